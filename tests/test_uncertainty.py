"""Gaussian-process error model and the coverage check."""
import numpy as np
import pytest

from robocal.nn import coverage, ensemble_spread, fit_gp, rbf_kernel


def test_rbf_kernel_properties():
    x = np.random.default_rng(0).normal(size=(6, 3))
    K = rbf_kernel(x, x, np.array([1.0, 2.0, 0.5]), 1.5)
    assert np.allclose(K, K.T) and np.allclose(np.diag(K), 2.25)
    assert np.linalg.eigvalsh(K).min() > -1e-10
    far = rbf_kernel(x[:1], x[:1] + 100.0, np.ones(3), 1.0)
    assert far[0, 0] < 1e-12


def test_gp_interpolates_and_doubts_far_away():
    x = np.linspace(0, 3, 25)[:, None]
    gp = fit_gp(x, np.c_[np.sin(x), np.cos(2 * x)])
    mean, std = gp.predict(np.array([[1.3], [30.0]]))
    assert np.allclose(mean[0], [np.sin(1.3), np.cos(2.6)], atol=0.02)
    assert (std[0] < 0.05).all() and (std[1] > 0.3).all()


def test_gp_bands_cover_noisy_data():
    rng = np.random.default_rng(1)
    x = rng.uniform(-2, 2, (150, 2))
    def f(x):
        return np.sin(2 * x[:, :1]) + 0.5 * x[:, 1:] ** 2
    gp = fit_gp(x, f(x) + rng.normal(0, 0.1, (150, 1)))
    xt = rng.uniform(-2, 2, (2000, 2))
    mean, std = gp.predict(xt)
    cov = coverage(f(xt) + rng.normal(0, 0.1, (2000, 1)), mean, std)
    assert cov[1.0][0] == pytest.approx(0.683, abs=0.06)
    assert cov[2.0][0] == pytest.approx(0.954, abs=0.04)
    assert gp.noise * gp.y_scale[0] == pytest.approx(0.1, rel=0.3)


def test_coverage_of_exact_gaussians():
    rng = np.random.default_rng(2)
    mean, std = rng.normal(size=(20000, 3)), rng.uniform(0.5, 2.0, (20000, 3))
    cov = coverage(mean + std * rng.normal(size=mean.shape), mean, std, k=(1, 2, 3))
    for k, (obs, exp) in cov.items():
        assert obs == pytest.approx(exp, abs=0.01)


class _Members:
    def predict(self, x):
        return np.stack([x, x + 2.0])


class _One:
    def predict(self, x):
        return x[None]


def test_ensemble_spread():
    mean, std = ensemble_spread(_Members(), np.zeros((3, 2)))
    assert np.allclose(mean, 1.0) and np.allclose(std, np.sqrt(2.0))


@pytest.mark.parametrize("call, name", [
    (lambda: fit_gp(np.array([[0.0], [np.nan], [1.0]]), np.zeros((3, 1))),
     r"x: expected finite values; NaN/inf in rows \[1\]"),
    (lambda: fit_gp(np.zeros((3, 1)), np.zeros((4, 1))), "y"),
    (lambda: fit_gp(np.zeros(3), np.zeros((3, 1))), "x"),
    (lambda: coverage(np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3))), "std"),
    (lambda: coverage(np.zeros((2, 3)), np.zeros((3, 3)), np.ones((2, 3))), "truth, mean, std"),
    (lambda: ensemble_spread(_One(), np.zeros((2, 1))), "networks"),
])
def test_bad_input_names_the_argument(call, name):
    with pytest.raises(ValueError, match=name):
        call()


def test_predict_checks_width():
    gp = fit_gp(np.random.default_rng(0).normal(size=(10, 2)), np.zeros((10, 1)) + 1.0)
    with pytest.raises(ValueError, match="x"):
        gp.predict(np.zeros((3, 3)))
