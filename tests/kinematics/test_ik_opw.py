"""IK of OPW-type arms (spherical wrist, shoulder offset, axes 2 and 3 parallel) against
eaik's H-P model on random arms of the family, and a throw planned and re-checked on one."""

import math

import numpy as np
import pytest

from tests.helpers import (
    default_description_mapping,
    eaik_solutions_missing,
    reached_candidates_reproduce,
)
from throwplan.kinematics import AnalyticIK, KinematicFamily, ball_pose
from throwplan.kinematics.ik_common import IKSolver
from throwplan.robot import robot_from_mapping

pytest.importorskip("eaik.IK_HP")

POSE_TOL = 1e-9
MATCH_TOL_RAD = 1e-6


def _arm(rows, name="opw_arm"):
    data = default_description_mapping()
    data["name"] = name
    data["collision_boxes"] = []
    for joint, (alpha, a, d) in zip(data["joints"], rows):
        joint["mdh"] = {"alpha_deg": alpha, "a_m": a, "d_m": d, "theta_offset_deg": 0.0}
        joint["position_limits_deg"] = [-180.0, 180.0]
    return robot_from_mapping(data)


# KUKA KR 6 R900-like (OPW a1 = 0.025, a2 = -0.035, c1 = 0.4, c2 = 0.455, c3 = 0.42,
# c4 = 0.08) in MDH rows (alpha_{i-1} deg, a_{i-1} m, d_i m).
KUKA_LIKE = [(0, 0, 0.4), (-90, 0.025, 0), (0, 0.455, 0), (-90, 0.035, 0.42), (90, 0, 0),
             (-90, 0, 0.08)]


def _random_rows(rng):
    s = rng.choice([-1.0, 1.0], size=4)
    return [(0, 0, rng.uniform(0.2, 0.7)), (90 * s[0], rng.uniform(0.02, 0.35), rng.uniform(-0.1, 0.1)),
            (180 * (s[1] < 0), rng.uniform(0.3, 1.1), rng.uniform(-0.1, 0.1)),
            (90 * s[2], rng.uniform(-0.2, 0.2), rng.uniform(0.3, 1.2)), (90 * s[3], 0, 0),
            (-90 * s[3], 0, rng.uniform(0.05, 0.25))]


def _compare(robot, n_poses, seed):
    ik = AnalyticIK(robot)
    assert ik.family is KinematicFamily.SPHERICAL_WRIST and ik.solver is IKSolver.OPW
    q = np.random.default_rng(seed).uniform(-math.pi, math.pi, size=(n_poses, 6))
    poses = ball_pose(robot, q)
    ours = ik.solve(poses)
    worst, reached = reached_candidates_reproduce(robot, ours, poses)
    assert worst < POSE_TOL
    found, missing = eaik_solutions_missing(robot, ours, poses, MATCH_TOL_RAD)
    assert found >= n_poses and missing == 0
    return found, int(reached.sum())


def test_kuka_like_arm_every_eaik_solution_found_on_1e5_poses():
    found, ours = _compare(_arm(KUKA_LIKE), 100_000, seed=18)
    assert found <= ours <= found * 1.001


def test_random_opw_arms_match_eaik():
    rng = np.random.default_rng(19)
    for k in range(10):
        _compare(_arm(_random_rows(rng)), 10_000, seed=int(rng.integers(1 << 30)))


def test_a_throw_with_an_opw_arm_passes_its_recheck():
    from throwplan.plan import PlannerOptions, plan_throw
    from throwplan.plan.io import plan_to_dict
    from throwplan.plan.verify import check_plan

    robot = _arm(KUKA_LIKE, name="kuka_like")  # no boxes: the paper's constraints only
    plan = plan_throw(robot, [1.4, 0.5, -0.6], options=PlannerOptions(check_collisions=False))
    assert plan.found
    check = check_plan(plan_to_dict(plan), rate_hz=1000.0)
    assert check.passed and check.landing_error_m < 1e-3
