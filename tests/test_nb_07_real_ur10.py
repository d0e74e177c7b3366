"""Chapter 7 (the real UR10) executes; with the data it publishes the held-out numbers.

Without the data (the second fixture points ``data_path`` at an empty folder) it must still
run and publish every number its prose shows, as "nan".
"""
import math
import re

import nbformat
import numpy as np
import pytest
from _support import few_poses
from nbtools import BOOK, prose_keys, run_notebook, skip_without_data

import robocal
from robocal import paper


@pytest.fixture(scope="module")
def glued(tmp_path_factory):
    return run_notebook("07_real_ur10", tmp_path_factory.mktemp("nb07"))


@pytest.fixture(scope="module")
def glued_without_data(tmp_path_factory):
    empty = tmp_path_factory.mktemp("no_ipa_data")
    return run_notebook("07_real_ur10", tmp_path_factory.mktemp("nb07_nodata"),
                        data_path=str(empty))


def needs_data(glued):
    skip_without_data(glued, "ur10_have_data")


@pytest.mark.notebook
def test_builds_with_or_without_data(glued):
    assert glued["ur10_have_data"] == robocal.ipa_data_available()
    assert prose_keys("07_real_ur10") <= set(glued), sorted(prose_keys("07_real_ur10") - set(glued))


@pytest.mark.notebook
def test_data_absent_path_publishes_every_prose_number(glued_without_data):
    g = glued_without_data
    assert g["ur10_have_data"] is False
    missing = prose_keys("07_real_ur10") - set(g)
    assert not missing, f"prose keys not glued without the data: {sorted(missing)}"
    assert str(g["ur10_hybrid_rms_test"]) == "nan" and str(g["ur10_lm_rms_test_mean"]) == "nan"
    # the paper's number in this chapter's measure needs no data
    assert g["ur10_paper_rms_rms"] == paper.NETWORK_SEARCH_BEST_MSE


@pytest.mark.notebook
def test_paper_number_under_each_unit_reading(glued):
    best = paper.NETWORK_SEARCH_BEST_MSE
    assert glued["ur10_paper_rms_per_axis"] == pytest.approx(math.sqrt(3 * best))
    assert glued["ur10_paper_rms_per_pose"] == pytest.approx(math.sqrt(best))
    assert glued["ur10_paper_rms_rms"] == pytest.approx(best)


@pytest.mark.notebook
def test_data_and_model(glued):
    needs_data(glued)
    assert glued["ur10_rows"] == [11911, 1495, 2773, 632]      # the published files
    assert glued["ur10_n_poses_total"] == sum(glued["ur10_rows"])
    assert 0.001 < glued["ur10_tracker_sigma"] < 0.05          # mm
    assert glued["ur10_commanded_dev_max"] < 1.0               # mm: loader + UR10 model agree
    assert glued["ur10_commanded_dev_median"] < glued["ur10_commanded_dev_max"]
    assert 90 < glued["ur10_commanded_tool_z"] < 130           # the planned tool centre, mm


@pytest.mark.notebook
def test_registration(glued):
    needs_data(glued)
    tool = glued["ur10_tool"]
    assert abs(tool[0]) < 2 and abs(tool[1]) < 2 and 85 < tool[2] < 100   # mm
    assert glued["ur10_tool_radial"] < 2
    assert glued["ur10_tool_short"] == pytest.approx(glued["ur10_commanded_tool_z"] - tool[2])
    assert glued["ur10_frames_std_max_mm"] < 0.2              # the frames are pinned down
    assert 0.5 < glued["ur10_frames_train_rms"] < 1.5          # what is left is the robot
    assert glued["ur10_n_outliers"] < 20


@pytest.mark.notebook
def test_held_out_errors(glued):
    needs_data(glued)
    frames, lm = glued["ur10_frames_rms_test"], glued["ur10_lm_rms_test"]
    assert 0.5 < frames < 1.5                                  # the nominal arm misses by ~1 mm
    assert lm < 0.65 * frames                                  # the geometry removes a good part
    assert glued["ur10_lm_mean_test"] < lm                     # mean distance below the RMS
    assert glued["ur10_lm_rms_test_mean"] < 0.65 * glued["ur10_frames_rms_test_mean"]
    curve = dict(zip(glued["ur10_curve_n"], glued["ur10_curve_lm_rms"]))
    assert curve[max(curve)] < curve[min(curve)]
    assert glued["ur10_curve_lm_366"] < 1.1 * glued["ur10_curve_lm_all"]   # 366 poses nearly enough


@pytest.mark.notebook
def test_joint_maps(glued):
    needs_data(glued)
    assert glued["ur10_map_rms_test"] < 0.35 * glued["ur10_lm_rms_test"]
    assert glued["ur10_map_rms_test_mean"] < 0.35 * glued["ur10_lm_rms_test_mean"]
    assert glued["ur10_lm_over_map"] > 1 / 0.35
    assert all(8 <= h <= 32 for h in glued["ur10_map_harmonics"])
    curve = dict(zip(glued["ur10_curve_n"], glued["ur10_curve_map_rms"]))
    lm_curve = dict(zip(glued["ur10_curve_n"], glued["ur10_curve_lm_rms"]))
    assert curve[max(curve)] < curve[min(curve)]
    assert all(curve[n] <= lm_curve[n] + 1e-9 for n in curve)   # the map never hurts here
    # the splits agree, joint 6 is flat (its errors are invisible from positions)
    assert glued["ur10_map_split_dev_max"] < 0.5 * glued["ur10_map_amp_max"]
    assert glued["ur10_map_amp_j6"] < 0.1 * glued["ur10_map_amp_max"]


@pytest.mark.notebook
def test_hybrid_beats_geometry(glued):
    needs_data(glued)
    lm, hybrid = glued["ur10_hybrid_lm_rms_test"], glued["ur10_hybrid_rms_test"]
    assert lm == pytest.approx(glued["ur10_lm_rms_test"], abs=1e-9)   # same split, same LM
    assert glued["ur10_hybrid_map_rms_test"] == pytest.approx(glued["ur10_map_rms_test"],
                                                               abs=1e-9)   # same joint maps
    assert glued["ur10_hybrid_harmonics"] == glued["ur10_map_harmonics"][0]
    assert hybrid < 0.35 * lm
    assert hybrid <= glued["ur10_hybrid_map_rms_test"] + 0.01        # the network does not hurt
    # training beside held-out: no overfitting
    train = glued["ur10_hybrid_rms_train"]
    assert 0.7 * hybrid < train < 1.3 * hybrid
    assert glued["ur10_hybrid_stop_reason"] in ("plateau", "max_epochs")
    assert glued["ur10_hybrid_best_epoch"] < glued["ur10_hybrid_epochs_run"]
    if glued["ur10_hybrid_epochs"] >= 1000:
        assert glued["ur10_hybrid_stop_reason"] == "plateau"         # converged at full size


@pytest.mark.notebook
def test_temperature_explains_little(glued):
    needs_data(glued)
    assert glued["ur10_temp_range"] < 2.0                           # °C within series C
    before, after = glued["ur10_temp_rms_before"], glued["ur10_temp_rms_after"]
    assert before == pytest.approx(glued["ur10_lm_rms_test"], rel=1e-9)
    assert 0.95 * before < after < 1.02 * before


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
        assert hybrid[-1] > 2 * glued["ur10_hybrid_rms_test"]
        assert hybrid[-1] > glued[f"ur10_register_{s}_frames_own_rms"] - 0.3
    assert glued["ur10_register_hybrid_vs_lm"] < 0.2
    assert glued["ur10_tool_z_D"] > glued["ur10_tool_z"] + 5     # D's probe offset differs


@pytest.mark.notebook
def test_few_pose_protocol(glued):
    needs_data(glued)
    g = glued
    # the geometric fit of full poses beats LM on positions; the CV hybrid never loses to it
    assert g["ur10_proto_geo_mean"] < g["ur10_proto_lm_mean"] < g["ur10_proto_frames_mean"]
    assert 0.38 < g["ur10_proto_geo_mean"] < 0.44
    assert g["ur10_proto_hyb_max"] <= g["ur10_proto_lm_max"]
    assert g["ur10_proto_hyb_mean"] <= g["ur10_proto_geo_mean"] + 1e-12
    assert g["ur10_proto_rank"] < g["ur10_proto_n_params"] == 36
    # the all-pose fit's floor is the same on every draw's test poses (they are almost the
    # whole grid) and below each 80-pose fit: the draws differ by their estimation error
    assert g["ur10_proto_floor_max"] - g["ur10_proto_floor_min"] < 0.003
    assert 0 < g["ur10_proto_excess_min"] <= g["ur10_proto_excess_max"] < 0.06
    assert g["ur10_proto_excess_max"] - g["ur10_proto_excess_min"] == pytest.approx(
        g["ur10_proto_geo_max"] - g["ur10_proto_geo_min"], abs=0.003)
    assert 0 < g["ur10_proto_geo_std"] < g["ur10_proto_geo_max"] - g["ur10_proto_geo_min"]


@pytest.mark.notebook
def test_few_pose_prose_follows_the_numbers(glued):
    """The section's comparisons are computed from its glued numbers (the prose's words are
    picked by these codes), on the peer's own draws, beside the peer's published figures."""
    needs_data(glued)
    g = glued
    geo, hyb = g["ur10_proto_geo_mean"], g["ur10_proto_hyb_mean"]
    mu, sd = few_poses.PEER_N80["geometric"]
    assert (mu, sd) == (0.4213, 0.0052)     # ../shared/peers/README.md, N = 80
    assert g["ur10_proto_geo_vs_ext"] == (-1 if geo < mu - sd else 1 if geo > mu + sd else 0)
    assert g["ur10_proto_draws"] == list(range(len(g["ur10_proto_draws"]))) and len(g["ur10_proto_draws"]) >= 2
    assert g["ur10_proto_geo_spread"] == pytest.approx(g["ur10_proto_geo_max"]
                                                       - g["ur10_proto_geo_min"])
    assert g["ur10_proto_lm_spread"] == pytest.approx(g["ur10_proto_lm_max"]
                                                      - g["ur10_proto_lm_min"])
    assert g["ur10_proto_narrower"] == float(g["ur10_proto_geo_spread"]
                                             < g["ur10_proto_lm_spread"])
    assert g["ur10_proto_hyb_vs_geo"] == (0 if abs(hyb - geo) <= 1e-12 else np.sign(hyb - geo))
    nb = nbformat.read(BOOK / "07_real_ur10.ipynb", as_version=4)
    heads = [i for i, c in enumerate(nb.cells) if c.source.startswith("## ")]
    first = next(i for i in heads if nb.cells[i].source.startswith("## First result"))
    end = next(i for i in heads if i > first)
    section = "\n".join(c.source for c in nb.cells[first:end])
    assert "occamolab/lawkan" in section and "default_rng(1000 + s)" in section
    # the peer's figures are quoted from its repository; the data's authors are not quoted
    assert not re.search(r"\bissue\b", section, re.I) and "Landgraf" not in section


def test_few_pose_draws_are_the_peers():
    # draw s is the peer's permutation: np.random.default_rng(1000 + s), split at N
    for s in (0, 9):
        train, test = few_poses.protocol_draw(11911, 80, s)
        perm = np.random.default_rng(1000 + s).permutation(11911)
        assert np.array_equal(train, perm[:80]) and np.array_equal(test, perm[80:])
    with pytest.raises(ValueError, match="n_train"):
        few_poses.protocol_draw(10, 10, 0)
