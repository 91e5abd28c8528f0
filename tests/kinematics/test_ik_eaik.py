"""Every built-in arm's IK against eaik's, on 10^5 random poses each: every exact solution
eaik returns is among ours (wrapped to one turn, 1e-6 rad), and every candidate of ours
that is not flagged unreachable reproduces the pose. eaik gets the arm as its joint axes
and offsets at q = 0 (its H-P form), so it shares no code or convention with ours."""

import numpy as np
import pytest

from throwplan.kinematics import AnalyticIK, ball_pose, link_frames
from throwplan.kinematics.ik import UNREACHABLE
from throwplan.robot import load_robot

hp = pytest.importorskip("eaik.IK_HP")

POSES = 100_000
MATCH_TOL_RAD = 1e-6
POSE_TOL = 1e-9


def _eaik_twin(robot):
    """eaik's model of the arm, and the fixed transform from its end frame to frame 6."""
    frames = link_frames(robot, np.zeros(6))
    axes = np.array([f[:3, 2] for f in frames])
    points = np.array([f[:3, 3] for f in frames])
    offsets = np.vstack([points[:1], np.diff(points, axis=0), np.zeros((1, 3))])
    twin = hp.HPRobot(axes, offsets)
    return twin, np.linalg.inv(twin.fwdKin(np.zeros(6))) @ frames[5]


@pytest.mark.parametrize("name", ["powercube6", "ur5", "ur10"])
def test_every_eaik_solution_is_found_on_1e5_poses(name):
    robot = load_robot(name)
    twin, fix = _eaik_twin(robot)
    assert twin.hasKnownDecomposition()
    rng = np.random.default_rng(17)
    q = rng.uniform(robot.position_lower_rad, robot.position_upper_rad, size=(POSES, 6))
    poses = ball_pose(robot, q)
    frame6 = poses @ np.linalg.inv(robot.transform_ball_to_flange)
    assert np.abs(twin.fwdKin(q[0]) @ fix - frame6[0]).max() < 1e-12  # the same arm
    ours = AnalyticIK(robot).solve(poses)
    reached = (ours.flags & UNREACHABLE) == 0
    n, s, _ = ours.q_rad.shape
    reproduced = ball_pose(robot, ours.q_rad.reshape(-1, 6)).reshape(n, s, 4, 4)
    error = np.abs(reproduced - poses[:, None]).max(axis=(2, 3))
    assert error[reached & ~ours.singular].max() < POSE_TOL
    found = missing = 0
    for k, result in enumerate(twin.IK_batched(frame6 @ np.linalg.inv(fix), 1)):
        for solution, least_squares in zip(result.Q, result.is_LS):
            if least_squares:
                continue
            found += 1
            gap = np.abs((ours.q_rad[k] - solution + np.pi) % (2 * np.pi) - np.pi).max(axis=1)
            gap[~reached[k]] = np.inf
            missing += gap.min() > MATCH_TOL_RAD
    assert found >= POSES  # at least the configuration each pose came from
    assert missing == 0
