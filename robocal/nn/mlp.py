"""The paper's feed-forward network: configuration, normalisation, training.

A small multilayer perceptron maps ideal robot positions to measured ones. Every
hyperparameter lives in one frozen :class:`NetworkConfig`, so later chapters can
tune them (for example with a genetic algorithm) or train many networks from the
same description. Data enter and leave as numpy arrays in their own units (mm);
inside, both sides are min-max normalised to ``config.norm_range``.

Precision: the default ``dtype`` is ``"float64"``. The networks are tiny (two
hidden layers of 50), so the CPU cost is dominated by per-step overhead, not by
arithmetic, and float64 keeps sub-micrometre residuals of metre-sized
workspaces well above round-off (float32 resolves ~1e-7 of the range, i.e.
~0.1 um on 1 m, which is close to the errors the linear robot reaches).
"""
from __future__ import annotations

import contextlib
import logging
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np
import torch

from .._validate import check_float, check_int, check_rng
from ..kinematics.serial import as_real_array

log = logging.getLogger(__name__)

#: Name -> torch activation class, loss function, optimizer class (read-only mappings).
ACTIVATIONS = MappingProxyType({"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU,
                                "sigmoid": torch.nn.Sigmoid, "elu": torch.nn.ELU,
                                "softplus": torch.nn.Softplus, "linear": torch.nn.Identity})
LOSSES = MappingProxyType({"mae": torch.nn.functional.l1_loss, "mse": torch.nn.functional.mse_loss,
                           "huber": torch.nn.functional.smooth_l1_loss})
OPTIMIZERS = MappingProxyType({"adam": torch.optim.Adam, "adamw": torch.optim.AdamW,
                               "sgd": torch.optim.SGD, "rmsprop": torch.optim.RMSprop,
                               "lbfgs": torch.optim.LBFGS})
#: Inner iterations of one L-BFGS "epoch" (one ``LBFGS.step`` on the full batch).
LBFGS_ITERATIONS = 5
STOP_REASONS = ("plateau", "max_epochs", "no_holdout", "diverged")
DTYPES = MappingProxyType({"float32": torch.float32, "float64": torch.float64})


def _choice(name: str, value, valid: dict) -> None:
    if not isinstance(value, str) or value not in valid:
        raise ValueError(f"{name}: unknown value {value!r}; valid choices are {sorted(valid)}")


@dataclass(frozen=True)
class NetworkConfig:
    """Every hyperparameter of the network and of its training.

    Attributes
    ----------
    hidden : tuple of int
        Neurons per hidden layer (default two layers of 50).
    activation, output_activation : str
        Hidden and output activations, one of ``ACTIVATIONS`` ("tanh", "linear", ...).
    loss : str
        Training loss on normalised data: "mae", "mse" or "huber".
    optimizer : str
        "adam", "adamw", "sgd" or "rmsprop".
    learning_rate : float
        Initial step size (ignored by ``"lbfgs"``, which takes unit steps with a
        strong-Wolfe line search).
    decay_rate, decay_steps : float, int
        Staircase exponential decay: ``lr = learning_rate * decay_rate ** (step // decay_steps)``,
        ``step`` counting mini-batches, never below ``min_learning_rate``.
    min_learning_rate : float
        Floor of the decay, so that the schedule cannot freeze the training
        before it has converged (capped at ``learning_rate``).
    batch_size : int
        Mini-batch size (``"lbfgs"`` always uses the full batch).
    epochs : int
        The most passes over the training set (one L-BFGS step of
        ``LBFGS_ITERATIONS`` iterations is one epoch). Training normally ends
        earlier, on the holdout plateau.
    holdout : float
        Fraction of the *training* rows held out (drawn with the rng) to decide
        when to stop: training ends when their MSE has not improved by a
        relative ``min_delta`` for ``patience`` epochs, and the weights of the
        best holdout epoch are restored. ``0`` fits every row for ``epochs``
        epochs, with no stopping rule.
    patience : int
        Epochs without a holdout improvement before the stop.
    min_delta : float
        Relative improvement of the holdout MSE that counts as one.
    norm_range : tuple of float
        Target interval of the min-max normalisation of inputs and outputs.
    dtype : str
        "float64" (default) or "float32".

    Examples
    --------
    >>> NetworkConfig(epochs=10).replace(hidden=[20]).hidden
    (20,)
    """

    hidden: tuple[int, ...] = (50, 50)
    activation: str = "tanh"
    output_activation: str = "linear"
    loss: str = "mae"
    optimizer: str = "adam"
    learning_rate: float = 3e-3
    decay_rate: float = 0.7
    decay_steps: int = 1000
    batch_size: int = 32
    epochs: int = 5000
    norm_range: tuple[float, float] = (-1.0, 1.0)
    dtype: str = "float64"
    holdout: float = 0.15
    patience: int = 100
    min_delta: float = 1e-4
    min_learning_rate: float = 1e-5

    def __post_init__(self):
        raw = self.hidden if isinstance(self.hidden, (list, tuple, np.ndarray)) else (self.hidden,)
        hidden = tuple(check_int(h, "hidden", minimum=1) for h in np.ravel(np.asarray(raw, dtype=object)))
        if not hidden:
            raise ValueError(f"hidden: expected positive layer sizes, got {self.hidden!r}")
        object.__setattr__(self, "hidden", hidden)
        _choice("activation", self.activation, ACTIVATIONS)
        _choice("output_activation", self.output_activation, ACTIVATIONS)
        _choice("loss", self.loss, LOSSES)
        _choice("optimizer", self.optimizer, OPTIMIZERS)
        _choice("dtype", self.dtype, DTYPES)
        for name in ("learning_rate", "decay_rate"):
            object.__setattr__(self, name, check_float(getattr(self, name), name, minimum=0,
                                                       strict=True))
        for name in ("decay_steps", "batch_size", "epochs", "patience"):
            object.__setattr__(self, name, check_int(getattr(self, name), name, minimum=1))
        for name, lo, hi in (("holdout", 0.0, 0.5), ("min_delta", 0.0, 1.0),
                             ("min_learning_rate", 0.0, np.inf)):
            value = check_float(getattr(self, name), name, minimum=lo)
            if not value < hi:
                raise ValueError(f"{name}: expected a number in [{lo}, {hi}), got {value!r}")
            object.__setattr__(self, name, value)
        rng_ = self.norm_range
        if isinstance(rng_, str) or np.shape(rng_) != (2,):
            raise ValueError(f"norm_range: expected (low, high) with low < high, got {rng_!r}")
        lo, hi = (check_float(v, "norm_range") for v in self.norm_range)
        if not lo < hi:
            raise ValueError("norm_range: expected (low, high) with low < high, "
                             f"got {self.norm_range!r}")
        object.__setattr__(self, "norm_range", (lo, hi))

    def replace(self, **changes) -> "NetworkConfig":
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def learning_rate_at(self, step: int) -> float:
        """Staircase exponential decay after ``step`` mini-batches, floored at
        ``min(min_learning_rate, learning_rate)``."""
        lr = self.learning_rate * self.decay_rate ** (step // self.decay_steps)
        return max(lr, min(self.min_learning_rate, self.learning_rate))


def check_matrix(name: str, a, width: int | None = None) -> np.ndarray:
    """``a`` as a finite float array of shape (n, width)."""
    arr = as_real_array(a, name, "an (n, d) array of data values (mm)")
    if arr.ndim != 2 or (width is not None and arr.shape[1] != width):
        want = f"(n, {width})" if width is not None else "(n, d)"
        raise ValueError(f"{name}: expected shape {want}, got {arr.shape}")
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        raise ValueError(f"{name}: expected finite values; NaN/inf in rows "
                         f"{np.flatnonzero(bad)[:10].tolist()}")
    return arr


@dataclass(frozen=True, eq=False)
class Normalizer:
    """Column-wise min-max map of data onto ``feature_range``.

    Constant columns (span below 1e-12 of their magnitude) are shifted, not scaled.

    Examples
    --------
    >>> norm = Normalizer.fit([[0.0, 5.0], [10.0, 5.0]])
    >>> norm.transform([[5.0, 5.0]]).tolist(), norm.inverse([[1.0, -1.0]]).tolist()
    ([[0.0, -1.0]], [[10.0, 5.0]])
    """

    low: np.ndarray
    high: np.ndarray
    feature_range: tuple[float, float] = (-1.0, 1.0)

    @classmethod
    def fit(cls, x, feature_range=(-1.0, 1.0)) -> "Normalizer":
        """Learn the column minima and maxima of ``x`` (n, d)."""
        x = check_matrix("x", x)
        low, high = x.min(0), x.max(0)
        low.setflags(write=False)
        high.setflags(write=False)
        return cls(low, high, tuple(float(v) for v in feature_range))

    @property
    def _scale(self) -> np.ndarray:
        span = self.high - self.low
        tiny = 1e-12 * np.maximum(1.0, np.maximum(np.abs(self.low), np.abs(self.high)))
        span = np.where(span > tiny, span, 1.0)
        return (self.feature_range[1] - self.feature_range[0]) / span

    def transform(self, x) -> np.ndarray:
        """Data units -> normalised units; shape (n, d) kept."""
        x = check_matrix("x", x, self.low.shape[0])
        return (x - self.low) * self._scale + self.feature_range[0]

    def inverse(self, z) -> np.ndarray:
        """Normalised units -> data units; shape (n, d) kept."""
        z = check_matrix("z", z, self.low.shape[0])
        return (z - self.feature_range[0]) / self._scale + self.low


def build_mlp(n_in: int, n_out: int, config: NetworkConfig = NetworkConfig(),
              generator: torch.Generator | None = None, *, rng=None) -> torch.nn.Sequential:
    """The multilayer perceptron of ``config``, Glorot-uniform weights, zero biases.

    The weights are drawn from ``generator`` only: the layers are allocated
    without torch's default initialisation, so torch's global generator
    (``torch.manual_seed``) is neither read nor advanced.

    Parameters
    ----------
    n_in, n_out : int
        Input and output widths.
    config : NetworkConfig
        Layer sizes, activations and dtype.
    generator : torch.Generator, optional
        Source of the initial weights (seed it for reproducible networks).
    rng : seed or numpy Generator, optional
        Used without ``generator``: the weights come from
        ``torch_generator(rng)``, so the same seed gives the same network
        (``None``: fresh entropy, a different network each call).

    Returns
    -------
    torch.nn.Sequential
        Linear layers, each followed by its activation, in ``config.dtype``.

    Examples
    --------
    >>> net = build_mlp(2, 2, NetworkConfig(hidden=(4,)), torch.Generator().manual_seed(0))
    >>> [tuple(p.shape) for p in net.parameters()]
    [(4, 2), (4,), (2, 4), (2,)]
    >>> a, b = (build_mlp(2, 2, NetworkConfig(hidden=(4,)), rng=7) for _ in range(2))
    >>> bool(torch.equal(a[0].weight, b[0].weight))
    True
    """
    n_in, n_out = (check_int(v, name, minimum=1) for name, v in (("n_in", n_in), ("n_out", n_out)))
    if not isinstance(config, NetworkConfig):
        raise ValueError(f"config: expected a NetworkConfig, got {type(config).__name__}")
    if generator is None:
        generator = torch_generator(rng)
    elif not isinstance(generator, torch.Generator):
        raise ValueError(f"generator: expected a torch.Generator or None, got "
                         f"{type(generator).__name__} (pass a seed or numpy Generator as rng=)")
    elif rng is not None:
        raise ValueError("generator, rng: give one of them, not both")
    sizes = (n_in,) + config.hidden + (n_out,)
    layers: list[torch.nn.Module] = []
    for k, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        # skip_init: no draw from torch's global generator for the default init
        lin = torch.nn.utils.skip_init(torch.nn.Linear, a, b, dtype=DTYPES[config.dtype])
        with torch.no_grad():
            torch.nn.init.xavier_uniform_(lin.weight, generator=generator)
            lin.bias.zero_()
        last = k == len(sizes) - 2
        layers += [lin, ACTIVATIONS[config.output_activation if last else config.activation]()]
    return torch.nn.Sequential(*layers)


@dataclass(frozen=True, eq=False)
class TrainingHistory:
    """Per-epoch record of one training, arrays of shape (epochs run,).

    The errors are per coordinate, as the names say (``*_mse_axis_mm2``: the mean
    over rows *and* output coordinates of the squared difference, mm^2); for
    positions that is a third of the per-pose MSE the calibration results report
    (``robocal.NNCalibrationResult.history``).

    Attributes
    ----------
    train_loss : array
        Mean mini-batch loss (normalised units, ``config.loss``).
    val_mse_axis_mm2 : array
        MSE per coordinate (mm^2, data units) on the caller's validation set,
        recorded only (it never decides anything); NaN without one.
    train_mse_axis_mm2 : array
        MSE per coordinate (mm^2) on the rows the network was fitted to.
    holdout_mse_axis_mm2 : array
        MSE per coordinate (mm^2) on the held-out training rows that decide the
        stop (NaN with ``holdout=0``).
    best_epoch : int
        Epoch whose weights were kept (the last one without a holdout).
    stop_reason : str
        ``"plateau"`` (the holdout MSE went ``patience`` epochs without a ``min_delta`` gain),
        ``"max_epochs"`` (the cap came first), ``"no_holdout"`` (``holdout=0``:
        all epochs run) or ``"diverged"`` (a non-finite loss; the best weights
        before it are kept).
    n_holdout : int
        Rows held out.
    holdout_rows : array of int or None
        Their indices in the training data (sorted).
    """

    train_loss: np.ndarray
    val_mse_axis_mm2: np.ndarray
    train_mse_axis_mm2: np.ndarray | None = None
    holdout_mse_axis_mm2: np.ndarray | None = None
    best_epoch: int = -1
    stop_reason: str = "max_epochs"
    n_holdout: int = 0
    holdout_rows: np.ndarray | None = None

    @property
    def converged(self) -> bool:
        """True when training stopped on the holdout plateau."""
        return self.stop_reason == "plateau"

    @property
    def epochs(self) -> int:
        """Epochs run."""
        return int(len(self.train_loss))


@dataclass(frozen=True, eq=False)
class TrainedNetwork:
    """A trained network with its normalisers; ``predict`` works in data units."""

    model: torch.nn.Sequential
    x_normalizer: Normalizer
    y_normalizer: Normalizer
    config: NetworkConfig
    history: TrainingHistory = field(repr=False)

    def predict(self, x) -> np.ndarray:
        """Outputs (n, d_out) in data units (mm) for inputs ``x`` (n, d_in) in data units."""
        z = torch.as_tensor(self.x_normalizer.transform(x), dtype=DTYPES[self.config.dtype])
        with torch.no_grad():
            out = self.model(z).numpy().astype(float)
        return self.y_normalizer.inverse(out)


def mse_axis_mm2(a, b) -> float:
    """Mean squared error over all elements (per coordinate, as Keras), mm^2.

    For ``d``-dimensional points the mean squared distance is ``d * mse_axis_mm2``.

    Examples
    --------
    >>> mse_axis_mm2([[0.0, 0.0]], [[1.0, 3.0]])
    5.0
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"b: expected the shape of a {a.shape}, got {b.shape}")
    return float(np.mean((a - b) ** 2))


def torch_generator(rng=None) -> torch.Generator:
    """A torch generator seeded from ``np.random.default_rng(rng)``."""
    seed = int(check_rng(rng).integers(2**63))
    return torch.Generator().manual_seed(seed)


def train_epoch(model, opt, loss_fn, xt, yt, config, gen, step: int) -> tuple[float, int]:
    """One pass over the training rows; returns the mean loss and the new step count.

    Mini-batch optimisers take shuffled batches of ``config.batch_size`` at the
    learning rate of :meth:`NetworkConfig.learning_rate_at`; ``"lbfgs"`` takes
    one full-batch L-BFGS step (``LBFGS_ITERATIONS`` iterations).
    """
    if config.optimizer == "lbfgs":
        def closure():
            opt.zero_grad(set_to_none=True)
            loss = loss_fn(model(xt), yt)
            loss.backward()
            return loss
        return float(opt.step(closure).detach()), step + 1
    order = torch.randperm(xt.shape[0], generator=gen)
    total, batches = 0.0, 0
    for start in range(0, xt.shape[0], config.batch_size):
        idx = order[start:start + config.batch_size]
        lr = config.learning_rate_at(step)
        for group in opt.param_groups:
            group["lr"] = lr
        opt.zero_grad(set_to_none=True)
        loss = loss_fn(model(xt[idx]), yt[idx])
        loss.backward()
        opt.step()
        total += float(loss.detach())
        batches += 1
        step += 1
    return total / batches, step


@contextlib.contextmanager
def torch_threads(n: int | None):
    """Run a block with ``torch.set_num_threads(n)``, restoring the old value after.

    ``None`` leaves torch's setting alone. One thread is the fastest choice for
    networks this small: multi-threaded kernels only add synchronisation.
    """
    old = torch.get_num_threads()
    if n is not None:
        torch.set_num_threads(int(n))
    try:
        yield
    finally:
        torch.set_num_threads(old)


def _optimizer(config: NetworkConfig, params):
    if config.optimizer == "lbfgs":
        return torch.optim.LBFGS(params, lr=1.0, max_iter=LBFGS_ITERATIONS, history_size=50,
                                 line_search_fn="strong_wolfe", tolerance_grad=1e-12,
                                 tolerance_change=1e-15)
    kwargs = {"fused": True} if config.optimizer in ("adam", "adamw") else {}
    return OPTIMIZERS[config.optimizer](params, lr=config.learning_rate, **kwargs)


def holdout_split(n_rows: int, fraction: float, rng=None) -> tuple[np.ndarray, np.ndarray]:
    """Indices (fitted, held out) of ``n_rows`` training rows, ``fraction`` held out.

    At least one row is held out when ``fraction > 0``; both index arrays are
    sorted. Raises ``ValueError`` when fewer than two rows leave nothing to fit.

    >>> fit, held = holdout_split(10, 0.2, rng=0)
    >>> len(fit), len(held), sorted(set(fit) | set(held)) == list(range(10))
    (8, 2, True)
    """
    n_rows, fraction = int(n_rows), float(fraction)
    if fraction <= 0:
        return np.arange(n_rows), np.arange(0)
    n_hold = max(1, int(round(fraction * n_rows)))
    if n_rows - n_hold < 1:
        raise ValueError(f"x: {n_rows} training rows are too few to hold out {fraction:g} "
                         "of them for the stopping rule; pass holdout=0")
    perm = check_rng(rng).permutation(n_rows)
    return np.sort(perm[n_hold:]), np.sort(perm[:n_hold])


def training_draws(n_rows: int, config: NetworkConfig, rng=None):
    """The random draws that start a training of ``n_rows`` rows, in their fixed order.

    Returns ``(generator, fitted, held_out)``: the torch generator of the weights
    and batch order (seeded by the first draw of ``np.random.default_rng(rng)``)
    and the row indices that :func:`fit_network` fits and holds out for its
    stopping rule (:func:`holdout_split`, the next draws). With an integer seed,
    ``training_draws(n, config, seed)[1:]`` are exactly the rows a training with
    ``rng=seed`` uses (a Generator passed as ``rng`` is advanced instead).

    >>> fit, held = training_draws(20, NetworkConfig(holdout=0.25), rng=0)[1:]
    >>> len(fit), len(held)
    (15, 5)
    """
    draws = check_rng(rng)
    gen = torch.Generator().manual_seed(int(draws.integers(2**63)))
    fit, held = holdout_split(n_rows, config.holdout, draws)
    return gen, fit, held


def fit_network(x, y, config: NetworkConfig, rng=None, monitor=None):
    """The training loop behind :func:`train_network`, with a per-epoch callback.

    ``x`` (n, d_in) and ``y`` (n, d_out) are checked data in data units.
    ``monitor(net)`` (optional) is called after every epoch with the
    :class:`TrainedNetwork` in its current state; its return values are
    collected. Returns ``(net, records)``: the network with the weights of its
    best holdout epoch and its :class:`TrainingHistory`, and the list of
    ``monitor`` results (one per epoch run).
    """
    dtype = DTYPES[config.dtype]
    gen, fit, held = training_draws(len(x), config, rng)
    xn = Normalizer.fit(x, config.norm_range)
    yn = Normalizer.fit(y, config.norm_range)
    model = build_mlp(x.shape[1], y.shape[1], config, gen)
    opt = _optimizer(config, model.parameters())
    xz = torch.as_tensor(xn.transform(x), dtype=dtype)
    yz = torch.as_tensor(yn.transform(y), dtype=dtype)
    fit_t, held_t = torch.as_tensor(fit), torch.as_tensor(held)
    xt, yt, xh, yh = xz[fit_t], yz[fit_t], xz[held_t], yz[held_t]
    scale = torch.as_tensor(yn._scale, dtype=dtype)          # normalised units per mm
    loss_fn = LOSSES[config.loss]
    net = TrainedNetwork(model, xn, yn, config, TrainingHistory(np.empty(0), np.empty(0)))

    def mm2(xs, ys) -> float:
        with torch.no_grad():
            return float((((model(xs) - ys) / scale) ** 2).mean()) if len(xs) else float("nan")

    losses, train_mse, hold_mse, records = [], [], [], []
    best, best_epoch, best_state, wait, step = np.inf, -1, None, 0, 0
    reason = "no_holdout" if len(held) == 0 else "max_epochs"
    for epoch in range(config.epochs):
        model.train()
        loss, step = train_epoch(model, opt, loss_fn, xt, yt, config, gen, step)
        model.eval()
        losses.append(loss)
        train_mse.append(mm2(xt, yt))
        hold_mse.append(mm2(xh, yh))
        if monitor is not None:
            records.append(monitor(net))
        score = hold_mse[-1] if len(held) else train_mse[-1]
        if not (np.isfinite(loss) and np.isfinite(score)):
            reason = "diverged"
            break
        if score < best * (1.0 - config.min_delta) or best_state is None:
            best, best_epoch, wait = score, epoch, 0
            best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}
        elif len(held):
            wait += 1
            if wait >= config.patience:
                reason = "plateau"
                break
    if len(held) == 0 and reason != "diverged":
        best_epoch = len(losses) - 1          # no stopping rule: keep the last weights
    elif best_state is not None:
        model.load_state_dict(best_state)
    model.eval()
    history = TrainingHistory(np.asarray(losses, float), np.full(len(losses), np.nan),
                              np.asarray(train_mse, float), np.asarray(hold_mse, float),
                              int(best_epoch), reason, int(len(held)), held)
    log.debug("trained %s: %s after %d epochs (best %d)", config, reason, len(losses),
              best_epoch)
    return replace(net, history=history), records


def train_network(x, y, config: NetworkConfig = NetworkConfig(), rng=None,
                  x_val=None, y_val=None, *, num_threads: int | None = 1) -> TrainedNetwork:
    """Fit the network of ``config`` to map ``x`` (n, d_in) onto ``y`` (n, d_out), to convergence.

    A fraction ``config.holdout`` of the rows (drawn with ``rng``) is held out;
    training stops when their MSE has not improved for ``config.patience``
    epochs (at most ``config.epochs``) and keeps the weights of the best epoch.
    Nothing but ``x`` and ``y`` decides anything.

    Parameters
    ----------
    x, y : array_like, shape (n, d_in) and (n, d_out)
        Training inputs and targets in data units (mm).
    config : NetworkConfig
        Architecture, training and stopping hyperparameters.
    rng : int or numpy Generator, optional
        Seeds the holdout split, the weight initialisation and the batch order;
        same seed, same network.
    x_val, y_val : array_like, optional
        A validation set whose MSE (mm^2 per coordinate) is recorded after every
        epoch in ``history.val_mse_axis_mm2``; it never influences the training.
    num_threads : int or None
        Torch threads while training (restored afterwards); ``None`` keeps torch's.

    Returns
    -------
    TrainedNetwork
        Its ``history`` holds the per-epoch training, holdout and validation
        MSE, the epoch kept and the stop reason.

    Examples
    --------
    >>> x = np.linspace(0, 100, 64)[:, None]
    >>> net = train_network(x, x + 1.0, NetworkConfig(epochs=5, holdout=0), rng=0)
    >>> net.predict(x).shape, len(net.history.train_loss), net.history.stop_reason
    ((64, 1), 5, 'no_holdout')
    """
    x, y = check_matrix("x", x), check_matrix("y", y)
    if y.shape[0] != x.shape[0]:
        raise ValueError(f"y: expected {x.shape[0]} rows like x, got {y.shape[0]}")
    has_val = x_val is not None or y_val is not None
    if has_val:
        x_val, y_val = check_matrix("x_val", x_val, x.shape[1]), check_matrix("y_val", y_val, y.shape[1])
        if x_val.shape[0] != y_val.shape[0]:
            raise ValueError(f"y_val: expected {x_val.shape[0]} rows like x_val, "
                             f"got {y_val.shape[0]}")
    monitor = (lambda net: mse_axis_mm2(net.predict(x_val), y_val)) if has_val else None
    with torch_threads(num_threads):
        net, val = fit_network(x, y, config, rng, monitor)
    if has_val:
        net = replace(net, history=replace(net.history, val_mse_axis_mm2=np.asarray(val, float)))
    return net


#: The paper's network and training (Sect. 2): two hidden layers of 50, tanh +
#: linear, mean absolute error, Adam with staircase exponential decay, min-max
#: normalised data; here with the holdout stopping rule and the decay's floor.
PAPER_CONFIG = NetworkConfig()
#: The same 2 x 50 tanh network fitted by full-batch L-BFGS on the MSE, for small
#: data sets where a second-order method converges in seconds.
LBFGS_CONFIG = NetworkConfig(loss="mse", optimizer="lbfgs", epochs=5000, patience=100)
