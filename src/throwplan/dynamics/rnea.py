"""Rigid-body inverse dynamics (recursive Newton-Euler, Craig Sec. 6.5) on MDH chains.

tau = M(q) qdd + C(q, qd) qd + g(q), batched over (N, 6) states and compiled. Link i's
mass, centre of mass and inertia (about the centre of mass) are expressed in MDH frame i.
Gravity enters as a base acceleration of -g.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from throwplan._arrays import as_batch
from throwplan.errors import InputError
from throwplan.kinematics.mdh import mdh_arrays
from throwplan.robot import Robot

GRAVITY_M_S2 = np.array([0.0, 0.0, -9.81])
"""Gravity in the base (world) frame: z up."""


@nb.njit(cache=True)
def rnea_workspace():
    """Scratch memory for :func:`rnea_one`, allocated once per batch."""
    return np.empty((6, 3, 3)), np.empty((6, 3)), np.empty((6, 3)), np.empty((6, 3)), np.empty((3, 3))


@nb.njit(cache=True, inline="always")
def rnea_one(q, qd, qdd, cos_alpha, sin_alpha, a, d, offset, mass, com, inertia, gravity, tau,
             work):
    """Joint torques for one state, written into tau (6,). All arrays per the module doc.

    ``work`` comes from :func:`rnea_workspace`; the hot loops call this millions of times.
    """
    rot, pos, force, moment, vectors = work  # R_{i-1,i}; origin of frame i in frame i-1
    for i in range(6):
        ct, st = np.cos(q[i] + offset[i]), np.sin(q[i] + offset[i])
        ca, sa = cos_alpha[i], sin_alpha[i]
        rot[i, 0, 0], rot[i, 0, 1], rot[i, 0, 2] = ct, -st, 0.0
        rot[i, 1, 0], rot[i, 1, 1], rot[i, 1, 2] = st * ca, ct * ca, -sa
        rot[i, 2, 0], rot[i, 2, 1], rot[i, 2, 2] = st * sa, ct * sa, ca
        pos[i, 0], pos[i, 1], pos[i, 2] = a[i], -sa * d[i], ca * d[i]
    w, wd, vd = vectors[0], vectors[1], vectors[2]
    for i in range(3):
        w[i] = 0.0
        wd[i] = 0.0
        vd[i] = -gravity[i]
    for i in range(6):
        r = rot[i]
        p = pos[i]
        # Quantities of frame i-1 seen from frame i: R^T x.
        # v̇_i = R^T (ω̇ × p + ω × (ω × p) + v̇)
        wxp0 = w[1] * p[2] - w[2] * p[1]
        wxp1 = w[2] * p[0] - w[0] * p[2]
        wxp2 = w[0] * p[1] - w[1] * p[0]
        t0 = wd[1] * p[2] - wd[2] * p[1] + (w[1] * wxp2 - w[2] * wxp1) + vd[0]
        t1 = wd[2] * p[0] - wd[0] * p[2] + (w[2] * wxp0 - w[0] * wxp2) + vd[1]
        t2 = wd[0] * p[1] - wd[1] * p[0] + (w[0] * wxp1 - w[1] * wxp0) + vd[2]
        vd0 = r[0, 0] * t0 + r[1, 0] * t1 + r[2, 0] * t2
        vd1 = r[0, 1] * t0 + r[1, 1] * t1 + r[2, 1] * t2
        vd2 = r[0, 2] * t0 + r[1, 2] * t1 + r[2, 2] * t2
        rw0 = r[0, 0] * w[0] + r[1, 0] * w[1] + r[2, 0] * w[2]
        rw1 = r[0, 1] * w[0] + r[1, 1] * w[1] + r[2, 1] * w[2]
        rw2 = r[0, 2] * w[0] + r[1, 2] * w[1] + r[2, 2] * w[2]
        rwd0 = r[0, 0] * wd[0] + r[1, 0] * wd[1] + r[2, 0] * wd[2]
        rwd1 = r[0, 1] * wd[0] + r[1, 1] * wd[1] + r[2, 1] * wd[2]
        rwd2 = r[0, 2] * wd[0] + r[1, 2] * wd[1] + r[2, 2] * wd[2]
        # ω_i = R^T ω + qd z;  ω̇_i = R^T ω̇ + (R^T ω) × qd z + qdd z
        w[0], w[1], w[2] = rw0, rw1, rw2 + qd[i]
        wd[0] = rwd0 + rw1 * qd[i]
        wd[1] = rwd1 - rw0 * qd[i]
        wd[2] = rwd2 + qdd[i]
        vd[0], vd[1], vd[2] = vd0, vd1, vd2
        c = com[i]
        wxc0 = w[1] * c[2] - w[2] * c[1]
        wxc1 = w[2] * c[0] - w[0] * c[2]
        wxc2 = w[0] * c[1] - w[1] * c[0]
        ac0 = wd[1] * c[2] - wd[2] * c[1] + (w[1] * wxc2 - w[2] * wxc1) + vd[0]
        ac1 = wd[2] * c[0] - wd[0] * c[2] + (w[2] * wxc0 - w[0] * wxc2) + vd[1]
        ac2 = wd[0] * c[1] - wd[1] * c[0] + (w[0] * wxc1 - w[1] * wxc0) + vd[2]
        m = mass[i]
        force[i, 0], force[i, 1], force[i, 2] = m * ac0, m * ac1, m * ac2
        inn = inertia[i]
        iw0 = inn[0, 0] * w[0] + inn[0, 1] * w[1] + inn[0, 2] * w[2]
        iw1 = inn[1, 0] * w[0] + inn[1, 1] * w[1] + inn[1, 2] * w[2]
        iw2 = inn[2, 0] * w[0] + inn[2, 1] * w[1] + inn[2, 2] * w[2]
        moment[i, 0] = inn[0, 0] * wd[0] + inn[0, 1] * wd[1] + inn[0, 2] * wd[2] + (w[1] * iw2 - w[2] * iw1)
        moment[i, 1] = inn[1, 0] * wd[0] + inn[1, 1] * wd[1] + inn[1, 2] * wd[2] + (w[2] * iw0 - w[0] * iw2)
        moment[i, 2] = inn[2, 0] * wd[0] + inn[2, 1] * wd[1] + inn[2, 2] * wd[2] + (w[0] * iw1 - w[1] * iw0)
    f0, f1, f2 = 0.0, 0.0, 0.0  # f_{i+1} expressed in frame i
    n0, n1, n2 = 0.0, 0.0, 0.0
    for i in range(5, -1, -1):
        c = com[i]
        fi0, fi1, fi2 = force[i, 0], force[i, 1], force[i, 2]
        if i < 5:
            r = rot[i + 1]
            p = pos[i + 1]
            rf0 = r[0, 0] * f0 + r[0, 1] * f1 + r[0, 2] * f2
            rf1 = r[1, 0] * f0 + r[1, 1] * f1 + r[1, 2] * f2
            rf2 = r[2, 0] * f0 + r[2, 1] * f1 + r[2, 2] * f2
            rn0 = r[0, 0] * n0 + r[0, 1] * n1 + r[0, 2] * n2
            rn1 = r[1, 0] * n0 + r[1, 1] * n1 + r[1, 2] * n2
            rn2 = r[2, 0] * n0 + r[2, 1] * n1 + r[2, 2] * n2
            pf0 = p[1] * rf2 - p[2] * rf1
            pf1 = p[2] * rf0 - p[0] * rf2
            pf2 = p[0] * rf1 - p[1] * rf0
        else:
            rf0 = rf1 = rf2 = 0.0
            rn0 = rn1 = rn2 = 0.0
            pf0 = pf1 = pf2 = 0.0
        n0 = moment[i, 0] + rn0 + (c[1] * fi2 - c[2] * fi1) + pf0
        n1 = moment[i, 1] + rn1 + (c[2] * fi0 - c[0] * fi2) + pf1
        n2 = moment[i, 2] + rn2 + (c[0] * fi1 - c[1] * fi0) + pf2
        f0, f1, f2 = fi0 + rf0, fi1 + rf1, fi2 + rf2
        tau[i] = n2


@nb.njit(cache=True)
def _rnea_kernel(q, qd, qdd, cos_alpha, sin_alpha, a, d, offset, mass, com, inertia, gravity,
                 out):
    work = rnea_workspace()
    for n in range(q.shape[0]):
        rnea_one(q[n], qd[n], qdd[n], cos_alpha, sin_alpha, a, d, offset, mass, com, inertia,
                 gravity, out[n], work)


def dynamics_arrays(robot: Robot) -> tuple[np.ndarray, ...]:
    """The arrays the compiled kernels take: :func:`mdh_arrays`, then mass, com, inertia."""
    return (*mdh_arrays(robot), robot.link_mass_kg, robot.link_com_m, robot.link_inertia_kg_m2)


def inverse_dynamics(robot: Robot, q_rad, qd_rad_s, qdd_rad_s2, gravity_m_s2=GRAVITY_M_S2):
    """Joint torques tau = M(q) qdd + C(q, qd) qd + g(q).

    Args:
        robot: The arm.
        q_rad: Joint positions, array (6,) or (N, 6).
        qd_rad_s: Joint velocities, same shape.
        qdd_rad_s2: Joint accelerations, same shape.
        gravity_m_s2: Gravity vector in the base frame, (3,).

    Returns:
        Torques in N*m, array (N, 6) (or (6,) for single states).
    """
    q, single = as_batch(q_rad, (6,), "q_rad")
    qd, _ = as_batch(qd_rad_s, (6,), "qd_rad_s")
    qdd, _ = as_batch(qdd_rad_s2, (6,), "qdd_rad_s2")
    gravity, _ = as_batch(gravity_m_s2, (3,), "gravity_m_s2")
    if not (q.shape == qd.shape == qdd.shape):
        raise InputError(
            "q_rad, qd_rad_s and qdd_rad_s2 must have the same shape, got "
            f"{q.shape}, {qd.shape}, {qdd.shape}"
        )
    out = np.empty_like(q)
    _rnea_kernel(q, qd, qdd, *dynamics_arrays(robot), gravity[0], out)
    return out[0] if single else out
