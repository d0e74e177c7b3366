"""Time to the paper's Table 1 accuracy: robocal's GA vs scipy DE, CMA-ES and DEAP's ``eaSimple``.

Same data for all (KR6 R900, true robot ``random_errors(rng=1)``, 10/100/1000
training poses with 0.018 mm tracker noise, 1000 noise-free validation
poses), same objective (training distance MSE) and same genes (identifiable
coordinates in the same bounds).  Each generation the best individual is
scored on the validation poses; the time to target is the first wall time at
which that validation MSE is <= 3x the paper's per-axis Table 1 MSE (5.06e-4,
2.04e-4, 1.34e-4 mm^2).  ``--rounds`` runs with seeds 0, 1, ... give ranges;
the ratios are other method's time / GA's time in the same round.
Goal: GA faster than DE and DEAP, and within 2x of CMA-ES.

Needs the peers for cma/deap: ``pip install -r requirements-bench.txt``.
Run: ``.venv/bin/python benchmarks/bench_peers_ga.py [--max-seconds 20] [--rounds 3] [--quick]``.
"""
import argparse
import os

import benchlib as bench
import numpy as np


def _fmt(values):
    vals = [v for v in values if v is not None]
    never = len(values) - len(vals)
    if not vals:
        return "never"
    text = f"{min(vals):.2f}-{max(vals):.2f}" if len(vals) > 1 else f"{vals[0]:.2f}"
    return text + (f" ({never} never)" if never else "")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--max-seconds", type=float, default=20.0)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--poses", type=int, nargs="*", default=[10, 100, 1000])
    ap.add_argument("--quick", action="store_true", help="1 round, 5 s budget")
    args = ap.parse_args()
    if args.quick:
        args.rounds, args.max_seconds = 1, 5.0
    print(f"budget {args.max_seconds:.0f} s per method, {args.rounds} rounds, "
          f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(f"{'poses':>5s} {'method':>6s} {'seconds to target':>22s} {'x GA (this/GA)':>18s} "
          f"{'final val mse_axis':>20s}")
    for n in args.poses:
        races = [bench.optimiser_race(n, max_seconds=args.max_seconds, rng=k)
                 for k in range(args.rounds)]
        ga = [r["ga"].time_to_target for r in races]
        for m in races[0]:
            t = [r[m].time_to_target for r in races]
            x = [a / g if a is not None and g else None for a, g in zip(t, ga)]
            final = np.array([r[m].val_mse[-1] / 3 for r in races])
            print(f"{n:5d} {m:>6s} {_fmt(t):>22s} {_fmt(x):>18s} "
                  f"{final.min():9.2e}-{final.max():8.2e}", flush=True)
        _goals(n, races, ga)


def _goals(n, races, ga):
    ok = []
    faster = lambda o, g: o is None or g < o          # noqa: E731  (other never got there)
    for m, rule in (("de", faster), ("deap", faster),
                    ("cma", lambda o, g: o is None or g <= 2 * o)):
        if m in races[0]:
            met = all(g is not None and rule(r[m].time_to_target, g) for r, g in zip(races, ga))
            ok.append(f"{'faster than' if m != 'cma' else 'within 2x of'} {m}: "
                      f"{'met' if met else 'NOT met'}")
    print(f"      goals at {n} poses: " + "; ".join(ok))


if __name__ == "__main__":
    main()
