"""The same arm as a Pinocchio model: the independent oracle for kinematics and dynamics.

Pinocchio is an optional dependency (extra ``pinocchio``); tests and benchmarks use it to
check and time throwplan's compiled kernels.

An MDH link transform Rx(alpha) Tx(a) Rz(offset + q) Tz(d) equals the fixed placement
Rx(alpha) Tx(a) Rz(offset) Tz(d) followed by a revolute joint Rz(q), because Rz(q) and
Tz(d) commute; so Pinocchio's joint frame i coincides with MDH frame i.
"""

from __future__ import annotations

import numpy as np

from throwplan.errors import require
from throwplan.robot.robot import Robot

BALL_FRAME = "ball"


def _mdh_placement(alpha: float, a: float, d: float, offset: float) -> np.ndarray:
    ca, sa, co, so = np.cos(alpha), np.sin(alpha), np.cos(offset), np.sin(offset)
    rx = np.array([[1, 0, 0, 0], [0, ca, -sa, 0], [0, sa, ca, 0], [0, 0, 0, 1.0]])
    tx = np.eye(4)
    tx[0, 3] = a
    rz = np.array([[co, -so, 0, 0], [so, co, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    tz = np.eye(4)
    tz[2, 3] = d
    return rx @ tx @ rz @ tz


def to_pinocchio(robot: Robot, gravity_m_s2: np.ndarray | None = None):
    """Build ``(model, data)`` of the arm in Pinocchio, with a ``ball`` operational frame.

    Args:
        robot: The arm.
        gravity_m_s2: Gravity vector in the base frame; default [0, 0, -9.81].
    """
    pin = require("pinocchio", "pinocchio", "the Pinocchio twin")

    model = pin.Model()
    model.name = robot.name
    parent = 0
    for i in range(6):
        placement = _mdh_placement(robot.mdh_alpha_rad[i], robot.mdh_a_m[i], robot.mdh_d_m[i],
                                   robot.mdh_theta_offset_rad[i])
        joint_id = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(placement),
                                  robot.joint_names[i])
        inertia = pin.Inertia(float(robot.link_mass_kg[i]), np.array(robot.link_com_m[i]),
                              np.array(robot.link_inertia_kg_m2[i]))
        model.appendBodyToJoint(joint_id, inertia, pin.SE3.Identity())
        parent = joint_id
    model.addFrame(pin.Frame(BALL_FRAME, parent, 0, pin.SE3(np.array(robot.transform_ball_to_flange)),
                             pin.FrameType.OP_FRAME))
    model.gravity.linear = np.array([0.0, 0.0, -9.81] if gravity_m_s2 is None else gravity_m_s2)
    return model, model.createData()
