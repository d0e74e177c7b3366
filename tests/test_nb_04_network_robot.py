"""Chapter 4 (the network as the robot): Fig. 2 in the paper's setting, trained to its stop, at quick parameters."""
import math

import pytest
from nbtools import run_notebook

from robocal import paper
from robocal.nn.mlp import LBFGS_CONFIG, PAPER_CONFIG

SETTINGS = ("box", "full")
TRAINERS = ("adam", "lbfgs")
CONFIGS = {"adam": PAPER_CONFIG, "lbfgs": LBFGS_CONFIG}
NON_PARAMETRIC = ("paper", "residual", "matrix", "joints")
MODEL_INFORMED = ("jacobian", "hybrid")


@pytest.fixture(scope="module")
def glued(tmp_path_factory):
    return run_notebook("04_network_robot", tmp_path_factory.mktemp("nb04"))


def finite(x):
    return isinstance(x, (int, float)) and math.isfinite(x)


@pytest.mark.notebook
def test_settings_and_paper_numbers(glued):
    assert glued["nn_fig2_claim"] == paper.FIG2_CLAIM
    assert glued["nn_paper_073"] == paper.NETWORK_SEARCH_BEST_MSE
    assert glued["nn_073_rms_axis"] == pytest.approx(math.sqrt(3 * 0.73))
    assert glued["nn_073_rms_pose"] == pytest.approx(math.sqrt(0.73))
    for w in SETTINGS:
        assert 0.5 < glued[f"nn_before_rms_{w}"] < 10.0
        assert glued[f"nn_before_mse_axis_{w}"] == pytest.approx(
            glued[f"nn_before_rms_{w}"] ** 2 / 3)
    # the small volume is smaller than the whole range
    assert glued["nn_span_box"] < 0.6 * glued["nn_span_full"]
    assert 1000 < glued["nn_span_full"] < 2500


@pytest.mark.notebook
def test_paper_network_stops_with_train_and_test_errors(glued):
    for w in SETTINGS:
        for t in TRAINERS:
            key = f"nn_fig2_{w}_{t}"
            # the rule or the cap, whichever comes first (which one can hinge on rounding, so the
            # test asks for none); a plateau stop gained less than min_delta in its last `patience`
            # epochs, a capped one ran every epoch, and the chapter's sentence names it
            stop, cfg = glued[f"{key}_stop"], CONFIGS[t]
            assert stop in ("plateau", "max_epochs")
            assert glued[f"{key}_best_epoch"] < glued[f"{key}_epochs"]
            if stop == "plateau":
                assert glued[f"{key}_late_gain"] <= cfg.min_delta
            else:
                assert glued[f"{key}_epochs"] == glued[f"nn_{t}_cap"]
                assert "cut by its cap" in glued["nn_stops_text"]
            for k in ("train", "val", "test"):
                assert finite(glued[f"{key}_{k}"]) and glued[f"{key}_{k}"] > 0
            assert glued[f"{key}_mse_axis"] == pytest.approx(glued[f"{key}_test"] ** 2 / 3)
            assert glued[f"{key}_ratio"] == pytest.approx(
                glued[f"nn_before_rms_{w}"] / glued[f"{key}_test"])
        # the paper's Adam training ends above the uncorrected error (the chapter says so)
        assert glued[f"nn_fig2_{w}_adam_ratio"] < 1.0
        # L-BFGS fits the paper's network better than its Adam training
        assert glued["nn_lbfgs_below_adam"] > 0.9
        assert glued[f"nn_fig2_{w}_lbfgs_test"] < glued[f"nn_fig2_{w}_adam_test"]
        assert glued[f"nn_fig2_{w}_lbfgs_train"] < glued[f"nn_fig2_{w}_adam_train"]


@pytest.mark.notebook
def test_fig2_claim_per_setting(glued):
    # small volume: the converged paper network (P_i -> P_m) improves several-fold ...
    assert glued["nn_fig2_best_ratio_box"] > 2.0
    # ... but its training error shows the fit, not the data, limits it
    assert glued["nn_fig2_box_lbfgs_train"] > 5 * glued["nn_noise_rms"]
    # whole range: it improves a little, and cannot beat the pose-ambiguity bound
    assert glued["nn_fig2_best_ratio_full"] > 1.0
    assert glued["nn_fig2_full_lbfgs_test"] > 0.8 * glued["nn_flip_bound"]
    for w in SETTINGS:
        ratio = glued[f"nn_fig2_best_ratio_{w}"]
        expected = "holds" if ratio >= 10 else "does not hold"
        assert glued[f"verdict_fig2_{w}"].startswith(expected + " (")
        assert glued[f"nn_fig2_best_trainer_{w}"] in TRAINERS


@pytest.mark.notebook
def test_ambiguity_bound(glued):
    assert glued["nn_flip_same_pose"] < 1e-9                 # same nominal pose ...
    assert glued["nn_flip_error_difference"] > 0.5           # ... different real errors
    assert glued["nn_flip_bound"] >= glued["nn_flip_error_difference"] / 2
    assert glued["nn_flip_bound"] == pytest.approx(
        math.hypot(glued["nn_flip_error_difference"] / 2, glued["nn_noise_rms"]))
    assert glued["nn_flip_box_inside"] == 0.0                # no twin inside the small volume
    assert 1 < glued["nn_flip_ratio_bound"] < 10             # no 10x possible from P_i alone
    assert 0.05 < glued["nn_wrap_fraction"] < 0.6
    assert glued["nn_wrap_fraction_box"] < 0.05
    # every function of P_i over the whole range stays above the bound (51-pose sampling slack)
    for v in ("paper", "residual", "matrix"):
        assert glued[f"nn_var_full_{v}_test"] > 0.8 * glued["nn_flip_bound"]


@pytest.mark.notebook
def test_variants_chosen_on_validation(glued):
    # each variant stops on its holdout plateau or, at the quick parameters' cap, on max_epochs:
    # which of the two depends on rounding (BLAS kernels), so the test asks for no particular one;
    # the choice between variants below is made on held-out training poses either way
    assert {"plateau"} <= set(glued["nn_variant_stops"]) <= {"plateau", "max_epochs"}
    for w in SETTINGS:
        val = {v: glued[f"nn_var_{w}_{v}_val"] for v in NON_PARAMETRIC}
        assert all(finite(x) for x in val.values())
        assert glued[f"nn_best_{w}_key"] == min(val, key=val.get)   # chosen on held-out poses
        assert glued[f"nn_best_{w}_key"] not in MODEL_INFORMED
        best = glued[f"nn_best_{w}_key"]
        assert glued[f"nn_best_{w}_test"] == glued[f"nn_var_{w}_{best}_test"]
        for v in (*NON_PARAMETRIC, *MODEL_INFORMED):
            assert finite(glued[f"nn_var_{w}_{v}_train"])
            assert finite(glued[f"nn_var_{w}_{v}_test"])
        assert glued[f"nn_var_{w}_lm_test"] < 0.1
    # the residual target removes the identity from the network's job
    assert glued["nn_var_box_residual_test"] < 0.3 * glued["nn_var_box_paper_test"]
    # in the small volume a non-parametric network reaches the order of magnitude
    assert glued["nn_best_box_ratio"] >= 10
    # over the whole range, joint inputs beat every function of the pose
    assert glued["nn_var_full_joints_test"] < 0.6 * glued["nn_var_full_residual_test"]
    assert glued["nn_best_full_ratio"] > 2


@pytest.mark.notebook
def test_compensation(glued):
    naive = glued["nn_comp_naive_rms"]
    assert naive > 1.0
    assert glued["nn_comp_LM_rms"] < 0.05
    assert glued["nn_comp_nn_rms"] < 0.5 * naive                # compensated << naive
    assert glued["nn_comp_nn_rms"] < 2 * glued["nn_best_full_test"]
    assert glued["nn_comp_nn_max"] < glued["nn_comp_naive_max"]
    # LM lands closer than its (tracker-noise-limited) test RMS
    assert glued["nn_comp_LM_rms"] < glued["nn_var_full_lm_test"]


@pytest.mark.notebook
def test_fig2_curve_direction_and_floor(glued):
    # Fig. 2 as a curve: the ratio grows with the error size and shrinks with the box
    widths, scales = glued["fig2c_widths"], glued["fig2c_scales"]
    med = glued["fig2c_ratio_median"]          # (width, scale), before / after in RMS
    assert widths == sorted(widths) and widths[-1] == 1.0 and 0.0 in scales and len(scales) >= 4
    small, whole = 0, len(widths) - 1
    one, big = scales.index(1.0), scales.index(max(scales))
    assert med[small][big] > med[small][one] > med[whole][one]
    # the floor (a robot without errors) grows with the span the network must rebuild
    floor = glued["fig2c_floor_mm"]
    assert floor[whole] > floor[small] > 0
    # in the boxes the ratio is about the uncorrected error over that floor
    assert 0.3 < glued["fig2c_over_bound_min"] <= glued["fig2c_over_bound_max"] < 2
    assert set(glued["fig2c_stops"]) <= {"plateau", "max_epochs"}
