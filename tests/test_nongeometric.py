"""Backlash and compliance error models of the virtual robot."""
import numpy as np
import pytest

import robocal
from robocal.data import (
    backlash_offsets,
    backlash_play,
    compliance_offsets,
    effective_joints,
    gravity_torques,
    make_compliant_dataset,
    make_trajectories,
    motion_signs,
    random_walk,
)

ROBOT = robocal.kr6r900()
TRUE = ROBOT.with_errors(robocal.random_errors(ROBOT, rng=3))


def test_motion_signs_hand_made_trajectory():
    # joint 0: up, stands, down, stands; joint 1: stands, then up
    q = np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.0], [0.05, 0.2], [0.05, 0.2]])
    s = motion_signs(q)
    assert s[:, 0].tolist() == [0, 1, 1, -1, -1]
    assert s[:, 1].tolist() == [0, 0, 0, 1, 1]
    s = motion_signs(q, initial=[-1, 1])
    assert s[:, 1].tolist() == [1, 1, 1, 1, 1] and s[0, 0] == -1
    b = backlash_offsets(s, [0.002, 0.004])
    assert b[3].tolist() == pytest.approx([0.001, -0.002])     # trails the motion


def test_backlash_play_hand_made_trajectory():
    # one joint, gap 4 mrad: up 10, back 1 (part-way across the gap), back 9 (crossed), stand
    q = np.array([[0.0], [0.010], [0.009], [0.0], [0.0]])
    o = backlash_play(q, [0.004], initial=1.0)[:, 0] * 1e3
    assert o.tolist() == pytest.approx([-2.0, -2.0, -1.0, 2.0, 2.0])
    assert backlash_play(q, [0.004], initial=-1.0)[0, 0] == pytest.approx(0.002)
    assert backlash_play(q, [0.004], initial=0.0)[0, 0] == 0.0


def test_backlash_play_equals_the_sign_model_once_the_gap_is_crossed():
    # where the joint sits at the gap's edge, it trails its last motion by b / 2
    q = random_walk(ROBOT, 4, 40, rng=3, step=0.05)
    b = np.full(6, 2e-3)
    o = backlash_play(q, b, initial=1.0)
    assert (np.abs(o) <= b / 2 + 1e-15).all()                  # never outside the gap
    edge = np.isclose(np.abs(o), b / 2)
    assert 0.85 < edge.mean() < 1.0                            # some short reversals sit inside
    assert np.allclose(o[edge], backlash_offsets(motion_signs(q, 1.0), b)[edge])


def test_motion_signs_batched_matches_loop():
    q = random_walk(ROBOT, 3, 20, rng=0)
    s = motion_signs(q, 1.0)
    for m in range(3):
        assert np.array_equal(s[m], motion_signs(q[m], 1.0))


def test_zero_effects_give_the_geometric_robot_exactly():
    tr = make_trajectories(ROBOT, TRUE, 4, 10, np.zeros(6), rng=1, noise=0.0)
    assert np.array_equal(tr.measured, TRUE.fk(tr.q)[..., :3, 3])
    assert np.array_equal(tr.ideal, ROBOT.fk(tr.q)[..., :3, 3])
    a = make_compliant_dataset(ROBOT, TRUE, 20, np.zeros(6), rng=5)
    b = robocal.make_dataset(ROBOT, TRUE, 20, rng=5)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.measured, b.measured)
    q = robocal.sample_joints(ROBOT, 5, rng=0)
    assert np.array_equal(effective_joints(ROBOT, q), q)


def test_backlash_moves_the_joints_by_the_play_state():
    b = np.array([1, 2, 3, 4, 5, 0]) * 1e-3
    tr = make_trajectories(ROBOT, TRUE, 2, 15, b, rng=2, noise=0.0)
    assert np.array_equal(tr.state, backlash_play(tr.q, b, 1.0))
    q_eff = tr.q + tr.state
    assert np.allclose(tr.measured, TRUE.fk(q_eff)[..., :3, 3], atol=1e-9)
    assert np.allclose(tr.state[:, 0], -b / 2)          # default: approached from below
    assert np.abs(tr.measured - TRUE.fk(tr.q)[..., :3, 3]).max() > 0.1   # mm: it matters


def test_gravity_torque_is_minus_the_potential_gradient():
    masses = np.array(robocal.data.KR6_MASSES)
    q = robocal.sample_joints(ROBOT, 4, rng=7)

    def potential(q):  # J, positions mm -> m
        p = robocal.kinematics.joint_frames(ROBOT, q)[..., 1:, :3, 3] / 1000.0
        return (masses * robocal.data.GRAVITY * p[..., 2]).sum(-1)

    tau_q = ROBOT.joint_sign * gravity_torques(ROBOT, q)   # torque in controller joints
    for j in range(6):
        d = np.zeros(6)
        d[j] = 1e-6
        grad = (potential(q + d) - potential(q - d)) / 2e-6
        assert np.allclose(-grad, tau_q[:, j], atol=1e-5)
    assert np.allclose(tau_q[:, 0], 0.0)                   # vertical axis 1 carries no gravity


def test_compliance_makes_the_stretched_arm_sag():
    q = np.zeros((1, 6))                                    # arm stretched forward
    c = np.array([0, 1e-5, 1e-5, 0, 0, 0])
    dq = compliance_offsets(ROBOT, q, c)
    assert np.abs(dq[0, [1, 2]]).min() > 1e-4 and np.allclose(dq[0, [0, 3, 4, 5]], 0)
    assert (ROBOT.fk(q + dq)[0, 2, 3] < ROBOT.fk(q)[0, 2, 3] - 0.3)   # flange goes down (mm)


def test_random_walk_stays_in_the_box_and_repeats():
    box = np.array([[-0.5, 0.5]] * 6)
    q = random_walk(ROBOT, 5, 200, rng=4, step=0.2, box=box)
    assert q.shape == (5, 200, 6)
    assert (q >= -0.5).all() and (q <= 0.5).all()
    moved = np.abs(np.diff(q, axis=1)) > 0
    assert 0.35 < moved.mean() < 0.65                       # p_move = 0.5
    assert np.array_equal(q, random_walk(ROBOT, 5, 200, rng=4, step=0.2, box=box))


@pytest.mark.parametrize("call, name", [
    (lambda: backlash_offsets(np.ones((2, 6)), -np.ones(6)), "backlash"),
    (lambda: backlash_play(np.zeros((3, 6)), -np.ones(6)), "backlash"),
    (lambda: backlash_play(np.zeros(6), np.ones(6)), "q"),
    (lambda: backlash_play(np.zeros((3, 6)), np.ones(6), initial=2.0), "initial"),
    (lambda: effective_joints(ROBOT, np.zeros((2, 6)), offsets=np.ones((3, 6))), "offsets"),
    (lambda: backlash_offsets(np.ones((2, 6)), np.ones(5)), "backlash"),
    (lambda: compliance_offsets(ROBOT, np.zeros(6), np.ones(3)), "compliance"),
    (lambda: gravity_torques(ROBOT, np.zeros(6), masses=np.ones(6)), "masses"),
    (lambda: motion_signs(np.zeros(6)), "q"),
    (lambda: motion_signs(np.zeros((3, 2)), initial=0.5), "initial"),
    (lambda: random_walk(ROBOT, 0, 5), "n_traj"),
    (lambda: random_walk(ROBOT, 2, 5, p_move=0.0), "p_move"),
    (lambda: random_walk(ROBOT, 2, 5, step=-1.0), "step"),
    (lambda: random_walk(ROBOT, 2, 5, box=np.zeros((6, 2)) + 9), "box"),
])
def test_bad_input_names_the_argument(call, name):
    with pytest.raises(ValueError, match=name):
        call()
