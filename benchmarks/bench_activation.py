"""The activation pass of the compiled population trainer: libm's exp and log per element
against the vectorising pass of :mod:`robocal.nn.population`.

The pass computes ``act(z + bias)`` and its derivative on an (n, width) block of
pre-activations, as every layer of every mini-batch does. The reference is the
pass as the trainer had it before, one element at a time with libm's ``exp``
and a ``log1p`` from libm's ``log`` (reproduced here); the two run interleaved in
one process, the best of ``--repeats`` rounds of each kept, so that the ratio
holds on a loaded machine (CPU time of the thread, not wall time). Also prints how far the two passes are apart in units
in the last place, and the load average::

    .venv/bin/python benchmarks/bench_activation.py [--rows 32] [--width 40] [--repeats 7]
"""
import argparse
import math
import os
import time

import numba
import numpy as np

from robocal.nn import population as P

OLD = {"cache": True, "nogil": True, "fastmath": False}


@numba.njit(**OLD)
def _old_log1p(x):
    u = 1.0 + x
    if u == 1.0:
        return x
    return math.log(u) * (x / (u - 1.0))


@numba.njit(**OLD)
def _old_act_der(code, z):
    if code == 1:
        if z > 20.0 or z < -20.0:
            a = 1.0 if z > 0.0 else -1.0
        else:
            a = 1.0 - 2.0 / (math.exp(2.0 * z) + 1.0)
        return a, 1.0 - a * a
    if code == 2:
        return (z, 1.0) if z > 0.0 else (0.0, 0.0)
    if code == 3:
        a = 1.0 / (1.0 + math.exp(-z))
        return a, (1.0 - a) * a
    if code == 4:
        if z > 0.0:
            return z, 1.0
        e = math.exp(z)
        return e - 1.0, e
    if code == 5:
        if z > 20.0:
            return z, 1.0
        e = math.exp(z)
        return _old_log1p(e), e / (e + 1.0)
    return z, 1.0


@numba.njit(**OLD)
def old_pass(code, o, dz, bias, train):
    """The trainer's former pass: one element at a time, libm per element."""
    n, b = o.shape
    for r in range(n):
        for j in range(b):
            a, d = _old_act_der(code, o[r, j] + bias[j])
            o[r, j] = a
            if train:
                dz[r, j] = d


@numba.njit(**OLD)
def _copy(z, o):
    for r in range(z.shape[0]):       # a loop: numba's o[:] = z costs more than the pass
        for j in range(z.shape[1]):
            o[r, j] = z[r, j]


@numba.njit(**OLD)
def _old_calls(code, z, o, dz, bias, calls):
    for _ in range(calls):
        _copy(z, o)
        old_pass(code, o, dz, bias, True)


@numba.njit(**OLD)
def _new_calls(code, z, o, dz, bias, calls):
    for _ in range(calls):
        _copy(z, o)
        P._activate(code, o, dz, bias, True)


def timed(f, code, z, bias, calls):
    """Seconds per pass of ``calls`` passes in one compiled loop (no Python call in the time)."""
    o, dz = z.copy(), np.empty_like(z)
    t = time.thread_time()
    f(code, z, o, dz, bias, calls)
    return (time.thread_time() - t) / calls, o, dz


def ulps(a, b):
    ok = np.isfinite(b) & (b != 0)
    return float(np.max(np.abs(a[ok] - b[ok]) / np.spacing(np.abs(b[ok]))))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=32, help="rows of the block (the mini-batch)")
    ap.add_argument("--width", type=int, default=40, help="neurons of the layer")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--calls", type=int, default=20000)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    z = rng.normal(0.0, 2.0, (args.rows, args.width))
    bias = rng.normal(0.0, 0.5, args.width)
    print(f"block {args.rows} x {args.width}, best of {args.repeats} x {args.calls} calls, "
          f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    for name, code in P.ACT_CODES.items():
        old, new = [], []
        for f in (_old_calls, _new_calls):      # compile
            f(code, z, z.copy(), np.empty_like(z), bias, 1)
        for _ in range(args.repeats):
            t_old, o_old, d_old = timed(_old_calls, code, z, bias, args.calls)
            t_new, o_new, d_new = timed(_new_calls, code, z, bias, args.calls)
            old.append(t_old)
            new.append(t_new)
        print(f"{name:9s}: libm pass {1e6 * min(old):7.2f} us, vectorised {1e6 * min(new):7.2f} us, "
              f"x{min(old) / min(new):5.2f}; apart by {ulps(o_new, o_old):.0f} ulp (value), "
              f"{ulps(d_new, d_old):.0f} ulp / {np.max(np.abs(d_new - d_old)):.0e} (derivative: "
              f"near saturation a difference of rounded numbers)")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
