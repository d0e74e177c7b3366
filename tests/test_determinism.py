"""Same seed, same numbers: every random entry point of robocal (numpy and torch).

Each entry point is called twice with the same integer seed and the outputs
are compared bit for bit (``assert_array_equal``); a third call with another
seed must differ, so that a test cannot pass because the seed is ignored and
the output is constant. Sizes are tiny: this checks reproducibility, not
quality.
"""
import numpy as np
import pytest

import robocal

ROBOT = robocal.kr6r900()
TRUE = ROBOT.with_errors(robocal.random_errors(ROBOT, rng=11))
Q = robocal.sample_joints(ROBOT, 40, rng=12)
MEASURED = TRUE.fk(Q)[:, :3, 3] + np.random.default_rng(13).normal(0, 0.02, (40, 3))
Q_PROBE = robocal.sample_joints(ROBOT, 7, rng=14)
TINY_NET = robocal.NetworkConfig(hidden=(4,), epochs=3, batch_size=8)


def _arrays(value) -> list:
    """The numbers inside ``value`` (array, tuple/list/dict of arrays, dataclass)."""
    if isinstance(value, dict):      # wall-clock "seconds" entries are not seeded
        return [a for k in sorted(value) if k != "seconds" for a in _arrays(value[k])]
    if isinstance(value, (list, tuple)):
        return [a for v in value for a in _arrays(v)]
    if hasattr(value, "__dataclass_fields__"):
        return [a for k in sorted(value.__dataclass_fields__) if k != "seconds"
                for a in _arrays(getattr(value, k))]
    if isinstance(value, (np.ndarray, float, int, np.floating, np.integer)):
        return [np.asarray(value)]
    return []


def assert_same_and_seeded(make):
    """``make(seed)`` twice with seed 0 gives identical numbers; seed 1 gives others."""
    a, b, c = _arrays(make(0)), _arrays(make(0)), _arrays(make(1))
    assert a, "nothing numeric to compare"
    assert len(a) == len(b)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    assert any(x.shape != z.shape or not np.array_equal(x, z) for x, z in zip(a, c)), \
        "a different seed gave identical numbers: the seed is ignored"


# --- numpy generators ---------------------------------------------------------------

@pytest.mark.parametrize("make", [
    lambda s: robocal.sample_joints(ROBOT, 5, rng=s),
    lambda s: robocal.sample_joints(ROBOT, 5, rng=s, box=ROBOT.limits / 2),
    lambda s: robocal.random_errors(ROBOT, rng=s),
    lambda s: robocal.random_errors(ROBOT, rng=s, distribution="uniform"),
    lambda s: robocal.make_dataset(ROBOT, TRUE, 5, rng=s),
    lambda s: robocal.make_dataset(ROBOT, TRUE, Q[:5], rng=s),        # noise only
    lambda s: robocal.data.make_train_test(ROBOT, TRUE, 4, 3, rng=s),
    lambda s: robocal.measure(TRUE, Q[:5], rng=s),
    lambda s: robocal.train_test_split(robocal.make_dataset(ROBOT, TRUE, 9, rng=0), 5, rng=s),
    lambda s: robocal.kinematics.random_linear_robot(3, rng=s),
    lambda s: robocal.kinematics.random_articulated_robot(3, rng=s),
    lambda s: robocal.kinematics.linear_data(3, 6, rng=s),
    lambda s: robocal.kinematics.articulated_data(3, 6, rng=s),
    lambda s: robocal.kinematics.sample_data(robocal.kinematics.random_articulated_robot(2, rng=0), 6, rng=s),
    lambda s: robocal.nn.split_validation(np.arange(20.0)[:, None], np.arange(20.0)[:, None],
                                       0.25, rng=s),
], ids=["sample_joints", "sample_joints_box", "random_errors", "random_errors_uniform",
        "make_dataset", "make_dataset_given_q", "make_train_test", "measure", "train_test_split",
        "random_linear_robot", "random_articulated_robot", "linear_data", "articulated_data",
        "sample_data", "split_validation"])
def test_numpy_entry_points_repeat_with_the_seed(make):
    assert_same_and_seeded(make)


def test_a_generator_and_its_seed_give_the_same_numbers():
    """rng may be a seed or a numpy Generator: default_rng(seed) gives the same stream."""
    a = robocal.make_dataset(ROBOT, TRUE, 5, rng=3)
    b = robocal.make_dataset(ROBOT, TRUE, 5, rng=np.random.default_rng(3))
    np.testing.assert_array_equal(a.measured, b.measured)


# --- calibration methods (numpy GA / scipy DE / torch networks) ----------------------

CALIBRATIONS = {
    "ga": dict(generations=5, population=10),
    "de": dict(maxiter=3, popsize=5),
    "nn": dict(epochs=3),
    "hybrid": dict(epochs=3),
}


@pytest.mark.parametrize("method", sorted(CALIBRATIONS))
def test_calibrate_repeats_with_the_seed(method):
    def make(seed):
        res = robocal.calibrate(ROBOT, Q, MEASURED, method=method, rng=seed,
                                **CALIBRATIONS[method])
        return res.predict(Q_PROBE), res.history
    assert_same_and_seeded(make)


#: methods whose seed only assigns poses to cross-validation folds: the selection records
#: (held-out errors per candidate) must follow the seed, the prediction may not change
SELECTIONS = {
    "geometric": dict(folds=4, prior="cv"),
    "hybrid_cv": dict(harmonics=[2], folds=4, networks=((4,),), epochs=3),
}


def _selection_records(res):
    if res.method == "geometric":
        return res.info["ridge_choice"].pose_errors
    return (res.choice.pose_errors, res.network_choice.holdout_mse)


@pytest.mark.parametrize("method", sorted(SELECTIONS))
def test_cross_validated_methods_repeat_with_the_seed(method):
    def make(seed):
        res = robocal.calibrate(ROBOT, Q, MEASURED, method=method, rng=seed,
                                **SELECTIONS[method])
        return res.predict(Q_PROBE), res.history, _selection_records(res)
    assert_same_and_seeded(make)


def test_every_random_calibration_method_is_covered():
    deterministic = {"lm", "frames"}     # least squares: no rng at all
    assert set(CALIBRATIONS) | set(SELECTIONS) | deterministic == \
        set(robocal.METHODS)


@pytest.mark.parametrize("method", ["lm", "frames"])
def test_deterministic_methods_ignore_the_seed(method):
    a = robocal.calibrate(ROBOT, Q, MEASURED, method=method, rng=0).predict(Q_PROBE)
    b = robocal.calibrate(ROBOT, Q, MEASURED, method=method, rng=1).predict(Q_PROBE)
    np.testing.assert_array_equal(a, b)


# --- networks (torch) -----------------------------------------------------------------

X = np.linspace(0.0, 100.0, 32)[:, None]
Y = np.hstack([np.sin(X / 20), X / 50])


def test_train_network_repeats_with_the_seed():
    def make(seed):
        net = robocal.train_network(X, Y, TINY_NET, rng=seed, x_val=X[:8], y_val=Y[:8])
        return net.predict(X), net.history
    assert_same_and_seeded(make)


def test_torch_generator_repeats_with_the_seed():
    import torch

    def make(seed):
        return torch.rand(5, generator=robocal.nn.torch_generator(seed)).numpy()
    assert_same_and_seeded(make)


def test_train_batched_repeats_with_the_seed():
    def make(seed):
        nets = robocal.nn.train_batched(X, Y, TINY_NET, rng=seed, n_members=2)
        return nets.predict(X)
    assert_same_and_seeded(make)


def test_search_networks_repeats_with_the_seed():
    space = robocal.SearchSpace(layers=(1, 1), neurons=(2, 4), epochs=(2, 3), batch_sizes=(8,))

    def make(seed):
        res = robocal.search_networks(X, Y, space=space, rng=seed, population=3,
                                      generations=1, elite=1)
        return res.best_fitness, res.best_seed, res.history
    assert_same_and_seeded(make)
