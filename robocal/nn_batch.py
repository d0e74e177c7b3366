"""Many networks of one depth trained at once, as one batched model.

Small networks spend their training time in per-step overhead (Python, autograd,
optimizer bookkeeping), not in arithmetic. Stacking ``B`` networks of the same
depth and activations into one model -- layer weights ``(B, n_in, n_out)``,
forward pass with :func:`torch.baddbmm` -- pays that overhead once per step for
all of them.

The members stay independent: the loss is the sum of the members' own losses,
so each member's gradient is exactly its own. Besides its weights, each member
may have its own

* training data (also a different number of samples) and validation data,
* seed (weight initialisation and batch order, drawn exactly as
  :func:`robocal.nn.train_network` draws them, so member ``b`` trained here
  equals ``train_network(x[b], y[b], configs[b], rng=seeds[b])``),
* layer widths (narrower members are zero-padded and masked, which is exact),
* learning rate and decay, batch size, epochs, loss, optimizer and
  normalisation range.

Only the number of hidden layers, the two activations and the dtype must be
shared (:func:`batch_key`). Members with a larger batch size or fewer epochs
finish earlier; from then on their learning rate is zero and their weights stay.
Units are those of the data (mm); losses are in normalised units, validation
MSE in data units squared (mm^2, per coordinate as :func:`robocal.nn.mse`).

The model itself (parameter layout, forward pass, :class:`BatchedNetworks`)
is in :mod:`robocal.nn_batch_model`; this module trains it.
"""
from __future__ import annotations

import math
import time

import numpy as np
import torch

from . import nn as N
from .nn_batch_model import (BatchedNetworks, _affine_inverse, _masks, _members, _owner,
                             _padded, _stack_params, _views, batch_key, forward)

_LOSS_NAMES = tuple(sorted(N.LOSSES))
CHUNK = 256  # steps of batch indices generated at a time


def member_seeds(rng, n_members: int) -> list:
    """One seed per member: ``rng`` itself when it is a sequence of ``n_members``
    seeds, otherwise integers drawn from ``np.random.default_rng(rng)``."""
    if isinstance(rng, (list, tuple)):
        if len(rng) != n_members:
            raise ValueError(f"rng: expected {n_members} member seeds, got {len(rng)}")
        return list(rng)
    return [int(s) for s in np.random.default_rng(rng).integers(2**63, size=n_members)]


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
    keys = {batch_key(c) for c in configs}
    if len(keys) > 1:
        raise ValueError(f"configs: members must share depth, activations and dtype "
                         f"(batch_key); got {sorted(keys)}")
    return configs


class _Stream:
    """A member's sequence of mini-batch indices, epoch after epoch, drawn from
    its generator exactly as :func:`robocal.nn.train_network` draws them."""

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


_UPDATES = {"adam": (2, _adam), "adamw": (2, lambda p, g, s, lr, t: _adam(p, g, s, lr, t, ADAMW_DECAY)),
            "sgd": (0, lambda p, g, s, lr, t: p.sub_(lr * g)), "rmsprop": (1, _rmsprop)}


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
class _Trainer:
    """State of one batched training run (see :func:`train_batched`)."""

    def __init__(self, xs, ys, configs, seeds, xv, yv):
        self.configs, cfg = configs, configs[0]
        self.dtype = N.DTYPES[cfg.dtype]
        self.B, n_in, n_out = len(configs), xs[0].shape[1], ys[0].shape[1]
        self.xn = tuple(N.Normalizer.fit(x, c.norm_range) for x, c in zip(xs, configs))
        self.yn = tuple(N.Normalizer.fit(y, c.norm_range) for y, c in zip(ys, configs))
        gens = [N.torch_generator(s) for s in seeds]
        models = [N.build_mlp(n_in, n_out, c, g) for c, g in zip(configs, gens)]
        depth = len(cfg.hidden)
        self.widths = (n_in,) + tuple(max(c.hidden[k] for c in configs) for k in range(depth)) + (n_out,)
        self.flat, self.layout = _stack_params(models, self.widths, self.dtype)
        self.masks = _masks(configs, self.widths, self.dtype)
        self.X = _padded([n.transform(x) for n, x in zip(self.xn, xs)], self.dtype)
        self.Y = _padded([n.transform(y) for n, y in zip(self.yn, ys)], self.dtype)
        self.offsets = (torch.arange(self.B) * self.X.shape[1]).view(-1, 1)
        width = max(c.batch_size for c in configs)
        self.streams = [_Stream(len(x), c, g, width) for x, c, g in zip(xs, configs, gens)]
        self.steps = np.array([s.steps for s in self.streams])
        self.spe = np.array([s.spe for s in self.streams])
        self.kinds = torch.as_tensor([_LOSS_NAMES.index(c.loss) for c in configs])
        self.present = sorted(set(self.kinds.tolist()))
        self.opt = _Optimizer([self.flat], configs, _owner(self.layout))
        self.E = max(c.epochs for c in configs)
        self.loss_sum = torch.zeros((self.B, self.E + 1), dtype=self.dtype)
        self.n_batches = torch.zeros((self.B, self.E + 1), dtype=self.dtype)
        self.val = np.full((self.B, self.E), np.nan)
        self.has_val = xv is not None
        if self.has_val:
            self.Xv = _padded([n.transform(x) for n, x in zip(self.xn, xv)], self.dtype)
            self.Yv = _padded(yv, self.dtype)
            nv = torch.as_tensor([len(a) for a in xv], dtype=self.dtype)
            rows = torch.arange(self.Xv.shape[1]).view(1, -1) < nv.view(-1, 1)
            self.v_weight = (rows.to(self.dtype) / (nv * n_out).view(-1, 1)).unsqueeze(-1)
            self.c0, self.c1 = _affine_inverse(self.yn, self.dtype)

    def _learning_rates(self, t0: int, k: int) -> torch.Tensor:
        """(k, B) staircase-decayed rates for steps t0..t0+k-1, zero after a member's last step."""
        t = np.arange(t0, t0 + k)[:, None]
        lr0 = np.array([c.learning_rate for c in self.configs])
        rate = np.array([c.decay_rate for c in self.configs])
        every = np.array([c.decay_steps for c in self.configs])
        return torch.as_tensor(lr0 * rate ** (t // every) * (t < self.steps), dtype=self.dtype)

    def _step(self, rows: torch.Tensor, lr: torch.Tensor, t: int) -> torch.Tensor:
        """One mini-batch step for every member; returns the members' losses (B,)."""
        valid = rows >= 0
        index = rows.clamp(min=0)
        flat = (index + self.offsets).view(-1)
        xb = self.X.view(-1, self.X.shape[-1]).index_select(0, flat).view(self.B, -1, self.X.shape[-1])
        yb = self.Y.view(-1, self.Y.shape[-1]).index_select(0, flat).view(self.B, -1, self.Y.shape[-1])
        cfg = self.configs[0]
        out = forward(*_views(self.flat, self.layout), self.masks, xb, cfg.activation,
                      cfg.output_activation)
        elem = _elementwise_loss(out - yb, self.kinds, self.present)
        count = valid.sum(1).clamp(min=1) * elem.shape[-1]
        losses = (elem.sum(-1) * valid.to(self.dtype)).sum(1) / count
        self.flat.grad = None
        losses.sum().backward()
        self.opt.step(lr, t + 1)
        return losses.detach()

    @torch.no_grad()
    def _validate(self, t: int):
        """Record the validation MSE of the members whose epoch ends at step ``t``."""
        if not self.has_val:
            return
        ends = np.flatnonzero(((t + 1) % self.spe == 0) & (t < self.steps))
        if ends.size == 0:
            return
        cfg = self.configs[0]
        z = forward(*_views(self.flat, self.layout), self.masks, self.Xv, cfg.activation,
                    cfg.output_activation)
        mse = (((self.c0 + z * self.c1 - self.Yv) ** 2) * self.v_weight).sum((1, 2)).numpy()
        self.val[ends, (t + 1) // self.spe[ends] - 1] = mse[ends]

    def run(self):
        T = int(self.steps.max())
        for t0 in range(0, T, CHUNK):
            k = min(CHUNK, T - t0)
            taken = [s.take(k) for s in self.streams]
            rows = torch.stack([r for r, _ in taken])
            ids = torch.stack([i for _, i in taken])
            lrs = self._learning_rates(t0, k)
            step_loss = torch.zeros((self.B, k), dtype=self.dtype)
            for s in range(k):
                step_loss[:, s] = self._step(rows[:, s], lrs[s], t0 + s)
                self._validate(t0 + s)
            col = torch.where(ids < 0, self.E, ids)
            self.loss_sum.scatter_add_(1, col, step_loss)
            self.n_batches.scatter_add_(1, col, torch.ones_like(step_loss))
        return self

    def result(self, seconds: float) -> BatchedNetworks:
        with torch.no_grad():
            ws, bs = _views(self.flat.detach(), self.layout)
            weights = tuple((W * m if self.masks is not None else W).clone()
                            for W, m in zip(ws, self.masks or ws))
        losses = (self.loss_sum / self.n_batches.clamp(min=1)).numpy()
        hist = tuple(N.TrainingHistory(losses[b, : c.epochs].copy(), self.val[b, : c.epochs].copy())
                     for b, c in enumerate(self.configs))
        return BatchedNetworks(weights, tuple(b.clone() for b in bs),
                               self.configs, self.xn, self.yn, hist, seconds)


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
    """Train ``B`` networks at once, as one batched model.

    Parameters
    ----------
    x, y : array_like
        Training inputs and targets in data units (mm): one (n, d) array shared
        by all members, a stacked (B, n, d) array, or a list of B arrays
        (n_b, d) (members may have different numbers of samples).
    configs : NetworkConfig or sequence of B NetworkConfig
        Members must share :func:`batch_key` (depth, activations, dtype); all
        other fields may differ.
    rng : seed, numpy Generator, or sequence of B seeds
        A sequence gives each member its own seed, and member ``b`` then ends
        with the weights of ``train_network(x[b], y[b], configs[b], rng=rng[b])``;
        otherwise the member seeds are drawn from ``np.random.default_rng(rng)``.
    x_val, y_val : array_like, optional
        Validation data (same forms); each member's MSE (mm^2) is recorded
        after each of its epochs.
    n_members : int, optional
        Number of members when nothing else is a list (shared data, one config).
    num_threads : int or None
        Torch threads while training (restored afterwards).

    Returns
    -------
    BatchedNetworks

    Examples
    --------
    >>> x = np.linspace(0, 100, 64)[:, None]
    >>> nets = train_batched(x, x + 1.0, N.NetworkConfig(hidden=(8,), epochs=3), rng=[0, 1])
    >>> nets.predict(x).shape, len(nets.histories[1].train_loss)
    ((2, 64, 1), 3)
    """
    args = _inputs(x, y, configs, rng, x_val, y_val, n_members)
    start = time.perf_counter()
    with N.torch_threads(num_threads):
        trainer = _Trainer(*args).run()
    return trainer.result(time.perf_counter() - start)


def train_sequential(x, y, configs=N.NetworkConfig(), rng=None, x_val=None, y_val=None, *,
                     n_members: int | None = None, num_threads: int | None = 1) -> list:
    """The same members as :func:`train_batched`, one after another with
    :func:`robocal.nn.train_network` (the baseline of the batched trainer).

    Returns a list of :class:`robocal.nn.TrainedNetwork`.
    """
    xs, ys, configs, seeds, xv, yv = _inputs(x, y, configs, rng, x_val, y_val, n_members)
    xv, yv = xv or [None] * len(xs), yv or [None] * len(xs)
    return [N.train_network(a, b, c, s, va, vb, num_threads=num_threads)
            for a, b, c, s, va, vb in zip(xs, ys, configs, seeds, xv, yv)]
