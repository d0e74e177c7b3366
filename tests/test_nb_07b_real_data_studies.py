"""Chapter 7b (studies on the real UR10 data) executes; with the data its trends hold.

Without the data (the second fixture points ``data_path`` at an empty folder) it must still
run and publish every number its prose shows, as "nan".
"""

import pytest
from nbtools import prose_keys, run_notebook, skip_without_data

import robocal
from robocal import paper

NAME = "07b_real_data_studies"


@pytest.fixture(scope="module")
def glued(tmp_path_factory):
    return run_notebook(NAME, tmp_path_factory.mktemp("nb07b"))


@pytest.fixture(scope="module")
def glued_without_data(tmp_path_factory):
    empty = tmp_path_factory.mktemp("no_ipa_data_07b")
    return run_notebook(NAME, tmp_path_factory.mktemp("nb07b_nodata"), data_path=str(empty))


def needs_data(glued):
    skip_without_data(glued, "b7_have_data")


@pytest.mark.notebook
def test_builds_and_publishes_its_prose_numbers(glued):
    assert glued["b7_have_data"] == robocal.ipa_data_available()
    assert prose_keys(NAME) <= set(glued), sorted(prose_keys(NAME) - set(glued))
    assert glued["b7_fig7_claim"] == paper.FIG7_CLAIM


@pytest.mark.notebook
def test_data_absent_path_publishes_every_prose_number(glued_without_data):
    g = glued_without_data
    assert g["b7_have_data"] is False
    missing = prose_keys(NAME) - set(g)
    assert not missing, f"prose keys not glued without the data: {sorted(missing)}"
    assert str(g["b7_lm_best"]) == "nan" and str(g["b7_final_mean"]) == "nan"


@pytest.mark.notebook
def test_density_trends(glued):
    needs_data(glued)
    assert 0.01 < glued["b7_floor_lo"] <= glued["b7_floor_hi"] < 0.03     # mm, from B-D's sigma
    sizes = glued["b7_density_sizes"]
    frames, lm = glued["b7_curve_frames_mean"], glued["b7_curve_lm_mean"]
    maps = glued["b7_curve_maps_mean"]
    assert all(g < 0.7 * f for g, f in zip(lm[1:], frames[1:]))       # geometry pays at once
    assert all(m <= g + 1e-9 for m, g in zip(maps, lm))                # maps never hurt here
    assert maps[-1] < 0.5 * lm[-1]                                     # with data, they pay
    assert lm[-1] < lm[0] and maps[-1] < maps[0]
    p90 = glued["b7_curve_maps_p90"]
    assert all(p > m for p, m in zip(p90, maps))
    assert glued["b7_stop_lm"] <= glued["b7_stop_maps"]                # the flexible model needs more
    assert glued["b7_maps_best"] > 2 * glued["b7_floor_hi"]            # not at the noise floor
    if max(sizes) >= 1000:
        assert 100 < glued["b7_reach_maps_2"] <= 3000                  # 0.2 mm: joint maps


@pytest.mark.notebook
def test_series_c_validation(glued):
    needs_data(glued)
    assert glued["b7_c_sessions"] == 3                                 # three temperature plateaus
    assert glued["b7_c_n1"] + glued["b7_c_n2"] + glued["b7_c_n3"] == glued["b7_c_n_used"]
    assert glued["b7_c_t1"] < glued["b7_c_t3"] < glued["b7_c_t2"]
    assert glued["b7_c_edge_below_limit"] == 0       # at the range's edge only at the data limit
    if glued["b7_c_n_used"] == 2773:                                   # all of series C
        assert glued["b7_c_n_edge"] == 0                               # every choice inside
        assert glued["b7_c_h_min"] > 32                                # the widening was needed
    assert glued["b7_c_h_max"] > 32
    for kind in ("blocked", "random"):
        assert glued[f"b7_c_{kind}_maps"] < 0.5 * glued[f"b7_c_{kind}_lm"]
        assert glued[f"b7_c_{kind}_hybrid"] <= glued[f"b7_c_{kind}_maps"] + 0.02
    assert glued["b7_c_blocked_over_random"] > 0.95                    # blocked is no easier


@pytest.mark.notebook
def test_cross_series_and_joint_ranges(glued):
    needs_data(glued)
    for key in ("base_lm", "frames_lm", "base_hybrid", "frames_hybrid"):
        assert 0.3 < glued[f"b7_x_{key}_mean"] < 2.0                   # mm: no transfer
    assert glued["b7_x_inside_share_min"] < 50                         # A, B, D leave C's range
    assert glued["b7_x_warning"].startswith("joint map:")              # and the map says so


@pytest.mark.notebook
def test_pose_selection_and_saved_report(glued):
    needs_data(glued)
    sel = glued["b7_sel"]
    assert set(sel) and all(0.2 < v["selected"] < 1.5 and 0.2 < v["random_mean"] < 1.5
                            for v in sel.values())
    assert glued["b7_final_same"] == 1.0                               # the report survives
    assert glued["b7_final_mean"] < glued["b7_final_rms"] < glued["b7_final_max"]
    assert glued["b7_final_mean"] < glued["b7_final_p90"] < glued["b7_final_max"]
    assert glued["b7_final_mean"] < 0.2                                # the hybrid of series C
