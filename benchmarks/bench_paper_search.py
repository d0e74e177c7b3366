"""The paper's network search budget: population 30 x 500 generations, timed against its 166 min.

The search of chapter 5 (:func:`robocal.search_networks`, every network trained
to its holdout plateau, the GA that keeps its categorical genes exploring) on
the paper's setting: the virtual KR 6 R900 of chapter 2, 366 poses split 315 /
51 (Sect. 2), the 315 training poses split again into the poses the networks
learn from and the validation poses that score them. The paper (Sect. 3): "Time
needed for reaching the 500th generation was 166 minutes". It gives no population
size for the network search; 30 ("30 in each new generation", Sect. 3) is said
of its parametric GA and assumed here.

    .venv/bin/python benchmarks/bench_paper_search.py                      # the paper's budget (hours)
    .venv/bin/python benchmarks/bench_paper_search.py --generations 10     # a part of it
    .venv/bin/python benchmarks/bench_paper_search.py --max-minutes 20     # stop after ~20 min

Prints the measured wall and CPU time per generation and in all, the ratio to
the paper's 166 minutes for the generations that ran, and -- when fewer than
the paper's 500 ran -- a linear extrapolation to 500, labelled as such (the
cost of a generation changes as the population moves, so the extrapolation is
a rough guide, not a measurement). On a shared machine the CPU time is the
steadier number (wall time includes waiting for other processes). One torch
thread; the load average is printed.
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


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--population", type=int, default=paper.GA_POPULATION)
    ap.add_argument("--generations", type=int, default=paper.NETWORK_SEARCH_GENERATIONS)
    ap.add_argument("--max-epochs", type=int, default=1000, help="upper end of the epochs gene")
    ap.add_argument("--patience", type=int, default=25, help="epochs without a holdout improvement")
    ap.add_argument("--max-minutes", type=float, default=None, help="stop after this wall time")
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--quiet", action="store_true", help="no line per generation")
    args = ap.parse_args()

    fit, val, test, space, initial = problem(args.max_epochs, args.patience)
    print(f"population {args.population} x {args.generations} generations (the paper: "
          f"{paper.GA_POPULATION} x {paper.NETWORK_SEARCH_GENERATIONS}), {len(fit)} training / "
          f"{len(val)} validation poses, epochs cap <= {args.max_epochs}, patience {args.patience}; "
          f"torch threads 1, load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores", flush=True)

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
                                  population=args.population, generations=args.generations,
                                  initial=[initial],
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
          + (f", later ones {wall[1:].mean():.1f} s wall / {cpu[1:].mean():.1f} s CPU on average" if ran else ""))
    print(f"best validation MSE {res.best_fitness:.4g} mm^2, its test MSE {test_mse:.4g} mm^2 "
          f"(per axis {test_mse / 3:.4g}; the paper's best network: {paper.NETWORK_SEARCH_BEST_MSE})")
    print(f"measured wall time / paper's {paper.NETWORK_SEARCH_MINUTES} min: "
          f"{minutes / paper.NETWORK_SEARCH_MINUTES:.3g}"
          + ("" if ran >= paper.NETWORK_SEARCH_GENERATIONS else
             f"  (for {ran} of the paper's {paper.NETWORK_SEARCH_GENERATIONS} generations)"))
    if ran and (ran < paper.NETWORK_SEARCH_GENERATIONS or args.population != paper.GA_POPULATION):
        scale = paper.GA_POPULATION / args.population
        for name, t in (("wall", wall), ("CPU", cpu)):
            est = (t[0] + t[1:].mean() * paper.NETWORK_SEARCH_GENERATIONS) * scale / 60
            print(f"EXTRAPOLATION (not measured), {name} time: {paper.NETWORK_SEARCH_GENERATIONS} "
                  f"generations of {paper.GA_POPULATION} at the mean measured rate would take "
                  f"~{est:.0f} min, ratio ~{est / paper.NETWORK_SEARCH_MINUTES:.2g} to the paper's "
                  f"{paper.NETWORK_SEARCH_MINUTES} min")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
