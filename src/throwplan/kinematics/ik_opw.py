"""Closed-form inverse kinematics of spherical-wrist arms whose axes 2 and 3 are parallel,
with any shoulder offset: the OPW-type industrial arms (KUKA, ABB, Fanuc, Staubli ...).

The conditions, in MDH rows (Craig): a spherical wrist (a_4 = d_5 = a_5 = 0, sin alpha_4,
sin alpha_5 != 0), axes 2 and 3 parallel (sin alpha_2 = 0) and axis 2 not parallel to axis
1 (sin alpha_1 != 0); a_1 (the shoulder offset), a_0, every d and the elbow offset
(a_3, d_4 with any alpha_3) are free. Eight branches, slot g = 4 i1 + 2 i3 + i5:

1. **Shoulder (q1).** The wrist centre w = o6 - d6 z6 keeps a constant height c_n =
   d2 + c_2 (d3 + c_3 d4) (c_k = cos(alpha_k)) along axis 2's direction n(q1), the
   argument of :mod:`throwplan.kinematics.ik_parallel`'s shoulder: theta_1 = phi + beta
   or phi + pi - beta with sin(beta) = (c_n - cos(alpha_1) w_z) / (sin(alpha_1) rho).
2. **Elbow (q2, q3).** In the frame of joint 2 before its rotation, w lies at
   a_2 + L (cos, sin)(theta_3 + beta_3) turned by theta_2 (in-plane), with the forearm's
   length L = |(a_3, sin(alpha_3) d_4)| and angle beta_3: the law of cosines gives
   theta_3 = +/- acos(...) - beta_3, then theta_2.
3. **Wrist (q4, q5, q6).** M = (R_03 Rx(alpha_3))^T R_06 = Rz(q4) Rx(a4) Rz(q5) Rx(a5) Rz(q6):
   cos(theta_5) from M_22, |sin(theta_5)| from M's third column, theta_4 from it, and
   theta_6 from the residual rotation (exact whatever theta_4 is: at the wrist
   singularity, where only theta_4 + theta_6 is fixed, theta_4 = 0 is returned).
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
    rx_rz,
)
from throwplan.kinematics.ik_common import (
    ELBOW_SINGULAR,
    REACH_TOL,
    SINGULAR_TOL,
    WRIST_SINGULAR,
    branch_pair,
    flange_of,
    place_angle,
    shoulder_pair,
    twist_table,
    write_branch,
    write_unreachable,
)
from throwplan.kinematics.ik_parallel import _compose, _inverse, _mdh


@nb.njit(cache=True, error_model="numpy", **NO_RUNTIME)
def _ik_opw_kernel(t_ball, pinned, ik, q_out, flags_out, reach_out, workspace):
    """All branches of every ball pose (N, 4, 4) into q_out (N, S, 6), flags_out (N, S) and
    reach_out (N,); ``pinned[n] >= 0`` makes reach_out that slot's branch's own."""
    n_shift = q_out.shape[1] // 8
    t_ball_inv, alpha, a, d, offset = ik.t_ball_inv, ik.alpha, ik.a, ik.d, ik.offset
    lower, upper, nrep = ik.lower, ik.upper, ik.nrep
    ca, sa = twist_table(alpha, workspace.twist)
    c_n = d[1] + ca[2] * (d[2] + ca[3] * d[3])
    forearm = math.hypot(a[3], sa[3] * d[3])
    beta3 = math.atan2(-sa[3] * d[3], a[3])
    flange = workspace.flange
    angles = workspace.block  # scratch: 8 branches x 6 angles
    for n in range(t_ball.shape[0]):
        f = flange_of(t_ball[n], t_ball_inv, flange)
        w = (f[9] - d[5] * f[2], f[10] - d[5] * f[5], f[11] - d[5] * f[8])  # wrist centre
        cphi, sphi, sb, cb_abs, margin1, shoulder_flag = shoulder_pair(w, ca, sa, a, d, c_n)
        pinned_group = pinned[n] // n_shift if pinned[n] >= 0 else -1
        best = -np.inf
        pinned_reach = -np.inf
        rotation = (f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8])
        for i1 in range(2):
            cb = cb_abs if i1 == 0 else -cb_abs
            c1 = cphi * cb - sphi * sb
            s1 = sphi * cb + cphi * sb
            b_frame = _compose(_mdh(ca[0], sa[0], a[0], c1, s1, d[0]),
                               _mdh(ca[1], sa[1], a[1], 1.0, 0.0, 0.0))
            b_inv = _inverse(b_frame)
            # The wrist centre in the frame of joint 2 before its rotation.
            px = b_inv[0] * w[0] + b_inv[1] * w[1] + b_inv[2] * w[2] + b_inv[9]
            py = b_inv[3] * w[0] + b_inv[4] * w[1] + b_inv[5] * w[2] + b_inv[10]
            c3b = (px * px + py * py - a[2] * a[2] - forearm * forearm) / (2.0 * a[2] * forearm)
            elbow_flag = ELBOW_SINGULAR if abs(c3b) > 1.0 - 1e-12 else np.uint8(0)
            c3b, s3b_abs, margin3 = branch_pair(c3b)
            to_w = atan2_select(py, px)
            t3b = atan2_select(s3b_abs, c3b)
            lean = atan2_select(ca[2] * forearm * s3b_abs, a[2] + forearm * c3b)
            theta1 = atan2_select(s1, c1)
            for i3 in range(2):
                t3 = (t3b if i3 == 0 else -t3b) - beta3
                theta2 = to_w - lean if i3 == 0 else to_w + lean
                c2, s2 = math.cos(theta2), math.sin(theta2)
                c3, s3 = math.cos(t3), math.sin(t3)
                r_b = mat3_product(mat3_product(mat3_product(rx_rz(ca[0], sa[0], c1, s1),
                                                             rx_rz(ca[1], sa[1], c2, s2)),
                                                rx_rz(ca[2], sa[2], c3, s3)),
                                   rx_rz(ca[3], sa[3], 1.0, 0.0))
                m = mat3_transpose_product(r_b, rotation)
                c5 = (ca[4] * ca[5] - m[8]) / (sa[4] * sa[5])
                c5, _, margin5 = branch_pair(c5)
                qw = -ca[4] * sa[5] * c5 - sa[4] * ca[5]
                s5_abs = min(1.0, math.sqrt(max(0.0, m[2] * m[2] + m[5] * m[5] - qw * qw))
                             / abs(sa[5]))
                for i5 in range(2):
                    g = 4 * i1 + 2 * i3 + i5
                    base = g * n_shift
                    if margin1 < -REACH_TOL:
                        reach, solved = margin1, False
                    elif margin3 < -REACH_TOL:
                        reach, solved = min(margin1, margin3), False
                    else:
                        reach = min(margin1, min(margin3, margin5))
                        solved = margin5 >= -REACH_TOL
                    best = max(best, reach)
                    if g == pinned_group:
                        pinned_reach = reach
                    if not solved:
                        write_unreachable(q_out, flags_out, n, base, base + n_shift)
                        continue
                    s5 = s5_abs if i5 == 0 else -s5_abs
                    pw = sa[5] * s5
                    den = pw * pw + qw * qw
                    wrist_flag = WRIST_SINGULAR if den < SINGULAR_TOL * SINGULAR_TOL else (
                        np.uint8(0))
                    c4 = pw * m[2] + qw * m[5]
                    s4 = pw * m[5] - qw * m[2]
                    norm4 = math.sqrt(c4 * c4 + s4 * s4)
                    c4, s4 = (c4 / norm4, s4 / norm4) if den >= 1e-300 and norm4 >= 1e-300 else (
                        1.0, 0.0)
                    # theta_6 from the rotation left after theta_4 and theta_5.
                    r_a = mat3_product(mat3_product(rx_rz(1.0, 0.0, c4, s4),
                                                    rx_rz(ca[4], sa[4], c5, s5)),
                                       rx_rz(ca[5], sa[5], 1.0, 0.0))
                    rest = mat3_transpose_product(r_a, m)
                    row = 6 * g
                    angles[row] = place_angle(theta1, offset[0], lower[0])
                    angles[row + 1] = place_angle(theta2, offset[1], lower[1])
                    angles[row + 2] = place_angle(t3, offset[2], lower[2])
                    angles[row + 3] = place_angle(atan2_select(s4, c4), offset[3], lower[3])
                    angles[row + 4] = place_angle(atan2_select(s5, c5), offset[4], lower[4])
                    angles[row + 5] = place_angle(atan2_select(rest[3], rest[0]), offset[5],
                                                  lower[5])
                    flag = shoulder_flag | elbow_flag | wrist_flag
                    write_branch(angles, row, flag, upper, nrep, q_out, flags_out, n, base)
        reach_out[n] = pinned_reach if pinned_group >= 0 else best
