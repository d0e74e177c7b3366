"""Training 30 small networks: the per-network torch loop against the compiled population trainer.

The paper's network (tanh, Adam, MAE, batch 32) on the paper's 315 training
poses (ideal -> measured flange positions of the KR6 R900), 30 members with
different seeds, for the paper's two hidden layers of 50 and for a smaller
(16, 16). Prints both wall times, their ratio and the largest weight
difference between the two (same seeds -> same networks), all measured in this
one run by :func:`benchlib.training_speedup`: torch on one thread, one network
after another (:func:`robocal.train_network`), against
:func:`robocal.nn.train_population` on every CPU. The two are timed in
alternation and the best of ``--repeats`` runs of each is kept, which makes the
ratio robust against other load on a shared machine (the load average is
printed too):

    .venv/bin/python benchmarks/bench_nn_population.py [--members 30] [--epochs 20]
"""
import argparse
import os

from benchlib import training_speedup


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--members", type=int, default=30)
    ap.add_argument("--epochs", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    print(f"{args.members} networks, float64, 315 samples, {args.epochs} epochs, torch threads 1, "
          f"compiled threads {os.cpu_count()}, load average {os.getloadavg()[0]:.2f}")
    rows = training_speedup(members=args.members, epochs=args.epochs, repeats=args.repeats)
    for hidden, r in rows.items():
        print(f"hidden {hidden}: torch loop {r['sequential']:6.2f} s, "
              f"compiled {r['batched']:6.2f} s, speed-up x{r['ratio']:5.1f}, "
              f"max weight difference {r['max_weight_diff']:.1e}")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
