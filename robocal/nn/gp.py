"""Error prediction with an uncertainty: a Gaussian process, and its calibration check.

With few measured poses a point prediction of the flange error says nothing
about how far it can be trusted. :func:`fit_gp` fits a Gaussian process
(squared-exponential kernel with one length scale per input, plus white
noise) to the errors, its hyperparameters chosen by maximising the
marginal likelihood; :meth:`GaussianProcess.predict` returns a mean and a
standard deviation per output. :func:`coverage` checks the uncertainty: the
fraction of held-out truths inside the 1 sigma and 2 sigma bands should be
near 68.3 % and 95.4 %. :func:`ensemble_spread` gives the same two numbers
for a deep ensemble (:func:`robocal.nn.train_population`) for comparison.

The outputs share the kernel hyperparameters and are standardised
separately. Units: inputs as given (e.g. sin/cos of joints), outputs in mm.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import linalg, optimize
from scipy.special import erf

from .._validate import check_array, check_float
from .mlp import check_matrix

LOG_BOUNDS = (-6.0, 6.0)  # bounds of every log-hyperparameter


def rbf_kernel(a, b, lengthscales, signal: float) -> np.ndarray:
    """Squared-exponential kernel ``s^2 exp(-|(a - b) / l|^2 / 2)``: (n, d), (m, d) -> (n, m)."""
    signal = check_float(signal, "signal", minimum=0)
    lengthscales = check_array(lengthscales, "lengthscales", what="length scales")
    if np.any(lengthscales <= 0):
        raise ValueError(f"lengthscales: expected values > 0, got {lengthscales}")
    za, zb = np.asarray(a) / lengthscales, np.asarray(b) / lengthscales
    d2 = (za ** 2).sum(1)[:, None] + (zb ** 2).sum(1)[None, :] - 2.0 * za @ zb.T
    return signal ** 2 * np.exp(-0.5 * np.maximum(d2, 0.0))


def _negative_log_likelihood(theta: np.ndarray, x: np.ndarray, y: np.ndarray) -> float:
    """Sum over the outputs of the GP's negative log marginal likelihood (standardised y)."""
    d = x.shape[1]
    ell, signal, noise = np.exp(theta[:d]), np.exp(theta[d]), np.exp(theta[d + 1])
    K = rbf_kernel(x, x, ell, signal) + (noise ** 2 + 1e-10) * np.eye(len(x))
    try:
        c = linalg.cho_factor(K, lower=True)
    except linalg.LinAlgError:
        return 1e25
    alpha = linalg.cho_solve(c, y)
    logdet = 2.0 * np.log(np.diag(c[0])).sum()
    return float(0.5 * (y * alpha).sum() + 0.5 * y.shape[1] * logdet)


@dataclass(frozen=True, eq=False)
class GaussianProcess:
    """A fitted GP regression (inputs as given, outputs in mm).

    Attributes
    ----------
    x : (n, d) training inputs
    alpha : (n, m) ``K^-1 y`` of the standardised outputs
    cholesky : (n, n) lower Cholesky factor of ``K + noise^2 I``
    lengthscales : (d,) ; signal, noise : float (standardised output units)
    y_mean, y_scale : (m,) output standardisation, mm
    nll : float, negative log marginal likelihood at the optimum
    """

    x: np.ndarray = field(repr=False)
    alpha: np.ndarray = field(repr=False)
    cholesky: np.ndarray = field(repr=False)
    lengthscales: np.ndarray
    signal: float
    noise: float
    y_mean: np.ndarray
    y_scale: np.ndarray
    nll: float

    def predict(self, x, noise: bool = True) -> tuple:
        """Mean (N, m) mm and standard deviation (N, m) mm at inputs ``x`` (N, d).

        ``noise=True`` includes the fitted white noise (the spread of a new
        *measurement*); ``False`` gives the uncertainty of the mean only.
        """
        x = check_matrix("x", x, self.x.shape[1])
        ks = rbf_kernel(x, self.x, self.lengthscales, self.signal)
        mean = ks @ self.alpha
        v = linalg.solve_triangular(self.cholesky, ks.T, lower=True)
        var = self.signal ** 2 - (v ** 2).sum(0) + (self.noise ** 2 if noise else 0.0)
        std = np.sqrt(np.maximum(var, 1e-300))[:, None]
        return mean * self.y_scale + self.y_mean, std * self.y_scale


def fit_gp(x, y, lengthscale: float = 1.0, noise: float = 0.1,
           maxiter: int = 200) -> GaussianProcess:
    """Fit a GP to inputs ``x`` (n, d) and outputs ``y`` (n, m) mm by maximum marginal likelihood.

    ``lengthscale`` and ``noise`` (standardised units) start the L-BFGS-B
    search; the fit is deterministic (no ``rng``).

    >>> x = np.linspace(0, 3, 20)[:, None]
    >>> gp = fit_gp(x, np.sin(x))
    >>> mean, std = gp.predict(x[:3])
    >>> bool(np.allclose(mean, np.sin(x[:3]), atol=0.05)), std.shape
    (True, (3, 1))
    """
    x = check_matrix("x", x)
    y = check_matrix("y", y)
    if len(y) != len(x) or len(x) < 2:
        raise ValueError(f"y: expected {len(x)} rows like x (at least 2), got {len(y)}")
    if not (lengthscale > 0 and noise > 0):
        raise ValueError(f"lengthscale, noise: expected positive starts, "
                         f"got {lengthscale}, {noise}")
    mu, sd = y.mean(0), y.std(0)
    sd = np.where(sd > 0, sd, 1.0)
    ys = (y - mu) / sd
    d = x.shape[1]
    theta0 = np.concatenate([np.full(d, np.log(lengthscale)), [0.0, np.log(noise)]])
    res = optimize.minimize(_negative_log_likelihood, theta0, args=(x, ys), method="L-BFGS-B",
                            bounds=[LOG_BOUNDS] * (d + 2), options={"maxiter": int(maxiter)})
    ell, signal, nz = np.exp(res.x[:d]), float(np.exp(res.x[d])), float(np.exp(res.x[d + 1]))
    K = rbf_kernel(x, x, ell, signal) + (nz ** 2 + 1e-10) * np.eye(len(x))
    L = linalg.cholesky(K, lower=True)
    alpha = linalg.cho_solve((L, True), ys)
    return GaussianProcess(x, alpha, L, ell, signal, nz, mu, sd, float(res.fun))


def coverage(truth, mean, std, k=(1.0, 2.0)) -> dict:
    """Fraction of ``|truth - mean| <= k std`` (elementwise, all outputs pooled).

    Returns ``{k: (observed, expected)}`` with the Gaussian expectation
    ``erf(k / sqrt 2)`` (0.683 for 1, 0.954 for 2).

    >>> coverage(np.zeros((4, 1)), np.array([[0.5], [1.5], [2.5], [0.0]]), np.ones((4, 1)))
    {1.0: (0.5, 0.6826894921370859), 2.0: (0.75, 0.9544997361036416)}
    """
    truth, mean, std = (check_array(a, nm, what="values", unit="mm") for nm, a in
                        (("truth", truth), ("mean", mean), ("std", std)))
    if not (truth.shape == mean.shape == std.shape):
        raise ValueError(f"truth, mean, std: expected one shape, got {truth.shape}, "
                         f"{mean.shape}, {std.shape}")
    if not (std > 0).all():
        raise ValueError("std: expected positive standard deviations (mm)")
    z = np.abs(truth - mean) / std
    return {float(kk): (float(np.mean(z <= kk)), float(erf(kk / np.sqrt(2.0)))) for kk in k}


def ensemble_spread(networks, x) -> tuple:
    """Mean and standard deviation (N, m) over the members of a deep ensemble.

    ``networks`` is a :class:`robocal.nn.Population` (or anything whose
    ``predict(x)`` returns (B, N, m)); ``x`` (N, d).
    """
    preds = np.asarray(networks.predict(check_matrix("x", x)))
    if preds.ndim != 3 or preds.shape[0] < 2:
        raise ValueError(f"networks: expected at least 2 members' (B, N, m) predictions, "
                         f"got shape {preds.shape}")
    return preds.mean(0), preds.std(0, ddof=1)
