"""Every built-in arm's IK against eaik's, on 10^5 random poses each: every exact solution
eaik returns is among ours (wrapped to one turn, 1e-6 rad), and every candidate of ours
that is not flagged unreachable reproduces the pose. eaik gets the arm as its joint axes
and offsets at q = 0 (its H-P form), so it shares no code or convention with ours."""

import numpy as np
import pytest

from tests.helpers import eaik_solutions_missing, eaik_twin, reached_candidates_reproduce
from throwplan.kinematics import AnalyticIK, ball_pose
from throwplan.robot import load_robot

pytest.importorskip("eaik.IK_HP")

POSES = 100_000
MATCH_TOL_RAD = 1e-6
POSE_TOL = 1e-9


@pytest.mark.parametrize("name", ["powercube6", "ur5", "ur10"])
def test_every_eaik_solution_is_found_on_1e5_poses(name):
    robot = load_robot(name)
    twin, fix = eaik_twin(robot)
    assert twin.hasKnownDecomposition()
    rng = np.random.default_rng(17)
    q = rng.uniform(robot.position_lower_rad, robot.position_upper_rad, size=(POSES, 6))
    poses = ball_pose(robot, q)
    frame6 = poses @ np.linalg.inv(robot.transform_ball_to_flange)
    assert np.abs(twin.fwdKin(q[0]) @ fix - frame6[0]).max() < 1e-12  # the same arm
    ours = AnalyticIK(robot).solve(poses)
    worst, _ = reached_candidates_reproduce(robot, ours, poses)
    assert worst < POSE_TOL
    found, missing = eaik_solutions_missing(robot, ours, poses, MATCH_TOL_RAD)
    assert found >= POSES  # at least the configuration each pose came from
    assert missing == 0
