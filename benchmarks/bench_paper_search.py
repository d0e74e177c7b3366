"""The paper's network search budget: population 30 x 500 generations, timed against its 166 min.

The search of chapter 5 (:func:`robocal.search_networks`: :func:`robocal.ga.evolve`
with random-reset mutation, niching and restarts, every network trained to its
holdout plateau by the compiled population trainer) on the paper's setting: the
virtual KR 6 R900 of chapter 2, 366 poses split 315 / 51 (Sect. 2), the 315
training poses split again into the poses the networks learn from and the
validation poses that score them. The paper (Sect. 3): "Time needed for reaching
the 500th generation was 166 minutes". It gives no population size for the
network search; 30 ("30 in each new generation", Sect. 3) is said of its
parametric GA and assumed here.

    .venv/bin/python benchmarks/bench_paper_search.py --full           # 30 x 500, the paper's budget
    .venv/bin/python benchmarks/bench_paper_search.py                  # 30 x 20, a part of it
    .venv/bin/python benchmarks/bench_paper_search.py --max-minutes 20 # stop after ~20 min

Prints the wall and CPU time per generation and in all, the ratio to the paper's
166 minutes, and -- measured in the same run -- the per-network torch loop
(:func:`robocal.train_network`, one torch thread) on the networks of the first
generation: its time per generation beside the compiled trainer's, and how far
the two trainings of each network are apart (stop epoch, validation MSE). Then
the best network's validation and test MSE. On a shared machine the CPU time is
the steadier number (wall time includes waiting for other processes); the load
average is printed.
"""
import argparse
import os
import time

import numpy as np

import robocal
from robocal import paper


def problem(max_epochs, patience):
    """The search's data and space: the virtual KR 6 of chapter 2, 366 poses split 315 / 51
    (Sect. 2), the 315 split 4:1 into training and validation poses. Returns the
    datasets (fit, val, test), the search space and the initial network config."""
    robot = robocal.kr6r900()
    true = robot.with_errors(robocal.random_errors(robot, rng=2020))
    data = robocal.make_dataset(robot, true, sum(robocal.data.PAPER_SPLIT), rng=7)
    train, test = robocal.train_test_split(data, *robocal.data.PAPER_SPLIT, rng=7)
    perm = np.random.default_rng(7).permutation(len(train))
    n_val = len(train) // 5
    fit, val = train.subset(perm[n_val:]), train.subset(perm[:n_val])
    base = robocal.nn.mlp.PAPER_CONFIG.replace(patience=patience)
    space = robocal.SearchSpace(epochs=(min(100, max_epochs), max_epochs),
                                batch_sizes=(32, 64, 128), base=base)
    return fit, val, test, space, base.replace(epochs=max_epochs)


def torch_loop(fit, configs, seeds):
    """The first generation's networks again with the per-network torch trainer:
    (wall s, CPU s, the trained networks)."""
    x, y = fit.ideal_position, fit.measured_position
    t, c = time.perf_counter(), time.process_time()
    nets = [robocal.train_network(x, y, cfg, rng=s) for cfg, s in zip(configs, seeds)]
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    return wall, cpu, nets


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="the paper's 500 generations")
    ap.add_argument("--population", type=int, default=paper.GA_POPULATION)
    ap.add_argument("--generations", type=int, default=20)
    ap.add_argument("--max-epochs", type=int, default=1000, help="upper end of the epochs gene")
    ap.add_argument("--patience", type=int, default=25, help="epochs without a holdout improvement")
    ap.add_argument("--max-minutes", type=float, default=None, help="stop after this wall time")
    ap.add_argument("--threads", type=int, default=os.cpu_count(), help="networks trained side by side")
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--quiet", action="store_true", help="no line per generation")
    args = ap.parse_args()
    generations = paper.NETWORK_SEARCH_GENERATIONS if args.full else args.generations

    fit, val, test, space, initial = problem(args.max_epochs, args.patience)
    print(f"population {args.population} x {generations} generations (the paper: "
          f"{paper.GA_POPULATION} x {paper.NETWORK_SEARCH_GENERATIONS}), {len(fit)} training / "
          f"{len(val)} validation poses, epochs cap <= {args.max_epochs}, patience {args.patience}; "
          f"{args.threads} trainer threads, load average {os.getloadavg()[0]:.2f} on "
          f"{os.cpu_count()} cores", flush=True)
    # compile the trainer once (numba caches it on disk) before anything is timed
    robocal.nn.train_population(fit.ideal_position, fit.measured_position,
                                initial.replace(epochs=2), rng=[0, 1])

    last = [time.perf_counter(), time.process_time()]
    cpu = []

    def report(g, h):
        now, now_cpu = time.perf_counter(), time.process_time()
        cpu.append(now_cpu - last[1])
        if not args.quiet:
            print(f"generation {g:4d}: {now - last[0]:6.1f} s wall, {cpu[-1]:6.1f} s CPU, "
                  f"{h['new'][-1]:3d} new networks, best {h['best'][-1]:.4g} mm^2, "
                  f"{h['genotypes'][-1]} genotypes", flush=True)
        last[0], last[1] = now, now_cpu

    max_s = None if args.max_minutes is None else 60 * args.max_minutes
    res = robocal.search_networks(fit.ideal_position, fit.measured_position, val.ideal_position,
                                  val.measured_position, space, rng=args.seed,
                                  population=args.population, generations=generations,
                                  initial=[initial], num_threads=args.threads,
                                  max_seconds=max_s, callback=report)
    ran = res.generations
    minutes = res.seconds / 60
    wall = np.diff(np.concatenate([[0.0], res.history["seconds"]]))
    cpu = np.asarray(cpu)
    net = robocal.train_network(fit.ideal_position, fit.measured_position, res.best, rng=res.best_seed)
    test_mse = robocal.position_errors(net.predict(test.ideal_position), test.measured_position)["mse"]
    print(f"\nmeasured: the initial generation and {ran} more in {minutes:.2f} min wall, "
          f"{cpu.sum() / 60:.2f} min CPU ({len(res.evaluated)} distinct networks); initial generation "
          f"{wall[0]:.1f} s wall / {cpu[0]:.1f} s CPU"
          + (f", later ones {wall[1:].mean():.2f} s wall / {cpu[1:].mean():.2f} s CPU on average" if ran else ""))
    print(f"best validation MSE {res.best_fitness:.4g} mm^2, its test MSE {test_mse:.4g} mm^2 "
          f"(per axis {test_mse / 3:.4g}; the paper's best network: {paper.NETWORK_SEARCH_BEST_MSE})")
    first = list(res.records)[:res.history["new"][0]]      # the first generation, in training order
    t_wall, t_cpu, nets = torch_loop(fit, first, [res.records[c]["seed"] for c in first])
    xv, yv = val.ideal_position, val.measured_position
    rel = max(abs(np.mean(np.sum((n.predict(xv) - yv) ** 2, -1)) - res.records[c]["fitness"])
              / res.records[c]["fitness"] for n, c in zip(nets, first))
    stops = all(n.history.epochs == res.records[c]["epochs"] for n, c in zip(nets, first))
    print(f"the same {len(first)} networks of the first generation with the per-network torch loop: "
          f"{t_wall:.1f} s wall / {t_cpu:.1f} s CPU, against {wall[0]:.2f} s wall / {cpu[0]:.2f} s CPU "
          f"compiled: {t_wall / wall[0]:.1f}x wall, {t_cpu / cpu[0]:.1f}x CPU; same stop epochs: "
          f"{stops}, validation MSE within {rel:.1e} (relative)")
    per_gen = 60 * paper.NETWORK_SEARCH_MINUTES / paper.NETWORK_SEARCH_GENERATIONS
    print(f"wall time per generation {res.seconds / (ran + 1):.2f} s against the paper's {per_gen:.1f} s "
          f"({per_gen * (ran + 1) / res.seconds:.1f}x faster)"
          + (f"; the paper's {paper.NETWORK_SEARCH_GENERATIONS} generations in {minutes:.1f} min against "
             f"its {paper.NETWORK_SEARCH_MINUTES} min" if ran >= paper.NETWORK_SEARCH_GENERATIONS else
             f" (for {ran} of the paper's {paper.NETWORK_SEARCH_GENERATIONS} generations)"))
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
