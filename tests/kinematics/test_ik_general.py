"""The general 6R IK (elimination) against independent oracles: the configuration each
pose came from, a batched multi-start Newton solve on the compiled forward kinematics,
eaik on Pieper-type arms, ik-geo's general 6R search, and the closed forms on the arms
they solve. Every candidate reproduces its pose; no oracle solution is missing from a
pose reported complete."""

import math

import numpy as np
import pytest

from tests.helpers import default_description_mapping, eaik_solutions_missing, eaik_twin
from throwplan.errors import UnsupportedKinematicsError
from throwplan.kinematics import (
    AnalyticIK,
    GeneralIK,
    KinematicFamily,
    ball_pose,
    kinematic_family,
    link_frames,
)
from throwplan.kinematics.ik_common import UNREACHABLE
from throwplan.robot import load_robot, robot_from_mapping

POSE_TOL = 1e-9
MATCH_TOL_RAD = 1e-6


def _arm(alpha, a, d, offset=None, limit_deg=180.0, name="general_arm"):
    data = default_description_mapping()
    data.update(name=name, power_supplies=[], collision_boxes=[], release_centre_m=None)
    data["transform_ball_to_flange"] = {"translation_m": [0.01, -0.02, 0.08]}
    offset = np.zeros(6) if offset is None else offset
    for i, joint in enumerate(data["joints"]):
        joint["mdh"] = {"alpha_deg": math.degrees(alpha[i]), "a_m": float(a[i]),
                        "d_m": float(d[i]), "theta_offset_deg": math.degrees(offset[i])}
        joint["position_limits_deg"] = [-limit_deg, limit_deg]
        joint["motor"] = None
        joint["torque_limit_nm"] = 100.0
    return robot_from_mapping(data)


def _random_general(rng):
    return _arm(rng.uniform(-math.pi, math.pi, 6), rng.uniform(-0.5, 0.5, 6),
                rng.uniform(-0.5, 0.5, 6), rng.uniform(-1.0, 1.0, 6))


def _random_pieper(rng):
    """Twists of 0 or +-90 deg with some lengths zero (intersecting or parallel axes), no
    two consecutive axes on one line, until the arm is of the Pieper class."""
    while True:
        alpha = rng.choice([0.0, math.pi / 2, -math.pi / 2], 6)
        a = rng.uniform(0.1, 0.5, 6) * rng.choice([-1.0, 1.0], 6) * (rng.random(6) < 0.5)
        d = rng.uniform(0.05, 0.4, 6) * rng.choice([-1.0, 1.0], 6) * (rng.random(6) < 0.5)
        a = np.where(np.abs(np.sin(alpha)) < 1e-9, rng.uniform(0.1, 0.4, 6), a)
        robot = _arm(alpha, a, d, name="pieper_arm")
        if kinematic_family(robot) is KinematicFamily.PIEPER:
            try:
                return robot, GeneralIK(robot)
            except UnsupportedKinematicsError:
                continue


def _wrapped_gap(q_candidates, q):
    return np.abs((q_candidates - q[..., None, :] + math.pi) % (2 * math.pi) - math.pi).max(-1)


def _jacobian(robot, q):
    """The 6 x 6 ball Jacobian (linear; angular) from the compiled FK, and the ball pose."""
    frames = link_frames(robot, q)
    ball = frames[:, 5] @ robot.transform_ball_to_flange
    jac = np.zeros((len(q), 6, 6))
    for i in range(6):
        z, o = frames[:, i, :3, 2], frames[:, i, :3, 3]
        jac[:, :3, i] = np.cross(z, ball[:, :3, 3] - o)
        jac[:, 3:, i] = z
    return jac, ball


def _check(robot, solutions, poses, q_true):
    """Every reached candidate reproduces its pose; the generating configuration is among
    the candidates of every complete pose (where it is not near a singularity: there a
    pose error of 1e-10 moves the joints by 1e-10 / sigma_min). Returns the fraction
    complete."""
    reached = (solutions.flags & UNREACHABLE) == 0
    n, s, _ = solutions.q_rad.shape
    reproduced = ball_pose(robot, solutions.q_rad.reshape(-1, 6)).reshape(n, s, 4, 4)
    error = np.abs(reproduced - poses[:, None]).max(axis=(2, 3))
    assert error[reached].max() < POSE_TOL
    gap = _wrapped_gap(solutions.q_rad, q_true)
    gap[~reached] = np.inf
    regular = np.linalg.svd(_jacobian(robot, q_true)[0], compute_uv=False)[:, -1] > 1e-4
    assert np.all(gap.min(axis=1)[solutions.complete & regular] < MATCH_TOL_RAD)
    assert regular.mean() > 0.8
    assert np.all(solutions.n_solutions[solutions.complete] % 2 == 0)
    assert np.isfinite(solutions.q_rad).all() and np.isfinite(solutions.reach_margin).all()
    return float(solutions.complete.mean())


def test_random_general_arms_recover_every_generating_configuration():
    rng = np.random.default_rng(1)
    for _ in range(6):
        robot = _random_general(rng)
        assert kinematic_family(robot) is KinematicFamily.GENERAL
        q = rng.uniform(-math.pi, math.pi, (600, 6))
        poses = ball_pose(robot, q)
        solutions = GeneralIK(robot).solve(poses)
        assert _check(robot, solutions, poses, q) == 1.0
        assert solutions.n_solutions.max() <= 16


def test_random_pieper_arms_are_solved_completely_almost_everywhere():
    rng = np.random.default_rng(2)
    complete = []
    for _ in range(6):
        robot, ik = _random_pieper(rng)
        q = rng.uniform(-math.pi, math.pi, (500, 6))
        poses = ball_pose(robot, q)
        complete.append(_check(robot, ik.solve(poses), poses, q))
    assert np.mean(complete) > 0.99


def _newton_solutions(robot, pose, rng, starts=300, steps=60, q=None):
    """Distinct exact solutions a damped Newton solve finds from random starts (or from
    q), on the compiled forward kinematics (not the eliminator's chain)."""
    q = rng.uniform(-math.pi, math.pi, (starts, 6)) if q is None else q
    for _ in range(steps):
        jac, ball = _jacobian(robot, q)
        err = np.concatenate([pose[:3, 3] - ball[:, :3, 3], 0.5 * sum(
            np.cross(ball[:, :3, c], pose[:3, c]) for c in range(3))], axis=1)
        jt = np.transpose(jac, (0, 2, 1))
        step = np.linalg.solve(jt @ jac + 1e-9 * np.eye(6), (jt @ err[..., None]))[..., 0]
        size = np.linalg.norm(step, axis=1, keepdims=True)
        q = q + step * np.minimum(1.0, 0.5 / np.maximum(size, 1e-300))
    exact = q[np.abs(ball_pose(robot, q) - pose).max(axis=(1, 2)) < 1e-10]
    distinct = []
    for candidate in exact:
        if not distinct or _wrapped_gap(np.array(distinct), candidate).min() > MATCH_TOL_RAD:
            distinct.append(candidate)
    return np.array(distinct).reshape(-1, 6)


@pytest.mark.parametrize("family", ["general", "pieper"])
def test_no_solution_of_a_multistart_newton_solve_is_missing(family):
    rng = np.random.default_rng(3 if family == "general" else 4)
    found = missing = 0
    for _ in range(3):
        if family == "general":
            robot = _random_general(rng)
            ik = GeneralIK(robot)
        else:
            robot, ik = _random_pieper(rng)
        q = rng.uniform(-math.pi, math.pi, (6, 6))
        poses = ball_pose(robot, q)
        solutions = ik.solve(poses)
        reached = (solutions.flags & UNREACHABLE) == 0
        for k in range(len(poses)):
            if not solutions.complete[k]:
                continue
            for solution in _newton_solutions(robot, poses[k], rng):
                found += 1
                gap = _wrapped_gap(solutions.q_rad[k], solution)
                gap[~reached[k]] = np.inf
                missing += gap.min() > MATCH_TOL_RAD
    assert found >= 18 * 2
    assert missing == 0


def test_every_eaik_solution_of_pieper_arms_is_found():
    pytest.importorskip("eaik.IK_HP")
    rng = np.random.default_rng(5)
    checked = 0
    while checked < 4:
        robot, ik = _random_pieper(rng)
        twin, _ = eaik_twin(robot)
        if not twin.hasKnownDecomposition():
            continue
        q = rng.uniform(-math.pi, math.pi, (2000, 6))
        poses = ball_pose(robot, q)
        solutions = ik.solve(poses)
        complete = solutions.complete
        found, missing = eaik_solutions_missing(robot, _rows(solutions, complete),
                                                poses[complete])
        assert found >= complete.sum()
        assert missing == 0
        assert complete.mean() > 0.98
        checked += 1


def _rows(solutions, keep):
    from throwplan.kinematics.ik_general import GeneralIKSolutions

    return GeneralIKSolutions(q_rad=solutions.q_rad[keep], flags=solutions.flags[keep],
                              reach_margin=solutions.reach_margin[keep],
                              complete=solutions.complete[keep],
                              n_solutions=solutions.n_solutions[keep])


def test_every_exact_ik_geo_solution_of_a_general_arm_is_found():
    ik_geo = pytest.importorskip("ik_geo")
    rng = np.random.default_rng(6)
    robot = _random_general(rng)
    frames = link_frames(robot, np.zeros(6))
    ball0 = frames[5] @ robot.transform_ball_to_flange
    axes = [f[:3, 2].tolist() for f in frames]
    points = [frames[0][:3, 3]] + [frames[i + 1][:3, 3] - frames[i][:3, 3] for i in range(5)]
    points = [p.tolist() for p in points] + [(ball0[:3, 3] - frames[5][:3, 3]).tolist()]
    twin = ik_geo.Robot.gen_six_dof(axes, points)
    q = rng.uniform(-math.pi, math.pi, (30, 6))
    poses = ball_pose(robot, q)
    rot, pos = twin.forward_kinematics(q[0].tolist())  # ik-geo's rotations are column-major
    assert np.abs(np.array(rot).T @ ball0[:3, :3] - poses[0][:3, :3]).max() < 1e-12
    assert np.abs(np.array(pos) - poses[0][:3, 3]).max() < 1e-12
    solutions = GeneralIK(robot).solve(poses)
    reached = (solutions.flags & UNREACHABLE) == 0
    found = 0
    for k in range(len(poses)):
        target = poses[k][:3, :3] @ ball0[:3, :3].T
        # ik-geo's 2-D search reaches its solutions to about 1e-4 (and marks them all
        # least-squares): Newton steps from them give the exact solutions they are near.
        theirs = np.array([q for q, _ in twin.get_ik(target.T.tolist(),
                                                     poses[k][:3, 3].tolist())])
        for solution in _newton_solutions(robot, poses[k], None, steps=10, q=theirs):
            found += 1
            gap = _wrapped_gap(solutions.q_rad[k], solution)
            gap[~reached[k]] = np.inf
            assert gap.min() < MATCH_TOL_RAD
    assert found >= 30


@pytest.mark.parametrize("name", ["ur5", "ur10"])
def test_closed_form_arms_give_the_closed_forms_solutions(name):
    robot = load_robot(name)
    rng = np.random.default_rng(7)
    q = rng.uniform(robot.position_lower_rad, robot.position_upper_rad, (300, 6))
    poses = ball_pose(robot, q)
    ours = GeneralIK(robot).solve(poses)
    closed = AnalyticIK(robot).solve(poses)
    for k in range(len(poses)):
        if not ours.complete[k]:
            continue
        mine = ours.q_rad[k][(ours.flags[k] & UNREACHABLE) == 0]
        theirs = closed.q_rad[k][(closed.flags[k] & UNREACHABLE) == 0]
        for solution in theirs:
            assert _wrapped_gap(mine, solution).min() < MATCH_TOL_RAD
    assert ours.complete.mean() > 0.98


def test_a_pose_out_of_reach_has_no_solution_and_a_negative_margin():
    robot = _random_general(np.random.default_rng(8))
    pose = np.eye(4)
    pose[:3, 3] = [5.0, 0.0, 0.0]
    solutions = GeneralIK(robot).solve(pose)
    assert solutions.n_solutions[0] == 0 and solutions.complete[0]
    assert np.all(solutions.flags == UNREACHABLE)
    assert solutions.reach_margin[0] < 0.0
    assert np.isfinite(solutions.q_rad).all()


def test_joints_over_one_turn_get_every_shift_within_the_limits():
    rng = np.random.default_rng(9)
    robot = _arm(rng.uniform(-math.pi, math.pi, 6), rng.uniform(-0.5, 0.5, 6),
                 rng.uniform(-0.5, 0.5, 6), limit_deg=270.0)
    ik = GeneralIK(robot)
    assert ik.n_candidates == 16 * 2 ** 6
    q = rng.uniform(-1.5 * math.pi, 1.5 * math.pi, (50, 6))
    solutions = ik.solve(ball_pose(robot, q))
    valid = solutions.valid
    assert np.all(np.abs(solutions.q_rad[valid]) <= 1.5 * math.pi + 1e-12)
    gap = np.abs(solutions.q_rad - q[:, None]).max(axis=2)  # not wrapped: the shift itself
    gap[~valid] = np.inf
    assert np.all(gap.min(axis=1) < MATCH_TOL_RAD)


def test_an_arm_with_two_axes_on_one_line_is_refused_naming_them():
    alpha = np.array([0.0, math.pi / 2, 0.0, math.pi / 2, -math.pi / 2, math.pi / 2])
    a = np.array([0.0, 0.1, 0.0, 0.3, 0.0, 0.1])
    robot = _arm(alpha, a, np.array([0.3, 0.1, 0.1, 0.2, 0.1, 0.1]))
    with pytest.raises(UnsupportedKinematicsError, match=r"axes 2 and 3 are one line \(row 3"):
        GeneralIK(robot)


def test_powercube6_degenerates_the_elimination_and_is_sent_to_its_closed_form():
    # A spherical wrist with axes 1, 2 meeting and 2, 3 parallel: every split's 12 x 12
    # pencil is singular, so the refusal names AnalyticIK, which solves the arm.
    with pytest.raises(UnsupportedKinematicsError, match="degenerates in every split.*AnalyticIK"):
        GeneralIK(load_robot("powercube6"))


def test_the_wrist_a_new_user_moved_off_its_axis_is_solved_completely():
    # powercube6 with d_5 = 5 cm: no closed form takes it (test_ik_parallel's refusal).
    data = default_description_mapping()
    data["joints"][4]["mdh"]["d_m"] = 0.05
    robot = robot_from_mapping(data)
    rng = np.random.default_rng(10)
    q = rng.uniform(robot.position_lower_rad, robot.position_upper_rad, (1000, 6))
    poses = ball_pose(robot, q)
    assert _check(robot, GeneralIK(robot).solve(poses), poses, q) == 1.0


def test_a_spherical_wrist_arm_outside_the_closed_forms_is_solved_completely():
    # A spherical wrist with a shoulder offset and no parallel shoulder axes (a_1 != 0,
    # alpha_1, alpha_2 not 0 or 180 deg): AnalyticIK has no closed form for it.
    alpha = np.array([0.0, 0.7, 0.9, math.pi / 2, -math.pi / 2, math.pi / 2])
    robot = _arm(alpha, np.array([0.0, 0.2, 0.4, 0.1, 0.0, 0.0]),
                 np.array([0.3, 0.05, -0.05, 0.4, 0.0, 0.1]))
    assert kinematic_family(robot) is KinematicFamily.SPHERICAL_WRIST
    with pytest.raises(UnsupportedKinematicsError, match="GeneralIK solves it") as refusal:
        AnalyticIK(robot)
    assert refusal.value.field == "kinematics"
    rng = np.random.default_rng(14)
    q = rng.uniform(-math.pi, math.pi, (500, 6))
    poses = ball_pose(robot, q)
    assert _check(robot, GeneralIK(robot).solve(poses), poses, q) == 1.0
