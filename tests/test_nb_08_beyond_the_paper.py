"""Chapter 8 (beyond the paper) executes and publishes its key numbers."""
import pytest
from nbtools import run_notebook

STOPS = ("plateau", "max_epochs")


@pytest.fixture(scope="module")
def glued(tmp_path_factory):
    return run_notebook("08_beyond_the_paper", tmp_path_factory.mktemp("nb08"))


@pytest.mark.notebook
def test_backlash_needs_the_direction(glued):
    # backlash of 2 mrad leaves about a millimetre after LM ...
    assert 0.5 < glued["bl_rms_lm"] < 2.0
    assert glued["bl_rms_lm"] < glued["bl_rms_before"]
    # ... which a memoryless network cannot remove (it sees no direction); what it fits of the
    # training walks does not carry over to new walks
    assert glued["bl_rms_memoryless"] > 0.8 * glued["bl_rms_lm"]
    assert glued["bl_rms_train_memoryless"] < glued["bl_rms_memoryless"]
    # the commanded directions and the LSTM do, by far
    assert glued["bl_rms_direction"] < 0.25 * glued["bl_rms_memoryless"]
    assert glued["bl_rms_lstm"] < 0.5 * glued["bl_rms_memoryless"]
    assert glued["bl_rms_direction"] < 0.3
    assert glued["bl_n_test"] > 300 and glued["bl_window"] == 8


@pytest.mark.notebook
def test_commanded_directions_are_not_the_hidden_state(glued):
    # the controller's direction bits describe the simulated state at most, not all, poses ...
    for key in ("bl_explained_train", "bl_explained_test"):
        assert 0.7 < glued[key] < 0.995
    # ... and what is left of the direction network's error sits where they do not
    assert glued["bl_direction_rms_explained"] < 0.5 * glued["bl_direction_rms_unexplained"]


@pytest.mark.notebook
def test_backlash_networks_report_their_training(glued):
    for key in ("memoryless", "direction", "lstm"):
        assert glued[f"bl_stop_{key}"] in STOPS
        assert 0 <= glued[f"bl_best_{key}"] < glued[f"bl_epochs_{key}"]
        assert glued[f"bl_rms_train_{key}"] > 0
    assert glued["verdict_ch8_lstm"].startswith("holds")


@pytest.mark.notebook
def test_hybrid_removes_the_sag(glued):
    assert 0.2 < glued["cp_rms_sag"] < 1.0          # the compliance matters ...
    assert 50 < glued["cp_tau_max"] < 120            # N m at joint 2
    assert 0.15 < glued["cp_rms_lm"] < glued["cp_rms_sag"]   # LM absorbs part of it
    assert glued["cp_rms_map"] < glued["cp_rms_lm"]           # the joint maps a little more
    assert glued["cp_rms_hybrid"] < 0.5 * glued["cp_rms_lm"]  # the hybrid most of the rest
    assert glued["cp_rms_lm"] < 0.5 * glued["cp_rms_before"]
    assert glued["cp_rms_train_hybrid"] < glued["cp_rms_train_lm"]
    assert glued["cp_lm_over_hybrid"] == pytest.approx(glued["cp_rms_lm"] / glued["cp_rms_hybrid"])
    assert glued["cp_stop"] in STOPS and glued["cp_best_epoch"] < glued["cp_epochs_run"]
    assert glued["verdict_ch8_compliance"].startswith("holds")


@pytest.mark.notebook
def test_gp_bands_hold_their_coverage(glued):
    sizes = glued["gp_sizes"]
    assert sizes == sorted(sizes) and len(sizes) >= 2
    rms, sigma = glued["gp_rms"], glued["gp_sigma"]
    assert rms[-1] < rms[0] and sigma[-1] < sigma[0]   # more data, smaller error and sigma
    for c1, c2 in zip(glued["gp_cov1"], glued["gp_cov2"]):
        assert 0.683 - 0.12 < c1 < 0.683 + 0.12
        assert 0.954 - 0.07 < c2 <= 1.0
    # a plain deep ensemble's spread is overconfident at the smallest size
    assert glued["gp_ens_cov1"][0] < glued["gp_cov1"][0] - 0.15
    assert glued["gp_ens_cov2"][0] < 0.9
    assert glued["gp_ens_cov1_last"] < glued["gp_cov1_last"]
    assert all(0 <= k <= glued["gp_n_members"] for k in glued["gp_ens_converged"])
    assert glued["gp_ens_rms"][-1] < glued["gp_ens_rms"][0]
