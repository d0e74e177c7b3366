"""Chapter 7 (the real UR10) executes; with the data it publishes the held-out numbers."""
import pytest

from nbtools import run_notebook


@pytest.fixture(scope="module")
def glued(tmp_path_factory):
    return run_notebook("07_real_ur10", tmp_path_factory.mktemp("nb07"))


def needs_data(glued):
    if not glued["ur10_have_data"]:
        pytest.skip("ipa-robot-accuracy data not found; the chapter skipped its computations")


@pytest.mark.notebook
def test_builds_with_or_without_data(glued):
    assert glued["ur10_have_data"] in (True, False)


@pytest.mark.notebook
def test_data_and_model(glued):
    needs_data(glued)
    assert glued["ur10_rows"] == [11911, 1495, 2773, 632]
    assert 0.001 < glued["ur10_tracker_sigma"] < 0.05          # mm
    assert glued["ur10_commanded_dev_max"] < 1.0               # mm: loader + UR10 model agree


@pytest.mark.notebook
def test_registration(glued):
    needs_data(glued)
    tool = glued["ur10_tool"]
    assert abs(tool[0]) < 2 and abs(tool[1]) < 2 and 85 < tool[2] < 100   # mm
    assert 0.8 < glued["ur10_frames_train_rms"] < 1.2
    assert glued["ur10_n_outliers"] < 20


@pytest.mark.notebook
def test_held_out_errors(glued):
    needs_data(glued)
    # an earlier reference run: 0.99 mm (frames only) and 0.51 mm (+ LM) on an 80/20 split of series C
    assert glued["ur10_frames_rms_test"] == pytest.approx(0.99, abs=0.06)
    assert glued["ur10_lm_rms_test"] == pytest.approx(0.51, abs=0.04)
    assert glued["ur10_lm_mean_test"] < glued["ur10_lm_rms_test"]
    assert glued["ur10_frames_rms_test_mean"] == pytest.approx(0.99, abs=0.06)
    assert glued["ur10_lm_rms_test_mean"] == pytest.approx(0.51, abs=0.04)
    curve = dict(zip(glued["ur10_curve_n"], glued["ur10_curve_lm_rms"]))
    assert curve[max(curve)] < curve[min(curve)]
    assert curve[366] < 0.6


@pytest.mark.notebook
def test_joint_maps(glued):
    needs_data(glued)
    # measured: 0.120 mm on split 0, 0.12-0.14 over five splits, against LM's 0.48-0.50
    assert glued["ur10_map_rms_test"] < 0.16
    assert glued["ur10_map_rms_test_mean"] < 0.16
    assert glued["ur10_map_rms_test"] < 0.35 * glued["ur10_lm_rms_test"]
    assert all(8 <= h <= 32 for h in glued["ur10_map_harmonics"])
    curve = dict(zip(glued["ur10_curve_n"], glued["ur10_curve_map_rms"]))
    lm_curve = dict(zip(glued["ur10_curve_n"], glued["ur10_curve_lm_rms"]))
    assert curve[max(curve)] < curve[min(curve)]
    assert all(curve[n] <= lm_curve[n] + 1e-9 for n in curve)   # the map never hurts here


@pytest.mark.notebook
def test_hybrid_beats_geometry(glued):
    needs_data(glued)
    # the goal: <= 0.2 mm held-out (an earlier reference run, LM + network without maps: 0.26 mm);
    # measured 0.113 mm at the full 300 epochs
    lm, hybrid = glued["ur10_hybrid_lm_rms_test"], glued["ur10_hybrid_rms_test"]
    assert lm == pytest.approx(glued["ur10_lm_rms_test"], abs=1e-9)   # same split, same LM
    assert glued["ur10_hybrid_map_rms_test"] == pytest.approx(glued["ur10_map_rms_test"],
                                                               abs=1e-9)   # same joint maps
    assert glued["ur10_hybrid_harmonics"] == glued["ur10_map_harmonics"][0]
    assert hybrid <= 0.2
    assert hybrid < 0.35 * lm
    if glued["ur10_hybrid_epochs"] >= 300:
        assert hybrid < glued["ur10_hybrid_map_rms_test"]            # the network adds a little


@pytest.mark.notebook
def test_base_reregistration_across_series(glued):
    needs_data(glued)
    sizes = glued["ur10_register_n"]
    assert sizes[0] == 3 and sizes[-1] >= 20
    for s in "ABD":
        hybrid, lm = glued[f"ur10_register_{s}_hybrid_rms"], glued[f"ur10_register_{s}_lm_rms"]
        assert len(hybrid) == len(lm) == len(sizes)
        assert hybrid[-1] <= hybrid[0] + 1e-9            # more points, no worse
        assert 0.6 < hybrid[-1] < 2.0                     # mm: the calibration does not transfer
        assert hybrid[-1] > glued[f"ur10_register_{s}_frames_own_rms"] - 0.3
