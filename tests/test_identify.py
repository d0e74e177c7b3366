"""Identification Jacobian (analytic == finite differences) and KR6 identifiability."""
import numpy as np
import pytest

import robocal


@pytest.fixture(scope="module")
def robot():
    return robocal.kr6r900()


@pytest.fixture(scope="module")
def q(robot):
    return robocal.sample_joints(robot, 60, rng=11)


def finite_difference(robot, q, point=np.zeros(3), eps=1e-6):
    """Central differences of the measured point w.r.t. each table entry."""
    cols = []
    for k in range(4 * robot.n_joints):
        e = np.zeros(4 * robot.n_joints)
        e[k] = eps
        plus, minus = robot.with_errors(e).fk(q), robot.with_errors(-e).fk(q)
        p = [T[..., :3, :3] @ point + T[..., :3, 3] for T in (plus, minus)]
        cols.append((p[0] - p[1]) / (2 * eps))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize("point", [None, (10.0, -20.0, 30.0)])
def test_analytic_equals_finite_difference(robot, q, point):
    J = robocal.kinematics.position_jacobian(robot, q, point=point)
    assert J.shape == (60, 3, 24)
    fd = finite_difference(robot, q, np.zeros(3) if point is None else np.array(point))
    np.testing.assert_allclose(J, fd, atol=1e-5, rtol=1e-6)


def test_jacobian_on_erroneous_robot(robot, q):
    bad = robot.with_errors(robocal.random_errors(robot, rng=1, angle=0.01, length=2.0))
    np.testing.assert_allclose(robocal.kinematics.position_jacobian(bad, q[:10]),
                               finite_difference(bad, q[:10]), atol=1e-5, rtol=1e-6)


def test_kr6_rank_and_null_directions(robot, q):
    ident = robocal.identifiability(robot, q)
    assert ident.rank == 20
    assert ident.singular_values.shape == (24,) and ident.basis.shape == (24, 20)
    assert ident.singular_values[19] > 1e-3 and ident.singular_values[20] < 1e-12
    dropped = {n for n, f in zip(ident.names, ident.free) if not f}
    assert dropped == {"dd3", "dalpha6", "da6", "dtheta6"}
    nulls = {tuple(sorted(d)): d for d in ident.null_directions}
    assert nulls[("dd2", "dd3")]["dd2"] == pytest.approx(-1.0)
    assert nulls[("dalpha6", "dd5")]["dd5"] == pytest.approx(-80.0)  # 80 mm wrist -> flange
    assert nulls[("da6", "dtheta5")]["dtheta5"] == pytest.approx(1 / 80)
    assert nulls[("dtheta6",)] == {"dtheta6": 1.0}


def test_null_directions_leave_positions_unchanged(robot, q):
    ident = robocal.identifiability(robot, q)
    J = robocal.kinematics.position_jacobian(robot, q).reshape(-1, 24)
    for d in ident.null_directions:
        v = np.array([d.get(n, 0.0) for n in ident.names])
        assert np.abs(J @ v).max() < 1e-9
    np.testing.assert_allclose(ident.basis.T @ ident.basis, np.eye(20), atol=1e-12)
    # the basis is orthogonal to every null direction
    N = np.array([[d.get(n, 0.0) for n in ident.names] for d in ident.null_directions])
    assert np.abs(N @ ident.basis).max() < 1e-12


def test_equivalent_and_projected_errors_same_effect(robot, q):
    ident = robocal.identifiability(robot, q)
    e = robocal.kinematics.flatten_errors(robocal.random_errors(robot, rng=3))
    J = robocal.kinematics.position_jacobian(robot, q).reshape(-1, 24)
    eq, pr = ident.equivalent(e), ident.project(e)
    assert np.all(eq[~ident.free] == 0)
    np.testing.assert_allclose(J @ eq, J @ e, atol=1e-9)
    np.testing.assert_allclose(J @ pr, J @ e, atol=1e-9)
    assert eq[ident.names.index("dd2")] == pytest.approx(e[ident.names.index("dd2")]
                                                          + e[ident.names.index("dd3")])
    assert "dd3" in ident.combinations["dd2"]


def test_measured_point_changes_null_set(robot, q):
    off_axis = robocal.identifiability(robot, q, point=(0.0, 50.0, 100.0))
    assert off_axis.rank == 23  # only dd2 + dd3 stays hidden
    on_axis6 = robocal.identifiability(robot, q, point=(30.0, 0.0, 0.0))  # 110 mm from the wrist
    assert on_axis6.rank == 20
    nulls = {tuple(sorted(d)): d for d in on_axis6.null_directions}
    assert nulls[("dalpha6", "dd5")]["dd5"] == pytest.approx(-110.0)


def test_bad_input(robot):
    with pytest.raises(ValueError, match="q"):
        robocal.kinematics.position_jacobian(robot, np.zeros((3, 5)))
    with pytest.raises(ValueError, match="point"):
        robocal.kinematics.position_jacobian(robot, np.zeros((3, 6)), point=(1.0, 2.0))


def test_observability_counts_the_zero_singular_values_of_too_few_poses():
    # 2 poses give 6 equations for 24 parameters: 18 singular values are zero, not missing
    from robocal.calibration import observability
    r = robocal.kr6r900()
    q = robocal.sample_joints(r, 2, rng=0)
    many = robocal.sample_joints(r, 40, rng=0)
    free = robocal.identifiability(r, many).free              # 20 identifiable parameters
    assert observability(r, q, "O3", free=free) == 0.0
    assert observability(r, q, "condition", free=free) == 0.0
    assert observability(r, q, "D", free=free) < observability(r, many, "D", free=free)


def test_pose_design_names_what_is_wrong():
    from robocal.calibration import observability, select_poses
    r = robocal.kr6r900()
    with pytest.raises(ValueError, match=r"^q: expected at least one pose"):
        observability(r, np.zeros((0, 6)))
    with pytest.raises(ValueError, match=r"^robot: expected a SerialRobot"):
        observability(object(), np.zeros((3, 6)))
    with pytest.raises(ValueError, match=r"^robot: expected a SerialRobot"):
        select_poses(object(), np.zeros((3, 6)), 2)
