"""Time to the paper's Table 1 accuracy: GA vs scipy's differential evolution (and LM).

For 10, 100 and 1000 training poses (tracker noise 0.018 mm) the GA
(population 30) and ``scipy.optimize.differential_evolution`` run on the
same objective; each generation the best individual is scored on 1000
noise-free test poses (the data of :func:`peers.race_problem`).
"Table 1 accuracy" is the paper's after-calibration MSE read as mm^2 per axis
(5.06e-4, 2.04e-4, 1.34e-4), i.e. a test ``mse_axis`` at or below it.  Prints
seconds and the speed-up against the paper's minutes (366, 134, 490).
Goal: <= 10 s each.  The race against CMA-ES and DEAP is ``bench_peers_ga.py``.
Run: ``python benchmarks/bench_ga.py [max_seconds]``.
"""
import sys

from peers import PAPER_TABLE1, race_from, race_problem, race_target

from robocal import calibrate

PAPER_MINUTES = {10: 366, 100: 134, 1000: 490}


def main(max_seconds=30.0):
    print(f"{'poses':>5s} {'paper min':>9s} {'method':>6s} {'seconds':>8s} "
          f"{'x paper':>9s} {'final test mse_axis':>20s}")
    for n, paper_min in PAPER_MINUTES.items():
        p = race_problem(n)
        assert race_target(n) == 3 * PAPER_TABLE1[n]
        for method in ("ga", "de", "lm"):
            opts = {} if method == "lm" else dict(max_seconds=max_seconds, rng=0)
            res = calibrate(p.robot, p.q, p.measured, method=method, q_val=p.q_val,
                            measured_val=p.measured_val, **opts)
            t = race_from(method, res.history, race_target(n)).time_to_target
            shown = f"{t:8.2f}" if t is not None else "   never"
            ratio = f"{paper_min * 60 / t:9.0f}" if t else "        -"
            print(f"{n:5d} {paper_min:9d} {method:>6s} {shown} {ratio} "
                  f"{res.history['val_mse'][-1] / 3:20.3e}", flush=True)


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 30.0)
