"""The planning IK of arms without a closed form (seeded Newton, compiled): every slot it
fills reproduces its pose and is one of the solutions the elimination finds; pinned
slots equal the unpinned ones; on a closed-form arm its slots are among the closed form's
solutions."""

import math

import numpy as np

from tests.helpers import default_description_mapping
from tests.kinematics.test_ik_general import _random_general, _wrapped_gap
from throwplan.kinematics import AnalyticIK, GeneralIK, ball_pose
from throwplan.kinematics.ik import SeededIK, planning_ik
from throwplan.kinematics.ik_common import UNREACHABLE
from throwplan.robot import load_robot, robot_from_mapping


def _offset_wrist():
    data = default_description_mapping()
    data["joints"][4]["mdh"]["d_m"] = 0.05
    return robot_from_mapping(data)


def _slots_are_solutions(robot, ik, poses, complete_ik):
    solutions = ik.solve(poses)
    reached = (solutions.flags & UNREACHABLE) == 0
    n, s, _ = solutions.q_rad.shape
    reproduced = ball_pose(robot, solutions.q_rad.reshape(-1, 6)).reshape(n, s, 4, 4)
    assert np.abs(reproduced - poses[:, None]).max(axis=(2, 3))[reached].max() < 1e-9
    complete = complete_ik.solve(poses)
    known = (complete.flags & UNREACHABLE) == 0
    for k in range(n):
        for q in solutions.q_rad[k][reached[k]]:
            gap = _wrapped_gap(complete.q_rad[k], q)
            gap[~known[k]] = np.inf
            assert gap.min() < 1e-6
    assert np.isfinite(solutions.q_rad).all() and np.isfinite(solutions.reach_margin).all()
    return solutions, reached


def test_every_filled_slot_is_a_solution_and_almost_every_pose_gets_one():
    # Newton's method from eight seeds reaches some solution of 99.9 % of the offset
    # wrist's poses, and of about 96 % of a random general arm's (two-solution poses have
    # small basins of attraction); every pose reached is a true solution.
    rng = np.random.default_rng(11)
    for robot, share in ((_offset_wrist(), 0.99), (_random_general(rng), 0.94)):
        ik = planning_ik(robot)
        assert isinstance(ik, SeededIK) and ik.n_candidates == 8
        q = rng.uniform(robot.position_lower_rad, robot.position_upper_rad, (400, 6))
        poses = ball_pose(robot, q)
        solutions, reached = _slots_are_solutions(robot, ik, poses, GeneralIK(robot))
        assert reached.any(axis=1).mean() > share
        assert np.all(solutions.reach_margin[reached.any(axis=1)] >= 0.0)


def test_a_pinned_slot_is_the_unpinned_slot():
    from throwplan.kinematics.ik import _ik_kernel, ik_workspace

    robot = _offset_wrist()
    ik = SeededIK(robot)
    rng = np.random.default_rng(12)
    poses = ball_pose(robot, rng.uniform(robot.position_lower_rad, robot.position_upper_rad,
                                         (50, 6)))
    free = ik.solve(poses)
    for slot in range(8):
        q = np.empty((50, 8, 6))
        flags = np.empty((50, 8), dtype=np.uint8)
        reach = np.empty(50)
        _ik_kernel(poses, np.full(50, slot), ik.kernel_arguments(), q, flags, reach,
                   ik_workspace())
        assert np.array_equal(flags[:, slot], free.flags[:, slot])
        assert np.array_equal(q[:, slot], free.q_rad[:, slot])
        others = np.arange(8) != slot
        assert np.all(flags[:, others] == UNREACHABLE)


def test_on_a_closed_form_arm_its_slots_are_among_the_closed_forms_solutions():
    robot = load_robot("ur5")
    rng = np.random.default_rng(13)
    poses = ball_pose(robot, rng.uniform(robot.position_lower_rad, robot.position_upper_rad,
                                         (200, 6)))
    _, reached = _slots_are_solutions(robot, SeededIK(robot), poses, AnalyticIK(robot))
    assert reached.any(axis=1).mean() > 0.95


def test_a_pose_out_of_reach_fills_no_slot_and_has_a_negative_margin():
    robot = _offset_wrist()
    pose = np.eye(4)
    pose[:3, 3] = [5.0, 0.0, 0.0]
    solutions = SeededIK(robot).solve(pose)
    assert np.all(solutions.flags == UNREACHABLE)
    assert solutions.reach_margin[0] < 0.0
    assert np.isfinite(solutions.q_rad).all()
    assert math.isfinite(solutions.reach_margin[0])


def test_arms_plan_with_their_closed_form_or_else_the_seeded_ik():
    from throwplan.errors import UnsupportedKinematicsError
    from throwplan.kinematics.ik_common import KinematicFamily

    assert type(planning_ik(load_robot("ur5"))) is AnalyticIK
    assert type(planning_ik(_offset_wrist())) is SeededIK
    # A spherical wrist the closed forms do not take (a shoulder offset, no parallel axes).
    data = default_description_mapping()
    data["joints"][1]["mdh"].update(alpha_deg=40.0, a_m=0.2)
    data["joints"][2]["mdh"].update(alpha_deg=150.0)
    robot = robot_from_mapping(data)
    assert type(planning_ik(robot)) is SeededIK
    # A degenerate arm without a closed form (axes 2 and 3 on one line) is refused, naming
    # them.
    data = default_description_mapping()
    data["joints"][4]["mdh"]["d_m"] = 0.05
    data["joints"][2]["mdh"].update(alpha_deg=0.0, a_m=0.0)
    try:
        planning_ik(robot_from_mapping(data))
    except UnsupportedKinematicsError as refusal:
        assert "axes 2 and 3 are one line" in str(refusal)
    else:
        raise AssertionError("a degenerate arm was not refused")
    assert KinematicFamily.PIEPER.describe().startswith("other Pieper type")
