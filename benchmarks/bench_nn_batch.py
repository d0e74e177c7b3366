"""Training 30 small networks: one after another vs. as one batched model.

The paper's network (tanh, Adam, MAE, batch 32) on the paper's 315 training
poses (ideal -> measured flange positions of the KR6 R900), 30 members with
different seeds, for the paper's two hidden layers of 50 and for a smaller
(16, 16). Prints both wall times, their ratio (goal >= 10) and the largest
weight difference between the two (same seeds -> same networks), all measured
in this one run by :func:`benchlib.training_speedup`, with one torch
thread. The two are timed in alternation and the best of ``--repeats`` runs of
each is kept, which makes the ratio robust against other load on a shared
machine (the load average is printed too):

    .venv/bin/python benchmarks/bench_nn_batch.py [--members 30] [--epochs 20] [--dtype float32]

The batched model removes the per-step overhead (Python, autograd, optimizer
calls) but not the arithmetic, so the ratio is largest for small networks and
float32, and bounded by overhead / arithmetic per step for large ones.
"""
import argparse
import os

from benchlib import training_speedup


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--members", type=int, default=30)
    ap.add_argument("--epochs", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--dtype", default="float64", choices=["float64", "float32"])
    args = ap.parse_args()
    print(f"{args.members} networks, {args.dtype}, 315 samples, {args.epochs} epochs, "
          f"torch threads 1, load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    rows = training_speedup(members=args.members, epochs=args.epochs, repeats=args.repeats,
                            dtype=args.dtype)
    for hidden, r in rows.items():
        print(f"hidden {hidden}: sequential {r['sequential']:6.2f} s, "
              f"batched {r['batched']:6.2f} s, "
              f"speed-up x{r['ratio']:5.1f} (goal >= 10), "
              f"max weight difference {r['max_weight_diff']:.1e}")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
