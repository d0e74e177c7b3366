"""Chapter 5 (GA-tuned networks, the paper's Fig. 6) executes and publishes its numbers."""
import math

import pytest
from nbtools import run_notebook

from robocal import paper


@pytest.fixture(scope="module")
def glued(tmp_path_factory):
    return run_notebook("05_ga_networks", tmp_path_factory.mktemp("nb05"))


@pytest.mark.notebook
def test_search_improves_and_is_consistent(glued):
    assert glued["nb05_best_monotone"] is True
    assert glued["nb05_best_val"] <= glued["nb05_first_best"]
    assert glued["nb05_best_val"] <= glued["nb05_paper_net_val"]
    # the best seed reproduces the network the search scored (recording test poses changes nothing)
    assert glued["nb05_best_val_retrained"] == pytest.approx(glued["nb05_best_val"], rel=1e-6)


@pytest.mark.notebook
def test_search_best_network_beats_no_calibration(glued):
    # trained to convergence, the search's best network corrects part of the error on the unseen
    # test poses (at quick parameters only just: the full search goes much further)
    assert glued["nb05_best_test"] < glued["nb05_uncal_test"]
    assert glued["nb05_vs_uncal"] == "better than"
    assert glued["nb05_best_val"] < 0.5 * glued["nb05_first_best"]


@pytest.mark.notebook
def test_networks_train_to_their_stop(glued):
    n = glued["nb05_n_stop_plateau"] + glued["nb05_n_stop_max_epochs"] + glued["nb05_n_stop_diverged"]
    assert n == glued["nb05_networks"]
    assert set(glued["nb05_stop_reasons"]) <= {"plateau", "max_epochs", "diverged"}
    assert glued["nb05_n_stop_plateau"] >= 1
    assert glued["nb05_best_stop_reason"] in ("plateau", "max_epochs")
    assert 0 <= glued["nb05_best_kept_epoch"] < glued["nb05_best_epochs"] <= glued["nb05_max_epochs"]
    if glued["nb05_best_stop_reason"] == "plateau":
        assert glued["nb05_best_epochs"] == glued["nb05_best_kept_epoch"] + 1 + glued["nb05_patience"]


@pytest.mark.notebook
def test_diversity_does_not_collapse(glued):
    g = glued["nb05_genotypes"]
    assert len(g) == glued["nb05_generations"] + 1
    assert min(g) >= 2 and glued["nb05_genotypes_last"] >= 2          # never one genotype
    assert glued["nb05_distinct_min"] == glued["nb05_population"]        # no duplicates in a generation
    assert glued["nb05_spread_last"] > 0.05


@pytest.mark.notebook
def test_parametric_references_far_below_the_networks(glued):
    # LM reaches the tracker noise (3 x 0.018^2 mm^2) on the test poses; robocal's GA gets well below uncalibrated
    assert 3e-4 < glued["nb05_lm_test"] < 5e-3
    assert glued["nb05_lm_val"] < 5e-3
    assert glued["nb05_ga_test"] < 0.2 * glued["nb05_uncal_test"]
    assert glued["nb05_ratio_to_lm"] > 100                  # the paper's conclusion, by far
    assert glued["nb05_best_test"] > glued["nb05_ga_test"]


@pytest.mark.notebook
def test_paper_number_and_verdict_follow_the_rule(glued):
    assert glued["nb05_paper_mse"] == paper.NETWORK_SEARCH_BEST_MSE
    assert glued["nb05_paper_minutes"] == paper.NETWORK_SEARCH_MINUTES
    assert glued["nb05_best_test_axis"] == pytest.approx(glued["nb05_best_test"] / 3)
    assert glued["nb05_fig6_ratio"] == pytest.approx(glued["nb05_best_test_axis"] / paper.NETWORK_SEARCH_BEST_MSE)
    assert glued["verdict_fig6"] == paper.verdict_value(glued["nb05_best_test_axis"], paper.NETWORK_SEARCH_BEST_MSE)
    assert glued["verdict_fig6"].startswith("reproduced") == (
        1 / paper.VERDICT_FACTOR <= glued["nb05_fig6_ratio"] <= paper.VERDICT_FACTOR)
    assert glued["nb05_vs_uncal"] == ("better than" if glued["nb05_best_test"] < glued["nb05_uncal_test"]
                                      else "worse than")
    assert glued["nb05_best_train"] > 0 and math.isfinite(glued["nb05_best_train"])
    assert 1 <= glued["nb05_families_near_best"] <= glued["nb05_families"]


@pytest.mark.notebook
def test_budget_readings_and_improvement_are_stated(glued):
    assert glued["nb05_budget_percent"] == round(100 * glued["nb05_population"] * glued["nb05_generations"]
                                                 / (paper.GA_POPULATION * paper.NETWORK_SEARCH_GENERATIONS))
    assert 0 <= glued["nb05_readings_passing"] <= 3
    assert (glued["nb05_readings_passing"] == 0) == (glued["nb05_passing_reading"] == "none")
    assert glued["nb05_gain_factor"] == pytest.approx(glued["nb05_first_best"] / glued["nb05_best_val"])
    assert glued["nb05_gain_factor"] >= glued["nb05_half_gain"] >= 1
    verdict = glued["nb05_no_improvement_verdict"]
    if glued["nb05_gain_factor"] <= 1.1:
        assert verdict.startswith("as in the paper")
    else:
        assert ("stalled" in verdict) == (glued["nb05_half_gain"] < 1.05)
    assert glued["nb05_uncal_gain"] == pytest.approx(glued["nb05_uncal_test"] / glued["nb05_best_test"])
