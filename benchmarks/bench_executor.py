"""The network search on 1 and 2 Dask workers: wall time, ratio, same result; the paper's 30 x 500 extrapolated.

The setting of ``bench_paper_search.py`` (chapter 5's search on the virtual
KR 6 R900: 366 poses split 315 / 51, the training poses split again into the
networks' training and the validation poses that score them). The same short
search -- the paper's population of 30 by default, ``--generations`` after the
initial one (default 0: the initial generation only, 30 networks, a few minutes
here) -- runs on a ``dask.distributed.LocalCluster`` of 1 and of 2 worker
processes (one thread each) and, with ``--in-process``, also in this process
(``executor=None``); every run must give the same result to the bit (checked
and printed). The cluster's start and the workers' first import of torch are not timed.

    .venv/bin/python benchmarks/bench_executor.py                    # short measurement (~3 min)
    .venv/bin/python benchmarks/bench_executor.py --generations 2 --in-process
    .venv/bin/python benchmarks/bench_executor.py --full --workers 2  # the paper's 30 x 500: hours
    .venv/bin/python benchmarks/bench_executor.py --scheduler tcp://host:8786 --full

Prints the wall time of each run (and the CPU seconds its workers used), the ratio of 1 to 2 workers, the measured
seconds per generation and an EXTRAPOLATION (labelled as such, not a
measurement) to the paper's 500 generations of 30 networks. ``--full`` runs
that budget for real (on ``--workers`` local workers, or on a running cluster
given by ``--scheduler``). A generation's cost changes as the population
moves (the epochs gene, the cache of networks seen before), so the
extrapolation is a rough guide. On a shared machine the timings are noisy: the
load average is printed before and after.
"""
import argparse
import os
import time

from bench_paper_search import problem  # the same search setting (benchmarks/ is on the path)

import robocal
from robocal import paper


def _warm():
    import robocal  # noqa: F401  (the workers' first import of torch, untimed)
    return os.getpid()


def search(args, data, executor, generations):
    fit, val, _, space, initial = data
    x, y, xv, yv = (fit.ideal_position, fit.measured_position, val.ideal_position,
                    val.measured_position)
    t0 = time.perf_counter()
    res = robocal.search_networks(x, y, xv, yv, space, rng=args.seed, population=args.population,
                                  generations=generations, initial=[initial], executor=executor,
                                  max_group=args.max_group, num_threads=1)
    return res, time.perf_counter() - t0


def on_cluster(args, data, n_workers, generations):
    from dask.distributed import Client, LocalCluster

    t0 = time.perf_counter()
    if args.scheduler:
        cluster, client = None, Client(args.scheduler)
    else:
        cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, dashboard_address=None)
        client = Client(cluster)
    client.run(_warm)
    start = time.perf_counter() - t0
    try:
        cpu0 = client.run(time.process_time)
        res, seconds = search(args, data, client, generations)
        cpu1 = client.run(time.process_time)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    cpu = sum(cpu1[w] - cpu0[w] for w in cpu1 if w in cpu0)   # the workers' CPU seconds
    return res, seconds, start, cpu


def same(a, b) -> bool:
    return a.evaluated == b.evaluated and a.best == b.best


def extrapolate(label, res, seconds, cpu=None, n_workers=None):
    n = paper.NETWORK_SEARCH_GENERATIONS
    scale = paper.GA_POPULATION / len(res.population) * (n + 1) / (res.generations + 1) / 60
    est = seconds * scale
    line = (f"EXTRAPOLATION (not measured), {label}: {seconds / (res.generations + 1):.1f} s wall per "
            f"generation x {n + 1} generations (the initial one and {n}) of {paper.GA_POPULATION} "
            f"networks ~ {est:.0f} min ({est / 60:.1f} h)")
    if cpu is not None:
        free = cpu * scale / n_workers
        line += (f"; from the workers' CPU time, on {n_workers} free core{'s' * (n_workers > 1)}: "
                 f"~ {free:.0f} min ({free / 60:.1f} h)")
    print(line + f"; the paper: {paper.NETWORK_SEARCH_MINUTES} min")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--population", type=int, default=paper.GA_POPULATION)
    ap.add_argument("--generations", type=int, default=0, help="generations after the initial one")
    ap.add_argument("--max-epochs", type=int, default=1000, help="upper end of the epochs gene")
    ap.add_argument("--patience", type=int, default=25)
    ap.add_argument("--max-group", type=int, default=4,
                    help="networks per task (more tasks to spread over the workers)")
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--full", action="store_true",
                    help=f"run the paper's {paper.GA_POPULATION} x {paper.NETWORK_SEARCH_GENERATIONS} "
                         "search on --workers workers (hours)")
    ap.add_argument("--workers", type=int, default=2, help="local workers of --full")
    ap.add_argument("--scheduler", default=None,
                    help="with --full: address of a running Dask scheduler (tcp://host:8786)")
    ap.add_argument("--in-process", action="store_true",
                    help="also run without an executor (the overhead of Dask against one process)")
    args = ap.parse_args()
    if args.scheduler and not args.full:
        ap.error("--scheduler: only with --full (the short measurement compares 1 and 2 local workers)")
    data = problem(args.max_epochs, args.patience)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores (shared: timings are noisy); "
          f"{len(data[0])} training / {len(data[1])} validation poses, epochs cap <= {args.max_epochs}, "
          f"patience {args.patience}, at most {args.max_group} networks per task, one trainer thread "
          f"per worker", flush=True)

    if args.full:
        gens = paper.NETWORK_SEARCH_GENERATIONS
        print(f"FULL RUN: population {args.population} x {gens} generations on "
              f"{args.scheduler or f'{args.workers} local workers'}", flush=True)
        res, seconds, start, _ = on_cluster(args, data, args.workers, gens)
        print(f"measured: {seconds / 60:.1f} min ({res.generations} generations, "
              f"{len(res.evaluated)} distinct networks, best validation MSE {res.best_fitness:.4g} "
              f"mm^2); the paper: {paper.NETWORK_SEARCH_MINUTES} min; cluster start {start:.1f} s")
        return

    print(f"short measurement: population {args.population}, the initial generation and "
          f"{args.generations} more (the paper: {paper.NETWORK_SEARCH_GENERATIONS})", flush=True)
    runs = {}
    if args.in_process:
        res, seconds = search(args, data, None, args.generations)
        runs["in-process"] = (res, seconds, None, None)
        print(f"in this process (executor=None): {seconds:.1f} s", flush=True)
    for n in (1, 2):
        res, seconds, start, cpu = on_cluster(args, data, n, args.generations)
        runs[f"{n} worker" + "s" * (n > 1)] = (res, seconds, cpu, n)
        print(f"LocalCluster, {n} worker{'s' * (n > 1)}: {seconds:.1f} s wall, {cpu:.1f} s CPU in "
              f"the workers (+ {start:.1f} s to start the cluster and import torch, not counted)",
              flush=True)
    t1, t2 = runs["1 worker"][1], runs["2 workers"][1]
    ref = next(iter(runs.values()))[0]
    print(f"same result in every run (every configuration's fitness to the bit): "
          f"{all(same(ref, r[0]) for r in runs.values())}; {len(ref.evaluated)} networks, best "
          f"validation MSE {ref.best_fitness:.4g} mm^2")
    print(f"wall time 1 worker / 2 workers: {t1 / t2:.2f} (ideal 2 on 2 free cores)")
    for label, run in runs.items():
        extrapolate(label, *run)
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
