"""Many networks at once: the training of :func:`robocal.train_network`, compiled.

:func:`train_population` trains a list of configurations, each with its own
seed, and returns the networks :func:`robocal.train_network` would return for
them: the same weight initialisation, holdout rows and batch order (drawn by
the same torch generator, in the same order), the same forward and backward
pass, optimizer (Adam, AdamW, SGD, RMSprop with torch's defaults), staircase
learning-rate decay with its floor, and the same stopping rule (holdout
plateau with ``patience`` and ``min_delta``, the best weights restored, a
non-finite loss ends the training as "diverged"). Only the summation order of
the small matrix products differs from torch's, and the activations take
``exp``, ``expm1`` and ``log1p`` from inline polynomials (within 2 units in the
last place of libm's, with libm's overflow, underflow and NaN), so a network
ends within round-off of its torch twin (relative 1e-12 or closer on most
networks of a search, and at the same epoch; a ReLU network, whose kinks
amplify round-off, can end some 1e-5 apart, at the same stop).

The epochs run in a numba kernel that releases the GIL, one network per call,
and a thread pool of ``num_threads`` runs the networks side by side, the
longest trainings (by epochs cap and size) first (each network's arithmetic is
independent of the others and of the threads, so the results do not depend on
``num_threads``). The kernel multiplies small matrices with plain loops and
larger ones with BLAS in blocks of rows small enough that OpenBLAS keeps them on
the calling thread: its own threads, spinning beside the trainer's, would
oversubscribe the cores. The activation and its derivative come from one pass
over a layer's outputs, one exp for both, in loops without a libm call, which
vectorise (AVX2). What the kernel does not cover (``"lbfgs"``, ``dtype="float32"``)
trains with :func:`robocal.train_network`. The per-network torch trainer stays
the reference and the trainer of single networks; on the population of a
search this one is some 20-40x faster. A late search's networks (one softplus
layer of some 40 neurons, batch 32) spent most of their time in libm's exp and
log; the vectorised pass takes some 1.7x less (``benchmarks/bench_activation.py``).
"""
from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from types import MappingProxyType

import numba
import numpy as np
import torch
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

from . import mlp as N

__all__ = ["compiled", "Population", "same_training", "train_population"]

ACT_CODES = MappingProxyType({"linear": 0, "tanh": 1, "relu": 2, "sigmoid": 3, "elu": 4,
                              "softplus": 5})
LOSS_CODES = MappingProxyType({"mae": 0, "mse": 1, "huber": 2})
OPT_CODES = MappingProxyType({"sgd": 0, "adam": 1, "adamw": 2, "rmsprop": 3})
REASONS = ("plateau", "max_epochs", "no_holdout", "diverged")
JIT = MappingProxyType({"cache": True, "nogil": True, "fastmath": False})
# the activation pass: no zero-division checks (numpy's error model: inf / NaN, which no
# division there can give) and fused multiply-adds, so that its loops vectorise; no other
# fast-math flag (NaN and inf keep their meaning: they mark a diverged training)
_VECTOR = MappingProxyType({**JIT, "error_model": "numpy", "fastmath": {"contract"}})
_INLINE = MappingProxyType({**_VECTOR, "inline": "always"})


def compiled(config: N.NetworkConfig) -> bool:
    """Whether :func:`train_population` trains ``config`` in the compiled kernel."""
    return config.optimizer in OPT_CODES and config.dtype == "float64"


@intrinsic
def _bits(typingctx, x):
    """The bits of a float64 as an int64 (a bitcast, which vectorises)."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))
    return types.int64(types.float64), codegen


@intrinsic
def _float(typingctx, i):
    """The float64 whose bits are the int64 ``i``."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())
    return types.float64(types.int64), codegen


_SHIFT = 6755399441055744.0                 # 1.5 * 2^52: x + _SHIFT rounds x to an integer
_INV_LN2 = 1.4426950408889634
_LN2_HI = 0.6931471803691238                # ln 2 in its leading 32 bits (n * _LN2_HI exact) ...
_LN2_LO = 1.9082149292705877e-10            # ... and the rest
_SQRT_HALF_BITS = 0x3FE6A09E667F3BCD        # the bits of sqrt(1/2)
# Chebyshev fits (mpmath.chebyfit, 200 bits), near minimax: (expm1(r) - r) / r^2 on
# |r| <= 1.001 ln2/2 to 1.4e-18 by degree 10, and (log((1+s)/(1-s)) - 2s) / s^3 in z = s^2 on
# 0 <= z <= 1.001 (3 - 2 sqrt 2)^2 to 3e-16 by degree 6 (4.6e-18 of the log)
_EXPM1 = (0.5, 0.1666666666666667, 0.04166666666666667, 0.008333333333326084, 0.0013888888888883711,
          0.0001984126987500228, 2.480158732567746e-05, 2.755725517000089e-06, 2.755727347871858e-07,
          2.5105312729622103e-08, 2.09147553258932e-09)
_ATANH = (0.666666666666667, 0.3999999999989889, 0.28571428626253836, 0.22222211089379496,
          0.1818289243253687, 0.15331611722055008, 0.14617807153417325)


@numba.njit(**_INLINE)
def _exp_expm1(x):
    """``exp(x)`` and ``expm1(x)`` from one polynomial, each within 1 ulp (2 ulp near
    underflow, where exp rounds twice): ``x = n ln 2 + r`` with ``|r| <= ln 2 / 2``,
    ``expm1(r) = r + r^2 q(r)`` with a fitted polynomial ``q`` of degree 10, ``2^n`` built
    from its bits in two halves (so that exp overflows to inf and underflows through
    the subnormals to 0 as libm's). NaN gives NaN. No libm call and no branch: a loop
    over these vectorises (4 lanes on AVX2)."""
    xs = -746.0 if x < -746.0 else x             # exp(-746) rounds to 0, exp(710) to inf
    xs = 710.0 if xs > 710.0 else xs
    xs = xs if xs == xs else 0.0                 # NaN: a harmless argument, the NaN put back below
    t = xs * _INV_LN2 + _SHIFT
    nf = t - _SHIFT
    r = (xs - nf * _LN2_HI) - nf * _LN2_LO
    c = _EXPM1                                   # Estrin's scheme: a short dependency chain
    r2 = r * r
    r4 = r2 * r2
    q = ((c[0] + c[1] * r) + (c[2] + c[3] * r) * r2) + ((c[4] + c[5] * r) + (c[6] + c[7] * r) * r2) * r4 \
        + ((c[8] + c[9] * r) + c[10] * r2) * (r4 * r4)
    pm1 = r + r2 * q                             # expm1(r)
    n = _bits(t) - _bits(_SHIFT)                 # nf as an integer, -1077 <= n <= 1025
    n1 = ((n + 2048) >> 1) - 1024
    s1, s2 = _float((n1 + 1023) << 52), _float((n - n1 + 1023) << 52)
    e = ((1.0 + pm1) * s1) * s2
    s = s1 * s2
    em1 = e - 1.0 if nf > 52.0 else s * pm1 + (s - 1.0)
    if x != x:
        return x, x
    return e, em1


@numba.njit(**_INLINE)
def _log1p(y):
    """``log(1 + y)`` for ``y >= 0`` within 2 ulp (NaN for NaN), vectorising as
    :func:`_exp_expm1`: ``u = 1 + y`` rounded, its rounding error ``c`` exactly (two-sum),
    ``u = 2^k m`` with ``m`` in [sqrt(1/2), sqrt(2)) read from its bits, ``f = m - 1 + c / 2^k``
    and ``log(1 + f) = 2 atanh(s)``, ``s = f / (2 + f)``, as ``2s + s^3`` times a fitted
    polynomial in ``s^2``."""
    u = 1.0 + y
    bb = u - 1.0
    c = (1.0 - (u - bb)) + (y - bb)
    ub = _bits(u)
    k = (ub - _SQRT_HALF_BITS) >> 52
    m = _float(ub - (k << 52))
    f = (m - 1.0) + c * _float((1023 - k) << 52)
    s = f / (2.0 + f)
    z = s * s
    a, z2 = _ATANH, z * z
    rs = ((a[0] + a[1] * z) + (a[2] + a[3] * z) * z2) + ((a[4] + a[5] * z) + a[6] * z2) * (z2 * z2)
    kf = float(k)
    out = kf * _LN2_HI + ((f - s * (f - rs * z)) + kf * _LN2_LO)
    return y if y == math.inf else out


@numba.njit(**_INLINE)
def _tanh(z):
    """tanh and its derivative as torch's backward takes it (1 - tanh^2), from
    ``expm1(-2|z|)`` (accurate near 0, where ``1 - 2 / (exp(2z) + 1)`` cancels)."""
    em1 = _exp_expm1(-2.0 * abs(z))[1]
    t = -em1 / (2.0 + em1)
    t = -t if z < 0.0 else t
    return t, 1.0 - t * t


@numba.njit(**_INLINE)
def _sigmoid(z):
    s = 1.0 / (1.0 + _exp_expm1(-z)[0])
    return s, (1.0 - s) * s


@numba.njit(**_INLINE)
def _elu(z):
    """ELU (torch's expm1) and its derivative (torch's exp) from one polynomial."""
    e, em1 = _exp_expm1(z)
    return (z if z > 0.0 else em1), (1.0 if z > 0.0 else e)


@numba.njit(**_INLINE)
def _softplus(z):
    """torch's softplus ``log1p(exp(z))`` (z above its threshold 20) and its derivative
    ``e / (e + 1)``."""
    e = _exp_expm1(z)[0]
    a, d = _log1p(e), e / (e + 1.0)              # both computed, then chosen: no branch
    return (z if z > 20.0 else a), (1.0 if z > 20.0 else d)


@numba.njit(**_VECTOR)
def _activate(code, o, dz, bias, train):
    """``o = act(o + bias)`` in place on an (n, width) block, with ``train`` the derivative
    (as torch's backward computes it) into ``dz``. One loop per activation, over a
    row's contiguous outputs, with no libm call in it: it vectorises."""
    n, b = o.shape
    for r in range(n):
        orow, drow = o[r], dz[r]                 # (views: no index arithmetic in the loops)
        if code == 1:
            if train:
                for j in range(b):
                    orow[j], drow[j] = _tanh(orow[j] + bias[j])
            else:
                for j in range(b):
                    orow[j] = _tanh(orow[j] + bias[j])[0]
        elif code == 2:
            for j in range(b):                  # as torch's: NaN stays NaN, its slope 1
                z = orow[j] + bias[j]
                orow[j] = 0.0 if z <= 0.0 else z
                if train:
                    drow[j] = 0.0 if z <= 0.0 else 1.0
        elif code == 3:
            if train:
                for j in range(b):
                    orow[j], drow[j] = _sigmoid(orow[j] + bias[j])
            else:
                for j in range(b):
                    orow[j] = _sigmoid(orow[j] + bias[j])[0]
        elif code == 4:
            if train:
                for j in range(b):
                    orow[j], drow[j] = _elu(orow[j] + bias[j])
            else:
                for j in range(b):
                    orow[j] = _elu(orow[j] + bias[j])[0]
        elif code == 5:
            if train:
                for j in range(b):
                    orow[j], drow[j] = _softplus(orow[j] + bias[j])
            else:
                for j in range(b):
                    orow[j] = _softplus(orow[j] + bias[j])[0]
        else:
            for j in range(b):
                orow[j] = orow[j] + bias[j]
                if train:
                    drow[j] = 1.0


@numba.njit(**JIT)
def _copy(src, dst, n):
    """``dst[:n] = src[:n]`` as a loop (numba's slice assignment, which allows for
    overlap, costs some 30x more on these short arrays)."""
    for i in range(n):
        dst[i] = src[i]


@numba.njit(**JIT)
def _layer(buf, offs, lay, n, width):
    """Layer ``lay``'s (n, width) block of a flat buffer (C-contiguous)."""
    return buf[offs[lay]:offs[lay] + n * width].reshape(n, width)


@numba.njit(**JIT)
def _gemm(a, b, c, trans_a):
    """``c = a @ b`` (``a.T @ b`` with ``trans_a``), every element summed over the inner
    index in order. Four inner indices per pass over a row of ``c`` (the row stays
    in cache, the loop over its columns vectorises); on these small matrices as
    fast as a BLAS call, and without its threads, which oversubscribe the cores
    when two trainer threads call it."""
    m, n = c.shape
    inner = a.shape[0] if trans_a else a.shape[1]
    for i in range(m):
        for j in range(n):
            c[i, j] = 0.0
        k = 0
        while k + 4 <= inner:
            if trans_a:
                a0, a1, a2, a3 = a[k, i], a[k + 1, i], a[k + 2, i], a[k + 3, i]
            else:
                a0, a1, a2, a3 = a[i, k], a[i, k + 1], a[i, k + 2], a[i, k + 3]
            for j in range(n):
                c[i, j] = (((c[i, j] + a0 * b[k, j]) + a1 * b[k + 1, j]) + a2 * b[k + 2, j]) \
                    + a3 * b[k + 3, j]
            k += 4
        while k < inner:
            a0 = a[k, i] if trans_a else a[i, k]
            for j in range(n):
                c[i, j] += a0 * b[k, j]
            k += 1


@numba.njit(**JIT)
def _matmul(a, b, c):
    """``c = a @ b``: :func:`_gemm` on small products, BLAS on larger ones in blocks of
    rows small enough that OpenBLAS runs each on the calling thread (rows are
    independent, so the blocks give the numbers of one call)."""
    m, inner, n = a.shape[0], a.shape[1], b.shape[1]
    if m * inner * n < 32768:
        _gemm(a, b, c, False)
        return
    step = max(1, 131072 // (inner * n))
    for r0 in range(0, m, step):
        r1 = min(m, r0 + step)
        np.dot(a[r0:r1], b, c[r0:r1])


@numba.njit(**JIT)
def _forward(p, sizes, woffs, aoffs, acts, x, rows, der, out, train):
    """Layer outputs of ``x[rows]`` into ``out``, one (n, width) block per layer; with
    ``train`` each output's activation derivative (as torch's backward computes it)
    into ``der``. A layer's weights are stored (in, out) row-major, then its bias.
    The products are plain loops (a row of outputs at a time, the inner loop over
    the outputs, which vectorises): on these widths they beat a BLAS call."""
    n = rows.shape[0]
    x0 = _layer(out, aoffs, 0, n, sizes[0])
    for r in range(n):
        for k in range(sizes[0]):
            x0[r, k] = x[rows[r], k]
    for lay in range(sizes.shape[0] - 1):
        a, b, w0, code = sizes[lay], sizes[lay + 1], woffs[lay], acts[lay]
        xin = _layer(out, aoffs, lay, n, a)
        o = _layer(out, aoffs, lay + 1, n, b)
        dz = _layer(der, aoffs, lay + 1, n, b)
        w = p[w0:w0 + a * b].reshape(a, b)
        bias = p[w0 + a * b:w0 + a * b + b]
        _matmul(xin, w, o)
        _activate(code, o, dz, bias, train)


@numba.njit(**JIT)
def _mse(p, sizes, woffs, aoffs, acts, x, y, rows, der, out, yscale, ylow, fr0, data_units):
    """Mean squared error per coordinate (mm^2) of ``rows``; NaN for no rows."""
    n, L, d = rows.shape[0], sizes.shape[0] - 1, sizes[-1]
    if n == 0:
        return np.nan
    _forward(p, sizes, woffs, aoffs, acts, x, rows, der, out, False)
    o = _layer(out, aoffs, L, n, d)
    s = 0.0
    for r in range(n):
        for j in range(d):
            if data_units:     # predict() then the error in mm, as the validation record
                e = (o[r, j] - fr0) / yscale[j] + ylow[j] - y[rows[r], j]
            else:              # the normalised error rescaled, as fit_network's mm2
                e = (o[r, j] - y[rows[r], j]) / yscale[j]
            s += e * e
    return s / (n * d)


@numba.njit(**JIT)
def _step(p, g, m, v, wt, sizes, woffs, aoffs, acts, loss, opt, lr, t, xz, yz, rows, der, out,
          delta, prev):
    """One mini-batch: forward, loss, backward into ``g``, optimizer update. Returns the loss."""
    n, L = rows.shape[0], sizes.shape[0] - 1
    d = sizes[L]
    _forward(p, sizes, woffs, aoffs, acts, xz, rows, der, out, True)
    o, dz = _layer(out, aoffs, L, n, d), _layer(der, aoffs, L, n, d)
    dl = delta[:n * d].reshape(n, d)
    total, scale = 0.0, 1.0 / (n * d)
    for r in range(n):
        for j in range(d):
            e = o[r, j] - yz[rows[r], j]
            if loss == 0:
                total += abs(e)
                gr = (1.0 if e > 0 else (-1.0 if e < 0 else 0.0)) * scale
            elif loss == 1:
                total += e * e
                gr = 2.0 * e * scale
            elif abs(e) < 1.0:
                total += 0.5 * e * e
                gr = e * scale
            else:
                total += abs(e) - 0.5
                gr = (1.0 if e > 0 else -1.0) * scale
            dl[r, j] = gr * dz[r, j]
    for lay in range(L - 1, -1, -1):
        a, b, w0 = sizes[lay], sizes[lay + 1], woffs[lay]
        dl = delta[:n * b].reshape(n, b)
        xin = _layer(out, aoffs, lay, n, a)
        gw = g[w0:w0 + a * b].reshape(a, b)
        gb = g[w0 + a * b:w0 + a * b + b]
        _gemm(xin, dl, gw, True)
        for j in range(b):
            gb[j] = 0.0
        for r in range(n):
            for j in range(b):
                gb[j] += dl[r, j]
        if lay > 0:                              # prev = (dl @ w.T) * act'(layer input)
            w = p[w0:w0 + a * b].reshape(a, b)
            wtl = wt[:a * b].reshape(b, a)
            for k in range(a):
                for j in range(b):
                    wtl[j, k] = w[k, j]
            pv = prev[:n * a].reshape(n, a)
            dzi = _layer(der, aoffs, lay, n, a)
            _matmul(dl, wtl, pv)
            for r in range(n):
                for k in range(a):
                    pv[r, k] *= dzi[r, k]
            _copy(prev, delta, n * a)
    if opt == 0:                                   # SGD
        for i in range(p.shape[0]):
            p[i] -= lr * g[i]
    elif opt == 3:                                 # RMSprop: alpha 0.99, eps 1e-8
        for i in range(p.shape[0]):
            m[i] = m[i] * 0.99 + 0.01 * g[i] * g[i]
            p[i] -= lr * (g[i] / (math.sqrt(m[i]) + 1e-8))
    else:                                          # Adam / AdamW (weight decay 0.01)
        bc1 = 1.0 - 0.9 ** t
        bc2 = math.sqrt(1.0 - 0.999 ** t)
        step = lr / bc1
        if opt == 2:
            for i in range(p.shape[0]):
                p[i] = p[i] - lr * 0.01 * p[i]
        for i in range(p.shape[0]):
            m[i] = m[i] + (g[i] - m[i]) * (1.0 - 0.9)
            v[i] = v[i] * 0.999 + g[i] * g[i] * (1.0 - 0.999)
            p[i] = p[i] - step * m[i] / (math.sqrt(v[i]) / bc2 + 1e-8)
    return total * scale


@numba.njit(**JIT)
def _train(p, sizes, acts, loss, opt, hyper, ints, xz, yz, fit, held, perms, yscale,
           xv, yv, ylow, fr0, hist, full):
    """Train one network in place (``p`` ends with the kept weights); fills
    ``hist`` (4, epochs) with loss, train, holdout and validation MSE per epoch
    (without ``full`` the train MSE of the kept weights only, when a holdout
    decides). Returns (epochs run, best epoch, reason code)."""
    lr0, decay, min_lr, min_delta = hyper[0], hyper[1], hyper[2], hyper[3]
    batch, decay_steps, epochs, patience = ints[0], ints[1], ints[2], ints[3]
    L = sizes.shape[0] - 1
    rows_max = max(fit.shape[0], held.shape[0], xv.shape[0])
    woffs, aoffs = np.zeros(L, np.int64), np.zeros(L + 1, np.int64)
    for lay in range(1, L + 1):
        aoffs[lay] = aoffs[lay - 1] + rows_max * sizes[lay - 1]
        if lay < L:
            woffs[lay] = woffs[lay - 1] + sizes[lay - 1] * sizes[lay] + sizes[lay]
    der, out = np.zeros(aoffs[L] + rows_max * sizes[L]), np.zeros(aoffs[L] + rows_max * sizes[L])
    delta, prev = np.zeros(batch * sizes.max()), np.zeros(batch * sizes.max())
    wt = np.zeros(sizes.max() * sizes.max())
    g, m, v = np.zeros_like(p), np.zeros_like(p), np.zeros_like(p)
    best_p = p.copy()
    vrows = np.arange(xv.shape[0])
    order = np.zeros(fit.shape[0], np.int64)
    floor = min(min_lr, lr0)
    best, best_epoch, have_best, wait, step = np.inf, -1, False, 0, 0
    reason = 2 if held.shape[0] == 0 else 1
    run = 0
    for epoch in range(epochs):
        for i in range(order.shape[0]):
            order[i] = fit[perms[epoch, i]]
        total, batches = 0.0, 0
        for start in range(0, order.shape[0], batch):
            lr = max(lr0 * math.pow(decay, float(step // decay_steps)), floor)
            total += _step(p, g, m, v, wt, sizes, woffs, aoffs, acts, loss, opt, lr, step + 1, xz, yz,
                           order[start:start + batch], der, out, delta, prev)
            batches += 1
            step += 1
        run = epoch + 1
        hist[0, epoch] = total / batches
        if full or held.shape[0] == 0:
            hist[1, epoch] = _mse(p, sizes, woffs, aoffs, acts, xz, yz, fit, der, out, yscale,
                                  ylow, fr0, False)
        hist[2, epoch] = _mse(p, sizes, woffs, aoffs, acts, xz, yz, held, der, out, yscale, ylow, fr0, False)
        if xv.shape[0]:
            hist[3, epoch] = _mse(p, sizes, woffs, aoffs, acts, xv, yv, vrows, der, out, yscale, ylow,
                                  fr0, True)
        score = hist[2, epoch] if held.shape[0] else hist[1, epoch]
        if not (math.isfinite(hist[0, epoch]) and math.isfinite(score)):
            reason = 3
            break
        if score < best * (1.0 - min_delta) or not have_best:
            best, best_epoch, wait, have_best = score, epoch, 0, True
            _copy(p, best_p, p.shape[0])
        elif held.shape[0]:
            wait += 1
            if wait >= patience:
                reason = 0
                break
    if held.shape[0] == 0 and reason != 3:
        best_epoch = run - 1
    elif have_best:
        _copy(best_p, p, p.shape[0])
    if not full and held.shape[0] and best_epoch >= 0:
        hist[1, best_epoch] = _mse(p, sizes, woffs, aoffs, acts, xz, yz, fit, der, out, yscale,
                                   ylow, fr0, False)
    return run, best_epoch, reason


@dataclass(frozen=True, eq=False)
class Population:
    """Networks trained by :func:`train_population`, in the order of their configurations.

    ``networks[i]`` is an ordinary :class:`robocal.TrainedNetwork`; ``predict``
    stacks the members' outputs (B, n, d_out), as a deep ensemble needs.
    """

    networks: tuple

    def __len__(self) -> int:
        return len(self.networks)

    def __getitem__(self, i) -> N.TrainedNetwork:
        return self.networks[i]

    def member(self, i: int) -> N.TrainedNetwork:
        """Member ``i`` (as ``population[i]``)."""
        return self.networks[i]

    @property
    def histories(self) -> tuple:
        return tuple(n.history for n in self.networks)

    @property
    def stop_reasons(self) -> tuple:
        return tuple(h.stop_reason for h in self.histories)

    def predict(self, x) -> np.ndarray:
        """(B, n, d_out) outputs in data units for inputs ``x`` (n, d_in)."""
        return np.stack([n.predict(x) for n in self.networks])


def _prepared(x, y, config, seed, x_val, y_val, full=True):
    """The draws of :func:`robocal.nn.mlp.fit_network` and the kernel's arguments."""
    gen, fit, held = N.training_draws(len(x), config, seed)
    model = N.build_mlp(x.shape[1], y.shape[1], config, gen)
    xn, yn = N.Normalizer.fit(x, config.norm_range), N.Normalizer.fit(y, config.norm_range)
    perms = torch.stack([torch.randperm(len(fit), generator=gen) for _ in range(config.epochs)])
    layers = [m for m in model if isinstance(m, torch.nn.Linear)]
    p = np.concatenate([np.concatenate([m.weight.detach().numpy().T.ravel(), m.bias.detach().numpy()])
                        for m in layers])
    sizes = np.array([x.shape[1], *config.hidden, y.shape[1]], np.int64)
    acts = np.array([ACT_CODES[config.activation]] * len(config.hidden)
                    + [ACT_CODES[config.output_activation]], np.int64)
    hyper = np.array([config.learning_rate, config.decay_rate, config.min_learning_rate,
                      config.min_delta])
    ints = np.array([config.batch_size, config.decay_steps, config.epochs, config.patience], np.int64)
    if x_val is None:
        x_val, y_val = np.zeros((0, x.shape[1])), np.zeros((0, y.shape[1]))
    args = (p, sizes, acts, LOSS_CODES[config.loss], OPT_CODES[config.optimizer], hyper, ints,
            xn.transform(x), yn.transform(y), fit.astype(np.int64), held.astype(np.int64),
            perms.numpy(), np.asarray(yn._scale, float),
            xn.transform(x_val) if len(x_val) else x_val, np.asarray(y_val, float),
            np.asarray(yn.low, float), float(config.norm_range[0]),
            np.full((4, config.epochs), np.nan), full)
    return args, (model, layers, xn, yn, held)


def _finish(config, args, keep, result, has_val) -> N.TrainedNetwork:
    """The kernel's weights and record as a :class:`robocal.TrainedNetwork`."""
    model, layers, xn, yn, held = keep
    run, best_epoch, code = result
    p, hist = args[0], args[-2][:, :run]
    at = 0
    with torch.no_grad():
        for m in layers:
            for t in (m.weight, m.bias):
                t.copy_(torch.from_numpy(p[at:at + t.numel()].reshape(t.shape[::-1]).T))
                at += t.numel()
    model.eval()
    history = N.TrainingHistory(hist[0].copy(), hist[3].copy() if has_val else np.full(run, np.nan),
                                hist[1].copy(), hist[2].copy(), int(best_epoch), REASONS[code],
                                int(len(held)), held)
    return N.TrainedNetwork(model, xn, yn, config, history)


def _cost(config: N.NetworkConfig) -> float:
    """A training's work, roughly: its epochs cap times the multiply-adds and activations
    of one row (the threads take the longest first, so that none ends alone)."""
    widths = (3, *config.hidden, 3)
    return config.epochs * (sum(a * b for a, b in zip(widths, widths[1:])) + 10 * sum(config.hidden))


def _one(job):
    x, y, config, seed, x_val, y_val, full = job
    if not compiled(config):
        return N.train_network(x, y, config, seed, x_val, y_val)
    with N.torch_threads(1):
        args, keep = _prepared(x, y, config, seed, x_val, y_val, full)
    return _finish(config, args, keep, _train(*args), x_val is not None)


def train_population(x, y, configs=N.NetworkConfig(), rng=None, x_val=None, y_val=None, *,
                     n_members: int | None = None, num_threads: int = 2,
                     history: bool = True) -> Population:
    """Train every configuration on ``(x, y)``, each to its own stop; the networks of
    ``[train_network(x, y, c, rng=s, x_val=x_val, y_val=y_val) for c, s in zip(configs, seeds)]``.

    Parameters
    ----------
    x, y : array_like, (n, d_in) and (n, d_out)
        Training data in data units (mm), shared by all members.
    configs : NetworkConfig or sequence of NetworkConfig
        One configuration per member (a single one is repeated ``n_members`` times).
    rng : seed, numpy Generator, or sequence of seeds
        A sequence gives each member its seed; otherwise the seeds are drawn from
        ``np.random.default_rng(rng)``.
    x_val, y_val : array_like, optional
        Validation data whose MSE per coordinate (mm^2) is recorded after every
        epoch; it decides nothing.
    n_members : int, optional
        Members when ``configs`` is a single configuration and ``rng`` no sequence.
    num_threads : int
        Networks trained side by side (threads); the numbers do not depend on it.
    history : bool
        ``False`` records the training MSE only for the kept weights (NaN at
        the other epochs) when a holdout decides the stop: a quarter less
        work, for a search that needs no curves.

    Returns
    -------
    Population

    Examples
    --------
    >>> x = np.linspace(0, 100, 64)[:, None]
    >>> cfg = N.NetworkConfig(hidden=(8,), epochs=30, patience=5)
    >>> pop = train_population(x, x + 1.0, cfg, rng=[0, 1])
    >>> ref = N.train_network(x, x + 1.0, cfg, rng=1)
    >>> pop[1].history.epochs == ref.history.epochs, bool(np.allclose(pop[1].predict(x), ref.predict(x)))
    (True, True)
    """
    x, y = N.check_matrix("x", x), N.check_matrix("y", y)
    if len(y) != len(x) or len(x) < 2:
        raise ValueError(f"y: expected {len(x)} rows like x (at least 2), got {len(y)}")
    if (x_val is None) != (y_val is None):
        raise ValueError("x_val, y_val: give both or neither")
    if x_val is not None:
        x_val = N.check_matrix("x_val", x_val, x.shape[1])
        y_val = N.check_matrix("y_val", y_val, y.shape[1])
        if len(x_val) != len(y_val) or not len(x_val):
            raise ValueError(f"y_val: expected {len(x_val)} rows like x_val (at least 1), got {len(y_val)}")
    if isinstance(configs, N.NetworkConfig):
        count = len(rng) if isinstance(rng, (list, tuple, np.ndarray)) else (n_members or 1)
        configs = [configs] * int(count)
    configs = list(configs)
    for i, c in enumerate(configs):
        if not isinstance(c, N.NetworkConfig):
            raise ValueError(f"configs: member {i} is a {type(c).__name__}, not a NetworkConfig")
    if isinstance(rng, (list, tuple, np.ndarray)):
        seeds = [int(s) for s in rng]
        if len(seeds) != len(configs):
            raise ValueError(f"rng: expected {len(configs)} member seeds, got {len(seeds)}")
    else:
        seeds = [int(s) for s in np.random.default_rng(rng).integers(2**63, size=len(configs))]
    jobs = [(x, y, c, s, x_val, y_val, bool(history)) for c, s in zip(configs, seeds)]
    threads = max(1, min(int(num_threads), len(jobs)))
    if threads == 1:
        return Population(tuple(map(_one, jobs)))
    order = sorted(range(len(jobs)), key=lambda i: -_cost(configs[i]))   # longest first
    with ThreadPoolExecutor(threads) as pool:
        done = dict(zip(order, pool.map(_one, [jobs[i] for i in order])))
    return Population(tuple(done[i] for i in range(len(jobs))))


def same_training(a: N.TrainedNetwork, b: N.TrainedNetwork) -> dict:
    """How far two trainings of one configuration are apart: equal stop (epochs, kept
    epoch, reason) and the largest relative difference of their histories."""
    ha, hb = a.history, b.history
    same = (ha.epochs, ha.best_epoch, ha.stop_reason) == (hb.epochs, hb.best_epoch, hb.stop_reason)
    rel = 0.0
    if same:
        for k in ("train_loss", "train_mse_axis_mm2", "holdout_mse_axis_mm2"):
            u, w = getattr(ha, k), getattr(hb, k)
            ok = np.isfinite(u) & np.isfinite(w)
            if ok.any():
                rel = max(rel, float(np.max(np.abs(u[ok] - w[ok]) / np.maximum(np.abs(w[ok]), 1e-300))))
    return {"same_stop": same, "max_rel_diff": rel}
