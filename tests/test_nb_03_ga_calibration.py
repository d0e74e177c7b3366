"""Chapter 3 (GA calibration, the paper's Table 1 and Fig. 5) executes and publishes its numbers."""
import pytest
from nbtools import run_notebook

from robocal import paper

PAPER_MSE = dict(paper.TABLE1_AFTER)  # Table 1, read as per-axis mm^2
SIZES = (10, 100, 1000)
READINGS = ("axis", "pose", "rms")
NOISE = ("train", "both", "none")


@pytest.fixture(scope="module")
def glued(tmp_path_factory):
    return run_notebook("03_ga_calibration", tmp_path_factory.mktemp("nb03"))


@pytest.mark.notebook
def test_before_calibration_is_millimetres(glued):
    assert 0.3 < glued["ga_before_rms"] < 10.0
    assert glued["ga_before_mse_axis"] == pytest.approx(glued["ga_before_rms"] ** 2 / 3, rel=1e-9)


@pytest.mark.notebook
@pytest.mark.parametrize("n", [100, 1000])
def test_ga_beats_the_paper(glued, n):
    assert glued[f"ga_mse_axis_{n}"] < PAPER_MSE[n]
    assert glued[f"ga_time_to_paper_{n}"] > 0  # it reached the paper's accuracy


@pytest.mark.notebook
def test_ga_ten_poses_near_the_paper(glued):
    # 10 poses: the optimum itself scatters with the draw around the paper's value
    assert glued["ga_mse_axis_10"] < 2.5 * PAPER_MSE[10]
    assert glued["ga_draw_p10_mse_axis_10"] < PAPER_MSE[10] < 2 * glued["ga_draw_p90_mse_axis_10"]


@pytest.mark.notebook
@pytest.mark.parametrize("n", [10, 100, 1000])
def test_ga_converges_to_the_least_squares_optimum(glued, n):
    assert glued[f"ga_train_mse_{n}"] == pytest.approx(glued[f"lm_train_mse_{n}"], rel=1e-3)
    assert glued[f"ga_mse_axis_{n}"] == pytest.approx(glued[f"lm_mse_axis_{n}"], rel=0.05)
    assert 10 < glued[f"ga_generations_{n}"] < 100_000


@pytest.mark.notebook
def test_lm_at_the_noise_floor(glued):
    # 0.018 mm per axis, 20 identifiable parameters, 1000 poses: RMS ~ 0.018*sqrt(20/1000)
    assert 0.001 < glued["lm_rms_1000"] < 0.004
    assert glued["lm_train_mse_1000"] == pytest.approx(3 * 0.018 ** 2, rel=0.15)
    assert glued["lm_mse_axis_100"] < glued["lm_mse_axis_10"]


@pytest.mark.notebook
def test_de_improves(glued):
    for n in (10, 100):
        assert glued[f"de_mse_axis_{n}"] < 0.01 * glued["ga_before_mse_axis"]


@pytest.mark.notebook
def test_unit_reading(glued):
    assert glued["ga_unit_reading"] == "mse_axis"
    assert glued["ga_ratio_rms_10"] > 10  # RMS in mm is impossible: far above the paper's number


@pytest.mark.notebook
def test_plain_ga_stalls(glued):
    # the paper's genes with a fixed decaying step stop short of the optimum; adaptive does not
    assert glued["ga_plain_decay_rms"] > 1.2 * glued["ga_lm_train_rms_10"]
    assert glued["ga_plain_ident_rms"] == pytest.approx(glued["ga_lm_train_rms_10"], rel=1e-3)


@pytest.mark.notebook
@pytest.mark.parametrize("n", SIZES)
def test_scaled_before_equals_the_paper_under_each_reading(glued, n):
    for r in READINGS:
        assert glued[f"t1_before_{r}_{n}"] == pytest.approx(paper.TABLE1_BEFORE[n], rel=1e-6)
        assert glued[f"t1_before_relerr_{r}_{n}"] < 1e-6
    # the same number read as an RMS asks for the largest errors, read per pose for the smallest
    assert glued[f"t1_scale_rms_{n}"] > glued[f"t1_scale_axis_{n}"] > glued[f"t1_scale_pose_{n}"] > 0


@pytest.mark.notebook
@pytest.mark.parametrize("n", SIZES)
def test_paper_ga_generation_counts(glued, n):
    to_paper, reached = glued[f"pga_generations_to_paper_{n}"], glued[f"pga_reached_{n}"]
    assert isinstance(to_paper, int) and isinstance(reached, bool)
    # every run goes to its cap: the recorded test error never stops it
    assert glued[f"pga_stop_{n}"] == "generations"
    assert glued[f"pga_generations_{n}"] == glued[f"pga_cap_{n}"]
    if reached:
        assert 1 <= to_paper <= glued[f"pga_cap_{n}"]
    else:
        assert to_paper == -1 and "not reached within" in glued[f"pga_reached_text_{n}"]
    # the mutation step is swept over at least three values and the reported one is among them
    assert len(glued["pga_sigmas"]) >= 3 and glued[f"pga_sigma_{n}"] in glued["pga_sigmas"]
    # the literal GA cannot beat the least-squares optimum of its own data
    assert glued[f"pga_ratio_to_lm_{n}"] > 1
    assert glued[f"pga_mse_axis_{n}"] < paper.TABLE1_BEFORE[n]   # but it does improve


@pytest.mark.notebook
@pytest.mark.parametrize("n", SIZES)
def test_robocal_ga_on_the_scaled_robots(glued, n):
    assert glued[f"t1_ga_mse_axis_{n}"] == pytest.approx(glued[f"t1_lm_mse_axis_{n}"], rel=0.05)
    assert glued[f"t1_ga_stop_{n}"] in ("converged", "generations")   # never a clock
    if n > 10:
        assert 1 <= glued[f"t1_ga_generations_to_paper_{n}"] <= glued[f"t1_ga_generations_{n}"]


@pytest.mark.notebook
def test_unit_hypotheses_table(glued):
    for r in READINGS:
        for noise in NOISE:
            assert glued[f"hyp_{r}_{noise}_verdict"] in ("consistent", "contradicted")
    assert glued["hyp_noise_floor_axis"] == pytest.approx(0.018 ** 2)
    # a noisy test set cannot score below the noise: the paper's 1000-pose value is below that floor
    assert glued["hyp_axis_both_opt_1000"] > glued["hyp_noise_floor_axis"] > PAPER_MSE[1000]
    for r in READINGS:
        assert glued[f"hyp_{r}_both_verdict"] == "contradicted"
        assert glued[f"hyp_{r}_none_verdict"] == "consistent"     # noise-free: any after value
    assert glued["hyp_rms_train_verdict"] == "contradicted"
    assert glued["hyp_rms_train_worst"] > 10
    # per-axis with training noise: near the paper at 10 poses, far below it at 100 and 1000 (1/N)
    assert glued["hyp_axis_train_ratio_10"] < 3
    assert glued["hyp_axis_train_ratio_1000"] < 0.1 < glued["hyp_axis_train_ratio_10"]
    assert "per-axis" in glued["hyp_consistent"]
    # errors from the GA initialisation range: a per-axis before above all of the paper's values
    assert glued["hyp_init_before_inside_axis"] is False
    assert glued["hyp_init_before_axis"] > max(paper.TABLE1_BEFORE.values())


@pytest.mark.notebook
def test_table1_verdicts_and_reading(glued):
    assert "per-axis" in glued["table1_reading"]
    for n in SIZES:
        ga, pga = glued[f"ga_mse_axis_{n}"], glued[f"pga_mse_axis_{n}"]
        assert glued[f"verdict_table1_{n}"].startswith(paper.verdict_value(ga, PAPER_MSE[n]) + "; ours "
                                                       + ("below" if ga < PAPER_MSE[n] else "above"))
        assert glued[f"verdict_table1_paper_ga_{n}"].startswith(paper.verdict_value(pga, PAPER_MSE[n]) + "; "
                                                                + ("above" if pga > PAPER_MSE[n] else "below"))
        # the before row is matched by construction: never called a result
        assert glued[f"verdict_table1_before_{n}"].startswith("set to the paper's value, not compared")


@pytest.mark.notebook
def test_stop_reasons_are_published(glued):
    stops = {glued[f"ga_stop_{n}"] for n in SIZES}
    assert glued["ga_stops"] == ", ".join(sorted(stops))
    for k in ("decay", "raw", "ident"):
        assert glued[f"ga_plain_{k}_stop"] in ("converged", "generations")
        assert glued[f"ga_plain_{k}_seconds"] > 0


@pytest.mark.notebook
def test_summary_keys_present(glued):
    """Every chapter-3 key that the summary (book/09_summary.ipynb) reads is glued here."""
    import re

    import nbformat
    from nbtools import BOOK
    nb = nbformat.read(BOOK / "09_summary.ipynb", as_version=4)
    text = "\n".join(c.source for c in nb.cells if c.cell_type == "markdown")
    keys = set(re.findall(r"03_ga_calibration\.ipynb::([A-Za-z0-9_]+)", text))
    assert len(keys) >= 5
    assert sorted(keys - set(glued)) == []


# --- the chapter's helpers (book/_support/ga_calibration), without the notebook ------------------

def _chapter_support():
    import sys

    from nbtools import BOOK
    sys.path.insert(0, str(BOOK))   # the chapter's kernel starts in book/, where _support lives
    from _support import ga_calibration
    return ga_calibration


def test_paper_ga_caps():
    ch3 = _chapter_support()
    caps = ch3.paper_ga_caps(None, 2000)
    assert caps == {n: min(g, 2000) for n, g in paper.TABLE1_GENERATIONS.items()}
    assert ch3.paper_ga_caps({"10": 7}, 2000) == {10: 7}
    with pytest.raises(ValueError, match="paper_ga_generations"):
        ch3.paper_ga_caps({10: 0}, 2000)


def test_scale_table_meets_the_paper_before_row():
    import numpy as np

    import robocal
    ch3 = _chapter_support()
    robot = robocal.kr6r900()
    errors = robocal.random_errors(robot, rng=2020)
    sets = ch3.scaled_sets(robot, errors, [10], robocal.sample_joints(robot, 20, rng=1), data_seed=7)
    (header, rows), values = ch3.scale_table(sets)
    assert len(header) == 2 and [r[0] for r in rows] == list(ch3.SHORT)
    for key in ch3.SHORT.values():
        assert values[f"t1_before_{key}_10"] == pytest.approx(paper.TABLE1_BEFORE[10], rel=1e-6)
    # the same poses for every reading: only the size of the errors differs
    assert np.array_equal(sets.scaled[ch3.AXIS, 10][0].q, sets.scaled[ch3.RMS, 10][0].q)
    assert values["t1_scale_rms_10"] > values["t1_scale_axis_10"] > values["t1_scale_pose_10"] > 0
    assert values["ga_n_test"] == 20
