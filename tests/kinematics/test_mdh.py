"""Forward kinematics against Pinocchio built from the same MDH rows."""

import numpy as np
import pinocchio as pin
import pytest

from tests.helpers import random_configurations
from throwplan.errors import InputError
from throwplan.kinematics import ball_pose, link_frames
from throwplan.robot.pinocchio_model import BALL_FRAME

TOL = 1e-10


def test_fk_matches_pinocchio_at_1000_configurations(robot, pin_robot):
    model, data = pin_robot
    ball_id = model.getFrameId(BALL_FRAME)
    q = random_configurations(robot, 1000, seed=10)
    frames = link_frames(robot, q)
    balls = ball_pose(robot, q)
    worst = 0.0
    for k in range(len(q)):
        pin.framesForwardKinematics(model, data, q[k])
        for i in range(6):
            worst = max(worst, np.abs(data.oMi[i + 1].homogeneous - frames[k, i]).max())
        worst = max(worst, np.abs(data.oMf[ball_id].homogeneous - balls[k]).max())
    assert worst < TOL


def test_single_configuration_shapes(robot):
    q = np.zeros(6)
    assert link_frames(robot, q).shape == (6, 4, 4)
    assert ball_pose(robot, q).shape == (4, 4)
    # At q = 0 the corrected arm points the forearm along x2 rotated: check the shoulder height.
    assert link_frames(robot, q)[0, 2, 3] == pytest.approx(0.27)


@pytest.mark.parametrize("bad", [np.zeros(5), np.zeros((3, 7)), [0, 0, 0, 0, 0, np.nan], "abc"])
def test_bad_configuration_is_rejected(robot, bad):
    with pytest.raises(InputError, match="q_rad"):
        ball_pose(robot, bad)
