"""Chapter 6 (data density, the paper's Fig. 7): a distribution of random architectures, converged,
against the uncorrected baseline, with the paper's claim tested per volume (quick parameters)."""
import math

import pytest
from nbtools import run_notebook

from robocal import paper
from robocal.nn.mlp import STOP_REASONS


@pytest.fixture(scope="module")
def glued(tmp_path_factory):
    return run_notebook("06_data_density", tmp_path_factory.mktemp("nb06"))


def finite_positive(x):
    return isinstance(x, (int, float)) and math.isfinite(x) and x > 0


@pytest.mark.notebook
def test_the_uncorrected_baseline_is_published_for_every_volume(glued):
    base = glued["nb06_uncorrected"]
    assert len(base) == len(glued["nb06_volumes"]) >= 2
    assert all(finite_positive(b) for b in base)
    # the geometric errors grow with the workspace: the whole range is worse than the small box
    assert base[0] < base[-1]
    # and they are far above the tracker noise the test poses carry
    assert min(base) > 100 * glued["nb06_noise_floor"]


@pytest.mark.notebook
def test_a_distribution_of_draws_every_network_with_its_stop_reason(glued):
    assert glued["nb06_n_draws"] >= 5
    n_nets = (glued["nb06_n_draws"] + 1) * len(glued["nb06_volumes"]) * len(glued["nb06_sizes"])
    assert glued["nb06_n_networks"] == n_nets
    reasons = glued["nb06_stop_reasons"]
    assert set(reasons) <= set(STOP_REASONS)
    assert sum(reasons.values()) == n_nets
    # the stopping rule, not the cap, ends most trainings
    assert glued["nb06_n_plateau"] == reasons.get("plateau", 0) >= 0.75 * n_nets


@pytest.mark.notebook
def test_the_median_draw_improves_with_data_in_the_small_volume(glued):
    small = glued["nb06_volumes"].index(glued["nb06_small_volume"])
    medians = glued["nb06_median_test"][small]
    assert all(finite_positive(m) for m in medians)
    assert medians[-1] < 0.8 * medians[0]
    assert glued["nb06_median_ratio"][small] < glued["nb06_median_ratio_first"][small]
    assert glued["nb06_median_falls"][small] is True
    # in the dense small box the median draw corrects part of the error ...
    assert glued["nb06_median_ratio"][small] < 1
    assert glued["nb06_fraction_beat"][small] >= 0.5


@pytest.mark.notebook
def test_the_small_volume_is_the_easiest(glued):
    assert glued["nb06_density_ratio"] > 5
    ratios = glued["nb06_median_ratio"]
    assert ratios[0] < ratios[-1]
    assert glued["nb06_densest_is_best"] is True
    # the trend of the paper's claim: an order of magnitude (in MSE) in the dense box, not over the whole range
    assert ratios[0] <= 1 / glued["nb06_claim_factor"] < ratios[-1]
    assert glued["nb06_fraction_reach"][0] >= 0.6 and glued["nb06_fraction_reach"][-1] <= 0.2


@pytest.mark.notebook
def test_training_error_is_published_beside_test_error(glued):
    train, test = glued["nb06_median_train"], glued["nb06_median_test"]
    assert len(train) == len(test) == len(glued["nb06_volumes"])
    assert all(finite_positive(m) for row in train for m in row)
    small = glued["nb06_volumes"].index(glued["nb06_small_volume"])
    # fitted rows are easier than fresh poses: training error below test error with few poses
    assert train[small][0] < test[small][0]
    assert glued["nb06_small_train_ratio"] == pytest.approx(glued["nb06_median_train_ratio"][small])


@pytest.mark.notebook
def test_the_verdict_follows_the_stated_rule(glued):
    factor = glued["nb06_claim_factor"]
    assert factor == 10.0
    expected = ["holds" if r <= 1 / factor else "does not hold" for r in glued["nb06_median_ratio"]]
    assert glued["nb06_verdict_by_volume"] == expected
    small = glued["nb06_volumes"].index(glued["nb06_small_volume"])
    assert glued["nb06_verdict_small"] == expected[small]
    rule = (f"median random network at least {factor:g}× below the uncorrected MSE at "
            f"{glued['nb06_max_n']} poses in the smallest volume")
    assert glued["nb06_verdict_fig7"] == paper.verdict_claim(expected[small] == "holds", rule)
    assert glued["nb06_claim"] == paper.FIG7_CLAIM
    assert glued["nb06_small_median_factor"] == pytest.approx(1 / glued["nb06_small_median_ratio"])
    reach = glued["nb06_fraction_reach"][small]
    assert 0 <= reach <= 1 and glued["nb06_small_fraction_reach"] == pytest.approx(100 * reach)
    assert glued["nb06_best_ratio"][small] <= glued["nb06_small_median_ratio"]
    # chapter 4's reading (10x in RMS = 100x in MSE) is stricter: never more draws reach it
    assert glued["nb06_claim_factor_rms"] == pytest.approx(factor ** 2)
    assert all(r <= f for r, f in zip(glued["nb06_fraction_reach_rms"], glued["nb06_fraction_reach"]))
    rms_holds = glued["nb06_small_median_ratio"] <= 1 / glued["nb06_claim_factor_rms"]
    rule_rms = rule.replace(f"{factor:g}×", f"{glued['nb06_claim_factor_rms']:g}×")
    assert glued["nb06_verdict_fig7_rms"] == paper.verdict_claim(rms_holds, rule_rms)


@pytest.mark.notebook
def test_lm_and_the_paper_network(glued):
    # parametric calibration with the same poses is close to the tracker noise and beats the networks
    assert glued["nb06_lm_small"] < 3 * glued["nb06_noise_floor"]
    assert glued["nb06_lm_vs_median_small"] > 10
    # the paper's 2 x 50 tanh network, converged, beats no correction in the small volume
    assert 0 < glued["nb06_paper_net_ratio"][0] < 1


@pytest.mark.notebook
def test_the_five_percent_box_and_density_apart_from_box_size(glued):
    # the +-5 % box stands beside the book's +-3 % box, with its own verdict
    assert 0.05 in glued["nb06_volumes"] and 0.03 in glued["nb06_volumes"]
    assert len(glued["nb06_verdict_by_volume"]) == len(glued["nb06_volumes"])
    # the density grid: more poses in one box is denser, a larger box with the same poses is sparser
    dens = glued["nb06_density_grid"]
    # every pair of boxes whose densities overlap is compared at a density inside both ranges
    volumes, pairs = glued["nb06_volumes"], glued["nb06_density_pairs"]
    overlapping = {(volumes[i], volumes[j]) for i in range(len(volumes)) for j in range(i + 1, len(volumes))
                   if max(min(dens[i]), min(dens[j])) <= min(max(dens[i]), max(dens[j]))}
    assert {(a, b) for a, b, *_ in pairs} == overlapping
    for a, b, d, ra, rb in pairs:
        i, j = volumes.index(a), volumes.index(b)
        assert max(min(dens[i]), min(dens[j])) <= d <= min(max(dens[i]), max(dens[j]))
        assert finite_positive(ra) and finite_positive(rb)
    assert all(row == sorted(row) for row in dens)
    assert all(dens[i][0] > dens[i + 1][0] for i in range(len(dens) - 1))
