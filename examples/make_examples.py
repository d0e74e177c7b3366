"""Write the example measurement files of examples/ (simulated, seeded; never overwrites).

    .venv/bin/python examples/make_examples.py

kr6_tracker.csv: 60 poses of a KUKA KR 6 R900 sixx with random MDH errors
(robocal.random_errors, seed 1), measured as a probe 60 mm beyond the flange
by a laser tracker standing 2.5 m away (its frame turned by 2 rad about z),
0.02 mm noise per axis; joints in degrees, positions in mm (tracker frame).
kr6_targets.csv: 5 poses and the tracker-frame positions the nominal model
expects there -- targets for ``robocal compensate``.
"""
from pathlib import Path

import numpy as np

import robocal

HERE = Path(__file__).resolve().parent


def main():
    robot = robocal.kr6r900()
    true = robot.with_errors(robocal.random_errors(robot, rng=1))
    tracker = robocal.xyzrpy_to_pose([2500.0, -400.0, -700.0, 0.01, -0.02, 2.0])
    probe = [10.0, -5.0, 60.0]
    q = robocal.sample_joints(robot, 60, rng=2).round(6)
    noise = np.random.default_rng(3).normal(0.0, 0.02, (60, 3))
    measured = robocal.calibration.probe_positions(true.fk(q), tracker, probe) + noise
    robocal.write_measurements(HERE / "kr6_tracker.csv", q, measured.round(4), "deg")
    q_t = robocal.sample_joints(robot, 5, rng=4).round(6)
    targets = robocal.calibration.probe_positions(robot.fk(q_t), tracker, probe)
    robocal.write_measurements(HERE / "kr6_targets.csv", q_t, targets.round(4), "deg")


if __name__ == "__main__":
    main()
