"""Analytic inverse kinematics for 6R arms with a spherical wrist (Pieper), batched.

The wrist axes 4, 5, 6 must meet in one point (MDH: a_4 = d_5 = a_5 = 0), so the wrist
centre, the origin of frame 4, depends on q1..q3 only. With the shoulder condition
a_1 = 0 (the squared distance of the wrist centre from frame 1 depends on theta_3 only)
or sin(alpha_1) = 0 (its height depends on theta_3 only), the position sub-problem has
two elbow branches, each with two shoulder branches, and joint 1 follows uniquely; the
orientation sub-problem adds two wrist branches: 8 branches in all (Craig, Sec. 4.7).

Each branch is then placed into the joint range: every 2*pi-shifted equivalent of every
joint angle that lies inside its limits is returned, so a joint with a range wider than
2*pi (or a range like [-240, 60] deg that does not contain (-pi, pi]) is handled.

Nothing here returns NaN: unreachable branches carry zeros and a flag.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from throwplan._arrays import as_batch
from throwplan.errors import UnsupportedKinematicsError
from throwplan.kinematics._vecmath import atan2_batch
from throwplan.robot import Robot

OUT_OF_LIMITS = np.uint8(1)
"""Flag: the branch exists but a joint angle (this 2*pi shift of it) is outside its limits."""
UNREACHABLE = np.uint8(2)
"""Flag: the pose is outside the workspace for this branch; q is zeros."""
SHOULDER_SINGULAR = np.uint8(4)
"""Flag: the wrist centre is on joint 1's axis; q1 is arbitrary (one is returned)."""
ELBOW_SINGULAR = np.uint8(8)
"""Flag: the two elbow branches coincide (arm stretched or folded)."""
WRIST_SINGULAR = np.uint8(16)
"""Flag: axes 4 and 6 are aligned; only q4 + q6 is determined (one split is returned)."""

_INVALID = OUT_OF_LIMITS | UNREACHABLE
_TWO_PI = 2.0 * math.pi
_REACH_TOL = 1e-12  # admissible round-off on a cosine or sine argument
_LIMIT_TOL_RAD = 1e-12
# Distances (m) and sines below which a branch is flagged singular. Near a singularity
# the angles that the pose barely determines lose digits, so the flagged candidates
# reproduce the pose only to about 1e-16 / distance; unflagged ones to 1e-9 or better.
_SINGULAR_TOL = 1e-6

_BLOCK_POSES = 32  # poses whose angles share one vectorised atan2 pass

_CASE_A1_ZERO = 0
_CASE_PARALLEL_12 = 1


@dataclass(frozen=True)
class IKSolutions:
    """All IK branches of a batch of poses.

    Attributes:
        q_rad: Joint positions of every candidate, array (N, S, 6); zeros where unreachable.
        flags: Bit flags per candidate (OUT_OF_LIMITS, UNREACHABLE, *_SINGULAR), (N, S) uint8.
        reach_margin: How far inside the workspace each pose is, array (N,): the smallest
            of 1 - |cos| / 1 - |sin| over the sub-problems' arguments on the best branch.
            >= 0 exactly when reachable, negative (and continuous) outside.
    """

    q_rad: np.ndarray
    flags: np.ndarray
    reach_margin: np.ndarray

    @property
    def valid(self) -> np.ndarray:
        """Candidates that reproduce the pose and lie within the joint limits, bool (N, S)."""
        return (self.flags & _INVALID) == 0

    @property
    def singular(self) -> np.ndarray:
        """Valid candidates at a shoulder, elbow or wrist singularity, bool (N, S)."""
        sing = SHOULDER_SINGULAR | ELBOW_SINGULAR | WRIST_SINGULAR
        return self.valid & ((self.flags & sing) != 0)

    @property
    def reachable(self) -> np.ndarray:
        """Poses with at least one branch inside the workspace (limits ignored), bool (N,)."""
        return np.any((self.flags & UNREACHABLE) == 0, axis=1)

    @property
    def n_valid(self) -> np.ndarray:
        """Number of valid candidates per pose, int (N,)."""
        return self.valid.sum(axis=1)


@nb.njit(cache=True, inline="always")
def _mul_rx_rz(r, ca, sa, ct, st, out):
    """out = r @ Rx(alpha) @ Rz(theta) for 3x3 rotations, from the cosines and sines."""
    l10, l11, l12 = st * ca, ct * ca, -sa
    l20, l21, l22 = st * sa, ct * sa, ca
    for i in range(3):
        a0, a1, a2 = r[i, 0], r[i, 1], r[i, 2]
        out[i, 0] = a0 * ct + a1 * l10 + a2 * l20
        out[i, 1] = -a0 * st + a1 * l11 + a2 * l21
        out[i, 2] = a1 * l12 + a2 * l22


@nb.njit(cache=True, error_model="numpy")
def _ik_kernel(t_ball, pinned, t_ball_inv, alpha, a, d, offset, lower, upper, nrep, case,
               flip_twin, q_out, flags_out, reach_out):
    # pinned[n] >= 0 solves only the elbow/shoulder branch of that candidate slot (both
    # wrist solutions); its reach margin is then that branch's own.
    # Each joint angle is first built as a (sine, cosine) pair, algebraically; the angles of
    # a block of poses then come from one vectorised atan2 pass, and a placement pass puts
    # them into the joint ranges.
    n_poses = t_ball.shape[0]
    n_shift = q_out.shape[1] // 8
    ca0, sa0 = np.cos(alpha[0]), np.sin(alpha[0])
    ca1, sa1 = np.cos(alpha[1]), np.sin(alpha[1])
    ca2, sa2 = np.cos(alpha[2]), np.sin(alpha[2])
    ca3, sa3 = np.cos(alpha[3]), np.sin(alpha[3])
    ca4, sa4 = np.cos(alpha[4]), np.sin(alpha[4])
    ca5, sa5 = np.cos(alpha[5]), np.sin(alpha[5])
    a0, a1, a2, a3 = a[0], a[1], a[2], a[3]
    d1, d2, d3, d4, d6 = d[0], d[1], d[2], d[3], d[5]
    u1 = a3
    u2 = -sa3 * d4
    w3 = ca3 * d4 + d3
    if case == 0:
        coef_a = 2.0 * (a2 * u1 + d2 * sa2 * u2)
        coef_b = 2.0 * (d2 * sa2 * u1 - a2 * u2)
        coef_c = a2 * a2 + u1 * u1 + u2 * u2 + w3 * w3 + d2 * d2 + 2.0 * d2 * ca2 * w3
    else:
        coef_a = sa2 * u2
        coef_b = sa2 * u1
        coef_c = ca2 * w3
    rho = np.hypot(coef_a, coef_b)
    cphi3, sphi3 = coef_a / rho, coef_b / rho

    identity = np.eye(3)
    r_a = np.empty((3, 3))
    r_b = np.empty((3, 3))
    r_c = np.empty((3, 3))
    m = np.empty((3, 3))
    t = np.empty((3, 4))
    qb = np.empty(6)
    # Per block: the (sine, cosine) pair of joint j of branch g of the block's pose i at
    # ((i * 8 + g) * 6 + j), and the branch's flags at (i * 8 + g).
    sin_pair = np.empty(_BLOCK_POSES * 48)
    cos_pair = np.empty(_BLOCK_POSES * 48)
    angle = np.empty(_BLOCK_POSES * 48)
    branch_flags = np.empty(_BLOCK_POSES * 8, dtype=np.uint8)
    for block_start in range(0, n_poses, _BLOCK_POSES):
        block_stop = min(block_start + _BLOCK_POSES, n_poses)
        for k in range((block_stop - block_start) * 48):
            sin_pair[k] = 0.0
            cos_pair[k] = 1.0
        for k in range((block_stop - block_start) * 8):
            branch_flags[k] = UNREACHABLE
        for n in range(block_start, block_stop):
            # Flange pose = ball pose @ inv(T_ball).
            tb = t_ball[n]
            for i in range(3):
                for j in range(4):
                    t[i, j] = (tb[i, 0] * t_ball_inv[0, j] + tb[i, 1] * t_ball_inv[1, j]
                               + tb[i, 2] * t_ball_inv[2, j] + tb[i, 3] * t_ball_inv[3, j])
            local = (n - block_start) * 8
            wx = t[0, 3] - d6 * t[0, 2]
            wy = t[1, 3] - d6 * t[1, 2]
            wz = t[2, 3] - d6 * t[2, 2]
            # Wrist centre in the frame before joint 1 (undo Rx(alpha0) Tx(a0)).
            x = wx - a0
            y = ca0 * wy + sa0 * wz
            z = -sa0 * wy + ca0 * wz - d1
            rr = x * x + y * y + z * z
            rxy = np.sqrt(x * x + y * y)
            shoulder_flag = SHOULDER_SINGULAR if rxy < _SINGULAR_TOL else np.uint8(0)
            if case == 0:
                c3arg = (rr - coef_c) / rho
            else:
                c3arg = (ca1 * z - d2 - coef_c) / rho
            reach_out[n] = 1.0 - abs(c3arg)
            if abs(c3arg) > 1.0 + _REACH_TOL:
                continue
            best_reach = -np.inf
            elbow_flag = ELBOW_SINGULAR if abs(c3arg) > 1.0 - 1e-12 else np.uint8(0)
            c3arg = min(1.0, max(-1.0, c3arg))
            s3arg = np.sqrt(1.0 - c3arg * c3arg)
            pin_i3, pin_i2 = -1, -1
            if pinned[n] >= 0:
                group = pinned[n] // n_shift
                pin_i3, pin_i2 = group // 4, (group // 2) % 2
            for i3 in range(2):
                if pin_i3 >= 0 and i3 != pin_i3:
                    continue
                # theta3 = phi3 +/- acos(c3arg)
                sb = s3arg if i3 == 0 else -s3arg
                c3 = cphi3 * c3arg - sphi3 * sb
                s3 = sphi3 * c3arg + cphi3 * sb
                v1 = a2 + c3 * u1 - s3 * u2
                v2 = s3 * u1 + c3 * u2
                f1 = v1
                f2 = ca2 * v2 - sa2 * w3
                f3 = sa2 * v2 + ca2 * w3
                rf = np.sqrt(f1 * f1 + f2 * f2)
                if rf < 1e-12:
                    continue
                cphi2, sphi2 = f1 / rf, f2 / rf
                if case == 0:
                    arg2 = (z - ca1 * (f3 + d2)) / (sa1 * rf)
                else:
                    norm_f = f1 * f1 + f2 * f2 + (f3 + d2) * (f3 + d2)
                    arg2 = (rr - a1 * a1 - norm_f) / (2.0 * a1 * rf)
                branch_reach = min(1.0 - abs(c3arg), 1.0 - abs(arg2))
                if abs(arg2) > 1.0 + _REACH_TOL:
                    best_reach = max(best_reach, branch_reach)
                    reach_out[n] = best_reach
                    continue
                arg2 = min(1.0, max(-1.0, arg2))
                other2 = np.sqrt(1.0 - arg2 * arg2)
                for i2 in range(2):
                    if pin_i2 >= 0 and i2 != pin_i2:
                        continue
                    # beta = theta2 + phi2 with sin(beta) = arg2 (case 0) or cos(beta) = arg2.
                    if case == 0:
                        sbeta = arg2
                        cbeta = other2 if i2 == 0 else -other2
                    else:
                        cbeta = arg2
                        sbeta = other2 if i2 == 0 else -other2
                    c2 = cbeta * cphi2 + sbeta * sphi2
                    s2 = sbeta * cphi2 - cbeta * sphi2
                    g1 = a1 + c2 * f1 - s2 * f2
                    g2 = ca1 * (s2 * f1 + c2 * f2) - sa1 * (f3 + d2)
                    # theta1 = atan2(y, x) - atan2(g2, g1)
                    if rxy < 1e-300:
                        c1, s1 = 1.0, 0.0
                    else:
                        c1 = x * g1 + y * g2
                        s1 = y * g1 - x * g2
                        norm1 = np.sqrt(c1 * c1 + s1 * s1)
                        c1, s1 = c1 / norm1, s1 / norm1
                    # P = R03 Rx(alpha3); M = P^T R_target = Rz(th4) Rx(a4) Rz(th5) Rx(a5) Rz(th6).
                    _mul_rx_rz(identity, ca0, sa0, c1, s1, r_a)
                    _mul_rx_rz(r_a, ca1, sa1, c2, s2, r_b)
                    _mul_rx_rz(r_b, ca2, sa2, c3, s3, r_a)
                    _mul_rx_rz(r_a, ca3, sa3, 1.0, 0.0, r_b)
                    # Only column 2 and row 2 of M are needed off the wrist singularity.
                    for i in range(3):
                        m[i, 2] = r_b[0, i] * t[0, 2] + r_b[1, i] * t[1, 2] + r_b[2, i] * t[2, 2]
                    for j in range(2):
                        m[2, j] = r_b[0, 2] * t[0, j] + r_b[1, 2] * t[1, j] + r_b[2, 2] * t[2, j]
                    c5 = (ca4 * ca5 - m[2, 2]) / (sa4 * sa5)
                    best_reach = max(best_reach, min(branch_reach, 1.0 - abs(c5)))
                    reach_out[n] = best_reach
                    if abs(c5) > 1.0 + _REACH_TOL:
                        continue
                    c5 = min(1.0, max(-1.0, c5))
                    qw = -ca4 * sa5 * c5 - sa4 * ca5
                    # |sin q5| from the first-order components of M (not sqrt(1 - c5^2), which
                    # loses half the digits next to q5 = 0).
                    s5_abs = np.sqrt(max(0.0, m[0, 2] ** 2 + m[1, 2] ** 2 - qw * qw)) / abs(sa5)
                    c4, s4, s5, c6, s6 = 1.0, 0.0, 0.0, 1.0, 0.0
                    singular = np.uint8(0)
                    for i5 in range(2):
                        if i5 == 1 and flip_twin:
                            # With |sin alpha_4| = |sin alpha_5| = 1 the second wrist branch is
                            # (q4 + pi, -q5, q6 + pi): Rx(pi) Rz(t) Rx(pi) = Rz(-t).
                            c4, s4, s5, c6, s6 = -c4, -s4, -s5, -c6, -s6
                        else:
                            s5 = s5_abs if i5 == 0 else -s5_abs
                            norm5 = np.sqrt(s5 * s5 + c5 * c5)
                            pw = sa5 * s5
                            # Rz(th4) [pw, qw] = [M02, M12]
                            den = pw * pw + qw * qw
                            if den < _SINGULAR_TOL * _SINGULAR_TOL:
                                wrist_flag = WRIST_SINGULAR
                            else:
                                wrist_flag = np.uint8(0)
                            if den < 1e-300:
                                c4, s4 = 1.0, 0.0
                            else:
                                c4 = pw * m[0, 2] + qw * m[1, 2]
                                s4 = pw * m[1, 2] - qw * m[0, 2]
                                norm4 = np.sqrt(c4 * c4 + s4 * s4)
                                if norm4 < 1e-300:
                                    c4, s4 = 1.0, 0.0
                                else:
                                    c4, s4 = c4 / norm4, s4 / norm4
                            # Row 2 of M is [p6 c6 + q6 s6, q6 c6 - p6 s6, .], p6 and q6 below.
                            p6 = sa4 * s5 / norm5
                            q6 = sa4 * c5 / norm5 * ca5 + ca4 * sa5
                            den6 = p6 * p6 + q6 * q6
                            if den6 > _SINGULAR_TOL * _SINGULAR_TOL:
                                s6 = q6 * m[2, 0] - p6 * m[2, 1]
                                c6 = p6 * m[2, 0] + q6 * m[2, 1]
                            else:
                                # At the singularity q6 follows from the residual rotation,
                                # which keeps FK exact whatever q4 was picked.
                                for i in range(2):
                                    m[i, 0] = (r_b[0, i] * t[0, 0] + r_b[1, i] * t[1, 0]
                                               + r_b[2, i] * t[2, 0])
                                _mul_rx_rz(identity, 1.0, 0.0, c4, s4, r_a)
                                _mul_rx_rz(r_a, ca4, sa4, c5 / norm5, s5 / norm5, r_c)
                                _mul_rx_rz(r_c, ca5, sa5, 1.0, 0.0, r_a)
                                c6 = r_a[0, 0] * m[0, 0] + r_a[1, 0] * m[1, 0] + r_a[2, 0] * m[2, 0]
                                s6 = r_a[0, 1] * m[0, 0] + r_a[1, 1] * m[1, 0] + r_a[2, 1] * m[2, 0]
                            singular = shoulder_flag | elbow_flag | wrist_flag
                        group = local + (i3 * 2 + i2) * 2 + i5
                        branch_flags[group] = singular
                        k = group * 6
                        sin_pair[k], sin_pair[k + 1], sin_pair[k + 2] = s1, s2, s3
                        cos_pair[k], cos_pair[k + 1], cos_pair[k + 2] = c1, c2, c3
                        sin_pair[k + 3], sin_pair[k + 4], sin_pair[k + 5] = s4, s5, s6
                        cos_pair[k + 3], cos_pair[k + 4], cos_pair[k + 5] = c4, c5, c6
        n_block = block_stop - block_start
        atan2_batch(sin_pair[:n_block * 48], cos_pair[:n_block * 48], angle)
        for i in range(n_block):
            n = block_start + i
            for g in range(8):
                group = i * 8 + g
                base = g * n_shift
                if branch_flags[group] & UNREACHABLE:
                    for k in range(base, base + n_shift):
                        flags_out[n, k] = UNREACHABLE
                        for j in range(6):
                            q_out[n, k, j] = 0.0
                    continue
                # Each angle minus its offset, into [lower, lower + 2 pi).
                for j in range(6):
                    lo = lower[j] - _LIMIT_TOL_RAD
                    span = angle[group * 6 + j] - offset[j] - lo
                    # atan2 angles minus an offset are within one turn of [0, 2 pi): a
                    # branch-free correction (random angles would mispredict a branch).
                    span += _TWO_PI * ((span < 0.0) - (span >= _TWO_PI))
                    if span < 0.0 or span >= _TWO_PI:
                        span -= _TWO_PI * np.floor(span / _TWO_PI)
                    qb[j] = lo + span
                if n_shift == 1:
                    flag = branch_flags[group]
                    for j in range(6):
                        if qb[j] > upper[j] + _LIMIT_TOL_RAD:
                            flag |= OUT_OF_LIMITS
                        q_out[n, base, j] = qb[j]
                    flags_out[n, base] = flag
                    continue
                # Every combination of 2 pi shifts that keeps each joint inside its range.
                for k in range(n_shift):
                    rem = k
                    flag = branch_flags[group]
                    for j in range(6):
                        shift = rem % nrep[j]
                        rem //= nrep[j]
                        value = qb[j] + _TWO_PI * shift
                        if value > upper[j] + _LIMIT_TOL_RAD:
                            flag |= OUT_OF_LIMITS
                            value = qb[j]
                        q_out[n, base + k, j] = value
                    flags_out[n, base + k] = flag

class AnalyticIK:
    """Pieper inverse kinematics of one robot; construct once, solve many batches.

    Args:
        robot: A 6R arm whose wrist axes meet (a_4 = d_5 = a_5 = 0, sin(alpha_4),
            sin(alpha_5) nonzero) and with a_1 = 0 or sin(alpha_1) = 0.

    Raises:
        UnsupportedKinematicsError: naming the MDH parameter that breaks the conditions.
    """

    def __init__(self, robot: Robot):
        self.robot = robot
        alpha, a, d = robot.mdh_alpha_rad, robot.mdh_a_m, robot.mdh_d_m
        tol = 1e-12
        for label, value in (("a_4 (row 5 a_m)", a[4]), ("d_5 (row 5 d_m)", d[4]),
                             ("a_5 (row 6 a_m)", a[5])):
            if abs(value) > tol:
                raise UnsupportedKinematicsError(
                    f"robot '{robot.name}': {label} = {value} m; the analytic IK needs a "
                    "spherical wrist (a_4 = d_5 = a_5 = 0)"
                )
        for label, value in (("alpha_4 (row 5)", alpha[4]), ("alpha_5 (row 6)", alpha[5])):
            if abs(math.sin(value)) < 1e-9:
                raise UnsupportedKinematicsError(
                    f"robot '{robot.name}': {label} = {math.degrees(value)} deg makes wrist axes "
                    "parallel; the analytic IK needs sin(alpha_4), sin(alpha_5) != 0"
                )
        if abs(a[1]) <= tol and abs(math.sin(alpha[1])) > 1e-9:
            self._case = _CASE_A1_ZERO
            u1, u2 = a[3], -math.sin(alpha[3]) * d[3]
            rho = math.hypot(a[2] * u1 + d[1] * math.sin(alpha[2]) * u2,
                             d[1] * math.sin(alpha[2]) * u1 - a[2] * u2)
        elif abs(math.sin(alpha[1])) <= 1e-9 and abs(a[1]) > tol:
            self._case = _CASE_PARALLEL_12
            rho = abs(math.sin(alpha[2])) * math.hypot(a[3], math.sin(alpha[3]) * d[3])
        else:
            raise UnsupportedKinematicsError(
                f"robot '{robot.name}': a_1 = {a[1]} m and alpha_1 = {math.degrees(alpha[1])} deg; "
                "the analytic IK needs a_1 = 0 or alpha_1 in {0, 180} deg (not both)"
            )
        if rho < 1e-9:
            raise UnsupportedKinematicsError(
                f"robot '{robot.name}': the elbow (joint 3) does not change the wrist-centre "
                "distance, so the position sub-problem is degenerate (rank-deficient arm)"
            )
        self._flip_twin = bool(abs(abs(math.sin(alpha[4])) - 1.0) < 1e-12
                               and abs(abs(math.sin(alpha[5])) - 1.0) < 1e-12)
        width = robot.position_upper_rad - robot.position_lower_rad
        self._nrep = np.maximum(1, np.ceil(width / _TWO_PI - 1e-12)).astype(np.int64)
        self.n_candidates = 8 * int(np.prod(self._nrep))
        self.twin_stride = self.n_candidates // 8 if self._flip_twin else 0
        """Slot s + twin_stride is the wrist twin (q4 + pi, -q5, q6 + pi) of slot s when
        (s // twin_stride) is even; 0 when the wrist has no such twins."""
        self._t_ball_inv = np.linalg.inv(robot.transform_ball_to_flange)

    def kernel_arguments(self) -> tuple:
        """The constant arguments of the compiled solver after the poses and the pinned
        slots, for callers that fuse it into their own kernel
        (``_ik_kernel(poses, pinned, *these, q, flags, reach)``)."""
        r = self.robot
        return (self._t_ball_inv, r.mdh_alpha_rad, r.mdh_a_m, r.mdh_d_m, r.mdh_theta_offset_rad,
                r.position_lower_rad, r.position_upper_rad, self._nrep, self._case,
                self._flip_twin)

    def solve(self, transform_ball_to_world: np.ndarray) -> IKSolutions:
        """IK for ball-frame poses (flange @ T_ball), array (N, 4, 4) or (4, 4).

        Returns:
            IKSolutions with N rows (N = 1 for a single pose).
        """
        t, _ = as_batch(transform_ball_to_world, (4, 4), "transform_ball_to_world")
        q = np.empty((t.shape[0], self.n_candidates, 6))
        flags = np.empty((t.shape[0], self.n_candidates), dtype=np.uint8)
        reach = np.empty(t.shape[0])
        _ik_kernel(t, np.full(t.shape[0], -1, dtype=np.int64), *self.kernel_arguments(), q,
                   flags, reach)
        return IKSolutions(q_rad=q, flags=flags, reach_margin=reach)
