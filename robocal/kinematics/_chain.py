"""Vectorised kernel of Eq. 4 for many MDH tables and many joint vectors (mm, rad).

Internal: :func:`robocal.kinematics.fk_tables` validates its input and calls
:func:`chain_population`. The work is cut into blocks of about ``_BLOCK``
(table, pose) pairs that stay in cache; blocks run on a thread pool, since
numpy releases the GIL inside its element-wise loops.

The pool belongs to one call (at most ``workers`` threads, :func:`pool_size`,
joined before it returns); the blocks do not depend on the number of threads, so
every ``workers`` value gives bitwise the same numbers.
"""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

_BLOCK = 16384  # (table, pose) pairs per block


def _joint_step(cols, spare, p, tmp, ca, sa, a, d, ct, st):
    """One Eq. 5 factor on the rotation columns ``cols`` and origin ``p`` (each (3, Pb, Nb)).

    With R = [r0 r1 r2]: u = c_a r1 + s_a r2, z' = c_a r2 - s_a r1,
    origin += a r0 + d z', x' = c_t r0 + s_t u, y' = c_t u - s_t r0.
    Writes into the ``spare`` buffers; returns (new columns, freed buffers).
    """
    r0, r1, r2 = cols
    u, z, x = spare
    np.multiply(r1, ca, out=u)
    np.multiply(r2, sa, out=tmp)
    u += tmp
    np.multiply(r2, ca, out=z)
    np.multiply(r1, sa, out=tmp)
    z -= tmp
    np.multiply(r0, a, out=tmp)
    p += tmp
    np.multiply(z, d, out=tmp)
    p += tmp
    np.multiply(r0, ct, out=x)
    np.multiply(u, st, out=tmp)
    x += tmp
    u *= ct
    np.multiply(r0, st, out=tmp)
    u -= tmp
    return [x, u, z], [r0, r1, r2]


def _block_chain(tab, cq, sq, base, flange, out):
    """Eq. 4 for a block: tables (Pb, n, 4) x joint cos/sin (n, Nb) -> out (Pb, Nb, 4, 4) or (Pb, Nb, 3).

    cos/sin of theta = offset + sign*q come from the angle-sum formula (offset
    per table, joint value per pose), so no trigonometry runs per (table, pose)
    pair; all products go into preallocated buffers.
    """
    Pb, Nb = out.shape[:2]
    ca, sa = np.cos(tab[..., 0]).T[:, None, :, None], np.sin(tab[..., 0]).T[:, None, :, None]
    co, so = np.cos(tab[..., 2]).T[:, :, None], np.sin(tab[..., 2]).T[:, :, None]
    a, d = tab[..., 1].T[:, None, :, None], tab[..., 3].T[:, None, :, None]
    buf = np.empty((8, 3, Pb, Nb))
    cols, spare, p, tmp = [buf[0], buf[1], buf[2]], [buf[3], buf[4], buf[5]], buf[6], buf[7]
    for k in range(3):
        cols[k][...] = base[:3, k, None, None]
    p[...] = base[:3, 3, None, None]
    ct, st, t1 = np.empty((3, Pb, Nb))
    for j in range(tab.shape[1]):
        np.multiply(co[j], cq[j], out=ct)
        np.multiply(so[j], sq[j], out=t1)
        ct -= t1
        np.multiply(so[j], cq[j], out=st)
        np.multiply(co[j], sq[j], out=t1)
        st += t1
        cols, spare = _joint_step(cols, spare, p, tmp, ca[j], sa[j], a[j], d[j], ct, st)
    _write_flange(cols, p, flange, out, tmp)


def _write_flange(cols, p, flange, out, tmp):
    """out = [R p] @ flange for component arrays (3, Pb, Nb).

    ``out`` is (Pb, Nb, 4, 4) for poses or (Pb, Nb, 3) for positions only.
    """
    positions = out.ndim == 3
    for j in (3,) if positions else range(4):
        acc = None
        for k in range(3):
            f = flange[k, j]
            if f != 0.0:
                term = cols[k] if f == 1.0 else np.multiply(cols[k], f, out=tmp)
                acc = term.copy() if acc is None else np.add(acc, term, out=acc)
        if j == 3:
            acc = p if acc is None else np.add(acc, p, out=acc)
        target = out if positions else out[..., :3, j]
        target[...] = 0.0 if acc is None else np.moveaxis(acc, 0, -1)
    if not positions:
        out[..., 3, :] = (0.0, 0.0, 0.0, 1.0)


def pool_size(n_jobs: int, workers: int | None) -> int:
    """Threads for ``n_jobs`` blocks: at most ``workers`` (``None``: ``os.cpu_count()``).

    One thread (``1``) means the blocks run in the calling thread, with no pool.

    >>> pool_size(5, None) == min(5, os.cpu_count() or 1), pool_size(5, 2), pool_size(1, 8)
    (True, 2, 1)
    """
    limit = (os.cpu_count() or 1) if workers is None else int(workers)
    return max(1, min(int(n_jobs), limit))


def chain_population(tables, q, joint_sign, base, flange, out, workers=None):
    """Fill ``out`` (P, N, 4, 4) or (P, N, 3) with Eq. 4 for tables (P, n, 4) x q (N, n) rad.

    Inputs must already be validated float64 arrays and ``workers`` an
    integer >= 1 or ``None`` (see :func:`pool_size`); returns ``out``.
    """
    P, N = tables.shape[0], q.shape[0]
    qT = np.ascontiguousarray(q.T)  # (n, N): contiguous per joint
    cq, sq = np.empty_like(qT), np.empty_like(qT)
    nb = min(N, _BLOCK) if N else 1
    pb = max(1, _BLOCK // nb)
    chunks = [slice(k, k + nb) for k in range(0, N, nb)]

    def trig(kq):
        np.cos(qT[:, kq], out=cq[:, kq])
        np.sin(qT[:, kq], out=sq[:, kq])
        sq[:, kq] *= joint_sign[:, None]

    def chain(job):
        ip, kq = job
        _block_chain(tables[ip], cq[:, kq], sq[:, kq], base, flange, out[ip, kq])

    jobs = [(slice(i, i + pb), kq) for i in range(0, P, pb) for kq in chunks]
    threads = pool_size(len(jobs), workers)
    if threads > 1:  # numpy releases the GIL inside the element-wise loops
        with ThreadPoolExecutor(threads, thread_name_prefix="robocal-fk") as pool:
            list(pool.map(trig, chunks))
            list(pool.map(chain, jobs))
    else:
        for kq in chunks:
            trig(kq)
        for job in jobs:
            chain(job)
    return out
