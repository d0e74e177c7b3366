"""History-aware error models: direction features and an LSTM over recent commands.

Backlash (:mod:`robocal.data.nongeometric`) makes the flange error depend on the
direction each joint last moved in, which a memoryless model of the pose
cannot see. Two remedies, both predicting the error ``P_m - P_i`` (mm):

* :func:`direction_features` -- sin/cos of the joints plus the sign of each
  joint's last commanded motion (:func:`commanded_directions`: computed from
  the command log alone, as a controller could; not the simulator's hidden
  backlash state), for an ordinary network;
* :func:`fit_sequence` -- a small ``torch.nn.LSTM`` reading the last ``k``
  commands (:func:`sequence_windows`) and predicting the error at the last.

Both train until a holdout carved from the training rows stops improving
(the rule of :class:`robocal.NetworkConfig`).

Units: millimetres and radians.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import torch

from .._validate import check_rng
from ..data.nongeometric import motion_signs
from .mlp import Normalizer, torch_generator, torch_threads


def commanded_directions(q) -> np.ndarray:
    """What a controller knows of the backlash: the sign of each joint's last commanded motion.

    ``q`` (..., T, n) rad is the command log in time order (one trajectory per
    leading index). Entry ``t`` is the sign (-1/+1) of the last non-zero
    ``q[t'] - q[t'-1]``, ``t' <= t``; 0 where the joint has not moved since the
    log began (how it reached ``q[0]`` is not in the log). Computed from the
    commands only -- never from a simulation's hidden state
    (``Trajectories.state``).

    >>> commanded_directions(np.array([[0.0, 1.0], [0.2, 1.0], [0.1, 1.0]])).tolist()
    [[0.0, 0.0], [1.0, 0.0], [-1.0, 0.0]]
    """
    return motion_signs(q, 0.0)


def direction_features(q, signs, joints=None) -> np.ndarray:
    """Memoryless inputs plus direction: [sin q_J, cos q_J, signs] (N, 2|J| + n).

    ``q`` (N, n) rad, ``signs`` (N, n) last-motion signs (-1/0/+1, e.g.
    :func:`commanded_directions`), ``joints`` the indices J fed as sin/cos
    (default all).

    >>> direction_features(np.zeros((2, 3)), np.ones((2, 3)), joints=(0,)).shape
    (2, 5)
    """
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or not np.isfinite(q).all():
        raise ValueError(f"q: expected finite joints (N, n) rad, got shape {q.shape}")
    signs = np.asarray(signs, dtype=float)
    if signs.shape != q.shape or not np.isin(signs, (-1.0, 0.0, 1.0)).all():
        raise ValueError(f"signs: expected -1/0/+1 of shape {q.shape}, got {signs.shape}")
    sel = q[:, list(range(q.shape[1]) if joints is None else joints)]
    return np.concatenate([np.sin(sel), np.cos(sel), signs], axis=1)


def sequence_windows(q, k: int) -> np.ndarray:
    """The last ``k`` commands before each time step: (M, T, n) -> (M, T - k + 1, k, n) rad.

    Window ``t`` holds commands ``t .. t + k - 1`` (its last row is the pose
    measured).

    >>> sequence_windows(np.zeros((2, 10, 6)), 4).shape
    (2, 7, 4, 6)
    """
    q = np.asarray(q, dtype=float)
    if q.ndim != 3 or not np.isfinite(q).all():
        raise ValueError(f"q: expected finite trajectories (M, T, n) rad, got shape {q.shape}")
    if int(k) != k or not 1 <= k <= q.shape[1]:
        raise ValueError(f"k: expected a window length in 1..{q.shape[1]}, got {k}")
    win = np.lib.stride_tricks.sliding_window_view(q, int(k), axis=1)  # (M, T-k+1, n, k)
    return np.ascontiguousarray(np.swapaxes(win, -1, -2))


def _step_inputs(windows: np.ndarray, joints) -> np.ndarray:
    """Per-step LSTM inputs: sin/cos of the joints and the sign of the command step (first 0)."""
    sel = windows[..., list(joints)]
    dq = np.sign(np.diff(windows, axis=-2, prepend=windows[..., :1, :]))
    return np.concatenate([np.sin(sel), np.cos(sel), dq], axis=-1)


class _LSTMHead(torch.nn.Module):
    def __init__(self, n_in: int, hidden: int, n_out: int):
        super().__init__()
        # allocated uninitialised (meta device, then empty): torch's default init would draw
        # from its global generator; fit_sequence initialises every parameter from its rng
        self.lstm = torch.nn.LSTM(n_in, hidden, batch_first=True, device="meta")
        self.head = torch.nn.Linear(hidden, n_out, device="meta")
        self.to_empty(device="cpu")

    def forward(self, x):
        out, _ = self.lstm(x)
        return self.head(out[:, -1])


@dataclass(frozen=True, eq=False)
class SequenceModel:
    """A trained LSTM error model (mm, rad).

    Attributes
    ----------
    module : torch.nn.Module
    x_normalizer, y_normalizer : Normalizer
        Per-feature scaling of the step inputs and of the errors (mm).
    k : int
        Window length (commands).
    joints : tuple of int
        Joints given as sin/cos (all joints give their command steps).
    history : dict
        Per-epoch arrays: "train_loss" (normalised MSE of the mini-batches),
        "train_mse" (mm^2 per axis on the rows fitted), "holdout_mse" (mm^2 per
        axis on the held-out training rows that decide the stop; NaN without
        a holdout) and "val_mse" (mm^2 per axis on the caller's validation
        set, recorded only; NaN without one).
    seconds : float
    best_epoch : int
        Epoch whose weights were kept.
    stop_reason : str
        "plateau" (the holdout stopped improving), "max_epochs" or
        "no_holdout" (``holdout=0``: every epoch run).
    """

    module: torch.nn.Module = field(repr=False)
    x_normalizer: Normalizer = field(repr=False)
    y_normalizer: Normalizer = field(repr=False)
    k: int
    joints: tuple
    history: dict = field(repr=False)
    seconds: float = 0.0
    best_epoch: int = -1
    stop_reason: str = "max_epochs"

    @property
    def converged(self) -> bool:
        """True when training stopped on the holdout plateau."""
        return self.stop_reason == "plateau"

    def predict(self, windows) -> np.ndarray:
        """Errors (N, 3) mm at the last command of each window (N, k, n) rad."""
        w = np.asarray(windows, dtype=float)
        if w.ndim != 3 or w.shape[1] != self.k:
            raise ValueError(f"windows: expected (N, {self.k}, n) rad, got shape {w.shape}")
        x = _step_inputs(w, self.joints)
        z = self.x_normalizer.transform(x.reshape(-1, x.shape[-1])).reshape(x.shape)
        return self.y_normalizer.inverse(_forward(self.module, torch.as_tensor(
            z, dtype=torch.float32)))


def _forward(module, xt, chunk: int = 4096) -> np.ndarray:
    """Module outputs (normalised units) for a tensor of windows, without gradients."""
    with torch.no_grad():
        out = [module(xt[i:i + chunk]).numpy() for i in range(0, len(xt), chunk)]
    return np.concatenate(out).astype(float) if out else np.empty((0, 0))


def _holdout_rows(n: int, fraction: float, groups, rng: np.random.Generator):
    """(fitted, held out) row indices; whole groups are held out when given."""
    if fraction == 0:
        return np.arange(n), np.arange(0)
    if groups is None:
        perm = rng.permutation(n)
        k = min(n - 1, max(1, int(round(fraction * n))))
        return np.sort(perm[k:]), np.sort(perm[:k])
    groups = np.asarray(groups)
    if groups.shape != (n,):
        raise ValueError(f"groups: expected one label per window ({n},), got shape {groups.shape}")
    labels = rng.permutation(np.unique(groups))
    if len(labels) < 2:
        raise ValueError("groups: expected at least two groups to hold one out")
    sizes = np.array([np.sum(groups == g) for g in labels])
    k = min(len(labels) - 1, max(1, int(np.searchsorted(np.cumsum(sizes), fraction * n)) + 1))
    held = np.isin(groups, labels[:k])
    return np.flatnonzero(~held), np.flatnonzero(held)


def fit_sequence(windows, y, rng=None, joints=None, hidden: int = 32, epochs: int = 1000,
                 learning_rate: float = 5e-3, batch_size: int = 64, holdout: float = 0.15,
                 patience: int = 40, min_delta: float = 1e-4, min_learning_rate: float = 1e-5,
                 groups=None, windows_val=None, y_val=None,
                 num_threads: int | None = 1) -> SequenceModel:
    """Train an LSTM on windows (N, k, n) rad to predict errors ``y`` (N, 3) mm.

    Adam on the MSE of min-max normalised data. Training stops when the MSE
    of a holdout -- a fraction ``holdout`` of the *training* windows, drawn
    with ``rng`` (whole ``groups``, e.g. trajectories, when given, so that
    overlapping windows of one walk do not sit on both sides) -- has not
    improved by a relative ``min_delta`` for ``patience`` epochs; the best
    weights are restored. The learning rate halves whenever the holdout has
    not improved for ``patience // 4`` epochs, never below
    ``min_learning_rate``. ``epochs`` is the cap; ``holdout=0`` runs every
    epoch with no stop. ``windows_val``, ``y_val`` are only recorded per epoch.
    ``rng`` seeds the split, the weights and the batch order (same seed, same
    model).

    >>> w = np.random.default_rng(0).uniform(-1, 1, (40, 3, 2))
    >>> m = fit_sequence(w, w[:, -1, :1], rng=0, epochs=2)
    >>> m.predict(w).shape, m.stop_reason
    ((40, 1), 'max_epochs')
    """
    w = np.asarray(windows, dtype=float)
    if w.ndim != 3 or not np.isfinite(w).all():
        raise ValueError(f"windows: expected finite (N, k, n) rad, got shape {w.shape}")
    y = np.asarray(y, dtype=float)
    if y.ndim != 2 or len(y) != len(w) or not np.isfinite(y).all():
        raise ValueError(f"y: expected finite errors ({len(w)}, d) mm, got shape {y.shape}")
    for name, v in (("epochs", epochs), ("patience", patience), ("hidden", hidden),
                    ("batch_size", batch_size)):
        if isinstance(v, bool) or int(v) != v or v < 1:
            raise ValueError(f"{name}: expected an integer >= 1, got {v!r}")
    if not 0 <= holdout < 0.5:
        raise ValueError(f"holdout: expected a fraction in [0, 0.5), got {holdout!r}")
    has_val = windows_val is not None or y_val is not None
    if has_val:
        wv, yv = np.asarray(windows_val, dtype=float), np.asarray(y_val, dtype=float)
        if wv.ndim != 3 or wv.shape[1:] != w.shape[1:] or yv.shape != (len(wv), y.shape[1]):
            raise ValueError(f"y_val: expected windows_val (M, {w.shape[1]}, {w.shape[2]}) rad "
                             f"and errors (M, {y.shape[1]}) mm, got {wv.shape} and {yv.shape}")
    joints = tuple(range(w.shape[2]) if joints is None else joints)
    rng = check_rng(rng)
    fit_rows, held_rows = _holdout_rows(len(w), float(holdout), groups, rng)
    x = _step_inputs(w, joints)
    xn = Normalizer.fit(x[fit_rows].reshape(-1, x.shape[-1]))
    yn = Normalizer.fit(y[fit_rows])

    def tensor(xs):
        return torch.as_tensor(xn.transform(xs.reshape(-1, xs.shape[-1])).reshape(xs.shape),
                               dtype=torch.float32)

    xt = tensor(x)
    yt = torch.as_tensor(yn.transform(y), dtype=torch.float32)
    xv = tensor(_step_inputs(wv, joints)) if has_val else None
    gen = torch_generator(rng)
    start = time.perf_counter()
    with torch_threads(num_threads):
        module = _LSTMHead(x.shape[-1], int(hidden), y.shape[1])
        bound = 1.0 / np.sqrt(int(hidden))
        with torch.no_grad():
            for p in module.parameters():   # PyTorch's default init, seeded by rng
                torch.nn.init.uniform_(p, -bound, bound, generator=gen)
        out = _train_lstm(module, xt, yt, fit_rows, held_rows, gen, int(epochs),
                          float(learning_rate), int(batch_size), int(patience),
                          float(min_delta), float(min_learning_rate),
                          lambda z: yn.inverse(z), y, xv, yv if has_val else None)
    module.eval()
    history, best, reason = out
    return SequenceModel(module, xn, yn, w.shape[1], joints, history,
                         time.perf_counter() - start, best, reason)


def _train_lstm(module, xt, yt, fit_rows, held_rows, gen, epochs, lr, batch_size, patience,
                min_delta, min_lr, inverse, y, xv, yv):
    """Mini-batch Adam with the holdout stopping rule; (history, best epoch, stop reason)."""
    opt = torch.optim.Adam(module.parameters(), lr=lr)
    fit_t = torch.as_tensor(fit_rows)
    rec = {k: np.full(epochs, np.nan) for k in ("train_loss", "train_mse", "holdout_mse",
                                                 "val_mse")}
    best, best_epoch, best_state, since, reason = np.inf, -1, None, 0, "max_epochs"
    reduce_after, stale = max(1, patience // 4), 0
    for epoch in range(epochs):
        module.train()
        perm, total = fit_t[torch.randperm(len(fit_t), generator=gen)], 0.0
        for b in range(0, len(perm), batch_size):
            rows = perm[b:b + batch_size]
            opt.zero_grad()
            loss = torch.mean((module(xt[rows]) - yt[rows]) ** 2)
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(rows)
        module.eval()
        rec["train_loss"][epoch] = total / len(fit_t)
        rec["train_mse"][epoch] = np.mean((inverse(_forward(module, xt[fit_t])) - y[fit_rows]) ** 2)
        if xv is not None:
            rec["val_mse"][epoch] = np.mean((inverse(_forward(module, xv)) - yv) ** 2)
        if len(held_rows) == 0:
            best_epoch, reason = epoch, "no_holdout"
            continue
        h = np.mean((inverse(_forward(module, xt[torch.as_tensor(held_rows)])) - y[held_rows]) ** 2)
        rec["holdout_mse"][epoch] = h
        if h < best * (1 - min_delta):
            best, best_epoch, since, stale = h, epoch, 0, 0
            best_state = {k: v.detach().clone() for k, v in module.state_dict().items()}
        else:
            since, stale = since + 1, stale + 1
            if stale >= reduce_after:          # halve the step on a plateau, floored
                for group in opt.param_groups:
                    group["lr"] = max(min_lr, group["lr"] * 0.5)
                stale = 0
            if since >= patience:
                reason = "plateau"
                break
    n = epoch + 1
    if best_state is not None:
        module.load_state_dict(best_state)
    return {k: v[:n] for k, v in rec.items()}, int(best_epoch), reason
