"""The ball Jacobian against central finite differences of FK, and against Pinocchio."""

import numpy as np
import pinocchio as pin

from tests.helpers import random_configurations
from throwplan.kinematics import ball_jacobian, ball_pose, ball_pose_and_jacobian
from throwplan.robot.pinocchio_model import BALL_FRAME


def _finite_difference_jacobian(robot, q, step=1e-6):
    """Linear part from differences of the ball position, angular part from R^T dR."""
    n = len(q)
    jac = np.empty((n, 6, 6))
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = step
        plus, minus = ball_pose(robot, q + dq), ball_pose(robot, q - dq)
        jac[:, :3, i] = (plus[:, :3, 3] - minus[:, :3, 3]) / (2 * step)
        r_dot = (plus[:, :3, :3] - minus[:, :3, :3]) / (2 * step)
        r = ball_pose(robot, q)[:, :3, :3]
        skew = r_dot @ np.transpose(r, (0, 2, 1))  # omega^ = R_dot R^T (world frame)
        jac[:, 3:, i] = np.stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]], axis=1)
    return jac


def test_jacobian_matches_finite_differences(robot):
    q = random_configurations(robot, 500, seed=20)
    np.testing.assert_allclose(ball_jacobian(robot, q), _finite_difference_jacobian(robot, q),
                               atol=1e-8)


def test_jacobian_matches_pinocchio(robot, pin_robot):
    model, data = pin_robot
    ball_id = model.getFrameId(BALL_FRAME)
    q = random_configurations(robot, 1000, seed=21)
    jac = ball_jacobian(robot, q)
    for k in range(len(q)):
        reference = pin.computeFrameJacobian(model, data, q[k], ball_id, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(jac[k], reference, atol=1e-12)


def test_pose_and_jacobian_agree_with_separate_calls(robot):
    q = random_configurations(robot, 50, seed=22)
    pose, jac = ball_pose_and_jacobian(robot, q)
    np.testing.assert_array_equal(pose, ball_pose(robot, q))
    np.testing.assert_array_equal(jac, ball_jacobian(robot, q))
