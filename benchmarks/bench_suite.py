"""Whole-book build time and whole test-suite time on 2 cores, against the goals.

Runs ``python3 dev.py book --out <tmp>`` (full-fidelity book into a
temporary folder, the real ``_build`` untouched) and ``python3 dev.py test``
as subprocesses pinned to ``--cores`` CPUs (Linux; default 2), and prints
minutes and the ratio to the goals: book <= 15 min, tests <= 10 min
(ratio < 1 means the goal is met).  The full run takes about 25 minutes.

Run: ``python3 benchmarks/bench_suite.py [--only book|test] [--cores 2] [-- pytest args]``.
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
GOALS_MIN = {"book": 15.0, "test": 10.0}


def _pin(cores):
    """preexec_fn restricting the child to the first ``cores`` CPUs (None where unsupported)."""
    if not hasattr(os, "sched_setaffinity"):
        return None
    cpus = sorted(os.sched_getaffinity(0))[:cores]
    return lambda: os.sched_setaffinity(0, cpus)


def timed(cmd, cores):
    """(minutes, return code) of ``cmd`` run from the repository root."""
    t = time.perf_counter()
    rc = subprocess.call([str(c) for c in cmd], cwd=ROOT, preexec_fn=_pin(cores))
    return (time.perf_counter() - t) / 60, rc


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", choices=["book", "test"], default=None)
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("pytest_args", nargs=argparse.REMAINDER,
                    help="after --: extra arguments for dev.py test")
    args = ap.parse_args()
    extra = args.pytest_args[1:] if args.pytest_args[:1] == ["--"] else args.pytest_args
    results = {}
    with tempfile.TemporaryDirectory(prefix="robocal-book-") as tmp:
        jobs = {"book": [sys.executable, "dev.py", "book", "--out", tmp],
                "test": [sys.executable, "dev.py", "test", *(["--", *extra] if extra else [])]}
        for name, cmd in jobs.items():
            if args.only in (None, name):
                results[name] = timed(cmd, args.cores)
    print(f"\non {args.cores} cores (machine has {os.cpu_count()}), "
          f"load average {os.getloadavg()[0]:.2f}")
    for name, (minutes, rc) in results.items():
        goal = GOALS_MIN[name]
        state = "met" if minutes <= goal and rc == 0 else "NOT met"
        print(f"{name:5s} {minutes:6.1f} min  goal <= {goal:.0f} min  ratio {minutes / goal:4.2f}"
              f"  exit {rc}  {state}")
    return max((rc for _, rc in results.values()), default=0)


if __name__ == "__main__":
    sys.exit(main())
