"""The batched network model: ``B`` MLPs stored and run as one.

What :mod:`robocal.nn.batched` trains and returns. Layer weights of all members
are stacked, ``(B, n_in, n_out)``, zero-padded to the widest member (masked
while training, which is exact; a shallower member passes through fixed
identity layers up to the deepest member's depth), and kept in one flat parameter tensor; the
forward pass is one :func:`torch.baddbmm` per layer. This module holds

* :func:`batch_key` -- what members of one model must share (the output
  activation and dtype; each member has its own depth, widths and hidden
  activation),
* the parameter layout (stacking members' ``torch.nn`` layers, views, masks),
* :func:`forward`, the batched forward pass in normalised units,
* :class:`BatchedNetworks`, the trained result, whose ``predict`` works in
  data units (mm) and whose ``member`` gives back an ordinary
  :class:`robocal.TrainedNetwork`.

The training loop, optimizers and :func:`robocal.nn.train_batched` are in
:mod:`robocal.nn.batched`, which re-exports the public names of this module.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
import torch

from .._validate import check_rng
from ..kinematics.serial import as_real_array
from . import mlp as N


def batch_key(config: N.NetworkConfig) -> tuple:
    """What members of one batched model must share: output activation and dtype.

    Depth, widths and hidden activation may differ between members: a shallower
    member continues through fixed identity layers (linear, untrained) to the
    stack's depth, which is exact; each member's own activation applies to its
    own rows of the stacked layer outputs.

    Examples
    --------
    >>> batch_key(N.NetworkConfig(hidden=(8, 4)))
    ('linear', 'float64')
    """
    if not isinstance(config, N.NetworkConfig):
        raise ValueError(f"config: expected a NetworkConfig, got {type(config).__name__}")
    return (config.output_activation, config.dtype)


def _members(name: str, a, n_members: int, width: int | None = None) -> list[np.ndarray]:
    """``a`` as a list of ``n_members`` (n_b, d) arrays: a shared (n, d) array,
    a stacked (B, n, d) array or a sequence of B arrays."""
    if isinstance(a, (list, tuple)):
        if len(a) != n_members:
            raise ValueError(f"{name}: expected {n_members} member arrays, got {len(a)}")
        return [N.check_matrix(f"{name}[{i}]", m, width) for i, m in enumerate(a)]
    arr = as_real_array(a, name, "an (n, d) or (B, n, d) array of data values (mm)")
    if arr.ndim == 3:
        if arr.shape[0] != n_members:
            raise ValueError(f"{name}: expected {n_members} members on axis 0, got {arr.shape}")
        return [N.check_matrix(f"{name}[{i}]", m, width) for i, m in enumerate(arr)]
    return [N.check_matrix(name, arr, width)] * n_members


# --------------------------------------------------------------------------- model
def member_sizes(config: N.NetworkConfig, n_in: int, n_out: int, depth: int) -> tuple:
    """Layer widths of a member inside a stack ``depth`` hidden layers deep: its own
    hidden layers, then identity layers of its last width, then the output."""
    h = config.hidden
    return (int(n_in),) + h + (h[-1],) * (depth - len(h)) + (int(n_out),)


def stack_widths(configs, n_in: int, n_out: int) -> tuple:
    """Widths of the stacked model: per position, the widest member."""
    depth = max(len(c.hidden) for c in configs)
    sizes = [member_sizes(c, n_in, n_out, depth) for c in configs]
    return tuple(max(s[k] for s in sizes) for k in range(depth + 2))


def _positions(config: N.NetworkConfig, depth: int) -> list:
    """Stack position of each of a member's own linear layers (the output layer last)."""
    return list(range(len(config.hidden))) + [depth]


def _stack_params(models, widths, dtype, configs):
    """All members' parameters in one flat leaf tensor, layer after layer, and
    the layout of its zero-padded blocks: weights then biases, ``(start, stop, shape)``
    with shapes (B, in, out) and (B, 1, out) (contiguous views). A shallower
    member's output layer sits at the last position; its identity layers hold zeros
    (the identity itself is added by :func:`_pads`)."""
    B, layout, start = len(models), [], 0
    shapes = [(B, widths[k], widths[k + 1]) for k in range(len(widths) - 1)]
    shapes += [(B, 1, widths[k + 1]) for k in range(len(widths) - 1)]
    for shape in shapes:
        layout.append((start, start + math.prod(shape), shape))
        start = layout[-1][1]
    flat = torch.zeros(start, dtype=dtype)
    weights, biases = _views(flat, layout)
    depth = len(widths) - 2
    for i, (model, config) in enumerate(zip(models, configs)):
        for j, k in enumerate(_positions(config, depth)):
            lin = model[2 * j]
            weights[k][i, : lin.in_features, : lin.out_features] = lin.weight.detach().T
            biases[k][i, 0, : lin.out_features] = lin.bias.detach()
    return flat.requires_grad_(), layout


def _views(flat, layout):
    """(weights, biases): views (B, in, out) and (B, 1, out) into the flat parameters."""
    views = [flat[a:b].view(shape) for a, b, shape in layout]
    half = len(views) // 2
    return views[:half], views[half:]


def _owner(layout) -> torch.Tensor:
    """Member index of every entry of the flat parameter vector."""
    return torch.cat([torch.arange(shape[0]).repeat_interleave(math.prod(shape[1:]))
                      for _, _, shape in layout])


def _masks(configs, widths, dtype):
    """0/1 masks of the trained weights (a member's own layers, its own widths), or
    None when every member fills the whole stack."""
    depth = len(widths) - 2
    sizes = [member_sizes(c, widths[0], widths[-1], depth) for c in configs]
    if all(s == tuple(widths) and len(c.hidden) == depth for s, c in zip(sizes, configs)):
        return None
    masks = []
    for k in range(len(widths) - 1):
        m = torch.zeros((len(configs), widths[k], widths[k + 1]), dtype=dtype)
        for i, (s, c) in enumerate(zip(sizes, configs)):
            if k < len(c.hidden) or k == depth:
                m[i, : s[k], : s[k + 1]] = 1.0
        masks.append(m)
    return masks


def _pads(configs, widths, dtype):
    """Per layer, None or (identity weights, bias mask) that turn the positions past a
    shallower member's last hidden layer into fixed identity layers; None if no member
    is shallower than the stack."""
    depth = len(widths) - 2
    if all(len(c.hidden) == depth for c in configs):
        return None
    pads = []
    for k in range(depth + 1):
        short = [i for i, c in enumerate(configs) if len(c.hidden) <= k < depth]
        if not short:
            pads.append(None)
            continue
        F = torch.zeros((len(configs), widths[k], widths[k + 1]), dtype=dtype)
        keep = torch.ones((len(configs), 1, widths[k + 1]), dtype=dtype)
        for i in short:
            n = configs[i].hidden[-1]
            F[i, :n, :n] = torch.eye(n, dtype=dtype)
            keep[i] = 0.0
        pads.append((F, keep))
    return pads


def _take_pads(pads, sel):
    return None if pads is None else [None if p is None else (p[0][sel], p[1][sel]) for p in pads]


class _Tanh(torch.autograd.Function):
    """tanh as ``2 sigmoid(2x) - 1`` (agrees with torch.tanh to ~3e-16 in float64):
    torch's vectorised sigmoid is about twice as fast as its tanh on CPU."""

    @staticmethod
    def forward(ctx, x):
        y = torch.sigmoid(2.0 * x).mul_(2.0).sub_(1.0)
        ctx.save_for_backward(y)
        return y

    @staticmethod
    def backward(ctx, grad):
        (y,) = ctx.saved_tensors
        return grad * (1.0 - y * y)


def _activation(name: str):
    return _Tanh.apply if name == "tanh" else N.ACTIVATIONS[name]()


def member_activation(names):
    """The hidden activation of a stack of members: one name for all, or one per member.

    Returns a function of (B, n, width) tensors applying member ``b``'s own
    activation to ``h[b]``, exact per member: members with the same activation
    next to each other are run as one slice (:func:`robocal.nn.train_batched`
    orders its members so); otherwise each activation present is evaluated on
    the whole stack and the members' own outputs selected.

    >>> act = member_activation(["relu", "linear"])
    >>> act(torch.tensor([[[-1.0]], [[-1.0]]])).flatten().tolist()
    [0.0, -1.0]
    """
    if isinstance(names, str):
        return _activation(names)
    names = tuple(names)
    kinds = sorted(set(names))
    if len(kinds) == 1:
        return _activation(kinds[0])
    runs = [0] + [i for i in range(1, len(names)) if names[i] != names[i - 1]] + [len(names)]
    if len(runs) - 1 == len(kinds):                       # contiguous: one slice per activation
        pieces = [(a, b, _activation(names[a])) for a, b in zip(runs[:-1], runs[1:])]
        return lambda h: torch.cat([fn(h[a:b]) for a, b, fn in pieces])
    fns = [_activation(k) for k in kinds]
    picks = [torch.as_tensor([n == k for n in names]).view(-1, 1, 1) for k in kinds]

    def apply(h):
        out = fns[0](h)
        for fn, pick in zip(fns[1:], picks[1:]):
            out = torch.where(pick, fn(h), out)
        return out
    return apply


def layer_activations(configs, depth: int) -> list:
    """Per stack layer, the function applying every member's activation there: its own
    hidden activation, "linear" on its identity layers, the output activation last."""
    acts = [member_activation([c.activation if k < len(c.hidden) else "linear" for c in configs])
            for k in range(depth)]
    return acts + [_activation(configs[0].output_activation)]


def forward(weights, biases, masks, x, activation="tanh", output_activation: str = "linear",
            pads=None, acts=None):
    """Batched MLP in normalised units: x (B, n, n_in) -> (B, n, n_out).

    ``weights[k]`` is (B, in_k, out_k), ``biases[k]`` (B, 1, out_k); ``masks``
    (same shapes as the weights, or None) zero the padding of narrower members.
    ``activation``: a name, one name per member, or a function from
    :func:`member_activation`. ``pads`` (from :func:`_pads`) makes the layers
    past a shallower member's depth identities; ``acts`` (one function per
    layer, :func:`layer_activations`) then replaces the two activations.

    Examples
    --------
    >>> W, b = [torch.ones(2, 3, 1, dtype=torch.float64)], [torch.zeros(2, 1, 1, dtype=torch.float64)]
    >>> forward(W, b, None, torch.ones(2, 4, 3, dtype=torch.float64)).shape
    torch.Size([2, 4, 1])
    """
    if acts is None:
        act = activation if callable(activation) else member_activation(activation)
        acts = [act] * (len(weights) - 1) + [_activation(output_activation)]
    h = x
    for k, (W, b) in enumerate(zip(weights, biases)):
        if masks is not None:
            W = W * masks[k]
        if pads is not None and pads[k] is not None:
            W = W + pads[k][0]
            b = b * pads[k][1]
        h = acts[k](torch.baddbmm(b, h, W))
    return h


# --------------------------------------------------------------------------- result
@dataclass(frozen=True, eq=False)
class BatchedNetworks:
    """``B`` trained networks; ``predict`` works in data units (mm).

    Attributes
    ----------
    weights, biases : tuple of torch.Tensor
        Per stack layer, (B, in, out) and (B, 1, out), zero-padded to the widest
        member; a shallower member's identity layers hold identity weights and its
        output layer is the last.
    configs, x_normalizers, y_normalizers, histories : tuple, one entry per member
        As in :class:`robocal.TrainedNetwork`.
    seconds : float
        Wall time of the training.
    """

    weights: tuple
    biases: tuple
    configs: tuple
    x_normalizers: tuple
    y_normalizers: tuple
    histories: tuple
    seconds: float = 0.0

    def __len__(self) -> int:
        return len(self.configs)

    @property
    def val_mse(self) -> np.ndarray:
        """(B,) validation MSE per coordinate (mm^2) of the weights kept (the best
        holdout epoch; NaN without validation data)."""
        return np.array([h.val_mse_axis_mm2[h.best_epoch]
                         if 0 <= h.best_epoch < len(h.val_mse_axis_mm2)
                         else np.nan for h in self.histories])

    @property
    def stop_reasons(self) -> tuple:
        """Each member's ``history.stop_reason`` ("plateau", "max_epochs", ...)."""
        return tuple(h.stop_reason for h in self.histories)

    @property
    def epochs_run(self) -> np.ndarray:
        """(B,) epochs each member trained before it stopped."""
        return np.array([h.epochs for h in self.histories])

    def predict(self, x):
        """Each member's outputs in data units.

        ``x``: a shared (n, d_in) array -> (B, n, d_out); a stacked (B, n, d_in)
        array -> (B, n, d_out); a list of B arrays (n_b, d_in) -> list of (n_b, d_out).
        """
        xs = _members("x", x, len(self), self.weights[0].shape[1])
        cfg = self.configs[0]
        z = _padded([xn.transform(a) for xn, a in zip(self.x_normalizers, xs)], N.DTYPES[cfg.dtype])
        acts = layer_activations(self.configs, len(self.weights) - 1)
        with torch.no_grad():
            out = forward(self.weights, self.biases, None, z, acts=acts).numpy()
        preds = [yn.inverse(o[: len(a)]) for yn, o, a in zip(self.y_normalizers, out, xs)]
        return preds if isinstance(x, (list, tuple)) else np.stack(preds)

    def member(self, i: int) -> N.TrainedNetwork:
        """Member ``i`` as an ordinary :class:`robocal.TrainedNetwork` (unpadded)."""
        cfg = self.configs[i]
        model = N.build_mlp(self.weights[0].shape[1], self.weights[-1].shape[2], cfg,
                            torch.Generator().manual_seed(0))
        with torch.no_grad():
            for j, k in enumerate(_positions(cfg, len(self.weights) - 1)):
                W, b = self.weights[k], self.biases[k]
                lin = model[2 * j]
                lin.weight.copy_(W[i, : lin.in_features, : lin.out_features].T)
                lin.bias.copy_(b[i, 0, : lin.out_features])
        model.eval()
        return N.TrainedNetwork(model, self.x_normalizers[i], self.y_normalizers[i], cfg,
                                self.histories[i])


def _padded(arrays, dtype) -> torch.Tensor:
    """List of (n_b, d) arrays -> (B, max n_b, d) tensor, zero rows appended."""
    n = max(len(a) for a in arrays)
    out = np.zeros((len(arrays), n, arrays[0].shape[1]))
    for i, a in enumerate(arrays):
        out[i, : len(a)] = a
    return torch.as_tensor(out, dtype=dtype)


# ---------------------------------------------------------------------- (was robocal/nn_batch.py)
# Many networks trained at once, as one batched model.
#
# Small networks spend their training time in per-step overhead (Python, autograd,
# optimizer bookkeeping), not in arithmetic. Stacking ``B`` networks into one
# model -- layer weights ``(B, n_in, n_out)``, forward pass with
# :func:`torch.baddbmm` -- pays that overhead once per step for all of them.
#
# The members stay independent: the loss is the sum of the members' own losses,
# so each member's gradient is exactly its own. Besides its weights, each member
# may have its own
#
# * training data (also a different number of samples) and validation data,
# * seed (holdout rows, weight initialisation and batch order, drawn exactly as
#   :func:`robocal.train_network` draws them, so member ``b`` trained here
#   equals ``train_network(x[b], y[b], configs[b], rng=seeds[b])``),
# * depth and layer widths (narrower members are zero-padded and masked, a
#   shallower one continues through fixed identity layers; both exact),
# * hidden activation, learning rate, decay and its floor, batch size, loss,
#   optimizer, normalisation range, and stopping rule (``epochs`` cap,
#   ``holdout``, ``patience``, ``min_delta``).
#
# Only the output activation and the dtype must be shared (:func:`batch_key`); the full-batch ``"lbfgs"`` optimizer is not batched.
#
# The stopping rule is :func:`robocal.train_network`'s, per member: the
# ``holdout`` fraction of the member's training rows (drawn from its seed) is
# held out; after each of its epochs the member's MSE on the fitted, held-out
# and validation rows is recorded; the member stops when the holdout MSE has
# not improved by a relative ``min_delta`` for ``patience`` epochs (or at its
# ``epochs`` cap, or on a non-finite loss) and keeps the weights of its best
# holdout epoch. A member that has stopped is frozen (learning rate zero) and,
# once a quarter of the stacked members have stopped, the stack is compacted to
# those still training. Training ends when every member has stopped.
#
# Units are those of the data (mm); losses are in normalised units, the MSEs
# in data units squared (mm^2, per coordinate as :func:`robocal.nn.mse_axis_mm2`).
#
# The model itself (parameter layout, forward pass, :class:`BatchedNetworks`)
# is in :mod:`robocal.nn.batched`; this module trains it.

_LOSS_NAMES = tuple(sorted(N.LOSSES))
CHUNK = 256  # steps of batch indices generated at a time
COMPACT = 0.75  # compact the stacked model when at most this fraction of its slots still train


def member_seeds(rng, n_members: int) -> list:
    """One seed per member: ``rng`` itself when it is a sequence of ``n_members``
    seeds, otherwise integers drawn from ``np.random.default_rng(rng)``."""
    if isinstance(rng, (list, tuple)):
        if len(rng) != n_members:
            raise ValueError(f"rng: expected {n_members} member seeds, got {len(rng)}")
        return list(rng)
    return [int(s) for s in check_rng(rng).integers(2**63, size=n_members)]


def _n_members(configs, x, rng, n_members) -> int:
    for obj in (configs, rng, x):
        if isinstance(obj, (list, tuple)):
            return len(obj)
    if isinstance(x, np.ndarray) and x.ndim == 3:
        return x.shape[0]
    if n_members is None:
        raise ValueError("n_members: give it, or lists of configs, data or seeds")
    return int(n_members)


def _configs(configs, n_members: int) -> tuple[N.NetworkConfig, ...]:
    if isinstance(configs, N.NetworkConfig):
        return (configs,) * n_members
    configs = tuple(configs)
    if len(configs) != n_members or not all(isinstance(c, N.NetworkConfig) for c in configs):
        raise ValueError(f"configs: expected a NetworkConfig or {n_members} of them")
    second = sorted({c.optimizer for c in configs} - set(_UPDATES))
    if second:
        raise ValueError(f"configs: optimizer {second[0]!r} is not batched (full-batch "
                         "second-order steps with a line search per member); train these "
                         "members with robocal.train_network or train_sequential")
    keys = {batch_key(c) for c in configs}
    if len(keys) > 1:
        raise ValueError(f"configs: members must share the output activation and dtype "
                         f"(batch_key); got {sorted(keys)}")
    return configs


class _Stream:
    """A member's sequence of mini-batch indices, epoch after epoch, drawn from
    its generator exactly as :func:`robocal.train_network` draws them."""

    def __init__(self, n: int, config: N.NetworkConfig, gen: torch.Generator, width: int):
        self.n, self.bs, self.epochs, self.gen, self.width = n, config.batch_size, config.epochs, gen, width
        self.spe = -(-n // self.bs)
        self.epoch = 0
        self.rows = torch.empty((0, width), dtype=torch.long)
        self.ids = torch.empty(0, dtype=torch.long)

    @property
    def steps(self) -> int:
        return self.spe * self.epochs

    def _draw_epoch(self):
        order = torch.full((self.spe * self.bs,), -1, dtype=torch.long)
        order[: self.n] = torch.randperm(self.n, generator=self.gen)
        rows = torch.full((self.spe, self.width), -1, dtype=torch.long)
        rows[:, : self.bs] = order.view(self.spe, self.bs)
        self.rows = torch.cat([self.rows, rows])
        self.ids = torch.cat([self.ids, torch.full((self.spe,), self.epoch, dtype=torch.long)])
        self.epoch += 1

    def take(self, k: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Next ``k`` steps: indices (k, width), -1 padded, and epoch ids (k,), -1 when done."""
        while len(self.rows) < k and self.epoch < self.epochs:
            self._draw_epoch()
        rows, ids = self.rows[:k], self.ids[:k]
        self.rows, self.ids = self.rows[k:], self.ids[k:]
        short = k - len(rows)
        if short:
            rows = torch.cat([rows, torch.full((short, self.width), -1, dtype=torch.long)])
            ids = torch.cat([ids, torch.full((short,), -1, dtype=torch.long)])
        return rows, ids


def _elementwise_loss(diff, kinds: torch.Tensor, present: list[int]):
    """Per-element loss (B, m, d), each member with its own loss (index into _LOSS_NAMES)."""
    absd = diff.abs()
    table = {"mse": lambda: diff * diff, "mae": lambda: absd,
             "huber": lambda: torch.where(absd < 1.0, 0.5 * diff * diff, absd - 0.5)}
    out = table[_LOSS_NAMES[present[0]]]()
    for k in present[1:]:
        out = torch.where((kinds == k).view(-1, 1, 1), table[_LOSS_NAMES[k]](), out)
    return out


# --------------------------------------------------------------------------- optimizers
BETAS, EPS, ADAMW_DECAY, RMS_ALPHA = (0.9, 0.999), 1e-8, 1e-2, 0.99  # torch's defaults


def _adam(p, g, state, lr, t, decay=0.0):
    """torch.optim.Adam / AdamW (defaults) on a stack of members; ``lr`` broadcasts to p."""
    b1, b2 = BETAS
    m, v = state
    m.mul_(b1).add_(g, alpha=1 - b1)
    v.mul_(b2).addcmul_(g, g, value=1 - b2)
    if decay:
        p.mul_(1 - lr * decay)
    denom = (v.sqrt() / math.sqrt(1 - b2 ** t)).add_(EPS)
    p.sub_(lr / (1 - b1 ** t) * (m / denom))


def _rmsprop(p, g, state, lr, t):
    """torch.optim.RMSprop (defaults: alpha 0.99, no momentum)."""
    (sq,) = state
    sq.mul_(RMS_ALPHA).addcmul_(g, g, value=1 - RMS_ALPHA)
    p.sub_(lr * (g / sq.sqrt().add_(EPS)))


# optimizer name -> (state tensors per parameter, update step); read-only
_UPDATES = MappingProxyType({
    "adam": (2, _adam), "adamw": (2, lambda p, g, s, lr, t: _adam(p, g, s, lr, t, ADAMW_DECAY)),
    "sgd": (0, lambda p, g, s, lr, t: p.sub_(lr * g)), "rmsprop": (1, _rmsprop)})


class _Optimizer:
    """Each member's own optimizer; members of other kinds get a zero step."""

    def __init__(self, params, configs, owner=None):
        kinds = np.array([c.optimizer for c in configs])
        self.params, self.owner, self._lr = params, owner, {}
        self.masks = {k: torch.as_tensor(kinds == k, dtype=params[0].dtype) for k in sorted(set(kinds))}
        self.state = {k: [[torch.zeros_like(p) for _ in range(_UPDATES[k][0])] for p in params]
                      for k in self.masks}

    def _expand(self, kind, lr):
        """Per-member rates -> per-parameter rates (cached: they change rarely)."""
        last = self._lr.get(kind)
        if last is None or not torch.equal(last[0], lr):
            self._lr[kind] = (lr.clone(), lr[self.owner])
        return self._lr[kind][1]

    @torch.no_grad()
    def step(self, lr: torch.Tensor, t: int):
        """One update with learning rates ``lr`` (B,) at step ``t`` (1-based)."""
        for kind, mask in self.masks.items():
            update = _UPDATES[kind][1]
            lr_k = lr * mask if len(self.masks) > 1 else lr
            if self.owner is not None:
                lr_k = self._expand(kind, lr_k)
            for p, state in zip(self.params, self.state[kind]):
                update(p, p.grad, state, lr_k.view((-1,) + (1,) * (p.dim() - 1)), t)


# --------------------------------------------------------------------------- training
def _blocks(flat, layout):
    """Views (B, ...) of the blocks of a flat parameter-shaped tensor."""
    return [flat[a:b].view(shape) for a, b, shape in layout]


def _take(flat, layout, keep: torch.Tensor):
    """The members ``keep`` of a flat parameter-shaped tensor, and their layout."""
    parts, new, start = [], [], 0
    for a, b, shape in layout:
        block = flat[a:b].view(shape)[keep]
        parts.append(block.reshape(-1))
        new.append((start, start + block.numel(), tuple(block.shape)))
        start += block.numel()
    return torch.cat(parts), new


class _Trainer:
    """State of one batched training run (see :func:`train_batched`).

    Members live in "slots" of the stacked model; a member that has stopped is
    frozen (learning rate zero), its best weights are stored, and once enough
    members have stopped the model is compacted to the members still training.
    ``self.ids[slot]`` is the member in that slot.
    """

    def __init__(self, xs, ys, configs, seeds, xv, yv):
        self.configs, cfg = configs, configs[0]
        self.dtype = N.DTYPES[cfg.dtype]
        self.B, n_in, n_out = len(configs), xs[0].shape[1], ys[0].shape[1]
        # the member's draws, in train_network's order: torch seed, holdout rows, weights, batches
        gens, splits = [], []
        for x, c, s in zip(xs, configs, seeds):
            gen, fit, held = N.training_draws(len(x), c, s)
            gens.append(gen)
            splits.append((fit, held))
        self.n_holdout = np.array([len(h) for _, h in splits])
        self.xn = tuple(N.Normalizer.fit(x, c.norm_range) for x, c in zip(xs, configs))
        self.yn = tuple(N.Normalizer.fit(y, c.norm_range) for y, c in zip(ys, configs))
        models = [N.build_mlp(n_in, n_out, c, g) for c, g in zip(configs, gens)]
        self.widths = stack_widths(configs, n_in, n_out)
        self.depth = len(self.widths) - 2
        self.flat, self.layout = _stack_params(models, self.widths, self.dtype, configs)
        self.masks = _masks(configs, self.widths, self.dtype)
        self.pads = _pads(configs, self.widths, self.dtype)
        xz = [n.transform(x) for n, x in zip(self.xn, xs)]
        yz = [n.transform(y) for n, y in zip(self.yn, ys)]
        self.X = _padded([x[f] for x, (f, _) in zip(xz, splits)], self.dtype)
        self.Y = _padded([y[f] for y, (f, _) in zip(yz, splits)], self.dtype)
        self._evaluation_rows(xz, yz, splits, xv, yv, n_out)
        width = max(c.batch_size for c in configs)
        n_fit = [len(f) for f, _ in splits]
        self.streams = [_Stream(n, c, g, width) for n, c, g in zip(n_fit, configs, gens)]
        self.kinds = torch.as_tensor([_LOSS_NAMES.index(c.loss) for c in configs])
        self.opt = _Optimizer([self.flat], configs, _owner(self.layout))
        # per-member constants and state, indexed by member (not slot)
        self.spe = np.array([s.spe for s in self.streams])
        self.epochs = np.array([c.epochs for c in configs])
        self.patience = np.array([c.patience for c in configs])
        self.min_delta = np.array([c.min_delta for c in configs])
        self.lr0 = np.array([c.learning_rate for c in configs])
        self.rate = np.array([c.decay_rate for c in configs])
        self.every = np.array([c.decay_steps for c in configs])
        self.floor = np.minimum([c.min_learning_rate for c in configs], self.lr0)
        self.done = np.zeros(self.B, bool)
        self.best = np.full(self.B, np.inf)
        self.best_epoch = np.full(self.B, -1)
        self.wait = np.zeros(self.B, int)
        self.saved = np.zeros(self.B, bool)
        self.reason = [""] * self.B
        self.rec = {k: [[] for _ in range(self.B)] for k in ("train_loss", "train_mse",
                                                             "holdout_mse", "val_mse")}
        self.loss_acc = torch.zeros(self.B, dtype=self.dtype)
        self.batches = np.zeros(self.B, int)
        self.best_flat = self.flat.detach().clone()
        self.out_w = [torch.zeros(shape, dtype=self.dtype) for _, _, shape in self.layout]
        self.ids = np.arange(self.B)
        self._slot_constants()

    def _evaluation_rows(self, xz, yz, splits, xv, yv, n_out):
        """Per member, the rows scored after each epoch: fitted, held out, validation
        (normalised), with weights that average each part over rows and columns."""
        parts = [(x[f], x[h], self.xn[b].transform(xv[b]) if xv is not None else x[:0],
                  y[f], y[h], self.yn[b].transform(yv[b]) if yv is not None else y[:0])
                 for b, (x, y, (f, h)) in enumerate(zip(xz, yz, splits))]
        self.Xe = _padded([np.concatenate(p[:3]) for p in parts], self.dtype)
        self.Ye = _padded([np.concatenate(p[3:]) for p in parts], self.dtype)
        R = self.Xe.shape[1]
        weights = np.zeros((3, self.B, R, 1))
        for b, p in enumerate(parts):
            start = 0
            for k in range(3):
                n = len(p[k])
                if n:
                    weights[k, b, start:start + n] = 1.0 / (n * n_out)
                start += n
        self.We = torch.as_tensor(weights, dtype=self.dtype)
        self.has_part = weights.reshape(3, self.B, -1).sum(-1) > 0     # (3, B)
        scale = np.stack([yn._scale for yn in self.yn])[:, None, :]
        self.inv_scale = torch.as_tensor(1.0 / scale, dtype=self.dtype)

    def _slot_constants(self):
        self.offsets = (torch.arange(len(self.ids)) * self.X.shape[1]).view(-1, 1)
        self.present = sorted(set(self.kinds.tolist()))
        self.acts = layer_activations([self.configs[m] for m in self.ids], self.depth)
        self.active = torch.ones(len(self.ids), dtype=self.dtype)

    def _learning_rates(self, t0: int, k: int) -> torch.Tensor:
        """(k, slots) staircase-decayed rates, floored, for steps t0..t0+k-1."""
        i = self.ids
        t = np.arange(t0, t0 + k)[:, None]
        lr = np.maximum(self.lr0[i] * self.rate[i] ** (t // self.every[i]), self.floor[i])
        return torch.as_tensor(lr, dtype=self.dtype)

    def _step(self, rows: torch.Tensor, lr: torch.Tensor, t: int) -> torch.Tensor:
        """One mini-batch step for every slot; returns the members' losses."""
        valid = rows >= 0
        index = rows.clamp(min=0)
        flat = (index + self.offsets).view(-1)
        S = len(self.ids)
        xb = self.X.view(-1, self.X.shape[-1]).index_select(0, flat).view(S, -1, self.X.shape[-1])
        yb = self.Y.view(-1, self.Y.shape[-1]).index_select(0, flat).view(S, -1, self.Y.shape[-1])
        out = forward(*_views(self.flat, self.layout), self.masks, xb, pads=self.pads,
                      acts=self.acts)
        elem = _elementwise_loss(out - yb, self.kinds, self.present)
        count = valid.sum(1).clamp(min=1) * elem.shape[-1]
        losses = (elem.sum(-1) * valid.to(self.dtype)).sum(1) / count
        self.flat.grad = None
        losses.sum().backward()
        self.opt.step(lr * self.active, t + 1)
        return losses.detach()

    @torch.no_grad()
    def _evaluate(self, slots: np.ndarray) -> np.ndarray:
        """(3, len(slots)) MSE per coordinate (mm^2): fitted, held-out, validation rows."""
        sel = torch.as_tensor(slots)
        ws, bs = _views(self.flat, self.layout)
        masks = None if self.masks is None else [m[sel] for m in self.masks]
        acts = layer_activations([self.configs[m] for m in self.ids[slots]], self.depth)
        z = forward([w[sel] for w in ws], [b[sel] for b in bs], masks, self.Xe[sel],
                    pads=_take_pads(self.pads, sel), acts=acts)
        err = ((z - self.Ye[sel]) * self.inv_scale[sel]) ** 2                   # (s, R, d)
        out = (err.unsqueeze(0) * self.We[:, sel]).sum((2, 3)).numpy()
        members = self.ids[slots]
        return np.where(self.has_part[:, members], out, np.nan)

    def _end_epochs(self, t: int) -> bool:
        """The stopping rule for the members whose epoch ends at step ``t``; True if any stopped."""
        i = self.ids
        slots = np.flatnonzero(((t + 1) % self.spe[i] == 0) & ~self.done[i])
        if slots.size == 0:
            return False
        scores = self._evaluate(slots)
        losses = (self.loss_acc[slots] / torch.as_tensor(self.batches[slots])).numpy()
        self.loss_acc[slots] = 0.0
        self.batches[slots] = 0
        stopped, improved = [], []
        for s, m, loss, (tr, ho, va) in zip(slots, i[slots], losses, scores.T):
            epoch = len(self.rec["train_loss"][m])
            for key, v in zip(self.rec, (loss, tr, ho, va)):
                self.rec[key][m].append(float(v))
            held = self.n_holdout[m] > 0
            score = ho if held else tr
            reason = None
            if not (np.isfinite(loss) and np.isfinite(score)):
                reason = "diverged"
            elif score < self.best[m] * (1.0 - self.min_delta[m]) or not self.saved[m]:
                self.best[m], self.best_epoch[m], self.wait[m] = score, epoch, 0
                self.saved[m] = True
                improved.append(s)
            elif held:
                self.wait[m] += 1
                if self.wait[m] >= self.patience[m]:
                    reason = "plateau"
            if reason is None and epoch + 1 >= self.epochs[m]:
                reason = "max_epochs" if held else "no_holdout"
            if reason is not None:
                self.reason[m] = reason
                stopped.append(s)
        if improved:
            self._save(np.array(improved), self.best_flat)
        for s in stopped:
            m = self.ids[s]
            if self.reason[m] == "no_holdout":
                self.best_epoch[m] = len(self.rec["train_loss"][m]) - 1
                self._store(s, self.flat)
            else:
                self._store(s, self.best_flat if self.saved[m] else self.flat)
            self.done[m] = True
            self.active[s] = 0.0
        return bool(stopped)

    @torch.no_grad()
    def _save(self, slots: np.ndarray, target):
        sel = torch.as_tensor(slots)
        for dst, src in zip(_blocks(target, self.layout), _blocks(self.flat.detach(), self.layout)):
            dst[sel] = src[sel]

    @torch.no_grad()
    def _store(self, slot: int, source):
        """Keep member ``ids[slot]``'s final weights (masked) in the result."""
        m = self.ids[slot]
        blocks = _blocks(source.detach(), self.layout)
        half = len(blocks) // 2
        for k, (dst, src) in enumerate(zip(self.out_w, blocks)):
            value = src[slot]
            layer = k if k < half else k - half
            if k < half and self.masks is not None:
                value = value * self.masks[k][slot]
            pad = None if self.pads is None else self.pads[layer]
            if pad is not None:
                value = value + pad[0][slot] if k < half else value * pad[1][slot]
            dst[m] = value

    @torch.no_grad()
    def _compact(self):
        """Drop the stopped members from the stacked model."""
        keep_np = np.flatnonzero(~self.done[self.ids])
        keep = torch.as_tensor(keep_np)
        flat, layout = _take(self.flat.detach(), self.layout, keep)
        self.best_flat, _ = _take(self.best_flat, self.layout, keep)
        for kind in self.opt.state:
            self.opt.state[kind] = [[_take(s, self.layout, keep)[0] for s in st]
                                    for st in self.opt.state[kind]]
        self.opt.masks = {k: m[keep] for k, m in self.opt.masks.items()}
        self.opt.owner, self.opt._lr = _owner(layout), {}
        self.flat, self.layout = flat.requires_grad_(), layout
        self.opt.params = [self.flat]
        if self.masks is not None:
            self.masks = [m[keep] for m in self.masks]
        self.pads = _take_pads(self.pads, keep)
        self.X, self.Y = self.X[keep], self.Y[keep]
        self.Xe, self.Ye, self.We = self.Xe[keep], self.Ye[keep], self.We[:, keep]
        self.inv_scale, self.kinds = self.inv_scale[keep], self.kinds[keep]
        self.loss_acc = self.loss_acc[keep]
        self.batches = self.batches[keep_np]
        self.streams = [self.streams[s] for s in keep_np]
        self.ids = self.ids[keep_np]
        active = self.active[keep]
        self._slot_constants()
        self.active = active

    def run(self):
        t = 0
        while not self.done.all():
            k = CHUNK
            taken = [s.take(k) for s in self.streams]
            rows = torch.stack([r for r, _ in taken])
            lrs = self._learning_rates(t, k)
            for s in range(k):
                self.loss_acc += self._step(rows[:, s], lrs[s], t)
                self.batches += 1
                t += 1
                if self._end_epochs(t - 1) and self.done.all():
                    break
            alive = int((~self.done[self.ids]).sum())
            if alive and alive <= COMPACT * len(self.ids):
                self._compact()
        self.steps = t
        return self

    def result(self, seconds: float) -> BatchedNetworks:
        half = len(self.out_w) // 2
        hist = []
        for m in range(self.B):
            r = {k: np.asarray(v[m], float) for k, v in self.rec.items()}
            hist.append(N.TrainingHistory(r["train_loss"], r["val_mse"], r["train_mse"],
                                          r["holdout_mse"], int(self.best_epoch[m]),
                                          self.reason[m], int(self.n_holdout[m])))
        return BatchedNetworks(tuple(self.out_w[:half]), tuple(self.out_w[half:]),
                               self.configs, self.xn, self.yn, tuple(hist), seconds)


def _inputs(x, y, configs, rng, x_val, y_val, n_members):
    """Validated member lists: (xs, ys, configs, seeds, xv, yv)."""
    B = _n_members(configs, x, rng, n_members)
    if B < 1:
        raise ValueError(f"n_members: expected at least one member, got {B}")
    configs = _configs(configs, B)
    xs = _members("x", x, B)
    ys = _members("y", y, B)
    n_in, n_out = xs[0].shape[1], ys[0].shape[1]
    for i, (a, b) in enumerate(zip(xs, ys)):
        if a.shape[1] != n_in or b.shape[1] != n_out:
            raise ValueError(f"x, y: every member needs {n_in} inputs and {n_out} outputs; "
                             f"member {i} has {a.shape[1]} and {b.shape[1]}")
        if len(b) != len(a):
            raise ValueError(f"y: member {i} has {len(b)} rows, x has {len(a)}")
        if len(a) < 2:
            raise ValueError(f"x: member {i} has {len(a)} samples; need at least 2")
    if (x_val is None) != (y_val is None):
        raise ValueError("x_val, y_val: give both or neither")
    xv = yv = None
    if x_val is not None:
        xv, yv = _members("x_val", x_val, B, n_in), _members("y_val", y_val, B, n_out)
        for i, (a, b) in enumerate(zip(xv, yv)):
            if len(a) != len(b) or len(a) == 0:
                raise ValueError(f"y_val: member {i} has {len(b)} rows, x_val has {len(a)} (need > 0)")
    return xs, ys, configs, member_seeds(rng, B), xv, yv


def train_batched(x, y, configs=N.NetworkConfig(), rng=None, x_val=None, y_val=None, *,
                  n_members: int | None = None, num_threads: int | None = 1) -> BatchedNetworks:
    """Train ``B`` networks at once, as one batched model, each to its own stop.

    Every member follows :func:`robocal.train_network`'s stopping rule (see
    the module docstring): holdout rows carved from its own training rows,
    patience on their MSE, best weights restored, the learning-rate floor.

    Parameters
    ----------
    x, y : array_like
        Training inputs and targets in data units (mm): one (n, d) array shared
        by all members, a stacked (B, n, d) array, or a list of B arrays
        (n_b, d) (members may have different numbers of samples).
    configs : NetworkConfig or sequence of B NetworkConfig
        Members must share :func:`batch_key` (output activation, dtype); all
        other fields may differ.
    rng : seed, numpy Generator, or sequence of B seeds
        A sequence gives each member its own seed, and member ``b`` then ends
        with the weights of ``train_network(x[b], y[b], configs[b], rng=rng[b])``;
        otherwise the member seeds are drawn from ``np.random.default_rng(rng)``.
    x_val, y_val : array_like, optional
        Validation data (same forms); each member's MSE (mm^2) is recorded
        after each of its epochs, never used to stop or choose.
    n_members : int, optional
        Number of members when nothing else is a list (shared data, one config).
    num_threads : int or None
        Torch threads while training (restored afterwards).

    Returns
    -------
    BatchedNetworks
        ``histories[b]`` is member ``b``'s :class:`robocal.nn.TrainingHistory`
        (train_loss, train_mse, holdout_mse, val_mse per epoch run, best_epoch,
        stop_reason); the weights are those of its best epoch.

    Raises
    ------
    ValueError
        Bad data or configurations, members of different :func:`batch_key`,
        or an ``"lbfgs"`` member (train those with :func:`train_sequential`).

    Examples
    --------
    >>> x = np.linspace(0, 100, 64)[:, None]
    >>> nets = train_batched(x, x + 1.0, N.NetworkConfig(hidden=(8,), epochs=3), rng=[0, 1])
    >>> nets.predict(x).shape, len(nets.histories[1].train_loss)
    ((2, 64, 1), 3)
    """
    xs, ys, configs, seeds, xv, yv = _inputs(x, y, configs, rng, x_val, y_val, n_members)
    start = time.perf_counter()
    # members with the same hidden activation next to each other (one slice each)
    order = sorted(range(len(configs)), key=lambda b: configs[b].activation)
    def pick(a):
        return None if a is None else [a[b] for b in order]
    with N.torch_threads(num_threads):
        trainer = _Trainer(pick(xs), pick(ys), tuple(pick(configs)), pick(seeds), pick(xv),
                           pick(yv)).run()
    return _unpermuted(trainer.result(time.perf_counter() - start), order)


def _unpermuted(nets: BatchedNetworks, order) -> BatchedNetworks:
    """The trained members back in the caller's order."""
    back = np.argsort(order)
    idx = torch.as_tensor(back)
    return BatchedNetworks(tuple(w[idx] for w in nets.weights), tuple(b[idx] for b in nets.biases),
                           *(tuple(seq[i] for i in back) for seq in
                             (nets.configs, nets.x_normalizers, nets.y_normalizers, nets.histories)),
                           nets.seconds)


def train_sequential(x, y, configs=N.NetworkConfig(), rng=None, x_val=None, y_val=None, *,
                     n_members: int | None = None, num_threads: int | None = 1) -> list:
    """The same members as :func:`train_batched`, one after another with
    :func:`robocal.train_network` (the baseline of the batched trainer).

    Returns a list of :class:`robocal.TrainedNetwork`.
    """
    xs, ys, configs, seeds, xv, yv = _inputs(x, y, configs, rng, x_val, y_val, n_members)
    xv, yv = xv or [None] * len(xs), yv or [None] * len(xs)
    return [N.train_network(a, b, c, s, va, vb, num_threads=num_threads)
            for a, b, c, s, va, vb in zip(xs, ys, configs, seeds, xv, yv)]
