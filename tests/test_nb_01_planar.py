"""Chapter 1 (planar robots) executes and reproduces the paper's Fig. 4 findings.

The notebook runs at its quick parameters (one seed per number of links, and a holdout stop
of 25 steps without a 2 % improvement instead of 30 without 1 %); the
assertions are the trends the chapter's text states, with tolerances.
"""
import numpy as np
import pytest
from nbtools import run_notebook

from robocal import paper


@pytest.fixture(scope="module")
def glued(tmp_path_factory):
    return run_notebook("01_planar", tmp_path_factory.mktemp("nb01"))


def arr(glued, name):
    return np.asarray(glued[name], dtype=float)


@pytest.mark.notebook
def test_fig4_values_published(glued):
    assert glued["fig4_n_links"] == [1, 2, 3, 4, 5, 6]
    for kind in ("lin", "art"):
        for key in ("test", "train", "holdout", "uncorrected"):
            v = arr(glued, f"fig4_{kind}_{key}_mse")
            assert v.shape == (6,) and np.all(np.isfinite(v)) and np.all(v > 0), (kind, key)
        ratio = arr(glued, f"fig4_{kind}_ratio_vs_1")
        np.testing.assert_allclose(ratio, arr(glued, f"fig4_{kind}_test_mse")
                                   / arr(glued, f"fig4_{kind}_test_mse")[0], rtol=1e-9)


@pytest.mark.notebook
def test_articulated_drop_is_two_orders_of_magnitude(glued):
    # the paper's claim: the articulated network, N >= 3 against N = 1
    ratio = arr(glued, "fig4_art_ratio_vs_1")
    assert glued["fig4_art_ratio_min_3up"] == pytest.approx(ratio[2:].min())
    assert ratio[2:].min() > 30.0
    assert np.all(np.diff(arr(glued, "fig4_art_test_mse")) > 0)  # worse with every link
    holds = bool(ratio[2:].min() >= glued["fig4_claim_factor"])
    assert glued["fig4_claim_factor"] == 100.0
    assert glued["verdict_fig4"].startswith(paper.verdict_claim(holds))
    assert glued["fig4_claim"] == paper.FIG4_CLAIM


@pytest.mark.notebook
def test_fig4_verdict_holds_from_four_links_and_three_is_short_by_its_floor(glued):
    # the factor is met at every N >= 4; where it is missed, the information floor misses it too
    assert {4, 5, 6} <= set(glued["fig4_holds_at"])
    assert set(glued["fig4_short_at"]) <= set(glued["fig4_floor_short_at"])
    text = glued["fig4_verdict_text"]
    assert text.startswith("holds") and ("floor" in text) == bool(glued["fig4_short_at"])
    # the spread over seeds is published with the ratio the verdict reads
    seeds = np.asarray(glued["fig4_art_seed_ratios"])
    assert seeds.shape == (6, glued["n_seeds"])


@pytest.mark.notebook
def test_networks_against_the_baselines(glued):
    art_net, art_const = arr(glued, "fig4_art_test_mse"), arr(glued, "fig4_art_constant_mse")
    art_raw = arr(glued, "fig4_art_uncorrected_mse")
    assert np.all(art_const < art_raw)
    assert np.all(art_net < art_const)          # converged: better than an offset at every N
    lin_net, lin_const = arr(glued, "fig4_lin_test_mse"), arr(glued, "fig4_lin_constant_mse")
    assert np.all(lin_const < 1e-20)            # the constant correction is exact
    assert np.all(lin_net > lin_const)          # so the network can only come close to it
    assert np.all(lin_net < 0.05 * arr(glued, "fig4_lin_uncorrected_mse"))


@pytest.mark.notebook
def test_training_error_beside_test_error_and_converged(glued):
    for kind in ("lin", "art"):
        train, test = arr(glued, f"fig4_{kind}_train_mse"), arr(glued, f"fig4_{kind}_test_mse")
        assert np.all(test < 2.0 * train) and np.all(test > 0.3 * train), kind
    assert glued["fig4_test_over_train_max"] < 2.0
    assert glued["curve_articulated_stop"] == "plateau"
    assert glued["curve_articulated_best"] < glued["curve_articulated_steps"]
    assert glued["curve_articulated_first_over_best"] > 10.0
    # every network stops on its holdout plateau, bar at most one linear network at the cap
    assert glued["fig4_n_plateau"] >= glued["fig4_n_networks"] - 1
    assert all(run[0] == "linear" for run in glued["fig4_capped"])
    assert glued["art_residual_stop_reasons"] == ["plateau"]


@pytest.mark.notebook
def test_linear_error_is_a_constant_offset(glued):
    assert glued["linear_error_spread_mm"] < 1e-9
    # min-max normalisation absorbs the offset: normalised targets equal normalised inputs
    assert glued["linear_norm_gap"] < 1e-12


@pytest.mark.notebook
def test_irreducible_floor(glued):
    nn, poly = arr(glued, "art_floor_nn"), arr(glued, "art_floor_poly")
    assert np.all(nn[:2] < 1e-3) and np.all(poly[:2] < 1e-3)  # error is a function of (x, y)
    assert np.all(nn[2:] > 1e-2)                              # redundant arm: it is not
    np.testing.assert_allclose(nn[2:], poly[2:], rtol=0.25)   # two estimators agree
    # the floor alone is two orders of magnitude above the one-link network
    assert np.all(arr(glued, "art_floor_over_n1_3up") > 30.0)


@pytest.mark.notebook
def test_networks_reach_the_floor(glued):
    floor, resid = arr(glued, "art_floor_nn"), arr(glued, "art_residual_mse")
    position = arr(glued, "art_check_position_mse")  # the same seeds as the floor
    assert np.all(resid[2:] < 1.5 * floor[2:]) and np.all(resid[2:] > 0.7 * floor[2:])
    assert np.all(position[2:] < 3.0 * floor[2:]) and np.all(position[2:] > 0.7 * floor[2:])
    assert np.all(resid[:2] < 0.05 * position[:2])  # the error target resolves N = 1, 2


@pytest.mark.notebook
def test_data_size_check(glued):
    assert glued["data_sizes"] == sorted(glued["data_sizes"])
    size = arr(glued, "size_articulated_mse")
    assert size[-1] < size[0]
    assert size[-1] > 0.7 * glued["size_art_floor"]
