"""Rigid-body inverse dynamics (recursive Newton-Euler, Craig Sec. 6.5) on MDH chains.

tau = M(q) qdd + C(q, qd) qd + g(q), batched over (N, n) states of an n-joint arm and compiled. Link i's
mass, centre of mass and inertia (about the centre of mass) are expressed in MDH frame i.
Gravity enters as a base acceleration of -g.
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from throwplan._arrays import as_batch
from throwplan._lanes import LANES
from throwplan.errors import InputError
from throwplan.kinematics._vecmath import joint_trig_lanes
from throwplan.kinematics.mdh import mdh_arrays
from throwplan.robot import Robot

GRAVITY_M_S2 = np.array([0.0, 0.0, -9.81])
"""Gravity in the base (world) frame: z up."""


def rnea_lane_work_rows(n: int) -> int:
    """Scratch rows :func:`rnea_lanes` needs for n joints: the running w, wd, vd (9) and
    every link's force and moment (6 n)."""
    return 9 + 6 * n


RNEA_LANE_WORK_ROWS = rnea_lane_work_rows(6)
"""Scratch rows :func:`rnea_lanes` needs for a 6R arm."""


@nb.njit(cache=True, inline="always")
def rnea_lanes(block, n, sin_row, cos_row, qd_row, qdd_row, tau_row, work_row, cos_alpha,
               sin_alpha, a, d, mass, com, inertia, gravity):
    """Joint torques of every lane of a lane block (:mod:`throwplan._lanes`), n joints.

    The n rows from ``sin_row`` and ``cos_row`` hold sin and cos of theta_i = q_i +
    offset_i, those from ``qd_row`` and ``qdd_row`` the rates and accelerations; the
    torques go into the n rows from ``tau_row``. ``work_row`` is the first of
    :func:`rnea_lane_work_rows` scratch rows. Inlined, a literal n compiles as a constant.
    """
    kin, links = work_row * LANES, (work_row + 9) * LANES
    g0, g1, g2 = -gravity[0], -gravity[1], -gravity[2]
    for lane in range(LANES):
        for k in range(6):
            block[kin + k * LANES + lane] = 0.0
        block[kin + 6 * LANES + lane] = g0
        block[kin + 7 * LANES + lane] = g1
        block[kin + 8 * LANES + lane] = g2
    # Forward pass: frame i-1's angular velocity w, angular acceleration wd and linear
    # acceleration vd, in frame i-1, become frame i's.
    for i in range(n):
        # R = R_{i-1,i} = Rx(alpha) Rz(theta); p = origin of frame i in frame i-1.
        ca, sa = cos_alpha[i], sin_alpha[i]
        p0, p1, p2 = a[i], -sa * d[i], ca * d[i]
        c0, c1, c2 = com[i, 0], com[i, 1], com[i, 2]
        m = mass[i]
        i00, i01, i02 = inertia[i, 0, 0], inertia[i, 0, 1], inertia[i, 0, 2]
        i10, i11, i12 = inertia[i, 1, 0], inertia[i, 1, 1], inertia[i, 1, 2]
        i20, i21, i22 = inertia[i, 2, 0], inertia[i, 2, 1], inertia[i, 2, 2]
        ct_i, st_i = (cos_row + i) * LANES, (sin_row + i) * LANES
        qd_i, qdd_i = (qd_row + i) * LANES, (qdd_row + i) * LANES
        link = links + 6 * i * LANES
        for lane in range(LANES):
            w0, w1, w2 = block[kin + lane], block[kin + LANES + lane], block[kin + 2 * LANES + lane]
            wd0, wd1, wd2 = (block[kin + 3 * LANES + lane], block[kin + 4 * LANES + lane],
                             block[kin + 5 * LANES + lane])
            vd0, vd1, vd2 = (block[kin + 6 * LANES + lane], block[kin + 7 * LANES + lane],
                             block[kin + 8 * LANES + lane])
            ct, st = block[ct_i + lane], block[st_i + lane]
            # vd_i = R^T (wd x p + w x (w x p) + vd)
            wxp0 = w1 * p2 - w2 * p1
            wxp1 = w2 * p0 - w0 * p2
            wxp2 = w0 * p1 - w1 * p0
            t0 = wd1 * p2 - wd2 * p1 + (w1 * wxp2 - w2 * wxp1) + vd0
            t1 = wd2 * p0 - wd0 * p2 + (w2 * wxp0 - w0 * wxp2) + vd1
            t2 = wd0 * p1 - wd1 * p0 + (w0 * wxp1 - w1 * wxp0) + vd2
            # R^T x = [ct x0 + st (ca x1 + sa x2), -st x0 + ct (ca x1 + sa x2), ca x2 - sa x1]
            u = ca * t1 + sa * t2
            vd0, vd1, vd2 = ct * t0 + st * u, ct * u - st * t0, ca * t2 - sa * t1
            u = ca * w1 + sa * w2
            rw0, rw1, rw2 = ct * w0 + st * u, ct * u - st * w0, ca * w2 - sa * w1
            u = ca * wd1 + sa * wd2
            rwd0, rwd1, rwd2 = ct * wd0 + st * u, ct * u - st * wd0, ca * wd2 - sa * wd1
            # w_i = R^T w + qd z;  wd_i = R^T wd + (R^T w) x qd z + qdd z
            rate = block[qd_i + lane]
            w0, w1, w2 = rw0, rw1, rw2 + rate
            wd0, wd1, wd2 = rwd0 + rw1 * rate, rwd1 - rw0 * rate, rwd2 + block[qdd_i + lane]
            # Link i's force m (wd x c + w x (w x c) + vd) and moment I wd + w x I w.
            wxc0 = w1 * c2 - w2 * c1
            wxc1 = w2 * c0 - w0 * c2
            wxc2 = w0 * c1 - w1 * c0
            block[link + lane] = m * (wd1 * c2 - wd2 * c1 + (w1 * wxc2 - w2 * wxc1) + vd0)
            block[link + LANES + lane] = m * (wd2 * c0 - wd0 * c2 + (w2 * wxc0 - w0 * wxc2) + vd1)
            block[link + 2 * LANES + lane] = m * (wd0 * c1 - wd1 * c0 + (w0 * wxc1 - w1 * wxc0)
                                                  + vd2)
            iw0 = i00 * w0 + i01 * w1 + i02 * w2
            iw1 = i10 * w0 + i11 * w1 + i12 * w2
            iw2 = i20 * w0 + i21 * w1 + i22 * w2
            block[link + 3 * LANES + lane] = (i00 * wd0 + i01 * wd1 + i02 * wd2
                                              + (w1 * iw2 - w2 * iw1))
            block[link + 4 * LANES + lane] = (i10 * wd0 + i11 * wd1 + i12 * wd2
                                              + (w2 * iw0 - w0 * iw2))
            block[link + 5 * LANES + lane] = (i20 * wd0 + i21 * wd1 + i22 * wd2
                                              + (w0 * iw1 - w1 * iw0))
            block[kin + lane], block[kin + LANES + lane], block[kin + 2 * LANES + lane] = w0, w1, w2
            block[kin + 3 * LANES + lane] = wd0
            block[kin + 4 * LANES + lane] = wd1
            block[kin + 5 * LANES + lane] = wd2
            block[kin + 6 * LANES + lane] = vd0
            block[kin + 7 * LANES + lane] = vd1
            block[kin + 8 * LANES + lane] = vd2
    # Backward pass: the running f_{i+1} and n_{i+1} (in frame i) replace w and wd.
    for lane in range(LANES):
        for k in range(6):
            block[kin + k * LANES + lane] = 0.0
    for i in range(n - 1, -1, -1):
        c0, c1, c2 = com[i, 0], com[i, 1], com[i, 2]
        # The last link has no successor: R = I and p = 0 act on f = n = 0.
        last = i == n - 1
        nxt = i if last else i + 1
        ca, sa = (1.0, 0.0) if last else (cos_alpha[i + 1], sin_alpha[i + 1])
        p0, p1, p2 = (0.0, 0.0, 0.0) if last else (a[i + 1], -sa * d[i + 1], ca * d[i + 1])
        ct_n, st_n = (cos_row + nxt) * LANES, (sin_row + nxt) * LANES
        link = links + 6 * i * LANES
        tau_i = (tau_row + i) * LANES
        for lane in range(LANES):
            f0, f1, f2 = block[kin + lane], block[kin + LANES + lane], block[kin + 2 * LANES + lane]
            n0, n1, n2 = (block[kin + 3 * LANES + lane], block[kin + 4 * LANES + lane],
                          block[kin + 5 * LANES + lane])
            ct, st = block[ct_n + lane], block[st_n + lane]
            fi0 = block[link + lane]
            fi1 = block[link + LANES + lane]
            fi2 = block[link + 2 * LANES + lane]
            # R x with R = R_{i,i+1}: [ct x0 - st x1, ca u - sa x2, sa u + ca x2],
            # u = st x0 + ct x1; p = origin of frame i+1 in frame i.
            u = st * f0 + ct * f1
            rf0, rf1, rf2 = ct * f0 - st * f1, ca * u - sa * f2, sa * u + ca * f2
            u = st * n0 + ct * n1
            rn0, rn1, rn2 = ct * n0 - st * n1, ca * u - sa * n2, sa * u + ca * n2
            pf0 = p1 * rf2 - p2 * rf1
            pf1 = p2 * rf0 - p0 * rf2
            pf2 = p0 * rf1 - p1 * rf0
            n0 = block[link + 3 * LANES + lane] + rn0 + (c1 * fi2 - c2 * fi1) + pf0
            n1 = block[link + 4 * LANES + lane] + rn1 + (c2 * fi0 - c0 * fi2) + pf1
            n2 = block[link + 5 * LANES + lane] + rn2 + (c0 * fi1 - c1 * fi0) + pf2
            block[kin + lane] = fi0 + rf0
            block[kin + LANES + lane] = fi1 + rf1
            block[kin + 2 * LANES + lane] = fi2 + rf2
            block[kin + 3 * LANES + lane] = n0
            block[kin + 4 * LANES + lane] = n1
            block[kin + 5 * LANES + lane] = n2
            block[tau_i + lane] = n2


@nb.njit(cache=True)
def _rnea_kernel(q, qd, qdd, cos_alpha, sin_alpha, a, d, offset, mass, com, inertia, gravity,
                 out):
    """Torques (N, n) of the states (N, n) into ``out``, LANES states per lane block."""
    n = q.shape[1]
    # The block's rows: theta, sin, cos, qd, qdd and tau (n each), then the scratch.
    theta_row, sin_row, cos_row, qd_row, qdd_row, tau_row = 0, n, 2 * n, 3 * n, 4 * n, 5 * n
    work_row = 6 * n
    block = np.zeros((work_row + 9 + 6 * n) * LANES)
    for first in range(0, q.shape[0], LANES):
        used = min(LANES, q.shape[0] - first)
        for lane in range(used):
            for j in range(n):
                block[(qd_row + j) * LANES + lane] = qd[first + lane, j]
                block[(qdd_row + j) * LANES + lane] = qdd[first + lane, j]
        joint_trig_lanes(block, q, first, used, offset, theta_row, sin_row, cos_row)
        rnea_lanes(block, n, sin_row, cos_row, qd_row, qdd_row, tau_row, work_row, cos_alpha,
                   sin_alpha, a, d, mass, com, inertia, gravity)
        for lane in range(used):
            for j in range(n):
                out[first + lane, j] = block[(tau_row + j) * LANES + lane]


class DynamicsArrays(NamedTuple):
    """The arrays the compiled kernels take: :func:`mdh_arrays`' five, then the links'
    masses (6,), centres of mass (6, 3) and inertias (6, 3, 3)."""

    ca: np.ndarray
    sa: np.ndarray
    a: np.ndarray
    d: np.ndarray
    offset: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray


def dynamics_arrays(robot: Robot) -> DynamicsArrays:
    """The robot's :class:`DynamicsArrays`."""
    return DynamicsArrays(*mdh_arrays(robot), robot.link_mass_kg, robot.link_com_m,
                          robot.link_inertia_kg_m2)


def inverse_dynamics(robot: Robot, q_rad, qd_rad_s, qdd_rad_s2, gravity_m_s2=GRAVITY_M_S2):
    """Joint torques tau = M(q) qdd + C(q, qd) qd + g(q), for an arm of any joint count n.

    Args:
        robot: The arm.
        q_rad: Joint positions, array (n,) or (N, n).
        qd_rad_s: Joint velocities, same shape.
        qdd_rad_s2: Joint accelerations, same shape.
        gravity_m_s2: Gravity vector in the base frame, (3,).

    Returns:
        Torques in N*m, array (N, n) (or (n,) for single states).
    """
    n = robot.n_joints
    q, single = as_batch(q_rad, (n,), "q_rad")
    qd, _ = as_batch(qd_rad_s, (n,), "qd_rad_s")
    qdd, _ = as_batch(qdd_rad_s2, (n,), "qdd_rad_s2")
    gravity, _ = as_batch(gravity_m_s2, (3,), "gravity_m_s2")
    if not (q.shape == qd.shape == qdd.shape):
        raise InputError(
            "q_rad, qd_rad_s and qdd_rad_s2 must have the same shape, got "
            f"{q.shape}, {qd.shape}, {qdd.shape}"
        )
    out = np.empty_like(q)
    _rnea_kernel(q, qd, qdd, *dynamics_arrays(robot), gravity[0], out)
    return out[0] if single else out
