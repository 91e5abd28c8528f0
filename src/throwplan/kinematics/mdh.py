"""Forward kinematics of modified Denavit-Hartenberg (Craig) chains, batched and compiled.

Frame i is attached to link i with z_i along joint i's axis; the link transform is
T_{i-1,i} = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i) with theta_i = q_i + offset_i.
The world frame is the robot base frame (frame 0). The last joint's frame (6, or 7 on a
7R arm) is the flange; the ball frame is flange @ T_ball.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from throwplan._arrays import as_batch
from throwplan.robot import Robot


@nb.njit(cache=True, inline="always")
def _chain_frames(q, cos_alpha, sin_alpha, a, d, offset, out):
    """Write frames 1..n in the base frame for one configuration into out (n, 4, 4)."""
    r00, r01, r02 = 1.0, 0.0, 0.0
    r10, r11, r12 = 0.0, 1.0, 0.0
    r20, r21, r22 = 0.0, 0.0, 1.0
    px, py, pz = 0.0, 0.0, 0.0
    for i in range(out.shape[0]):
        ct = np.cos(q[i] + offset[i])
        st = np.sin(q[i] + offset[i])
        ca = cos_alpha[i]
        sa = sin_alpha[i]
        # Local transform rows: [ct, -st, 0, a], [st ca, ct ca, -sa, -sa d], [st sa, ct sa, ca, ca d]
        l00, l01, l02, l03 = ct, -st, 0.0, a[i]
        l10, l11, l12, l13 = st * ca, ct * ca, -sa, -sa * d[i]
        l20, l21, l22, l23 = st * sa, ct * sa, ca, ca * d[i]
        n00 = r00 * l00 + r01 * l10 + r02 * l20
        n01 = r00 * l01 + r01 * l11 + r02 * l21
        n02 = r00 * l02 + r01 * l12 + r02 * l22
        n10 = r10 * l00 + r11 * l10 + r12 * l20
        n11 = r10 * l01 + r11 * l11 + r12 * l21
        n12 = r10 * l02 + r11 * l12 + r12 * l22
        n20 = r20 * l00 + r21 * l10 + r22 * l20
        n21 = r20 * l01 + r21 * l11 + r22 * l21
        n22 = r20 * l02 + r21 * l12 + r22 * l22
        px, py, pz = (
            px + r00 * l03 + r01 * l13 + r02 * l23,
            py + r10 * l03 + r11 * l13 + r12 * l23,
            pz + r20 * l03 + r21 * l13 + r22 * l23,
        )
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = n00, n01, n02, n10, n11, n12, n20, n21, n22
        f = out[i]
        f[0, 0], f[0, 1], f[0, 2], f[0, 3] = r00, r01, r02, px
        f[1, 0], f[1, 1], f[1, 2], f[1, 3] = r10, r11, r12, py
        f[2, 0], f[2, 1], f[2, 2], f[2, 3] = r20, r21, r22, pz
        f[3, 0], f[3, 1], f[3, 2], f[3, 3] = 0.0, 0.0, 0.0, 1.0


@nb.njit(cache=True)
def _fk_kernel(q, cos_alpha, sin_alpha, a, d, offset, frames):
    for n in range(q.shape[0]):
        _chain_frames(q[n], cos_alpha, sin_alpha, a, d, offset, frames[n])


@nb.njit(cache=True)
def _ball_kernel(q, cos_alpha, sin_alpha, a, d, offset, t_ball, out):
    frames = np.empty((a.shape[0], 4, 4))
    flange = a.shape[0] - 1
    for n in range(q.shape[0]):
        _chain_frames(q[n], cos_alpha, sin_alpha, a, d, offset, frames)
        # flange @ T_ball written out: Numba's matrix product compiles its BLAS binding,
        # 5-6 s of a first run (docs/benchmarks.md), for a 4 x 4 product.
        for i in range(4):
            for j in range(4):
                out[n, i, j] = (frames[flange, i, 0] * t_ball[0, j]
                                + frames[flange, i, 1] * t_ball[1, j]
                                + frames[flange, i, 2] * t_ball[2, j]
                                + frames[flange, i, 3] * t_ball[3, j])


def mdh_arrays(robot: Robot) -> tuple[np.ndarray, ...]:
    """The MDH columns as the compiled kernels take them: cos(alpha), sin(alpha), a, d, offset.

    The twist cosines and sines are constants of the arm; the hot loops take them
    precomputed instead of calling cos and sin on them per configuration.
    """
    return (np.cos(robot.mdh_alpha_rad), np.sin(robot.mdh_alpha_rad), robot.mdh_a_m,
            robot.mdh_d_m, robot.mdh_theta_offset_rad)


def link_frames(robot: Robot, q_rad: np.ndarray) -> np.ndarray:
    """Frames 1..n (n = the flange: 6, or 7 on a 7R arm) in the base frame.

    Args:
        robot: The arm.
        q_rad: Joint positions, array (n,) or (N, n).

    Returns:
        Homogeneous transforms, array (N, n, 4, 4) (or (n, 4, 4) for a single q).
    """
    n = robot.n_joints
    q, single = as_batch(q_rad, (n,), "q_rad")
    frames = np.empty((q.shape[0], n, 4, 4))
    _fk_kernel(q, *mdh_arrays(robot), frames)
    return frames[0] if single else frames


def ball_pose(robot: Robot, q_rad: np.ndarray) -> np.ndarray:
    """Ball frame (flange @ T_ball) in the base frame, array (N, 4, 4) (or (4, 4))."""
    q, single = as_batch(q_rad, (robot.n_joints,), "q_rad")
    out = np.empty((q.shape[0], 4, 4))
    _ball_kernel(q, *mdh_arrays(robot), robot.transform_ball_to_flange, out)
    return out[0] if single else out
