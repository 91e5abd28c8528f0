"""Closed-form inverse kinematics of 6R arms with three parallel axes (the UR family).

The conditions, in MDH rows (Craig): axes 2, 3, 4 parallel (sin alpha_2 = sin alpha_3 = 0),
axis 2 not parallel to axis 1 (sin alpha_1 != 0), a_2 and a_3 nonzero (the two planar
links), wrist axes not parallel (sin alpha_4, sin alpha_5 != 0) and a_5 = 0 (axis 6
meets the common normal of axes 5 and 6 at frame 5's origin). Offsets a_0, a_1, a_4 and
every d are free, so the UR3/5/10/16/e-series, and any arm of that structure, qualify.

The three sub-problems, each with two solutions (8 branches, Hawkins' UR derivation
generalised to the MDH twists and offsets above):

1. **Shoulder (q1).** The point o5 = o6 - d6 z6 (the origin of frame 5, known from the
   flange pose because a_5 = 0) keeps a constant height c_n along the parallel axes'
   direction n(q1): n . (o5 - o1) = d2 + c_2 d3 + c_2 c_3 (d4 + c_4 d5) with c_k =
   cos(alpha_k). In frame 1's base-rotated coordinates that is
   sin(alpha_1) rho sin(theta_1 - phi) = c_n - cos(alpha_1) w_z: theta_1 = phi + beta
   or phi + pi - beta.
2. **Wrist (q5, q6).** z4 = c_2 c_3 n is now known, and z4 . z6 =
   cos(alpha_4) cos(alpha_5) - sin(alpha_4) sin(alpha_5) cos(theta_5) gives +/- theta_5.
   z4 seen from frame 6, Rz(theta_6)^T Rx(alpha_5)^T Rz(theta_5)^T Rx(alpha_4)^T e_z, is
   linear in (cos theta_6, sin theta_6): theta_6 follows uniquely unless z4 is parallel
   to z6 (the wrist singularity: only a combination is determined; theta_6 = 0 is
   returned and flagged).
3. **Elbow (q2, q3, q4).** With frames 1 and 4 known (T04 = T06 T46^-1), what is left
   is a planar 3R chain: |o4|^2 in the plane gives +/- theta_3 (law of cosines), then
   theta_2 from the direction to o4 and theta_4 from the angle of x4.

Slot layout: branch g = 4 i1 + 2 i5 + i3 (shoulder, wrist and elbow choice), then the
2 pi shifts of each joint as in :mod:`throwplan.kinematics.ik` (slot g * n_shift + k).
The reach margin of a branch is the smallest 1 - |argument| over the sub-problems it
reached (the first failing one's when one fails); a pose's is the best branch's, or the
pinned branch's own.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from throwplan._jit import NO_RUNTIME
from throwplan.kinematics._vecmath import atan2_select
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


# Below this (sin theta_5)^2-like denominator theta_6 from the pose's z4 would carry
# errors of 1e-16 / 1e-10 rad; there the free theta_6 is chosen for the elbow instead
# (its own error is then about |sin theta_5| < 1e-10).
_FREE_Q6_DEN = 1e-20


@nb.njit(cache=True, inline="always")
def _mdh(ca, sa, a, ct, st, d):
    """Rx(alpha) Tx(a) Rz(theta) Tz(d) as a 12-tuple: rotation row-major, then position."""
    return (ct, -st, 0.0, st * ca, ct * ca, -sa, st * sa, ct * sa, ca, a, -sa * d, ca * d)


@nb.njit(cache=True, inline="always")
def _compose(x, y):
    """The product of two rigid transforms given as 12-tuples."""
    return (x[0] * y[0] + x[1] * y[3] + x[2] * y[6], x[0] * y[1] + x[1] * y[4] + x[2] * y[7],
            x[0] * y[2] + x[1] * y[5] + x[2] * y[8], x[3] * y[0] + x[4] * y[3] + x[5] * y[6],
            x[3] * y[1] + x[4] * y[4] + x[5] * y[7], x[3] * y[2] + x[4] * y[5] + x[5] * y[8],
            x[6] * y[0] + x[7] * y[3] + x[8] * y[6], x[6] * y[1] + x[7] * y[4] + x[8] * y[7],
            x[6] * y[2] + x[7] * y[5] + x[8] * y[8],
            x[0] * y[9] + x[1] * y[10] + x[2] * y[11] + x[9],
            x[3] * y[9] + x[4] * y[10] + x[5] * y[11] + x[10],
            x[6] * y[9] + x[7] * y[10] + x[8] * y[11] + x[11])


@nb.njit(cache=True, inline="always")
def _inverse(x):
    """The inverse of a rigid transform given as a 12-tuple."""
    return (x[0], x[3], x[6], x[1], x[4], x[7], x[2], x[5], x[8],
            -(x[0] * x[9] + x[3] * x[10] + x[6] * x[11]),
            -(x[1] * x[9] + x[4] * x[10] + x[7] * x[11]),
            -(x[2] * x[9] + x[5] * x[10] + x[8] * x[11]))


@nb.njit(cache=True, inline="always")
def _planar(b_inv, f, ca, sa, a, d, c5, s5, c6, s6):
    """Frame 4 in the frame of joint 2 before its rotation, P = B^-1 T06 T46^-1."""
    t46 = _compose(_mdh(ca[4], sa[4], a[4], c5, s5, d[4]), _mdh(ca[5], sa[5], a[5], c6, s6, d[5]))
    return _compose(b_inv, _compose(f, _inverse(t46)))


@nb.njit(cache=True, inline="always", error_model="numpy")
def _elbow_cosine(p, a):
    return (p[9] * p[9] + p[10] * p[10] - a[2] * a[2] - a[3] * a[3]) / (2.0 * a[2] * a[3])


@nb.njit(cache=True, inline="always", error_model="numpy")
def _singular_q6(b_inv, f, ca, sa, a, d, c5, s5):
    """(cos, sin) of the theta_6 that puts the elbow deepest inside its range, where the
    pose leaves theta_6 free (axes 4 and 6 aligned): there cos theta_3 is
    A + B cos theta_6 + C sin theta_6 (o4 turns on a circle about the aligned axes), known
    from three theta_6, and theta_6 makes it 0 or as close to 0 as the circle allows."""
    c_0 = _elbow_cosine(_planar(b_inv, f, ca, sa, a, d, c5, s5, 1.0, 0.0), a)
    c_90 = _elbow_cosine(_planar(b_inv, f, ca, sa, a, d, c5, s5, 0.0, 1.0), a)
    c_180 = _elbow_cosine(_planar(b_inv, f, ca, sa, a, d, c5, s5, -1.0, 0.0), a)
    big_a = (c_0 + c_180) / 2.0
    big_b = (c_0 - c_180) / 2.0
    big_c = c_90 - big_a
    radius = math.sqrt(big_b * big_b + big_c * big_c)
    phase = math.atan2(big_c, big_b)
    if radius > abs(big_a):
        theta6 = phase + math.acos(-big_a / radius)
    else:
        theta6 = phase + (math.pi if big_a > 0.0 else 0.0)
    return math.cos(theta6), math.sin(theta6)


@nb.njit(cache=True, error_model="numpy", **NO_RUNTIME)
def _ik_parallel_kernel(t_ball, pinned, ik, q_out, flags_out, reach_out, workspace):
    """All branches of every ball pose (N, 4, 4) into q_out (N, S, 6), flags_out (N, S) and
    reach_out (N,); ``pinned[n] >= 0`` makes reach_out that slot's branch's own."""
    n_shift = q_out.shape[1] // 8
    t_ball_inv, alpha, a, d, offset = ik.t_ball_inv, ik.alpha, ik.a, ik.d, ik.offset
    lower, upper, nrep = ik.lower, ik.upper, ik.nrep
    ca, sa = twist_table(alpha, workspace.twist)
    # Height of o5 along the parallel axes, and the sign of z4 along n.
    sign4 = ca[2] * ca[3]
    c_n = d[1] + ca[2] * d[2] + sign4 * (d[3] + ca[4] * d[4])
    flange = workspace.flange
    angles = workspace.block  # scratch: 8 branches x 6 angles
    for n in range(t_ball.shape[0]):
        f = flange_of(t_ball[n], t_ball_inv, flange)
        z6x, z6y, z6z = f[2], f[5], f[8]
        # o5, the origin of frame 5, known from the flange because a_5 = 0.
        cphi, sphi, sb, cb_abs, margin1, shoulder_flag = shoulder_pair(
            (f[9] - d[5] * z6x, f[10] - d[5] * z6y, f[11] - d[5] * z6z), ca, sa, a, d, c_n)
        best = -np.inf
        pinned_reach = -np.inf
        pinned_group = pinned[n] // n_shift if pinned[n] >= 0 else -1
        if margin1 < -REACH_TOL:
            # No shoulder angle: every branch is out of reach by the same margin.
            write_unreachable(q_out, flags_out, n, 0, q_out.shape[1])
            reach_out[n] = margin1
            continue
        for i1 in range(2):
            cb = cb_abs if i1 == 0 else -cb_abs
            c1 = cphi * cb - sphi * sb
            s1 = sphi * cb + cphi * sb
            theta1 = atan2_select(s1, c1)
            # n in the base frame: Rx(alpha_0) (sa1 s1, -sa1 c1, ca1).
            nx = sa[1] * s1
            ny1, nz1 = -sa[1] * c1, ca[1]
            ny = ca[0] * ny1 - sa[0] * nz1
            nz = sa[0] * ny1 + ca[0] * nz1
            z4x, z4y, z4z = sign4 * nx, sign4 * ny, sign4 * nz
            dot46 = z4x * z6x + z4y * z6y + z4z * z6z
            c5 = (ca[4] * ca[5] - dot46) / (sa[4] * sa[5])
            c5, s5_abs, margin5 = branch_pair(c5)
            if margin5 < -REACH_TOL:
                reach = min(margin1, margin5)
                best = max(best, reach)
                for g in range(4 * i1, 4 * i1 + 4):
                    if g == pinned_group:
                        pinned_reach = reach
                write_unreachable(q_out, flags_out, n, 4 * i1 * n_shift, (4 * i1 + 4) * n_shift)
                continue
            if abs(ca[4] * ca[5]) < 1e-15:
                # |sin theta_5| = |z4 x z6| / |sa4 sa5| exactly: sqrt(1 - c5^2) would lose
                # half the digits next to theta_5 = 0.
                cx = z4y * z6z - z4z * z6y
                cy = z4z * z6x - z4x * z6z
                cz = z4x * z6y - z4y * z6x
                s5_abs = min(1.0, math.sqrt(cx * cx + cy * cy + cz * cz) / abs(sa[4] * sa[5]))
            theta5_abs = atan2_select(s5_abs, c5)
            # z4 in frame-6 coordinates.
            b0 = f[0] * z4x + f[3] * z4y + f[6] * z4z
            b1 = f[1] * z4x + f[4] * z4y + f[7] * z4z
            t01 = _mdh(ca[0], sa[0], a[0], c1, s1, d[0])
            b_frame = _compose(t01, _mdh(ca[1], sa[1], a[1], 1.0, 0.0, 0.0))
            b_inv = _inverse(b_frame)
            for i5 in range(2):
                s5 = s5_abs if i5 == 0 else -s5_abs
                u0 = s5 * sa[4]
                v1, v2 = c5 * sa[4], ca[4]
                u1 = ca[5] * v1 + sa[5] * v2
                den = u0 * u0 + u1 * u1
                wrist_flag = WRIST_SINGULAR if den < SINGULAR_TOL * SINGULAR_TOL else np.uint8(0)
                c6 = u0 * b0 + u1 * b1
                s6 = u1 * b0 - u0 * b1
                norm6 = math.sqrt(c6 * c6 + s6 * s6)
                if den >= _FREE_Q6_DEN and norm6 >= 1e-300:
                    c6, s6 = c6 / norm6, s6 / norm6
                else:
                    # theta_6 is (numerically) free: choose it for the elbow.
                    c6, s6 = _singular_q6(b_inv, f, ca, sa, a, d, c5, s5)
                p = _planar(b_inv, f, ca, sa, a, d, c5, s5, c6, s6)
                ox, oy = p[9], p[10]
                c3 = _elbow_cosine(p, a)
                elbow_flag = ELBOW_SINGULAR if abs(c3) > 1.0 - 1e-12 else np.uint8(0)
                c3, s3_abs, margin3 = branch_pair(c3)
                solved = margin3 >= -REACH_TOL
                reach = min(margin1, min(margin5, margin3))
                best = max(best, reach)
                flag = shoulder_flag | wrist_flag | elbow_flag
                # The two elbow branches: theta_3 = +/-t3, and the sign of s3 flips the
                # second atan2 of theta_2 (atan2(-y, x) = -atan2(y, x)).
                t3 = atan2_select(s3_abs, c3)
                to_o4 = atan2_select(oy, ox)
                lean = atan2_select(ca[2] * a[3] * s3_abs, a[2] + a[3] * c3)
                psi = atan2_select(p[3], p[0])
                theta6 = atan2_select(s6, c6)
                theta5 = theta5_abs if i5 == 0 else -theta5_abs
                for i3 in range(2):
                    g = 4 * i1 + 2 * i5 + i3
                    if g == pinned_group:
                        pinned_reach = reach
                    base = g * n_shift
                    if not solved:
                        write_unreachable(q_out, flags_out, n, base, base + n_shift)
                        continue
                    theta3 = t3 if i3 == 0 else -t3
                    theta2 = to_o4 - lean if i3 == 0 else to_o4 + lean
                    theta4 = sign4 * (psi - theta2 - ca[2] * theta3)
                    row = 6 * g
                    angles[row] = place_angle(theta1, offset[0], lower[0])
                    angles[row + 1] = place_angle(theta2, offset[1], lower[1])
                    angles[row + 2] = place_angle(theta3, offset[2], lower[2])
                    angles[row + 3] = place_angle(theta4, offset[3], lower[3])
                    angles[row + 4] = place_angle(theta5, offset[4], lower[4])
                    angles[row + 5] = place_angle(theta6, offset[5], lower[5])
                    write_branch(angles, row, flag, upper, nrep, q_out, flags_out, n, base)
        reach_out[n] = pinned_reach if pinned_group >= 0 else best
