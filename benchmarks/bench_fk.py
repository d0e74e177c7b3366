"""Forward-kinematics throughput: batched and population forms vs a per-pose loop.

Prints full poses per second (and flange positions per second) measured in
one run, and the ratios against a plain Python loop over poses that
multiplies the Eq. 5 link matrices one pose at a time.  Goal: >= 4 M full
poses/s for the batched form.  Against the peer packages (roboticstoolbox, pytorch-kinematics) see
``bench_peers_fk.py``.  Run: ``python benchmarks/bench_fk.py``.
"""
import numpy as np
from benchlib import best_rate

from robocal import kr6r900, random_errors, sample_joints
from robocal.kinematics import fk_tables, fk_tables_positions, joint_angles, mdh_transform


def loop_fk(robot, q):
    """Reference: one pose at a time, one 4x4 product per link."""
    out = np.empty((len(q), 4, 4))
    for k, qk in enumerate(q):
        T = robot.base.copy()
        for (alpha, a, _, d), theta in zip(robot.mdh, joint_angles(robot, qk)):
            T = T @ mdh_transform(alpha, a, theta, d)
        out[k] = T @ robot.flange
    return out


def main():
    robot = kr6r900()
    q_loop = sample_joints(robot, 2000, rng=0)
    q = sample_joints(robot, 200_000, rng=1)
    tables = robot.mdh + np.stack([random_errors(robot, rng=s) for s in range(30)])
    q_pop = sample_joints(robot, 1000, rng=2)
    ref = loop_fk(robot, q_loop[:50])
    assert np.allclose(ref, robot.fk(q_loop[:50]), atol=1e-9)

    rates = {
        "per-pose python loop": best_rate(lambda: loop_fk(robot, q_loop), len(q_loop), repeat=2),
        "robot.fk, 200k poses (full 4x4)": best_rate(lambda: robot.fk(q), len(q)),
        "fk_tables, 30 tables x 1000 poses (full)":
            best_rate(lambda: fk_tables(robot, tables, q_pop), 30 * len(q_pop)),
        "fk_tables_positions, 30 x 1000 (positions)":
            best_rate(lambda: fk_tables_positions(robot, tables, q_pop), 30 * len(q_pop)),
        "fk_tables_positions, 30 x 10 (GA on 10 poses)":
            best_rate(lambda: fk_tables_positions(robot, tables, q_pop[:10]), 300, repeat=50),
    }
    base = rates["per-pose python loop"]
    print(f"{'form':48s} {'poses/s':>12s} {'x loop':>8s}")
    for name, r in rates.items():
        print(f"{name:48s} {r:12.3e} {r / base:8.0f}")
    for name in ("robot.fk, 200k poses (full 4x4)", "fk_tables, 30 tables x 1000 poses (full)"):
        ok = "met" if rates[name] >= 4e6 else "NOT met"
        print(f"goal >= 4e6 full poses/s, {name}: {ok} ({rates[name]:.2e})")


if __name__ == "__main__":
    main()
