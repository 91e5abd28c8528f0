"""Geometric Jacobian at the ball point, batched and compiled.

Rows 0-2 map joint rates to the linear velocity of the ball centre, rows 3-5 to the
angular velocity of the hand, both expressed in the base frame.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from throwplan._arrays import as_batch
from throwplan.kinematics.mdh import _chain_frames, mdh_arrays
from throwplan.robot import Robot


@nb.njit(cache=True, inline="always")
def _jacobian_from_frames(frames, t_ball, jac):
    f6 = frames[5]
    bx = f6[0, 0] * t_ball[0, 3] + f6[0, 1] * t_ball[1, 3] + f6[0, 2] * t_ball[2, 3] + f6[0, 3]
    by = f6[1, 0] * t_ball[0, 3] + f6[1, 1] * t_ball[1, 3] + f6[1, 2] * t_ball[2, 3] + f6[1, 3]
    bz = f6[2, 0] * t_ball[0, 3] + f6[2, 1] * t_ball[1, 3] + f6[2, 2] * t_ball[2, 3] + f6[2, 3]
    for i in range(6):
        zx, zy, zz = frames[i, 0, 2], frames[i, 1, 2], frames[i, 2, 2]
        rx, ry, rz = bx - frames[i, 0, 3], by - frames[i, 1, 3], bz - frames[i, 2, 3]
        jac[0, i] = zy * rz - zz * ry
        jac[1, i] = zz * rx - zx * rz
        jac[2, i] = zx * ry - zy * rx
        jac[3, i] = zx
        jac[4, i] = zy
        jac[5, i] = zz


@nb.njit(cache=True)
def _jacobian_kernel(q, cos_alpha, sin_alpha, a, d, offset, t_ball, out):
    frames = np.empty((6, 4, 4))
    for n in range(q.shape[0]):
        _chain_frames(q[n], cos_alpha, sin_alpha, a, d, offset, frames)
        _jacobian_from_frames(frames, t_ball, out[n])


@nb.njit(cache=True)
def _pose_and_jacobian_kernel(q, cos_alpha, sin_alpha, a, d, offset, t_ball, pose, jac):
    frames = np.empty((6, 4, 4))
    for n in range(q.shape[0]):
        _chain_frames(q[n], cos_alpha, sin_alpha, a, d, offset, frames)
        pose[n] = frames[5] @ t_ball
        _jacobian_from_frames(frames, t_ball, jac[n])


def ball_jacobian(robot: Robot, q_rad: np.ndarray) -> np.ndarray:
    """6x6 geometric Jacobian [v_ball; omega_hand] = J(q) q_dot, base frame.

    Args:
        robot: The arm.
        q_rad: Joint positions, array (6,) or (N, 6).

    Returns:
        Array (N, 6, 6), or (6, 6) for a single configuration.
    """
    q, single = as_batch(q_rad, (6,), "q_rad")
    out = np.empty((q.shape[0], 6, 6))
    _jacobian_kernel(q, *mdh_arrays(robot), robot.transform_ball_to_flange, out)
    return out[0] if single else out


def ball_pose_and_jacobian(robot: Robot, q_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ball pose (N, 4, 4) and Jacobian (N, 6, 6) from one pass over the chain."""
    q, single = as_batch(q_rad, (6,), "q_rad")
    pose = np.empty((q.shape[0], 4, 4))
    jac = np.empty((q.shape[0], 6, 6))
    _pose_and_jacobian_kernel(q, *mdh_arrays(robot), robot.transform_ball_to_flange, pose, jac)
    return (pose[0], jac[0]) if single else (pose, jac)
