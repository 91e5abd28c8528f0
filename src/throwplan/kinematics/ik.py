"""Analytic inverse kinematics of 6R arms, batched: the arm families, and the solver for a
spherical wrist (Pieper).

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
from typing import NamedTuple

import numba as nb
import numpy as np
from numba.extending import overload, register_jitable

from throwplan._arrays import as_batch, read_only
from throwplan.errors import UnsupportedKinematicsError
from throwplan._jit import NO_RUNTIME
from throwplan._lanes import LANES
from throwplan.kinematics._vecmath import atan2_lanes, mat3_product, rx_rz
from throwplan.kinematics.ik_common import (
    ELBOW_SINGULAR,
    IKSolutions,
    IKSolver,
    KinematicFamily,
    LIMIT_TOL_RAD,
    OUT_OF_LIMITS,
    REACH_TOL,
    SHOULDER_SINGULAR,
    SINGULAR_TOL,
    TWO_PI,
    UNREACHABLE,
    WRIST_SINGULAR,
    shift_counts,
    twist_table,
)
from throwplan.kinematics.ik_general import refuse_degenerate
from throwplan.kinematics.ik_opw import _ik_opw_kernel
from throwplan.kinematics.ik_parallel import _ik_parallel_kernel
from throwplan.kinematics.ik_redundant import (
    elbow_is_degenerate,
    panda_type_misfit,
    redundant_family,
)
from throwplan.kinematics.ik_seeded import N_SEEDS, _ik_seeded_kernel, planning_seeds
from throwplan.kinematics.ik_shoulder import _ik_shoulder_kernel
from throwplan.robot import Robot

_CASE_A1_ZERO = 0
_CASE_PARALLEL_12 = 1
_GEOMETRY_TOL_M = 1e-12  # an MDH length below this is zero
_PARALLEL_TOL = 1e-9  # a twist sine below this makes two axes parallel
NO_CLOSED_FORM = "kinematics"
"""The ``field`` of AnalyticIK's refusal of an arm no closed form here takes (its other
refusals are of degenerate arms)."""
_CLOSED_FORMS = ("a spherical wrist with a_1 = 0, axes 1 and 2 parallel, or axes 2 and 3 "
                 "parallel; three parallel axes 2-4; a spherical shoulder with axes 5 and 6 "
                 "meeting")


@nb.njit(cache=True, inline="always", error_model="numpy")
def _wrist(m, s5, c5, ca4, sa4, ca5, sa5):
    """(c4, s4, c6, s6, wrist flag, regular) of one wrist branch (the sign of s5 picks it)
    from M = P^T R_target (tuple, row-major). Where ``regular`` is False, q6 must come
    from the residual rotation (:func:`_residual_q6`) instead."""
    norm5 = math.sqrt(s5 * s5 + c5 * c5)
    qw = -ca4 * sa5 * c5 - sa4 * ca5
    pw = sa5 * s5
    # Rz(th4) [pw, qw] = [M02, M12]
    den = pw * pw + qw * qw
    wrist_flag = WRIST_SINGULAR if den < SINGULAR_TOL * SINGULAR_TOL else np.uint8(0)
    c4 = pw * m[2] + qw * m[5]
    s4 = pw * m[5] - qw * m[2]
    norm4 = math.sqrt(c4 * c4 + s4 * s4)
    regular4 = den >= 1e-300 and norm4 >= 1e-300
    c4, s4 = (c4 / norm4, s4 / norm4) if regular4 else (1.0, 0.0)
    # Row 2 of M is [p6 c6 + q6 s6, q6 c6 - p6 s6, .], p6 and q6 below.
    p6 = sa4 * s5 / norm5
    q6 = sa4 * c5 / norm5 * ca5 + ca4 * sa5
    regular6 = p6 * p6 + q6 * q6 > SINGULAR_TOL * SINGULAR_TOL
    return c4, s4, p6 * m[6] + q6 * m[7], q6 * m[6] - p6 * m[7], wrist_flag, regular6


@nb.njit(cache=True, inline="always", error_model="numpy")
def _residual_q6(m00, m10, m20, c4, s4, s5, c5, ca4, sa4, ca5, sa5):
    """(c6, s6) at the singularity, where q6 follows from the residual rotation, which
    keeps FK exact whatever q4 was picked: column 0 of M against
    Rz(th4) Rx(a4) Rz(th5) Rx(a5)."""
    norm5 = math.sqrt(s5 * s5 + c5 * c5)
    r_a = mat3_product(mat3_product(rx_rz(1.0, 0.0, c4, s4),
                                    rx_rz(ca4, sa4, c5 / norm5, s5 / norm5)),
                       rx_rz(ca5, sa5, 1.0, 0.0))
    return r_a[0] * m00 + r_a[3] * m10 + r_a[6] * m20, r_a[1] * m00 + r_a[4] * m10 + r_a[7] * m20


# Rows of the IK's lane block: one lane per pose and elbow/shoulder branch (4 per pose),
# each solving both wrist branches.
# The angle rows: theta_1..3, then theta_4..6 of the first and of the second wrist branch.
# _L_M0: column 0 of M; _L_RESIDUAL: per wrist branch, 1 where q6 needs _residual_q6.
_L_T, _L_ACTIVE, _L_SIN, _L_COS, _L_ANGLE, _L_FLAG, _L_REACH, _L_REACH0, _L_OUT = (
    0, 12, 13, 22, 31, 40, 42, 43, 44)
_L_M0, _L_RESIDUAL = 46, 49
_L_ROWS = 51
_POSES_PER_BLOCK = LANES // 4


@nb.njit(cache=True, inline="always", error_model="numpy")
def _elbow_argument(ax, ay, az, px, py, pz, a0, d1, d2, d6, ca0, sa0, ca1, case, coef_c, rho):
    """The wrist centre (x, y, z) in the frame before joint 1 and the cosine argument of
    the theta_3 sub-problem, from the flange's approach axis (ax, ay, az) and origin; the
    pose is out of reach where |argument| > 1."""
    # Undo Rx(alpha0) Tx(a0).
    x = px - d6 * ax - a0
    wy = py - d6 * ay
    wz = pz - d6 * az
    y = ca0 * wy + sa0 * wz
    z = -sa0 * wy + ca0 * wz - d1
    rr = x * x + y * y + z * z
    return x, y, z, (rr - coef_c) / rho if case == 0 else (ca1 * z - d2 - coef_c) / rho


@nb.njit(cache=True, error_model="numpy", **NO_RUNTIME)
def _arm_branch_lanes(block, ca, sa, a, d, case, coef_c, rho, cphi3, sphi3, flip_twin):
    """Every lane's elbow/shoulder branch (lane % 4 = 2 i3 + i2) and both of its wrist
    branches, as (sine, cosine) pairs per joint, with flags and reach margins (the
    module's algorithm, straight-line: unreachable sub-problems are clamped and flagged
    instead of skipped)."""
    ca0, sa0, ca1, sa1, ca2, sa2, ca3, sa3, ca4, sa4, ca5, sa5 = (
        ca[0], sa[0], ca[1], sa[1], ca[2], sa[2], ca[3], sa[3], ca[4], sa[4], ca[5], sa[5])
    a0, a1, a2, a3 = a[0], a[1], a[2], a[3]
    d1, d2, d3, d4, d6 = d[0], d[1], d[2], d[3], d[5]
    u1 = a3
    u2 = -sa3 * d4
    w3 = ca3 * d4 + d3
    for lane in range(LANES):
        t = (block[_L_T * LANES + lane], block[(_L_T + 1) * LANES + lane],
             block[(_L_T + 2) * LANES + lane], block[(_L_T + 3) * LANES + lane],
             block[(_L_T + 4) * LANES + lane], block[(_L_T + 5) * LANES + lane],
             block[(_L_T + 6) * LANES + lane], block[(_L_T + 7) * LANES + lane],
             block[(_L_T + 8) * LANES + lane])
        px = block[(_L_T + 9) * LANES + lane]
        py = block[(_L_T + 10) * LANES + lane]
        pz = block[(_L_T + 11) * LANES + lane]
        active = block[_L_ACTIVE * LANES + lane] > 0.0
        sign3 = 1.0 if (lane // 2) % 2 == 0 else -1.0
        sign2 = 1.0 if lane % 2 == 0 else -1.0
        x, y, z, c3arg = _elbow_argument(t[2], t[5], t[8], px, py, pz, a0, d1, d2, d6, ca0, sa0,
                                         ca1, case, coef_c, rho)
        rr = x * x + y * y + z * z
        rxy = math.sqrt(x * x + y * y)
        shoulder_flag = SHOULDER_SINGULAR if rxy < SINGULAR_TOL else np.uint8(0)
        reach0 = 1.0 - abs(c3arg)
        ok3 = abs(c3arg) <= 1.0 + REACH_TOL
        elbow_flag = ELBOW_SINGULAR if abs(c3arg) > 1.0 - 1e-12 else np.uint8(0)
        c3arg = min(1.0, max(-1.0, c3arg))
        # theta3 = phi3 +/- acos(c3arg)
        sb = sign3 * math.sqrt(1.0 - c3arg * c3arg)
        c3 = cphi3 * c3arg - sphi3 * sb
        s3 = sphi3 * c3arg + cphi3 * sb
        v1 = a2 + c3 * u1 - s3 * u2
        v2 = s3 * u1 + c3 * u2
        f1 = v1
        f2 = ca2 * v2 - sa2 * w3
        f3 = sa2 * v2 + ca2 * w3
        rf = math.sqrt(f1 * f1 + f2 * f2)
        ok_f = rf >= 1e-12
        rf = rf if ok_f else 1.0
        cphi2, sphi2 = f1 / rf, f2 / rf
        if case == 0:
            arg2 = (z - ca1 * (f3 + d2)) / (sa1 * rf)
        else:
            arg2 = (rr - a1 * a1 - (f1 * f1 + f2 * f2 + (f3 + d2) * (f3 + d2))) / (2.0 * a1 * rf)
        branch_reach = min(reach0, 1.0 - abs(arg2))
        ok2 = abs(arg2) <= 1.0 + REACH_TOL
        arg2 = min(1.0, max(-1.0, arg2))
        other2 = sign2 * math.sqrt(1.0 - arg2 * arg2)
        # beta = theta2 + phi2 with sin(beta) = arg2 (case 0) or cos(beta) = arg2.
        sbeta, cbeta = (arg2, other2) if case == 0 else (other2, arg2)
        c2 = cbeta * cphi2 + sbeta * sphi2
        s2 = sbeta * cphi2 - cbeta * sphi2
        g1 = a1 + c2 * f1 - s2 * f2
        g2 = ca1 * (s2 * f1 + c2 * f2) - sa1 * (f3 + d2)
        # theta1 = atan2(y, x) - atan2(g2, g1)
        c1 = x * g1 + y * g2
        s1 = y * g1 - x * g2
        norm1 = math.sqrt(c1 * c1 + s1 * s1)
        c1, s1 = (c1 / norm1, s1 / norm1) if rxy >= 1e-300 else (1.0, 0.0)
        # P = R03 Rx(alpha3); M = P^T R_target = Rz(th4) Rx(a4) Rz(th5) Rx(a5) Rz(th6).
        r_b = mat3_product(mat3_product(mat3_product(rx_rz(ca0, sa0, c1, s1),
                                                     rx_rz(ca1, sa1, c2, s2)),
                                        rx_rz(ca2, sa2, c3, s3)), rx_rz(ca3, sa3, 1.0, 0.0))
        # Only column 2 and row 2 of M are needed off the wrist singularity.
        m = (0.0, 0.0, r_b[0] * t[2] + r_b[3] * t[5] + r_b[6] * t[8],
             0.0, 0.0, r_b[1] * t[2] + r_b[4] * t[5] + r_b[7] * t[8],
             r_b[2] * t[0] + r_b[5] * t[3] + r_b[8] * t[6],
             r_b[2] * t[1] + r_b[5] * t[4] + r_b[8] * t[7],
             r_b[2] * t[2] + r_b[5] * t[5] + r_b[8] * t[8])
        c5 = (ca4 * ca5 - m[8]) / (sa4 * sa5)
        reach5 = min(branch_reach, 1.0 - abs(c5))
        ok5 = abs(c5) <= 1.0 + REACH_TOL
        c5 = min(1.0, max(-1.0, c5))
        qw = -ca4 * sa5 * c5 - sa4 * ca5
        # |sin q5| from the first-order components of M (not sqrt(1 - c5^2), which loses
        # half the digits next to q5 = 0).
        s5_abs = math.sqrt(max(0.0, m[2] ** 2 + m[5] ** 2 - qw * qw)) / abs(sa5)
        c4, s4, c6, s6, wrist0, regular0 = _wrist(m, s5_abs, c5, ca4, sa4, ca5, sa5)
        if flip_twin:
            # With |sin alpha_4| = |sin alpha_5| = 1 the second wrist branch is
            # (q4 + pi, -q5, q6 + pi): Rx(pi) Rz(t) Rx(pi) = Rz(-t).
            c4b, s4b, c6b, s6b, wrist1, regular1 = -c4, -s4, -c6, -s6, wrist0, regular0
        else:
            c4b, s4b, c6b, s6b, wrist1, regular1 = _wrist(m, -s5_abs, c5, ca4, sa4, ca5, sa5)
        # Column 0 of M, for the branches whose q6 comes from the residual rotation.
        block[_L_M0 * LANES + lane] = r_b[0] * t[0] + r_b[3] * t[3] + r_b[6] * t[6]
        block[(_L_M0 + 1) * LANES + lane] = r_b[1] * t[0] + r_b[4] * t[3] + r_b[7] * t[6]
        block[(_L_M0 + 2) * LANES + lane] = m[6]
        block[_L_RESIDUAL * LANES + lane] = 0.0 if regular0 else 1.0
        block[(_L_RESIDUAL + 1) * LANES + lane] = 0.0 if regular1 else 1.0
        # Reach: that of the deepest sub-problem solved (none when this branch is not
        # asked for or degenerate); the caller takes the best over a pose's branches.
        reach = reach0 if not ok3 else (-np.inf if not (active and ok_f) else
                                        (branch_reach if not ok2 else reach5))
        solved = active and ok3 and ok_f and ok2 and ok5
        block[_L_REACH * LANES + lane] = reach
        block[_L_REACH0 * LANES + lane] = reach0
        singular = shoulder_flag | elbow_flag
        block[_L_FLAG * LANES + lane] = float(singular | wrist0) if solved else float(UNREACHABLE)
        block[(_L_FLAG + 1) * LANES + lane] = (float(singular | wrist1) if solved
                                               else float(UNREACHABLE))
        sin_at, cos_at = _L_SIN * LANES + lane, _L_COS * LANES + lane
        block[sin_at], block[cos_at] = s1, c1
        block[sin_at + LANES], block[cos_at + LANES] = s2, c2
        block[sin_at + 2 * LANES], block[cos_at + 2 * LANES] = s3, c3
        block[sin_at + 3 * LANES], block[cos_at + 3 * LANES] = s4, c4
        block[sin_at + 4 * LANES], block[cos_at + 4 * LANES] = s5_abs, c5
        block[sin_at + 5 * LANES], block[cos_at + 5 * LANES] = s6, c6
        block[sin_at + 6 * LANES], block[cos_at + 6 * LANES] = s4b, c4b
        block[sin_at + 7 * LANES], block[cos_at + 7 * LANES] = -s5_abs, c5
        block[sin_at + 8 * LANES], block[cos_at + 8 * LANES] = s6b, c6b


@nb.njit(cache=True, error_model="numpy", **NO_RUNTIME)
def _place_lanes(block, offset, lower, upper):
    """Each angle row minus its joint offset, into [lower, lower + 2 pi) (in place), and
    per wrist branch whether a joint of this shift is above its upper limit (_L_OUT)."""
    out0, out1 = _L_OUT * LANES, (_L_OUT + 1) * LANES
    for lane in range(LANES):
        block[out0 + lane] = 0.0
        block[out1 + lane] = 0.0
    for k in range(9):
        j = k if k < 3 else 3 + (k - 3) % 3
        lo = lower[j] - LIMIT_TOL_RAD
        shift, hi = offset[j] + lo, upper[j] + LIMIT_TOL_RAD
        row = (_L_ANGLE + k) * LANES
        # Rows 0-2 belong to both wrist branches, 3-5 to the first, 6-8 to the second.
        first, second = k < 6, k < 3 or k >= 6
        for lane in range(LANES):
            span = block[row + lane] - shift
            # atan2 angles minus an offset are within one turn of [0, 2 pi): the first
            # correction; the second only for offsets beyond a turn.
            # (Conditional expressions, not bool arithmetic: numpy refuses to subtract
            # booleans when the reference path runs this without the compiler.)
            span += TWO_PI * ((1.0 if span < 0.0 else 0.0)
                               - (1.0 if span >= TWO_PI else 0.0))
            span = (span - TWO_PI * np.floor(span / TWO_PI)
                    if span < 0.0 or span >= TWO_PI else span)
            value = lo + span
            block[row + lane] = value
            above = value > hi
            block[out0 + lane] = 1.0 if above and first else block[out0 + lane]
            block[out1 + lane] = 1.0 if above and second else block[out1 + lane]


@nb.njit(cache=True, inline="always")
def _angle_row(joint, wrist):
    """The angle row of a joint on a wrist branch (rows 0-2 are shared)."""
    return _L_ANGLE + (joint if joint < 3 else joint + 3 * wrist)


@nb.njit(cache=True, error_model="numpy", **NO_RUNTIME)
def _angles_stage(block):
    """Every branch's nine angles from their (sine, cosine) rows, one vectorised pass."""
    atan2_lanes(block, _L_SIN, _L_COS, _L_ANGLE, 9)


class IKConstants(NamedTuple):
    """What the compiled solver reads of the robot (:meth:`AnalyticIK.kernel_arguments`).

    Attributes:
        t_ball_inv: T_ball^-1, (4, 4).
        alpha, a, d, offset: MDH rows, (6,).
        lower, upper: Joint limits, rad, (6,).
        nrep: 2 pi shifts per joint that fit its range, int64 (6,).
        case: The shoulder case of a spherical wrist (a_1 = 0, or axes 1 and 2 parallel).
        flip_twin: Whether the wrist makes twins (q4 + pi, -q5, q6 + pi).
        solver: Which solver solves the arm, as its :func:`solver_tag` (a type to the
            kernels, which so compile only the solvers used).
        seeds: The seed configurations of the seeded Newton solver, (8, 6) (zeros for the
            closed forms).
    """

    t_ball_inv: np.ndarray
    alpha: np.ndarray
    a: np.ndarray
    d: np.ndarray
    offset: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    nrep: np.ndarray
    case: int
    flip_twin: bool
    solver: tuple
    seeds: np.ndarray


class IKWorkspace(NamedTuple):
    """The scratch :func:`_ik_kernel` works in (allocate once, reuse across calls).

    Attributes:
        block: Its lane block.
        flange: A flange pose, (3, 4).
        block_poses: The poses of a block, int64 (poses per block,).
        twist: Cosines (row 0) and sines (row 1) of the twists, (2, 6).
        frames, jac, system, q, det: The seeded Newton solver's link frames (6, 4, 4),
            Jacobian (6, 6), normal equations (6, 7), joints (6,) and determinant (1,).
    """

    block: np.ndarray
    flange: np.ndarray
    block_poses: np.ndarray
    twist: np.ndarray
    frames: np.ndarray
    jac: np.ndarray
    system: np.ndarray
    q: np.ndarray
    det: np.ndarray


@register_jitable
def ik_workspace():
    """A fresh :class:`IKWorkspace` (plain Python from Python; compiled into a kernel that
    calls it, so that a workspace allocated from Python compiles nothing)."""
    return IKWorkspace(np.zeros(_L_ROWS * LANES), np.empty((3, 4)),
                       np.empty(_POSES_PER_BLOCK, dtype=np.int64), np.empty((2, 6)),
                       np.empty((6, 4, 4)), np.empty((6, 6)), np.empty((6, 7)), np.empty(6),
                       np.empty(1))


def solver_tag(solver: IKSolver) -> tuple[int, ...]:
    """The solver as a type the kernels specialise on: ``int(solver) + 1`` zeros.

    Numba types a tuple by its length, so every compiled function that takes the IK's
    constants gets one specialisation per solver, with only that solver's code in it
    (a solver chosen by an ``if`` on a value is compiled into every caller whatever the
    arm, since type inference reaches every branch). A process so compiles only the
    solvers of the arms it plans: the default robot's first run skips four of five.
    """
    return (0,) * (int(solver) + 1)


def solver_of_tag(tag: tuple[int, ...]) -> IKSolver:
    """The :class:`IKSolver` of a :func:`solver_tag`."""
    return IKSolver(len(tag) - 1)


def _solve_by_tag(t_ball, pinned, ik, q_out, flags_out, reach_out, workspace):
    """The solver of ``ik.solver``'s tag, chosen in Python (``NUMBA_DISABLE_JIT`` runs
    this; compiled callers get the overload below, which chooses while typing)."""
    _SOLVER_KERNELS[solver_of_tag(ik.solver)](t_ball, pinned, ik, q_out, flags_out,
                                              reach_out, workspace)


@overload(_solve_by_tag, inline="always")
def _solve_by_tag_typed(t_ball, pinned, ik, q_out, flags_out, reach_out, workspace):
    tag = ik.types[ik.fields.index("solver")]
    kernel = _SOLVER_KERNELS[IKSolver(tag.count - 1)]

    def solve(t_ball, pinned, ik, q_out, flags_out, reach_out, workspace):
        kernel(t_ball, pinned, ik, q_out, flags_out, reach_out, workspace)

    return solve


@nb.njit(cache=True, error_model="numpy", **NO_RUNTIME)
def _ik_kernel(t_ball, pinned, ik, q_out, flags_out, reach_out, workspace):
    """All IK candidates of ball poses (N, 4, 4) by the arm's solver (see
    :class:`AnalyticIK`; ``ik.solver`` is its :func:`solver_tag`), into q_out (N, S, 6),
    flags_out (N, S) and reach_out (N,)."""
    _solve_by_tag(t_ball, pinned, ik, q_out, flags_out, reach_out, workspace)


@nb.njit(cache=True, error_model="numpy", **NO_RUNTIME)
def _ik_spherical_kernel(t_ball, pinned, ik, q_out, flags_out, reach_out, workspace):
    # pinned[n] >= 0 solves only the elbow/shoulder branch of that candidate slot (both
    # wrist solutions); its reach margin is then that branch's own.
    # Poses whose elbow can reach go through lane blocks of _POSES_PER_BLOCK: their
    # branches as (sine, cosine) pairs (_arm_branch_lanes), the flagged singular wrists'
    # q6 fixed, one vectorised atan2 pass, the angles placed into the joint ranges
    # (_place_lanes), then copied out per candidate slot.
    n_poses = t_ball.shape[0]
    n_shift = q_out.shape[1] // 8
    t_ball_inv, alpha, a, d, offset = ik.t_ball_inv, ik.alpha, ik.a, ik.d, ik.offset
    lower, upper, nrep, case, flip_twin = ik.lower, ik.upper, ik.nrep, ik.case, ik.flip_twin
    block, flange, block_poses, twist = (workspace.block, workspace.flange,
                                         workspace.block_poses, workspace.twist)
    ca, sa = twist_table(alpha, twist)
    u1, u2, w3 = a[3], -sa[3] * d[3], ca[3] * d[3] + d[2]
    if case == 0:
        coef_a = 2.0 * (a[2] * u1 + d[1] * sa[2] * u2)
        coef_b = 2.0 * (d[1] * sa[2] * u1 - a[2] * u2)
        coef_c = a[2] * a[2] + u1 * u1 + u2 * u2 + w3 * w3 + d[1] * d[1] + 2.0 * d[1] * ca[2] * w3
    else:
        coef_a = sa[2] * u2
        coef_b = sa[2] * u1
        coef_c = ca[2] * w3
    rho = np.hypot(coef_a, coef_b)
    cphi3, sphi3 = coef_a / rho, coef_b / rho
    cursor = 0
    while cursor < n_poses:
        # The next poses the elbow can reach get the block's lanes; the others (a third of
        # random release points) are answered here.
        used = 0
        while used < _POSES_PER_BLOCK and cursor < n_poses:
            n = cursor
            cursor += 1
            # Flange pose = ball pose @ inv(T_ball).
            tb = t_ball[n]
            for r in range(3):
                for c in range(4):
                    flange[r, c] = (tb[r, 0] * t_ball_inv[0, c] + tb[r, 1] * t_ball_inv[1, c]
                                    + tb[r, 2] * t_ball_inv[2, c] + tb[r, 3] * t_ball_inv[3, c])
            _, _, _, c3arg = _elbow_argument(
                flange[0, 2], flange[1, 2], flange[2, 2], flange[0, 3], flange[1, 3],
                flange[2, 3], a[0], d[0], d[1], d[5], ca[0], sa[0], ca[1], case, coef_c, rho)
            if abs(c3arg) > 1.0 + REACH_TOL:
                reach_out[n] = 1.0 - abs(c3arg)
                for k in range(q_out.shape[1]):
                    flags_out[n, k] = UNREACHABLE
                    for j in range(6):
                        q_out[n, k, j] = 0.0
                continue
            i = used
            block_poses[i] = n
            used += 1
            # Rotation row-major, then position.
            for r in range(3):
                for c in range(4):
                    row = _L_T + 9 + r if c == 3 else _L_T + 3 * r + c
                    for b in range(4):
                        block[row * LANES + 4 * i + b] = flange[r, c]
            group = pinned[n] // n_shift
            for b in range(4):
                asked = pinned[n] < 0 or group // 2 == b
                block[_L_ACTIVE * LANES + 4 * i + b] = 1.0 if asked else 0.0
        if used == 0:
            continue
        _arm_branch_lanes(block, ca, sa, a, d, case, coef_c, rho, cphi3, sphi3, flip_twin)
        for lane in range(4 * used):
            for wrist in range(2):
                if block[(_L_RESIDUAL + wrist) * LANES + lane] == 0.0:
                    continue
                if wrist == 1 and flip_twin:  # the twin of the first branch, fixed above
                    c6 = -block[(_L_COS + 5) * LANES + lane]
                    s6 = -block[(_L_SIN + 5) * LANES + lane]
                else:
                    k = 3 + 3 * wrist  # theta_4 of this wrist branch; theta_5, theta_6 follow
                    c6, s6 = _residual_q6(
                        block[_L_M0 * LANES + lane], block[(_L_M0 + 1) * LANES + lane],
                        block[(_L_M0 + 2) * LANES + lane], block[(_L_COS + k) * LANES + lane],
                        block[(_L_SIN + k) * LANES + lane],
                        block[(_L_SIN + k + 1) * LANES + lane],
                        block[(_L_COS + k + 1) * LANES + lane], ca[4], sa[4], ca[5], sa[5])
                block[(_L_COS + 5 + 3 * wrist) * LANES + lane] = c6
                block[(_L_SIN + 5 + 3 * wrist) * LANES + lane] = s6
        _angles_stage(block)
        _place_lanes(block, offset, lower, upper)
        for i in range(used):
            n = block_poses[i]
            reach = -np.inf
            for b in range(4):
                reach = max(reach, block[_L_REACH * LANES + 4 * i + b])
            reach_out[n] = reach if reach > -np.inf else block[_L_REACH0 * LANES + 4 * i]
            for g in range(8):
                lane, wrist = 4 * i + g // 2, g % 2
                base = g * n_shift
                flag = np.uint8(block[(_L_FLAG + wrist) * LANES + lane])
                if flag & UNREACHABLE:
                    for k in range(base, base + n_shift):
                        flags_out[n, k] = UNREACHABLE
                        for j in range(6):
                            q_out[n, k, j] = 0.0
                    continue
                if n_shift == 1:
                    if block[(_L_OUT + wrist) * LANES + lane] > 0.0:
                        flag |= OUT_OF_LIMITS
                    for j in range(6):
                        q_out[n, base, j] = block[_angle_row(j, wrist) * LANES + lane]
                    flags_out[n, base] = flag
                    continue
                # Every combination of 2 pi shifts that keeps each joint inside its range.
                for k in range(n_shift):
                    rem = k
                    shifted_flag = flag
                    for j in range(6):
                        shift = rem % nrep[j]
                        rem //= nrep[j]
                        placed = block[_angle_row(j, wrist) * LANES + lane]
                        value = placed + TWO_PI * shift
                        if value > upper[j] + LIMIT_TOL_RAD:
                            shifted_flag |= OUT_OF_LIMITS
                            value = placed
                        q_out[n, base + k, j] = value
                    flags_out[n, base + k] = shifted_flag


_SOLVER_KERNELS = {IKSolver.SPHERICAL_LANES: _ik_spherical_kernel,
                   IKSolver.THREE_PARALLEL: _ik_parallel_kernel,
                   IKSolver.OPW: _ik_opw_kernel,
                   IKSolver.SPHERICAL_SHOULDER: _ik_shoulder_kernel,
                   IKSolver.SEEDED_NEWTON: _ik_seeded_kernel}
"""The compiled solver of each :class:`IKSolver`."""


def _spherical_wrist_misfit(robot: Robot) -> str | None:
    """Why the spherical-wrist solver cannot take this arm, or None when it can."""
    alpha, a, d = robot.mdh_alpha_rad, robot.mdh_a_m, robot.mdh_d_m
    for label, value in (("a_4 (row 5 a_m)", a[4]), ("d_5 (row 5 d_m)", d[4]),
                         ("a_5 (row 6 a_m)", a[5])):
        if abs(value) > _GEOMETRY_TOL_M:
            return f"{label} = {value} m (a spherical wrist needs a_4 = d_5 = a_5 = 0)"
    for label, value in (("alpha_4 (row 5)", alpha[4]), ("alpha_5 (row 6)", alpha[5])):
        if abs(math.sin(value)) < _PARALLEL_TOL:
            return (f"{label} = {math.degrees(value)} deg makes wrist axes parallel "
                    "(sin(alpha_4), sin(alpha_5) != 0 needed)")
    return None


def _three_parallel_misfit(robot: Robot) -> str | None:
    """Why the three-parallel-axes solver cannot take this arm, or None when it can."""
    alpha, a = robot.mdh_alpha_rad, robot.mdh_a_m
    for label, value in (("alpha_2 (row 3)", alpha[2]), ("alpha_3 (row 4)", alpha[3])):
        if abs(math.sin(value)) > _PARALLEL_TOL:
            return f"{label} = {math.degrees(value)} deg (axes 2, 3, 4 parallel need 0 or 180)"
    if abs(math.sin(alpha[1])) < _PARALLEL_TOL:
        return "alpha_1 (row 2) makes axes 1 and 2 parallel"
    for label, value in (("a_2 (row 3 a_m)", a[2]), ("a_3 (row 4 a_m)", a[3])):
        if abs(value) <= _GEOMETRY_TOL_M:
            return f"{label} = {value} m (the two planar links need a_2, a_3 != 0)"
    for label, value in (("alpha_4 (row 5)", alpha[4]), ("alpha_5 (row 6)", alpha[5])):
        if abs(math.sin(value)) < _PARALLEL_TOL:
            return f"{label} = {math.degrees(value)} deg makes wrist axes parallel"
    if abs(a[5]) > _GEOMETRY_TOL_M:
        return f"a_5 (row 6 a_m) = {a[5]} m (axis 6 must pass through frame 5's origin)"
    return None


def kinematic_family(robot: Robot) -> KinematicFamily:
    """The arm's geometry class, from its joint axes (MDH rows): a spherical wrist
    (Pieper), three parallel axes (the UR family), or a general 6R; for a 7R arm
    :func:`~throwplan.kinematics.ik_redundant.redundant_family`'s."""
    if robot.redundant:
        return redundant_family(robot)
    if _spherical_wrist_misfit(robot) is None:
        return KinematicFamily.SPHERICAL_WRIST
    if _three_parallel_misfit(robot) is None:
        return KinematicFamily.THREE_PARALLEL
    if panda_type_misfit(robot) is None:
        return KinematicFamily.SPHERICAL_SHOULDER_6R
    if pieper_triple(robot) is not None:
        return KinematicFamily.PIEPER
    return KinematicFamily.GENERAL


def pieper_triple(robot: Robot) -> tuple[int, int, int] | None:
    """The first three consecutive axes (1-based) of a 6R arm that meet in one point or
    are parallel, or None: in MDH rows, axes j, j+1, j+2 are parallel when the twists of
    rows j+1 and j+2 are 0 or 180 deg, and meet when a of both rows and d of row j+1 are
    zero."""
    alpha, a, d = robot.mdh_alpha_rad, robot.mdh_a_m, robot.mdh_d_m
    for j in range(4):
        parallel = all(abs(math.sin(alpha[k])) < _PARALLEL_TOL for k in (j + 1, j + 2))
        meet = all(abs(v) <= _GEOMETRY_TOL_M for v in (a[j + 1], a[j + 2], d[j + 1]))
        if parallel or meet:
            return (j + 1, j + 2, j + 3)
    return None


class KernelIK:
    """What the compiled IK solvers share: the candidate slots (8 groups times the 2 pi
    shifts each joint's range holds), the constants the kernel reads, and a batched
    solve. Subclasses set ``robot``, ``family``, ``solver``, ``_case``, ``_flip_twin`` and
    ``_seeds``, then call ``_init_slots``."""

    def _init_slots(self, robot: Robot) -> None:
        self._nrep = shift_counts(robot)
        self.n_candidates = 8 * int(np.prod(self._nrep))
        self.twin_stride = self.n_candidates // 8 if self._flip_twin else 0
        """Slot s + twin_stride is the wrist twin (q4 + pi, -q5, q6 + pi) of slot s when
        (s // twin_stride) is even; 0 when the wrist has no such twins."""
        self._t_ball_inv = np.linalg.inv(robot.transform_ball_to_flange)

    def kernel_arguments(self) -> IKConstants:
        """The constants of the compiled solver, for callers that fuse it into their own
        kernel (``_ik_kernel(poses, pinned, these, q, flags, reach, ik_workspace())``),
        its arrays read-only (:func:`throwplan._arrays.read_only`)."""
        cached = getattr(self, "_kernel_arguments", None)
        if cached is not None:  # the solver's constants never change: frozen once
            return cached
        r = self.robot
        self._kernel_arguments = read_only(IKConstants(
            t_ball_inv=self._t_ball_inv, alpha=r.mdh_alpha_rad, a=r.mdh_a_m, d=r.mdh_d_m,
            offset=r.mdh_theta_offset_rad, lower=r.position_lower_rad,
            upper=r.position_upper_rad, nrep=self._nrep, case=int(self._case),
            flip_twin=bool(self._flip_twin), solver=solver_tag(self.solver),
            seeds=self._seeds))
        return self._kernel_arguments

    def solve(self, transform_ball_to_world: np.ndarray) -> IKSolutions:
        """IK for ball-frame poses (flange @ T_ball), array (N, 4, 4) or (4, 4).

        Returns:
            IKSolutions with N rows (N = 1 for a single pose).
        """
        t, _ = as_batch(transform_ball_to_world, (4, 4), "transform_ball_to_world")
        q = np.empty((t.shape[0], self.n_candidates, 6))
        flags = np.empty((t.shape[0], self.n_candidates), dtype=np.uint8)
        reach = np.empty(t.shape[0])
        _ik_kernel(t, np.full(t.shape[0], -1, dtype=np.int64), self.kernel_arguments(), q,
                   flags, reach, ik_workspace())
        return IKSolutions(q_rad=q, flags=flags, reach_margin=reach)


class AnalyticIK(KernelIK):
    """Closed-form inverse kinematics of one robot, all solutions; construct once, solve
    many batches.

    The solver follows the arm's :func:`kinematic_family`: a spherical wrist (this
    module's Pieper solver, which also needs a_1 = 0 or sin(alpha_1) = 0), or three
    parallel axes (:mod:`throwplan.kinematics.ik_parallel`). Both give 8 branches.

    Args:
        robot: A 6R arm of one of those families.

    Raises:
        UnsupportedKinematicsError: naming the geometry and the MDH parameters that keep
            the arm out of both families.
    """

    def __init__(self, robot: Robot):
        robot.require_six_joints("the 6R analytic IK (AnalyticIK)")
        self.robot = robot
        self.family = kinematic_family(robot)
        alpha, a, d = robot.mdh_alpha_rad, robot.mdh_a_m, robot.mdh_d_m
        self._case = _CASE_A1_ZERO
        self._flip_twin = False
        self.solver = {KinematicFamily.THREE_PARALLEL: IKSolver.THREE_PARALLEL,
                       KinematicFamily.SPHERICAL_SHOULDER_6R: IKSolver.SPHERICAL_SHOULDER,
                       }.get(self.family, IKSolver.SPHERICAL_LANES)
        if self.family in (KinematicFamily.GENERAL, KinematicFamily.PIEPER):
            raise UnsupportedKinematicsError(
                f"robot '{robot.name}' ({self.family.describe()}) has no closed-form IK "
                "here, GeneralIK solves it: "
                f"not a spherical wrist ({_spherical_wrist_misfit(robot)}), not three parallel "
                f"axes ({_three_parallel_misfit(robot)}), not a spherical shoulder with axes "
                f"5 and 6 meeting ({panda_type_misfit(robot)})", field=NO_CLOSED_FORM,
                value=self.family.name, allowed=_CLOSED_FORMS)
        if self.family is KinematicFamily.SPHERICAL_SHOULDER_6R and elbow_is_degenerate(robot):
            raise UnsupportedKinematicsError(
                f"robot '{robot.name}': the elbow (joint 4) does not change the "
                "shoulder-wrist distance, so the position sub-problem is degenerate "
                "(rank-deficient arm)")
        if self.family is KinematicFamily.SPHERICAL_WRIST:
            if abs(a[1]) <= _GEOMETRY_TOL_M and abs(math.sin(alpha[1])) > _PARALLEL_TOL:
                u1, u2 = a[3], -math.sin(alpha[3]) * d[3]
                rho = math.hypot(a[2] * u1 + d[1] * math.sin(alpha[2]) * u2,
                                 d[1] * math.sin(alpha[2]) * u1 - a[2] * u2)
            elif abs(math.sin(alpha[1])) <= _PARALLEL_TOL and abs(a[1]) > _GEOMETRY_TOL_M:
                self._case = _CASE_PARALLEL_12
                rho = abs(math.sin(alpha[2])) * math.hypot(a[3], math.sin(alpha[3]) * d[3])
            elif abs(math.sin(alpha[2])) <= _PARALLEL_TOL and abs(math.sin(alpha[1])) > _PARALLEL_TOL:
                # A shoulder offset with axes 2 and 3 parallel: the OPW-type arms.
                self.solver = IKSolver.OPW
                forearm = math.hypot(a[3], math.sin(alpha[3]) * d[3])
                if min(abs(a[2]), forearm) < 1e-9:
                    raise UnsupportedKinematicsError(
                        f"robot '{robot.name}': a_1 = {a[1]} m with a_2 = {a[2]} m and a "
                        f"forearm of {forearm} m: axes 2 and 3 coincide or the elbow does "
                        "not move the wrist centre, so the position sub-problem is "
                        "degenerate (rank-deficient arm)")
                rho = min(abs(a[2]), forearm)
            else:
                raise UnsupportedKinematicsError(
                    f"robot '{robot.name}': a_1 = {a[1]} m, alpha_1 = {math.degrees(alpha[1])} "
                    f"deg and alpha_2 = {math.degrees(alpha[2])} deg; the spherical-wrist IK "
                    "needs a_1 = 0, or alpha_1 in {0, 180} deg, or axes 2 and 3 parallel "
                    "(alpha_2 in {0, 180} deg); GeneralIK solves it", field=NO_CLOSED_FORM,
                    value=self.family.name, allowed=_CLOSED_FORMS)
            if rho < 1e-9:
                raise UnsupportedKinematicsError(
                    f"robot '{robot.name}': the elbow (joint 3) does not change the wrist-centre "
                    "distance, so the position sub-problem is degenerate (rank-deficient arm)"
                )
            self._flip_twin = bool(abs(abs(math.sin(alpha[4])) - 1.0) < 1e-12
                                   and abs(abs(math.sin(alpha[5])) - 1.0) < 1e-12)
        self._seeds = np.zeros((N_SEEDS, 6))
        self._init_slots(robot)


class SeededIK(KernelIK):
    """The planning IK of a 6R arm without a closed form (the GENERAL and PIEPER classes):
    what damped Newton steps reach from eight seed configurations
    (:mod:`throwplan.kinematics.ik_seeded`), compiled into the throw kernel like the
    closed forms. Not every solution of a pose: :class:`~throwplan.kinematics.GeneralIK`
    gives all.

    Args:
        robot: A 6R arm.
    """

    def __init__(self, robot: Robot):
        robot.require_six_joints("the seeded 6R IK (SeededIK)")
        self.robot = robot
        self.family = kinematic_family(robot)
        self.solver = IKSolver.SEEDED_NEWTON
        self._case = _CASE_A1_ZERO
        self._flip_twin = False
        self._seeds = planning_seeds(robot)
        self._init_slots(robot)


def planning_ik(robot: Robot) -> KernelIK:
    """The IK the throw kernel plans with: the arm's closed form, or :class:`SeededIK`
    for an arm that has none (raises for a degenerate arm, naming what makes it so)."""
    try:
        return AnalyticIK(robot)
    except UnsupportedKinematicsError as refusal:
        if refusal.field != NO_CLOSED_FORM:
            raise
    refuse_degenerate(robot)
    return SeededIK(robot)
