"""The batched network model: ``B`` MLPs of one depth stored and run as one.

What :mod:`robocal.nn_batch` trains and returns. Layer weights of all members
are stacked, ``(B, n_in, n_out)``, zero-padded to the widest member (masked
while training, which is exact), and kept in one flat parameter tensor; the
forward pass is one :func:`torch.baddbmm` per layer. This module holds

* :func:`batch_key` -- what members of one model must share (depth, the two
  activations, dtype),
* the parameter layout (stacking members' ``torch.nn`` layers, views, masks),
* :func:`forward`, the batched forward pass in normalised units,
* :class:`BatchedNetworks`, the trained result, whose ``predict`` works in
  data units (mm) and whose ``member`` gives back an ordinary
  :class:`robocal.nn.TrainedNetwork`.

The training loop, optimizers and :func:`robocal.nn_batch.train_batched` are in
:mod:`robocal.nn_batch`, which re-exports the public names of this module.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from . import nn as N
from .kinematics import as_real_array


def batch_key(config: N.NetworkConfig) -> tuple:
    """What members of one batched model must share: depth, activations, dtype.

    Examples
    --------
    >>> batch_key(N.NetworkConfig(hidden=(8, 4)))
    (2, 'tanh', 'linear', 'float64')
    """
    return (len(config.hidden), config.activation, config.output_activation, config.dtype)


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
def _stack_params(models, widths, dtype):
    """All members' parameters in one flat leaf tensor, layer after layer, and
    the layout of its zero-padded blocks: weights then biases, ``(start, stop, shape)``
    with shapes (B, in, out) and (B, 1, out) (contiguous views)."""
    B, layout, start = len(models), [], 0
    shapes = [(B, widths[k], widths[k + 1]) for k in range(len(widths) - 1)]
    shapes += [(B, 1, widths[k + 1]) for k in range(len(widths) - 1)]
    for shape in shapes:
        layout.append((start, start + math.prod(shape), shape))
        start = layout[-1][1]
    flat = torch.zeros(start, dtype=dtype)
    weights, biases = _views(flat, layout)
    for i, model in enumerate(models):
        for k, (W, b) in enumerate(zip(weights, biases)):
            lin = model[2 * k]
            W[i, : lin.in_features, : lin.out_features] = lin.weight.detach().T
            b[i, 0, : lin.out_features] = lin.bias.detach()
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
    """0/1 masks of the real weights of narrower members, or None if all have ``widths``."""
    sizes = [(widths[0],) + c.hidden + (widths[-1],) for c in configs]
    if all(s == tuple(widths) for s in sizes):
        return None
    masks = []
    for k in range(len(widths) - 1):
        m = torch.zeros((len(configs), widths[k], widths[k + 1]), dtype=dtype)
        for i, s in enumerate(sizes):
            m[i, : s[k], : s[k + 1]] = 1.0
        masks.append(m)
    return masks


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


def forward(weights, biases, masks, x, activation: str = "tanh", output_activation: str = "linear"):
    """Batched MLP in normalised units: x (B, n, n_in) -> (B, n, n_out).

    ``weights[k]`` is (B, in_k, out_k), ``biases[k]`` (B, 1, out_k); ``masks``
    (same shapes as the weights, or None) zero the padding of narrower members.

    Examples
    --------
    >>> W, b = [torch.ones(2, 3, 1, dtype=torch.float64)], [torch.zeros(2, 1, 1, dtype=torch.float64)]
    >>> forward(W, b, None, torch.ones(2, 4, 3, dtype=torch.float64)).shape
    torch.Size([2, 4, 1])
    """
    act, out_act = _activation(activation), _activation(output_activation)
    h, last = x, len(weights) - 1
    for k, (W, b) in enumerate(zip(weights, biases)):
        if masks is not None:
            W = W * masks[k]
        h = torch.baddbmm(b, h, W)
        h = out_act(h) if k == last else act(h)
    return h


# --------------------------------------------------------------------------- result
@dataclass(frozen=True, eq=False)
class BatchedNetworks:
    """``B`` trained networks of one depth; ``predict`` works in data units (mm).

    Attributes
    ----------
    weights, biases : tuple of torch.Tensor
        Per layer, (B, in, out) and (B, 1, out), zero-padded to the widest member.
    configs, x_normalizers, y_normalizers, histories : tuple, one entry per member
        As in :class:`robocal.nn.TrainedNetwork`.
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
        """(B,) validation MSE after the last epoch, mm^2 (NaN without validation data)."""
        return np.array([h.val_mse[-1] for h in self.histories])

    def predict(self, x):
        """Each member's outputs in data units.

        ``x``: a shared (n, d_in) array -> (B, n, d_out); a stacked (B, n, d_in)
        array -> (B, n, d_out); a list of B arrays (n_b, d_in) -> list of (n_b, d_out).
        """
        xs = _members("x", x, len(self), self.weights[0].shape[1])
        cfg = self.configs[0]
        z = _padded([xn.transform(a) for xn, a in zip(self.x_normalizers, xs)], N.DTYPES[cfg.dtype])
        with torch.no_grad():
            out = forward(self.weights, self.biases, None, z, cfg.activation,
                          cfg.output_activation).numpy()
        preds = [yn.inverse(o[: len(a)]) for yn, o, a in zip(self.y_normalizers, out, xs)]
        return preds if isinstance(x, (list, tuple)) else np.stack(preds)

    def member(self, i: int) -> N.TrainedNetwork:
        """Member ``i`` as an ordinary :class:`robocal.nn.TrainedNetwork` (unpadded)."""
        cfg = self.configs[i]
        model = N.build_mlp(self.weights[0].shape[1], self.weights[-1].shape[2], cfg,
                            torch.Generator().manual_seed(0))
        with torch.no_grad():
            for k, (W, b) in enumerate(zip(self.weights, self.biases)):
                lin = model[2 * k]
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


def _affine_inverse(normalizers, dtype):
    """Offsets and scales (B, 1, d) with ``inverse(z) = c0 + z * c1``."""
    d = normalizers[0].low.shape[0]
    c0 = np.stack([yn.inverse(np.zeros((1, d))) for yn in normalizers])
    c1 = np.stack([yn.inverse(np.ones((1, d))) for yn in normalizers]) - c0
    return torch.as_tensor(c0, dtype=dtype), torch.as_tensor(c1, dtype=dtype)
