"""Forward kinematics: robocal vs roboticstoolbox's C ``ETS.eval`` and pytorch-kinematics.

The same KUKA KR6 R900 (modified DH, joint signs, base and flange frames) is
built in each package; the poses are first checked to agree with robocal's
to 1e-9 mm, then full 4x4 flange poses are timed on the same (N, 6) float64
joints, the implementations taking turns within each repetition (best of
``--repeat``).  Prints poses/s and the ratio to ``ETS.eval``, with the thread
settings (torch's as it is; roboticstoolbox runs one thread; robocal's
thread pool uses every CPU -- ``--one-core`` pins everything to one CPU for
per-core rates).
Goal: robocal >= 3x ``ETS.eval``.

Needs the peers: ``pip install -r requirements-bench.txt``.
Run: ``.venv/bin/python benchmarks/bench_peers_fk.py [--poses 200000] [--rounds 3] [--quick]``.
"""
import argparse
import os

import benchlib as bench
import numpy as np

import robocal


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--poses", type=int, default=200_000)
    ap.add_argument("--repeat", type=int, default=5, help="timings per round (best kept)")
    ap.add_argument("--rounds", type=int, default=3, help="independent rounds (range shown)")
    ap.add_argument("--quick", action="store_true", help="20k poses, 2 rounds")
    ap.add_argument("--one-core", action="store_true",
                    help="pin the process to one CPU and torch to one thread (per-core rates)")
    args = ap.parse_args()
    if args.one_core:
        import torch
        os.sched_setaffinity(0, sorted(os.sched_getaffinity(0))[:1])
        torch.set_num_threads(1)
    if args.quick:
        args.poses, args.rounds = 20_000, 2
    robot = robocal.kr6r900()
    q = robocal.sample_joints(robot, args.poses, rng=1)
    dev = bench.check_peer_fk(robot, q[:300])
    cores = len(os.sched_getaffinity(0))
    print(f"{robot.name}: {args.poses} poses, float64, {cores} usable core(s), "
          f"threads {bench.thread_settings()}, "
          f"load average {os.getloadavg()[0]:.2f}")
    for label, d in dev.items():
        print(f"  {label}: largest pose difference to robocal {d:.1e} mm (300 poses)")
    rounds = [bench.fk_rates(robot, q, repeat=args.repeat, check=False) for _ in range(args.rounds)]
    rates = {k: np.array([r[k] for r in rounds]) for k in rounds[0]}
    ratio = {k: np.array([bench.ratios(r)[k] for r in rounds]) for k in rounds[0]
             } if bench.FK_BASELINE in rates else {}
    print(f"{'implementation':28s} {'full poses/s (range)':>26s} {'x ETS.eval (range)':>22s}")
    for k, v in rates.items():
        x = f"{ratio[k].min():9.2f} - {ratio[k].max():5.2f}" if ratio else "-"
        print(f"{k:28s} {v.min():12.3e} - {v.max():9.3e} {x:>22s}")
    if ratio:
        worst = ratio[bench.FK_LABELS[0]].min()
        print(f"goal robocal >= 3x ETS.eval: {'met' if worst >= 3 else 'NOT met'} "
              f"(worst round {worst:.2f}x)")


if __name__ == "__main__":
    main()
