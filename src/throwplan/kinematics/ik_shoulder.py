"""Closed-form inverse kinematics of 6R arms with a spherical shoulder whose axes 5 and 6
meet: a Franka Panda with joint 7 held (:func:`throwplan.robot.lock_joint`).

The conditions, in MDH rows (Craig): axes 1, 2, 3 meet in the shoulder point S
(a_0 = a_1 = d_2 = a_2 = 0, sin alpha_1, sin alpha_2 != 0), axes 5 and 6 meet in the
wrist point W (a_5 = 0, sin alpha_5 != 0). The derivation is that of the 7R Panda-type
solver with q7 given (:mod:`throwplan.kinematics.ik_redundant`, the oracle of this
kernel's tests), frame 6 being the flange: W = o6 - d6 z6 is fixed in frame 4, so
|W - S|^2 = A cos(theta_4) + B sin(theta_4) + C (two elbow branches); the rotations R_03
carrying W - S's frame-3 coordinates onto W - S are Rot(w, phi) R_a, and axis 5 making
the twist alpha_5 with axis 6 is linear in cos(phi), sin(phi) (two branches); R_03 then
gives theta_1..theta_3 (two Euler branches) and the rest theta_5, theta_6. Slot
g = 4 i4 + 2 i_phi + i_euler.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from throwplan._jit import NO_RUNTIME
from throwplan.kinematics._vecmath import (
    atan2_select,
    mat3_product,
    mat3_transpose_product,
    mat3_vector,
    rx_rz,
)
from throwplan.kinematics.ik_common import (
    ELBOW_SINGULAR,
    REACH_TOL,
    SHOULDER_SINGULAR,
    SINGULAR_TOL,
    WRIST_SINGULAR,
    branch_pair,
    flange_of,
    place_angle,
    twist_table,
    write_branch,
    write_unreachable,
)


_IDENTITY = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


@nb.njit(cache=True, inline="always")
def _frame_of(v):
    """Columns [v, p, v x p] (row-major 9-tuple) with p a unit perpendicular of unit v."""
    if abs(v[0]) < 0.9:
        hx, hy, hz = 1.0, 0.0, 0.0
    else:
        hx, hy, hz = 0.0, 1.0, 0.0
    px, py, pz = v[1] * hz - v[2] * hy, v[2] * hx - v[0] * hz, v[0] * hy - v[1] * hx
    norm = math.sqrt(px * px + py * py + pz * pz)
    px, py, pz = px / norm, py / norm, pz / norm
    qx, qy, qz = v[1] * pz - v[2] * py, v[2] * px - v[0] * pz, v[0] * py - v[1] * px
    return (v[0], px, qx, v[1], py, qy, v[2], pz, qz)


@nb.njit(cache=True, inline="always")
def _rotation_about(w, c, s):
    """Rot(w, phi) as a row-major 9-tuple from cos and sin of phi (unit w)."""
    t = 1.0 - c
    x, y, z = w
    return (c + t * x * x, t * x * y - s * z, t * x * z + s * y,
            t * x * y + s * z, c + t * y * y, t * y * z - s * x,
            t * x * z - s * y, t * y * z + s * x, c + t * z * z)


@nb.njit(cache=True, error_model="numpy", **NO_RUNTIME)
def _ik_shoulder_kernel(t_ball, pinned, ik, q_out, flags_out, reach_out, workspace):
    """All branches of every ball pose (N, 4, 4) into q_out (N, S, 6), flags_out (N, S) and
    reach_out (N,); ``pinned[n] >= 0`` makes reach_out that slot's branch's own."""
    n_shift = q_out.shape[1] // 8
    t_ball_inv, alpha, a, d, offset = ik.t_ball_inv, ik.alpha, ik.a, ik.d, ik.offset
    lower, upper, nrep = ik.lower, ik.upper, ik.nrep
    ca, sa = twist_table(alpha, workspace.twist)
    flange = workspace.flange
    angles = workspace.block  # scratch: 8 branches x 6 angles
    shoulder = (0.0, -sa[0] * d[0], ca[0] * d[0])
    # W in frame 4 (v) and W - S's frame-3 part that theta_4 does not turn (c3).
    vx, vy, vz = a[4], -sa[4] * d[4], ca[4] * d[4] + d[3]
    c3 = (a[3], 0.0, d[2])
    cpx, cpy, cpz = a[3], sa[3] * d[2], ca[3] * d[2]  # Rx(alpha_3)^T c3
    coef_a = 2.0 * (cpx * vx + cpy * vy)
    coef_b = 2.0 * (cpy * vx - cpx * vy)
    coef_c = c3[0] * c3[0] + c3[2] * c3[2] + vx * vx + vy * vy + vz * vz + 2.0 * cpz * vz
    rho4 = math.hypot(coef_a, coef_b)
    base4 = math.atan2(coef_b, coef_a)
    rx3 = rx_rz(ca[3], sa[3], 1.0, 0.0)
    z5_in_4 = (0.0, -sa[4], ca[4])
    for n in range(t_ball.shape[0]):
        f = flange_of(t_ball[n], t_ball_inv, flange)
        r06 = (f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8])
        z6 = (f[2], f[5], f[8])
        wx = f[9] - d[5] * z6[0] - shoulder[0]
        wy = f[10] - d[5] * z6[1] - shoulder[1]
        wz = f[11] - d[5] * z6[2] - shoulder[2]
        w_norm = math.sqrt(wx * wx + wy * wy + wz * wz)
        pinned_group = pinned[n] // n_shift if pinned[n] >= 0 else -1
        best = -np.inf
        pinned_reach = -np.inf
        c4arg, s4_abs, margin4 = branch_pair((w_norm * w_norm - coef_c) / rho4)
        elbow_flag = ELBOW_SINGULAR if margin4 < SINGULAR_TOL else np.uint8(0)
        delta4 = atan2_select(s4_abs, c4arg)
        w = (wx / w_norm, wy / w_norm, wz / w_norm) if w_norm > 1e-300 else (1.0, 0.0, 0.0)
        frame_w = _frame_of(w)
        for i4 in range(2):
            theta4 = base4 + delta4 if i4 == 0 else base4 - delta4
            c4, s4 = math.cos(theta4), math.sin(theta4)
            r34 = rx_rz(ca[3], sa[3], c4, s4)
            turned = mat3_vector(rx3, (c4 * vx - s4 * vy, s4 * vx + c4 * vy, vz))
            ux, uy, uz = c3[0] + turned[0], c3[1] + turned[1], c3[2] + turned[2]
            u_norm = math.sqrt(ux * ux + uy * uy + uz * uz)
            u = (ux / u_norm, uy / u_norm, uz / u_norm) if u_norm > 1e-300 else (1.0, 0.0, 0.0)
            # R_a = F(w) F(u)^T carries u onto w.
            r_a = mat3_product(frame_w, mat3_transpose_product(_frame_of(u), _IDENTITY))
            z5 = mat3_vector(r_a, mat3_vector(r34, z5_in_4))
            c_par = z5[0] * w[0] + z5[1] * w[1] + z5[2] * w[2]
            perp = (z5[0] - c_par * w[0], z5[1] - c_par * w[1], z5[2] - c_par * w[2])
            cross = (w[1] * z5[2] - w[2] * z5[1], w[2] * z5[0] - w[0] * z5[2],
                     w[0] * z5[1] - w[1] * z5[0])
            p = perp[0] * z6[0] + perp[1] * z6[1] + perp[2] * z6[2]
            q = cross[0] * z6[0] + cross[1] * z6[1] + cross[2] * z6[2]
            k = ca[5] - c_par * (w[0] * z6[0] + w[1] * z6[1] + w[2] * z6[2])
            rho_phi = math.hypot(p, q)
            argument = k / rho_phi if rho_phi > 1e-300 else (0.0 if abs(k) < 1e-300 else np.inf)
            cphi_arg, sphi_abs, margin_phi = branch_pair(argument)
            phi_flag = ELBOW_SINGULAR if margin_phi < SINGULAR_TOL else np.uint8(0)
            base_phi = math.atan2(q, p)
            delta_phi = atan2_select(sphi_abs, cphi_arg)
            for i_phi in range(2):
                phi = base_phi + delta_phi if i_phi == 0 else base_phi - delta_phi
                r03 = mat3_product(_rotation_about(w, math.cos(phi), math.sin(phi)), r_a)
                m = mat3_transpose_product(rx_rz(ca[0], sa[0], 1.0, 0.0), r03)
                # Rz(t1) Rx(alpha_1) Rz(t2) Rx(alpha_2) Rz(t3) = m: cos t2 from m e_z's z.
                cos2 = (ca[1] * ca[2] - m[8]) / (sa[1] * sa[2])
                cos2, sin2_abs, margin2 = branch_pair(cos2)
                for i_e in range(2):
                    g = 4 * i4 + 2 * i_phi + i_e
                    base = g * n_shift
                    reach = min(margin4, min(margin_phi, margin2))
                    best = max(best, reach)
                    if g == pinned_group:
                        pinned_reach = reach
                    if margin4 < -REACH_TOL or margin_phi < -REACH_TOL or margin2 < -REACH_TOL:
                        write_unreachable(q_out, flags_out, n, base, base + n_shift)
                        continue
                    sin2 = sin2_abs if i_e == 0 else -sin2_abs
                    x = sa[2] * sin2
                    y = -sa[2] * ca[1] * cos2 - ca[2] * sa[1]
                    shoulder_flag = SHOULDER_SINGULAR if math.hypot(x, y) < SINGULAR_TOL else (
                        np.uint8(0))
                    theta1 = atan2_select(m[5], m[2]) - atan2_select(y, x)
                    x2 = sa[1] * sin2
                    y2 = sa[1] * cos2 * ca[2] + ca[1] * sa[2]
                    theta3 = atan2_select(y2, x2) - atan2_select(m[7], m[6])
                    theta2 = atan2_select(sin2, cos2)
                    r04 = mat3_product(r03, r34)
                    m56 = mat3_transpose_product(rx_rz(ca[4], sa[4], 1.0, 0.0),
                                                 mat3_transpose_product(r04, r06))
                    wrist_flag = WRIST_SINGULAR if math.hypot(m56[2], m56[5]) < SINGULAR_TOL else (
                        np.uint8(0))
                    theta5 = atan2_select(m56[5], m56[2]) - math.atan2(-sa[5], 0.0)
                    theta6 = math.atan2(sa[5], 0.0) - atan2_select(m56[7], m56[6])
                    row = 6 * g
                    angles[row] = place_angle(theta1, offset[0], lower[0])
                    angles[row + 1] = place_angle(theta2, offset[1], lower[1])
                    angles[row + 2] = place_angle(theta3, offset[2], lower[2])
                    angles[row + 3] = place_angle(theta4, offset[3], lower[3])
                    angles[row + 4] = place_angle(theta5, offset[4], lower[4])
                    angles[row + 5] = place_angle(theta6, offset[5], lower[5])
                    flag = shoulder_flag | elbow_flag | phi_flag | wrist_flag
                    write_branch(angles, row, flag, upper, nrep, q_out, flags_out, n, base)
        reach_out[n] = pinned_reach if pinned_group >= 0 else best
