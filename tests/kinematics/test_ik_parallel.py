"""IK of three-parallel-axes arms (the UR family) against eaik, at scale: every solution
eaik finds is found, none of ours fails FK; the family is classified from the axes."""

import math

import numpy as np
import pytest

from tests.helpers import default_description_mapping
from throwplan.errors import UnsupportedKinematicsError
from throwplan.kinematics import AnalyticIK, KinematicFamily, ball_pose, kinematic_family
from throwplan.kinematics.ik import SHOULDER_SINGULAR, WRIST_SINGULAR
from throwplan.robot import load_robot, robot_from_mapping

eaik_dh = pytest.importorskip("eaik.IK_DH")

POSES = 100_000
POSE_TOL = 1e-9
MATCH_TOL_RAD = 1e-6


def _from_standard_dh(alpha, a, d, name="dh_arm"):
    """A one-turn, torque-limited arm from standard DH rows (Rz(theta) Tz(d) Tx(a) Rx(alpha)),
    rewritten as MDH rows: row i takes alpha_{i-1}, a_{i-1} of DH row i - 1 (the last DH
    a and alpha are zero here, so frame 6 is DH frame 6)."""
    data = default_description_mapping()
    data["name"] = name
    data["power_supplies"] = []
    data["collision_boxes"] = []
    data["release_centre_m"] = None
    data["transform_ball_to_flange"] = {"translation_m": [0.0, 0.0, 0.0]}
    for i, joint in enumerate(data["joints"]):
        joint["mdh"] = {"alpha_deg": math.degrees(alpha[i - 1]) if i else 0.0,
                        "a_m": float(a[i - 1]) if i else 0.0, "d_m": float(d[i]),
                        "theta_offset_deg": 0.0}
        joint["position_limits_deg"] = [-180.0, 180.0]
        joint["motor"] = None
        joint["torque_limit_nm"] = 100.0
    return robot_from_mapping(data)


UR5_DH = (np.array([math.pi / 2, 0, 0, math.pi / 2, -math.pi / 2, 0]),
          np.array([0, -0.425, -0.39225, 0, 0, 0]),
          np.array([0.089159, 0, 0, 0.10915, 0.09465, 0.0823]))


def _random_family_member(rng):
    """A random UR-like arm: twists of +/-90 deg at joints 1, 4, 5, random lengths."""
    signs = rng.choice([-1.0, 1.0], size=3)
    alpha = np.array([signs[0] * math.pi / 2, 0, 0, signs[1] * math.pi / 2,
                      signs[2] * math.pi / 2, 0])
    a = np.array([0, rng.uniform(-0.8, -0.2), rng.uniform(-0.7, -0.15), 0, 0, 0])
    d = np.array([rng.uniform(0.05, 0.3), 0, 0, rng.uniform(0.05, 0.2), rng.uniform(0.05, 0.15),
                  rng.uniform(0.03, 0.12)])
    return alpha, a, d


def _wrapped(x):
    return (x + math.pi) % (2 * math.pi) - math.pi


def _compare_with_eaik(alpha, a, d, n_poses, seed):
    robot = _from_standard_dh(alpha, a, d)
    assert kinematic_family(robot) is KinematicFamily.THREE_PARALLEL
    rng = np.random.default_rng(seed)
    q = rng.uniform(-math.pi, math.pi, size=(n_poses, 6))
    poses = ball_pose(robot, q)
    ours = AnalyticIK(robot).solve(poses)
    valid = ours.valid
    # Ours: every valid candidate reproduces the pose.
    n, s, _ = ours.q_rad.shape
    reproduced = ball_pose(robot, ours.q_rad.reshape(-1, 6)).reshape(n, s, 4, 4)
    error = np.abs(reproduced - poses[:, None]).max(axis=(2, 3))
    regular = valid & ~ours.singular
    assert error[regular].max() < POSE_TOL
    # eaik's: every exact solution it finds is among ours.
    dh = eaik_dh.DhRobot(alpha, a, d)
    assert np.abs(dh.fwdKin(q[0]) - poses[0]).max() < 1e-12  # the same arm
    found = missing = 0
    for k, result in enumerate(dh.IK_batched(poses, 1)):
        exact = [sol for sol, ls in zip(result.Q, result.is_LS) if not ls]
        for solution in exact:
            found += 1
            gap = np.abs(_wrapped(ours.q_rad[k] - solution)).max(axis=1)
            gap[~valid[k]] = np.inf
            missing += gap.min() > MATCH_TOL_RAD
    assert found > 4 * n_poses  # eaik solves the poses (8 branches, most within reach)
    return missing, found, int(ours.n_valid.sum())


def test_ur5_every_eaik_solution_is_found_on_1e5_poses():
    missing, found, ours = _compare_with_eaik(*UR5_DH, POSES, seed=11)
    assert missing == 0
    # Not fewer than eaik, and within 0.1 % more (branches eaik drops at its tolerances).
    assert found <= ours <= found * 1.001


def test_random_family_members_match_eaik():
    rng = np.random.default_rng(12)
    for _ in range(10):
        missing, found, ours = _compare_with_eaik(*_random_family_member(rng), 10_000,
                                                  seed=int(rng.integers(1 << 30)))
        assert missing == 0
        assert ours >= found


def test_builtin_ur_arms_round_trip_and_recover_the_configuration():
    for name in ("ur5", "ur10"):
        robot = load_robot(name)
        ik = AnalyticIK(robot)
        assert ik.family is KinematicFamily.THREE_PARALLEL and ik.n_candidates == 8
        rng = np.random.default_rng(13)
        q = rng.uniform(robot.position_lower_rad, robot.position_upper_rad, size=(20_000, 6))
        solutions = ik.solve(ball_pose(robot, q))
        gap = np.abs(_wrapped(solutions.q_rad - q[:, None])).max(axis=2)
        gap[~solutions.valid] = np.inf
        assert np.all(gap.min(axis=1) < 1e-7)
        assert np.all(solutions.reach_margin >= 0.0)


def test_wrist_singularity_is_flagged_and_still_exact():
    robot = load_robot("ur5")
    rng = np.random.default_rng(14)
    q = rng.uniform(-3.0, 3.0, size=(1000, 6))
    q[:, 4] = 0.0  # axes 4 and 6 aligned
    poses = ball_pose(robot, q)
    solutions = AnalyticIK(robot).solve(poses)
    flagged = (solutions.flags & WRIST_SINGULAR) != 0
    assert np.all(np.any(flagged & solutions.valid, axis=1))
    n, s, _ = solutions.q_rad.shape
    reproduced = ball_pose(robot, solutions.q_rad.reshape(-1, 6)).reshape(n, s, 4, 4)
    error = np.abs(reproduced - poses[:, None]).max(axis=(2, 3))
    assert error[solutions.valid].max() < 1e-6


def test_shoulder_singularity_is_flagged():
    # With d4 = 0 frame 5's origin can sit on joint 1's axis, where q1 is free: a
    # configuration that puts it there.
    alpha, a, d = UR5_DH
    robot = _from_standard_dh(alpha, a, np.array([0.089159, 0, 0, 0.0, 0.09465, 0.0823]))
    from scipy.optimize import least_squares

    def o5_off_axis(q234):
        frame = ball_pose(robot, np.concatenate([[0.3], q234, [0.7, 0.2]]))
        return (frame[:3, 3] - 0.0823 * frame[:3, 2])[:2]

    fit = least_squares(o5_off_axis, [-1.0, 1.2, 0.4], xtol=1e-15, ftol=1e-15, gtol=1e-15)
    assert np.abs(fit.fun).max() < 1e-12
    pose = ball_pose(robot, np.concatenate([[0.3], fit.x, [0.7, 0.2]]))
    solutions = AnalyticIK(robot).solve(pose)
    assert solutions.valid.sum() >= 4
    assert np.all((solutions.flags[solutions.valid] & SHOULDER_SINGULAR) != 0)
    reproduced = ball_pose(robot, solutions.q_rad[solutions.valid])
    assert np.abs(reproduced - pose).max() < 1e-6


def test_an_arm_of_neither_family_is_refused_naming_the_geometry():
    # The wrist moved 5 cm off its axis, as a new user would try: no spherical wrist
    # (d_5 != 0) and no three parallel axes (alpha_3 = -90 deg).
    data = default_description_mapping()
    data["joints"][4]["mdh"]["d_m"] = 0.05
    robot = robot_from_mapping(data)
    assert kinematic_family(robot) is KinematicFamily.GENERAL
    with pytest.raises(UnsupportedKinematicsError, match=r"general 6R.*GeneralIK solves it.*d_5 "
                       r"\(row 5 d_m\) = 0.05 m.*alpha_3 \(row 4\)"):
        AnalyticIK(robot)


def test_powercube6_is_a_spherical_wrist():
    assert kinematic_family(load_robot("powercube6")) is KinematicFamily.SPHERICAL_WRIST
