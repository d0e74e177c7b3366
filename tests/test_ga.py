"""The generic genetic algorithm (robocal.ga): operators and main loop."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robocal import ga


def sphere(pop):
    return np.sum(np.asarray(pop) ** 2, axis=1)


def ellipsoid(pop):
    """Rotated, badly conditioned quadratic (condition number 1e4)."""
    pop = np.asarray(pop)
    rot = np.linalg.qr(np.random.default_rng(7).normal(size=(pop.shape[1],) * 2))[0]
    w = np.logspace(0, 4, pop.shape[1])
    return (pop @ rot) ** 2 @ w


seeds = st.integers(0, 2**32 - 1)


# --------------------------------------------------------------------------- operators
@given(seeds, st.integers(1, 40), st.integers(1, 6))
def test_init_uniform_inside_bounds(seed, size, genes):
    lower, upper = -np.arange(1, genes + 1.0), np.arange(1, genes + 1.0) * 2
    pop = ga.init_uniform(lower, upper, size, rng=seed)
    assert pop.shape == (size, genes)
    assert np.all(pop >= lower) and np.all(pop <= upper)


def test_init_uniform_is_deterministic():
    a = ga.init_uniform([0, 0], [1, 1], 5, rng=3)
    b = ga.init_uniform([0, 0], [1, 1], 5, rng=3)
    c = ga.init_uniform([0, 0], [1, 1], 5, rng=4)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_sel_tournament_prefers_good_individuals():
    fitness = np.arange(100.0)  # index = rank
    winners = ga.sel_tournament(fitness, 5000, tournsize=3, rng=0)
    assert winners.shape == (5000,) and winners.min() >= 0 and winners.max() < 100
    # expected rank of the best of 3 uniform draws is ~ 1/4 of the range
    assert 20 < winners.mean() < 30
    uniform = ga.sel_tournament(fitness, 5000, tournsize=1, rng=0)
    assert 45 < uniform.mean() < 55


def test_sel_tournament_full_size_almost_always_best():
    fitness = np.array([5.0, 0.1, 3.0, 4.0])
    winners = ga.sel_tournament(fitness, 200, tournsize=20, rng=1)
    assert np.mean(winners == 1) > 0.95


def test_sel_best_orders_and_counts():
    assert ga.sel_best([3.0, 1.0, 2.0, 0.5], 3).tolist() == [3, 1, 2]


@given(seeds, st.floats(0.0, 1.0))
def test_cx_blend_preserves_sum_and_box(seed, alpha):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(4, 5)), rng.normal(size=(4, 5))
    c1, c2 = ga.cx_blend(a, b, alpha, rng=seed)
    assert c1.shape == c2.shape == a.shape
    np.testing.assert_allclose(c1 + c2, a + b, atol=1e-12)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    span = hi - lo
    assert np.all(c1 >= lo - alpha * span - 1e-12) and np.all(c1 <= hi + alpha * span + 1e-12)


def test_cx_blend_alpha_zero_stays_between_parents():
    a, b = np.zeros((50, 3)), np.ones((50, 3))
    c1, c2 = ga.cx_blend(a, b, 0.0, rng=0)
    assert np.all((c1 >= 0) & (c1 <= 1) & (c2 >= 0) & (c2 <= 1))


@given(seeds)
def test_cx_line_children_on_the_parents_line(seed):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(3, 4)), rng.normal(size=(3, 4))
    c1, _ = ga.cx_line(a, b, 0.5, rng=seed)
    d, e = c1 - a, b - a
    cos = np.sum(d * e, 1) / (np.linalg.norm(d, axis=1) * np.linalg.norm(e, axis=1))
    np.testing.assert_allclose(np.abs(cos), 1.0, atol=1e-9)


@given(seeds)
def test_cx_sbx_is_symmetric_about_the_parents(seed):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(6, 3)), rng.normal(size=(6, 3))
    c1, c2 = ga.cx_sbx(a, b, 15.0, rng=seed)
    np.testing.assert_allclose(c1 + c2, a + b, atol=1e-12)


def test_mut_gaussian_probability_and_scale():
    x = np.zeros((2000, 4))
    assert np.array_equal(ga.mut_gaussian(x, 1.0, indpb=0.0, rng=0), x)
    assert np.array_equal(ga.mut_gaussian(x, 0.0, indpb=1.0, rng=0), x)
    y = ga.mut_gaussian(x, np.array([1.0, 2.0, 3.0, 4.0]), indpb=1.0, rng=0)
    np.testing.assert_allclose(y.std(axis=0), [1, 2, 3, 4], rtol=0.06)
    z = ga.mut_gaussian(x, 1.0, indpb=0.25, rng=0)
    assert abs(np.mean(z != 0) - 0.25) < 0.02


def test_mut_correlated_follows_population_shape():
    rng = np.random.default_rng(0)
    pop = rng.normal(size=(400, 2)) * [10.0, 0.1]
    y = ga.mut_correlated(np.zeros((4000, 2)), pop, 1.0, rng=1)
    np.testing.assert_allclose(y.std(axis=0), pop.std(axis=0), rtol=0.1)


@given(seeds, st.floats(0.1, 5.0))
def test_repair_reflect_respects_bounds(seed, scale):
    x = np.random.default_rng(seed).normal(size=(20, 3)) * scale * 3
    lower, upper = -np.ones(3) * scale, np.ones(3) * scale * 2
    y = ga.repair_reflect(x, lower, upper)
    assert np.all(y >= lower) and np.all(y <= upper)
    inside = np.all((x >= lower) & (x <= upper), axis=1)
    assert np.array_equal(y[inside], x[inside])


def test_one_fifth_rule():
    assert ga.one_fifth_rule(1.0, 0.5) == pytest.approx(1 / 0.85)
    assert ga.one_fifth_rule(1.0, 0.05) == pytest.approx(0.85)
    assert ga.one_fifth_rule(1.0, 0.2) == 1.0


def test_mapped_matches_batched():
    pop = np.random.default_rng(0).normal(size=(7, 3))
    ev = ga.mapped(lambda x: float(np.sum(x ** 2)))
    np.testing.assert_allclose(ev(pop), sphere(pop))


# --------------------------------------------------------------------------- evolve
def test_evolve_reaches_target_on_sphere():
    res = ga.evolve(sphere, [-5] * 4, [5] * 4, rng=1, target=1e-10)
    assert res.stop_reason == "target" and res.fitness <= 1e-10
    assert np.all(np.abs(res.best) < 1e-4)


def test_evolve_reaches_target_on_rotated_ellipsoid():
    # rotation-invariant variant: population-shaped mutation, gentle SBX
    res = ga.evolve(ellipsoid, [-1] * 8, [1] * 8, rng=2, target=1e-8, generations=5000,
                    crossover="sbx", mutation="correlated")
    assert res.stop_reason == "target", res.fitness


def test_decaying_step_is_worse_than_adaptive():
    kw = dict(generations=1500, patience=None, crossover="sbx", mutation="correlated")
    adaptive = ga.evolve(ellipsoid, [-1] * 8, [1] * 8, rng=3, **kw)
    decay = ga.evolve(ellipsoid, [-1] * 8, [1] * 8, rng=3, adapt="decay", decay=0.99, **kw)
    assert adaptive.fitness < 1e-3 * decay.fitness


@pytest.mark.parametrize("options", [dict(crossover="line"), dict(crossover="sbx"),
                                     dict(mutation="correlated"), dict(adapt="one_fifth")])
def test_evolve_variants_improve(options):
    res = ga.evolve(sphere, [-5] * 3, [5] * 3, rng=4, generations=300, **options)
    assert res.fitness < 1e-3 * res.history["best"][0]


def test_same_seed_same_numbers():
    a = ga.evolve(ellipsoid, [-1] * 5, [1] * 5, rng=11, generations=50)
    b = ga.evolve(ellipsoid, [-1] * 5, [1] * 5, rng=11, generations=50)
    c = ga.evolve(ellipsoid, [-1] * 5, [1] * 5, rng=12, generations=50)
    assert np.array_equal(a.best, b.best) and np.array_equal(a.history["best"], b.history["best"])
    assert not np.array_equal(a.best, c.best)


def test_history_is_monotone_with_elitism_and_bounds_hold():
    lower, upper = np.array([1.0, 2.0, -3.0]), np.array([2.0, 4.0, -1.0])
    seen = []

    def evaluate(pop):
        seen.append(pop.copy())
        return sphere(pop)

    res = ga.evolve(evaluate, lower, upper, rng=5, generations=40, population=12)
    allpop = np.concatenate(seen)
    assert np.all(allpop >= lower) and np.all(allpop <= upper)
    best = res.history["best"]
    assert len(best) == res.generations + 1 == 41
    assert np.all(np.diff(best) <= 0)
    assert res.evaluations == 12 + 40 * 10
    assert 6.0 <= res.fitness < best[0]  # heading for the corner (1, 2, -1), f = 6


def test_stop_rules():
    assert ga.evolve(sphere, [-1] * 2, [1] * 2, rng=0, generations=7).generations == 7
    res = ga.evolve(sphere, [-1] * 2, [1] * 2, rng=0, max_seconds=0.05, patience=None)
    assert res.stop_reason == "max_seconds" and res.seconds >= 0.05
    flat = ga.evolve(lambda p: np.ones(len(p)), [-1] * 2, [1] * 2, rng=0, patience=20,
                     generations=1000)
    assert flat.stop_reason == "converged" and flat.generations == 20


def test_monitor_and_initial():
    res = ga.evolve(sphere, [-1] * 3, [1] * 3, rng=0, generations=5,
                    monitor=lambda best: float(np.abs(best).sum()), initial=np.zeros((1, 3)))
    assert res.fitness == 0.0 and len(res.history["monitor"]) == 6
    assert res.history["monitor"][0] == 0.0


@pytest.mark.parametrize("bad", [dict(population=2), dict(crossover="nope"), dict(adapt="x")])
def test_bad_options(bad):
    with pytest.raises(ValueError):
        ga.evolve(sphere, [-1] * 2, [1] * 2, rng=0, **bad)


def test_bad_bounds():
    with pytest.raises(ValueError, match="bounds"):
        ga.evolve(sphere, [1, 1], [0, 2], rng=0)


@settings(max_examples=10, deadline=None)
@given(seeds)
def test_best_is_inside_bounds_and_matches_its_fitness(seed):
    lower, upper = np.array([-2.0, 0.5]), np.array([1.0, 3.0])
    res = ga.evolve(sphere, lower, upper, rng=seed, generations=20)
    assert np.all(res.best >= lower) and np.all(res.best <= upper)
    assert res.fitness == pytest.approx(float(sphere(res.best[None])[0]))


# --------------------------------------------------------------------------- the paper's GA
from robocal import paper  # noqa: E402


def shifted_sphere(centre):
    return lambda pop: np.sum((np.asarray(pop) - centre) ** 2, axis=1)


def test_sel_truncation_only_picks_the_best():
    fit = np.array([5.0, 0.1, 3.0, 4.0, 0.2, 9.0])
    idx = ga.sel_truncation(fit, 1000, 2, rng=0)
    assert set(idx.tolist()) == {1, 4}
    assert 0.4 < np.mean(idx == 1) < 0.6
    with pytest.raises(ValueError, match="n_best"):
        ga.sel_truncation(fit, 3, 7, rng=0)


@given(seeds)
def test_cx_uniform_swaps_genes(seed):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(5, 4)), rng.normal(size=(5, 4))
    c1, c2 = ga.cx_uniform(a, b, 0.5, rng=seed)
    assert np.all((c1 == a) | (c1 == b)) and np.all((c2 == a) | (c2 == b))
    np.testing.assert_allclose(c1 + c2, a + b, atol=1e-12)
    same, _ = ga.cx_uniform(a, b, 0.0, rng=seed)
    assert np.array_equal(same, a)


def test_evolve_paper_initialises_in_the_paper_range_and_is_deterministic():
    first = []

    def evaluate(pop):
        if not first:
            first.append(pop.copy())
        return shifted_sphere(0.004)(pop)

    a = ga.evolve_paper(evaluate, 24, rng=3, generations=40)
    low, high = paper.GA_INIT_RANGE
    assert first[0].shape == (paper.GA_POPULATION, 24)
    assert np.all(first[0] >= low) and np.all(first[0] <= high)
    b = ga.evolve_paper(shifted_sphere(0.004), 24, rng=3, generations=40)
    c = ga.evolve_paper(shifted_sphere(0.004), 24, rng=4, generations=40)
    assert np.array_equal(a.best, b.best) and np.array_equal(a.history["best"], b.history["best"])
    assert not np.array_equal(a.best, c.best)
    assert a.generations == 40 and a.evaluations == 30 * 41 and len(a.history["best"]) == 41


def test_evolve_paper_operator_order(monkeypatch):
    calls = []
    for name, label in [("sel_truncation", "selection"), ("mut_gaussian", "mutation"),
                        ("cx_uniform", "recombination")]:
        original = getattr(ga, name)

        def wrapper(*args, _f=original, _label=label, **kwargs):
            calls.append(_label)
            return _f(*args, **kwargs)
        monkeypatch.setattr(ga.algorithm, name, wrapper)   # where evolve looks them up
        if name == "cx_uniform":                            # ... or through the crossovers' table
            monkeypatch.setattr(ga.algorithm, "CROSSOVERS", {**ga.algorithm.CROSSOVERS, "uniform": wrapper})
    ga.evolve_paper(shifted_sphere(0.003), 4, rng=0, generations=5)
    assert len(calls) == 15
    assert tuple(calls[:3]) == paper.GA_OPERATOR_ORDER == ("selection", "mutation", "recombination")
    assert calls == list(paper.GA_OPERATOR_ORDER) * 5


def test_evolve_paper_improves_and_travels_outside_the_init_range():
    inside = ga.evolve_paper(shifted_sphere(0.005), 6, rng=1, generations=300)
    assert inside.fitness < 1e-3 * inside.history["best"][0]
    outside = ga.evolve_paper(shifted_sphere(-0.02), 6, rng=1, generations=600, sigma=1e-3)
    assert outside.fitness < 1e-2 * outside.history["best"][0]
    assert np.all(outside.best < 0)  # unbounded after the initialisation


def test_evolve_paper_has_no_elitism_and_a_fixed_step():
    # a fixed step and full replacement: the best of a generation rises again, which an elite forbids
    res = ga.evolve_paper(shifted_sphere(0.005), 6, rng=2, generations=400, sigma=1e-3)
    best = res.history["best"]
    assert np.any(np.diff(best) > 0)
    assert res.fitness == pytest.approx(best.min())   # the best ever seen is reported
    elitist = ga.evolve(shifted_sphere(0.005), [1e-8] * 6, [1e-2] * 6, rng=2, generations=100)
    assert np.all(np.diff(elitist.history["best"]) <= 0)


def test_evolve_paper_needs_no_jacobian(monkeypatch):
    import robocal
    from robocal.calibration import identification, problem
    from robocal.kinematics import jacobians

    def forbidden(*args, **kwargs):
        raise AssertionError("the paper's GA must not use the identification Jacobian")
    for module in (jacobians, identification, problem, robocal.kinematics):
        if hasattr(module, "position_jacobian"):
            monkeypatch.setattr(module, "position_jacobian", forbidden)
    robot = robocal.kr6r900()
    errors = np.random.default_rng(5).uniform(1e-8, 1e-2, (6, 4))
    q = robocal.sample_joints(robot, 20, rng=1)
    target = robot.with_errors(errors).fk(q)[:, :3, 3]
    seen = []

    def evaluate(genes):
        seen.append(genes.shape)
        pos = robocal.kinematics.fk_tables_positions(robot, robot.mdh + genes.reshape(-1, 6, 4), q)
        return np.mean((pos - target) ** 2, axis=(1, 2))
    res = ga.evolve_paper(evaluate, 24, rng=0, generations=150, sigma=1e-4)
    assert set(seen) == {(30, 24)}           # raw genes: the 24 table errors, whole populations
    assert res.fitness < 0.1 * res.history["best"][0]


def test_evolve_paper_stop_rules_and_monitor():
    mon = ga.evolve_paper(shifted_sphere(0.005), 3, rng=0, generations=500,
                          monitor=lambda b: float(np.sum((b - 0.005) ** 2)), monitor_every=7,
                          monitor_target=1e-7)
    assert mon.stop_reason == "monitor_target" and mon.history["monitor"][-1] <= 1e-7
    assert np.all(mon.history["monitor_generation"] % 7 == 0)
    assert mon.history["monitor_generation"][-1] == mon.generations
    tgt = ga.evolve_paper(shifted_sphere(0.005), 3, rng=0, generations=500, target=1e-7)
    assert tgt.stop_reason == "target" and tgt.fitness <= 1e-7
    full = ga.evolve_paper(shifted_sphere(0.005), 3, rng=0, generations=20)
    assert full.stop_reason == "generations" and "monitor" not in full.history


@pytest.mark.parametrize("bad", [dict(population=31), dict(n_best=40), dict(sigma=-1.0),
                                 dict(init_range=(1.0, 0.0)), dict(genes=0)])
def test_evolve_paper_bad_options(bad):
    kw = dict(genes=3, rng=0, generations=2)
    kw.update(bad)
    with pytest.raises(ValueError):
        ga.evolve_paper(shifted_sphere(0.0), **kw)
