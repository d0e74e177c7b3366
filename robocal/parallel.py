"""Seeded tasks on an executor: one process, a process pool or a Dask cluster, same numbers.

:func:`run_tasks` runs ``fn(*args)`` for every task and returns the results in
task order. It relies only on ``executor.submit(fn, *args)`` and
``future.result()``, so any :class:`concurrent.futures.Executor` works, and so
does a :class:`dask.distributed.Client` (a local cluster or a remote
scheduler). ``executor=None`` runs the tasks here, one after the other.

Every task carries its own seed, drawn up front by :func:`task_seeds` from the
caller's ``rng``, and results are collected in task order, so the numbers are
bitwise those of one process on any executor (same library versions; every task
runs with ``num_threads`` torch threads, 1 by default). A process pool pickles
functions by reference (module level only); a Dask client also sends notebook
functions.

Starting a cluster on this machine and pointing the same call at a remote one::

    from dask.distributed import Client, LocalCluster
    client = Client(LocalCluster(n_workers=2, threads_per_worker=1))   # here
    # client = Client("tcp://host:8786")                  # a running cluster's scheduler
    results = robocal.parallel.sweep(fn, seeds, executor=client)
    client.close()

(the workers of a remote cluster need the same ``robocal``, ``torch`` and
``numpy`` versions installed; results are bitwise equal only between equal
versions on the same CPU architecture.)
"""
from __future__ import annotations

import threading
from contextlib import contextmanager
from types import SimpleNamespace

import numpy as np

from ._validate import check_int, check_rng

__all__ = ["TaskError", "run_tasks", "sweep", "task_seeds"]


class TaskError(RuntimeError):
    """A task of :func:`run_tasks` raised: the message names the task, ``__cause__`` is its error.

    Attributes: ``index`` (position among the tasks), ``name`` and ``results`` (those
    collected before the failure, ``results[:index]``).
    """

    def __init__(self, message, index, name, results):
        super().__init__(message)
        self.index, self.name, self.results = index, name, results


def task_seeds(rng, shape) -> np.ndarray:
    """One independent seed per task, ``default_rng(rng).integers(2**63, size=shape)``.

    The seeds depend only on ``rng`` and ``shape`` (int or tuple), never on the worker.

    >>> task_seeds(3, 2).tolist() == task_seeds(3, 2).tolist()
    True
    """
    shape = tuple(check_int(n, "shape", minimum=0) for n in np.atleast_1d(shape).tolist()) \
        if not isinstance(shape, (int, np.integer)) else check_int(shape, "shape", minimum=0)
    return check_rng(rng).integers(2**63, size=shape)


# torch's thread count is process-wide: in a thread pool the first task to start
# sets it and the last to end restores it
_threads_lock = threading.Lock()
_threads_state = {"active": 0, "old": None}


@contextmanager
def _torch_threads(n):
    if n is None:
        yield
        return
    import torch

    with _threads_lock:
        if _threads_state["active"] == 0:
            _threads_state["old"] = torch.get_num_threads()
        _threads_state["active"] += 1
        torch.set_num_threads(int(n))
    try:
        yield
    finally:
        with _threads_lock:
            _threads_state["active"] -= 1
            if _threads_state["active"] == 0:
                torch.set_num_threads(_threads_state["old"])


def _call(fn, args, num_threads):
    """Run one task with ``num_threads`` torch threads (module level: picklable)."""
    with _torch_threads(num_threads):
        return fn(*args)


class _Here:
    """``executor=None``: each task runs when its result is asked for, in task order."""

    def submit(self, fn, *args):
        return SimpleNamespace(result=lambda: fn(*args), cancel=lambda: None)


def _check_executor(executor):
    if not callable(getattr(executor, "submit", None)):
        hint = (" (a map function? pass it as map=, or pass the executor itself)"
                if callable(executor) else "")
        raise TypeError(f"executor: expected None or an object with a submit(fn, *args) method "
                        f"(a concurrent.futures.Executor or a dask.distributed.Client), got "
                        f"{type(executor).__name__}{hint}")


def run_tasks(fn, tasks, executor=None, *, names=None, num_threads: int | None = 1,
              callback=None) -> list:
    """Run ``fn(*args)`` for every ``args`` in ``tasks``; results in task order.

    Parameters
    ----------
    fn : callable
        Module-level for a process pool; a Dask client also takes notebook functions.
    tasks : sequence of tuple
        Positional arguments of each call (seeds from :func:`task_seeds` included).
    executor : concurrent.futures.Executor, dask.distributed.Client or None
        Only ``submit(fn, *args)`` and ``future.result()`` are used (never shut
        down); ``None``: here, one after the other.
    names : sequence of str, optional
        A name per task for error messages (default ``"task <i>"``).
    num_threads : int or None
        Torch threads while a task runs (restored after); ``None`` leaves them.
    callback : callable, optional
        ``callback(index, result)`` for every result as it is collected.

    Raises
    ------
    TypeError
        ``executor`` has no ``submit`` method.
    ValueError
        A task is not a tuple or list, or ``names`` does not match ``tasks``.
    TaskError
        A task raised (tasks not started yet are cancelled).

    Examples
    --------
    >>> from concurrent.futures import ThreadPoolExecutor
    >>> with ThreadPoolExecutor(2) as pool:
    ...     run_tasks(pow, [(2, 3), (3, 2)], pool)
    [8, 9]
    >>> run_tasks(pow, [(2, 3), (3, 2)])
    [8, 9]
    """
    if not callable(fn):
        raise TypeError(f"fn: expected a function to run, got {type(fn).__name__}")
    num_threads = check_int(num_threads, "num_threads", minimum=1, allow_none=True)
    if executor is None:
        executor = _Here()
    _check_executor(executor)
    tasks = list(tasks)
    for i, t in enumerate(tasks):
        if not isinstance(t, (tuple, list)):
            raise ValueError(f"tasks: task {i} is a {type(t).__name__}, expected a tuple of "
                             "positional arguments (wrap a single argument as (value,))")
    n = len(tasks)
    names = [f"task {i}" for i in range(n)] if names is None else [str(s) for s in names]
    if len(names) != n:
        raise ValueError(f"names: expected {n} names (one per task), got {len(names)}")
    futures, results = [], []
    for i, args in enumerate(tasks):
        try:
            futures.append(executor.submit(_call, fn, tuple(args), num_threads))
        except Exception as exc:        # a closed pool, a client that lost its scheduler
            _cancel(futures)
            raise TaskError(f"executor: submitting {names[i]} (of {n}) raised "
                            f"{type(exc).__name__}: {exc}; nothing was computed by it",
                            i, names[i], []) from exc
    for i, fut in enumerate(futures):
        try:
            results.append(fut.result())
        except Exception as exc:
            _cancel(futures[i + 1:])
            message = f"{names[i]} (task {i + 1} of {n}) failed: {type(exc).__name__}: {exc}"
            if "pickle" in f"{type(exc).__name__} {exc}".lower():
                message += (" -- a process pool pickles the task function by name: define it at "
                            "module level (no lambda, closure or notebook function), or use a "
                            "Dask client")
            raise TaskError(message, i, names[i], results) from exc
        if callback is not None:
            callback(i, results[-1])
    return results


def _cancel(futures) -> None:
    for f in futures:
        try:
            f.cancel()
        except Exception:   # a future that cannot be cancelled just finishes
            pass


def sweep(fn, params, *, args=(), kwargs=None, rng=None, executor=None, names=None,
          num_threads: int | None = 1, callback=None) -> list:
    """``fn(p, *args, **kwargs)`` for every ``p`` in ``params``, in order: a seed or parameter sweep.

    With ``rng`` given each call also gets its own seed from :func:`task_seeds`:
    ``fn(p, *args, rng=seed_p, **kwargs)``. ``executor``, ``names`` (default
    ``"params[<i>] = <p>"``), ``num_threads`` and ``callback`` as in :func:`run_tasks`.

    Examples
    --------
    >>> import numpy as np
    >>> sweep(round, [1.26, 2.71], args=(1,))
    [1.3, 2.7]
    >>> def draw(n, rng=None):
    ...     return np.random.default_rng(rng).random(n)
    >>> a, b = sweep(draw, [2, 3], rng=5)
    >>> a.shape, b.shape, bool(np.all(sweep(draw, [2, 3], rng=5)[1] == b))
    ((2,), (3,), True)
    """
    params = list(params)
    kwargs = dict(kwargs or {})
    if "rng" in kwargs and rng is not None:
        raise ValueError("rng: given both as sweep(rng=...) and in kwargs; give one")
    if names is None:
        names = [f"params[{i}] = {_short(p)}" for i, p in enumerate(params)]
    seeds = [None] * len(params) if rng is None else [int(s) for s in task_seeds(rng, len(params))]
    tasks = [(fn, p, tuple(args), kwargs, s) for p, s in zip(params, seeds)]
    return run_tasks(_sweep_call, tasks, executor, names=names, num_threads=num_threads,
                     callback=callback)


def _sweep_call(fn, p, args, kwargs, seed):
    return fn(p, *args, **kwargs) if seed is None else fn(p, *args, rng=seed, **kwargs)


def _short(value, width: int = 40) -> str:
    text = repr(value)
    return text if len(text) <= width else text[: width - 3] + "..."
