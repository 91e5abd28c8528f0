"""Geometric Jacobian at the ball point, batched and compiled.

Rows 0-2 map joint rates to the linear velocity of the ball centre, rows 3-5 to the
angular velocity of the hand, both expressed in the base frame.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from throwplan._arrays import as_batch
from throwplan._lanes import LANES
from throwplan.kinematics._vecmath import joint_trig_lanes
from throwplan.kinematics.mdh import ball_pose, mdh_arrays
from throwplan.robot import Robot


JACOBIAN_LANE_WORK_ROWS = 30
"""Scratch rows :func:`jacobian_lanes` needs."""


@nb.njit(cache=True, inline="always")
def jacobian_lanes(block, sin_row, cos_row, jac_row, work_row, cos_alpha, sin_alpha, a, d, t_ball):
    """The ball Jacobian of every lane of a lane block (:mod:`throwplan._lanes`).

    Args:
        block: The lane block.
        sin_row: First of the 6 rows holding sin(theta_i), theta_i = q_i + offset_i.
        cos_row: First of the 6 rows holding cos(theta_i).
        jac_row: Where the Jacobian goes: entry (r, c) into row jac_row + 6 r + c.
        work_row: First of 30 scratch rows: the running rotation (9) and origin (3), then
            the origins of frames 1..6 (18).
        cos_alpha, sin_alpha, a, d: The MDH columns (:func:`mdh_arrays`).
        t_ball: Ball frame in the flange frame, (4, 4).
    """
    rot, origin, origins = work_row * LANES, (work_row + 9) * LANES, (work_row + 12) * LANES
    for lane in range(LANES):
        for k in range(9):
            block[rot + k * LANES + lane] = 1.0 if k % 4 == 0 else 0.0
        for k in range(3):
            block[origin + k * LANES + lane] = 0.0
    for i in range(6):
        ca, sa, a_i, d_i = cos_alpha[i], sin_alpha[i], a[i], d[i]
        sin_i, cos_i = (sin_row + i) * LANES, (cos_row + i) * LANES
        z_col = (jac_row + 18 + i) * LANES
        p_i = origins + 3 * i * LANES
        for lane in range(LANES):
            r00, r01 = block[rot + lane], block[rot + LANES + lane]
            r02 = block[rot + 2 * LANES + lane]
            r10, r11, r12 = (block[rot + 3 * LANES + lane], block[rot + 4 * LANES + lane],
                             block[rot + 5 * LANES + lane])
            r20, r21, r22 = (block[rot + 6 * LANES + lane], block[rot + 7 * LANES + lane],
                             block[rot + 8 * LANES + lane])
            ct, st = block[cos_i + lane], block[sin_i + lane]
            # Local transform rows: [ct, -st, 0, a], [st ca, ct ca, -sa, -sa d],
            # [st sa, ct sa, ca, ca d], as in _chain_frames.
            l10, l11, l13 = st * ca, ct * ca, -sa * d_i
            l20, l21, l23 = st * sa, ct * sa, ca * d_i
            px = block[origin + lane] + r00 * a_i + r01 * l13 + r02 * l23
            py = block[origin + LANES + lane] + r10 * a_i + r11 * l13 + r12 * l23
            pz = block[origin + 2 * LANES + lane] + r20 * a_i + r21 * l13 + r22 * l23
            n00 = r00 * ct + r01 * l10 + r02 * l20
            n01 = -r00 * st + r01 * l11 + r02 * l21
            n02 = -r01 * sa + r02 * ca
            n10 = r10 * ct + r11 * l10 + r12 * l20
            n11 = -r10 * st + r11 * l11 + r12 * l21
            n12 = -r11 * sa + r12 * ca
            n20 = r20 * ct + r21 * l10 + r22 * l20
            n21 = -r20 * st + r21 * l11 + r22 * l21
            n22 = -r21 * sa + r22 * ca
            block[rot + lane], block[rot + LANES + lane] = n00, n01
            block[rot + 2 * LANES + lane] = n02
            block[rot + 3 * LANES + lane], block[rot + 4 * LANES + lane] = n10, n11
            block[rot + 5 * LANES + lane] = n12
            block[rot + 6 * LANES + lane], block[rot + 7 * LANES + lane] = n20, n21
            block[rot + 8 * LANES + lane] = n22
            block[origin + lane], block[origin + LANES + lane] = px, py
            block[origin + 2 * LANES + lane] = pz
            block[p_i + lane], block[p_i + LANES + lane], block[p_i + 2 * LANES + lane] = px, py, pz
            block[z_col + lane] = n02
            block[z_col + 6 * LANES + lane] = n12
            block[z_col + 2 * 6 * LANES + lane] = n22
    tx, ty, tz = t_ball[0, 3], t_ball[1, 3], t_ball[2, 3]
    # The ball centre replaces the running origin.
    for lane in range(LANES):
        bx = (block[rot + lane] * tx + block[rot + LANES + lane] * ty
              + block[rot + 2 * LANES + lane] * tz + block[origin + lane])
        by = (block[rot + 3 * LANES + lane] * tx + block[rot + 4 * LANES + lane] * ty
              + block[rot + 5 * LANES + lane] * tz + block[origin + LANES + lane])
        bz = (block[rot + 6 * LANES + lane] * tx + block[rot + 7 * LANES + lane] * ty
              + block[rot + 8 * LANES + lane] * tz + block[origin + 2 * LANES + lane])
        block[origin + lane] = bx
        block[origin + LANES + lane] = by
        block[origin + 2 * LANES + lane] = bz
    for i in range(6):
        p_i = origins + 3 * i * LANES
        v_col = (jac_row + i) * LANES
        z_col = (jac_row + 18 + i) * LANES
        step = 6 * LANES
        for lane in range(LANES):
            zx, zy = block[z_col + lane], block[z_col + step + lane]
            zz = block[z_col + 2 * step + lane]
            rx = block[origin + lane] - block[p_i + lane]
            ry = block[origin + LANES + lane] - block[p_i + LANES + lane]
            rz = block[origin + 2 * LANES + lane] - block[p_i + 2 * LANES + lane]
            block[v_col + lane] = zy * rz - zz * ry
            block[v_col + step + lane] = zz * rx - zx * rz
            block[v_col + 2 * step + lane] = zx * ry - zy * rx


# Rows of the lane block of _jacobian_kernel.
_THETA, _SIN, _COS, _JAC, _WORK = 0, 6, 12, 18, 54


@nb.njit(cache=True)
def _jacobian_kernel(q, cos_alpha, sin_alpha, a, d, offset, t_ball, out):
    block = np.zeros((_WORK + JACOBIAN_LANE_WORK_ROWS) * LANES)
    for first in range(0, q.shape[0], LANES):
        used = min(LANES, q.shape[0] - first)
        joint_trig_lanes(block, q, first, used, offset, _THETA, _SIN, _COS)
        jacobian_lanes(block, _SIN, _COS, _JAC, _WORK, cos_alpha, sin_alpha, a, d, t_ball)
        for lane in range(used):
            for r in range(6):
                for c in range(6):
                    out[first + lane, r, c] = block[(_JAC + 6 * r + c) * LANES + lane]


def ball_jacobian(robot: Robot, q_rad: np.ndarray) -> np.ndarray:
    """6x6 geometric Jacobian [v_ball; omega_hand] = J(q) q_dot, base frame.

    Args:
        robot: The arm.
        q_rad: Joint positions, array (6,) or (N, 6).

    Returns:
        Array (N, 6, 6), or (6, 6) for a single configuration.
    """
    robot.require_six_joints("the 6x6 ball Jacobian")
    q, single = as_batch(q_rad, (6,), "q_rad")
    out = np.empty((q.shape[0], 6, 6))
    _jacobian_kernel(q, *mdh_arrays(robot), robot.transform_ball_to_flange, out)
    return out[0] if single else out


def ball_pose_and_jacobian(robot: Robot, q_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ball pose (N, 4, 4) and Jacobian (N, 6, 6) (or (4, 4) and (6, 6) for a single q)."""
    return ball_pose(robot, q_rad), ball_jacobian(robot, q_rad)
