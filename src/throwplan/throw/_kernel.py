"""Compiled inner loop of the throw model: release state, IK-branch choice, margins.

Called by :meth:`throwplan.throw.model.ThrowProblem.evaluate`; see there for the meaning
of every output. Poses go chunk by chunk: the IK of the chunk, then its branches in
branch blocks (one lane per IK branch: Jacobian, release rates and condition number by
3x3 blocks, violations of (2)-(6), torques where the choice compares currents), the
wrist twins' from their partners' lanes, then the whole-motion samples of the chosen
branches in sample blocks (see :mod:`throwplan._lanes`).

The inputs, outputs and scratch are the named structures of :mod:`throwplan.throw.layout`,
which also defines the columns of ``margins`` (U(h)). ``_evaluate_chunk`` is a driver of
stages, each compiled once (inlining them made the first compile of this module take
twice as long, for the same run time):

1. ``_reset_outputs``; per sweep ``_gather_branches`` (a lane per branch, wrist twins
   paired with their partners);
2. per branch block ``_release_state_block`` (step 3: Jacobian, release rates and
   conditioning), ``_twin_block`` and ``_choose_branches`` (the paper's step 3);
3. ``_quick_currents_of_chosen``, ``_kinematic_margins_and_samples`` and
   ``_current_margins`` (step 5).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
from numba.extending import register_jitable
import numpy as np

from throwplan._jit import NO_RUNTIME, copy_into
from throwplan._lanes import LANES
from throwplan.dynamics.rnea import RNEA_LANE_WORK_ROWS, rnea_lanes
from throwplan.kinematics._vecmath import mat3_inverse, mat3_product, mat3_vector, sincos_lanes
from throwplan.kinematics.ik import (
    OUT_OF_LIMITS,
    UNREACHABLE,
    IKConstants,
    _ik_kernel,
    ik_workspace,
)
from throwplan.kinematics.jacobian import JACOBIAN_LANE_WORK_ROWS, jacobian_lanes
from throwplan.throw.layout import (
    KINEMATIC_COLUMNS,
    MOTOR_CURRENT,
    SUPPLY_CURRENT,
    ChunkWorkspace,
    KernelInputs,
    KernelStatus,
    KernelWorkspace,
    ThrowConstants,
    ThrowOutputs,
)
from throwplan.throw.flight import (
    FLIGHT_LANE_ROWS,
    drag_release_velocities,
    has_drag,
    named_drag,
)
from throwplan.throw.release import _release_frame_kernel, _release_point_kernel
from throwplan.throw.release_window import margins_of_window
from throwplan.throw.spline import spline_lanes

# KernelStatus's codes as plain ints, the form compiled code compares int8 arrays with.
STATUS_OK = int(KernelStatus.OK)
STATUS_UNREACHABLE = int(KernelStatus.UNREACHABLE)
STATUS_NO_IK_WITHIN_LIMITS = int(KernelStatus.NO_IK_WITHIN_LIMITS)
STATUS_SINGULAR = int(KernelStatus.SINGULAR)
STATUS_NO_FLIGHT = int(KernelStatus.NO_FLIGHT)

NOT_EVALUATED = -1.0
"""Margin given to constraints that cannot be evaluated (the paper's 'high predefined value')."""

_PIVOT_TOL = 1e-13


@nb.njit(cache=True, **NO_RUNTIME)
def _lu_solve_with_condition(jac, rhs, x, lu, perm, y):
    """Solve jac x = rhs (6x6) by LU with partial pivoting; return the Frobenius-norm
    condition number ||J||_F ||J^-1||_F.

    The Frobenius number is smooth wherever J is invertible (the 1- and 2-norm ones have
    kinks where the maximising column or singular value changes), so the conditioning
    margin built on it has the derivatives an optimiser needs; it bounds the 2-norm number
    from above, kappa_2 <= kappa_F <= 6 kappa_2. lu (6, 6), perm (6,) int and y (6,) are
    scratch. Returns inf (and x = 0) when a pivot vanishes.
    """
    for i in range(6):
        perm[i] = i
        for j in range(6):
            lu[i, j] = jac[i, j]
    norm1 = 0.0
    norm_f2 = 0.0
    for j in range(6):
        col = 0.0
        for i in range(6):
            col += abs(jac[i, j])
            norm_f2 += jac[i, j] * jac[i, j]
        norm1 = max(norm1, col)
    for k in range(6):
        p = k
        for i in range(k + 1, 6):
            if abs(lu[i, k]) > abs(lu[p, k]):
                p = i
        if abs(lu[p, k]) < _PIVOT_TOL * norm1:
            x[:] = 0.0
            return np.inf
        if p != k:
            for j in range(6):
                lu[k, j], lu[p, j] = lu[p, j], lu[k, j]
            perm[k], perm[p] = perm[p], perm[k]
        for i in range(k + 1, 6):
            lu[i, k] /= lu[k, k]
            for j in range(k + 1, 6):
                lu[i, j] -= lu[i, k] * lu[k, j]
    # Columns 0..5 of the inverse give ||J^-1||_F; column 6 is the requested solution.
    inv_norm_f2 = 0.0
    for c in range(7):
        for i in range(6):
            b = rhs[perm[i]] if c == 6 else (1.0 if perm[i] == c else 0.0)
            for j in range(i):
                b -= lu[i, j] * y[j]
            y[i] = b
        for i in range(5, -1, -1):
            b = y[i]
            for j in range(i + 1, 6):
                b -= lu[i, j] * y[j]
            y[i] = b / lu[i, i]
        if c == 6:
            for i in range(6):
                x[i] = y[i]
        else:
            for i in range(6):
                inv_norm_f2 += y[i] * y[i]
    return np.sqrt(norm_f2 * inv_norm_f2)


@nb.njit(cache=True, inline="always")
def _kinematic_margins(q_r, qd_r, h_a, h_b, lower, upper, vel, acc, jerk, out):
    """Margins of (2)-(6) into out[0:30]; returns the summed violation."""
    violation = 0.0
    to_start, to_end = 2.0 * h_a / 3.0, 2.0 * h_b / 3.0
    step_rate = 2.0 / min(h_a, h_b)  # the acceleration step is step_rate |qd_r|
    for j in range(6):
        span = upper[j] - lower[j]
        q0 = q_r[j] - qd_r[j] * to_start
        q1 = q_r[j] + qd_r[j] * to_end
        speed = abs(qd_r[j])
        out[j] = (upper[j] - max(q0, q1)) / span
        out[6 + j] = (min(q0, q1) - lower[j]) / span
        out[12 + j] = 1.0 - speed / vel[j]
        out[18 + j] = 1.0 - step_rate * speed / acc[j]
        out[24 + j] = 1.0 - step_rate * speed / min(h_a, h_b) / jerk[j]
    for i in range(30):
        if out[i] < 0.0:
            violation -= out[i]
    return violation


@nb.njit(cache=True, inline="always")
def _currents(qd, tau, k_b, k_m, feeds, out):
    """Eq. (9) per motor into out[0:6], and each supply's sum into out[6:6 + n]."""
    for j in range(6):
        out[j] = k_b[j] * abs(qd[j]) + k_m[j] * abs(tau[j])
    for k in range(feeds.shape[0]):
        total = 0.0
        for j in range(6):
            if feeds[k, j]:
                total += out[j]
        out[6 + k] = total


@nb.njit(cache=True, inline="always")
def _refined_peak(values, count):
    """Largest of count uniform samples, refined by a parabola through the top three."""
    k = 0
    for i in range(1, count):
        if values[i] > values[k]:
            k = i
    peak = values[k]
    if 0 < k < count - 1:
        curvature = values[k - 1] - 2.0 * values[k] + values[k + 1]
        if curvature < 0.0:
            slope = values[k + 1] - values[k - 1]
            peak = values[k] - slope * slope / (8.0 * curvature)
    return peak


_TRUSTED_RATIO = 1e-2
"""Smallest Hadamard ratio (see :func:`mat3_inverse`) of the two 3x3 pivots for which
:func:`_solve_lanes` trusts its block solution; below it the lane is solved by LU."""


@nb.njit(cache=True, inline="always")
def _frobenius2(x):
    total = 0.0
    for value in x:
        total += value * value
    return total


@nb.njit(cache=True, inline="always", error_model="numpy")
def _solve_lanes(block, jac_row, rhs_row, x_row, kappa_row, lu_row):
    """qd = J^-1 rhs and the Frobenius-norm condition number ||J||_F ||J^-1||_F of every
    lane of a lane block, by 3x3 blocks.

    With J = [[Jv1, Jv2], [Jw1, Jw2]] (rows: ball velocity, hand angular velocity; columns:
    joints 1-3, 4-6) the system is [[A, B], [C, D]] [qd_456; qd_123] = [w; v] with the
    wrist block A = Jw2, B = Jw1, C = Jv2, D = Jv1, and the Schur complement
    S = D - C A^-1 B gives qd_123 = S^-1 (v - C A^-1 w), qd_456 = A^-1 (w - B qd_123) and
    every block of J^-1 from the two 3x3 inverses, straight-line code that vectorises.
    Where the Hadamard ratio of A or S is below ``_TRUSTED_RATIO`` (near a wrist
    singularity, or a J that is nearly singular or badly scaled) the lane's lu_row is set to 1
    and the caller solves it by :func:`_lu_solve_with_condition`, with pivoting.

    Rows: J entry (r, c) at jac_row + 6 r + c, rhs at the 6 rows from rhs_row, qd into the
    6 rows from x_row, the condition number into kappa_row, the flag into lu_row.
    """
    for lane in range(LANES):
        o = jac_row * LANES + lane
        d = (block[o], block[o + LANES], block[o + 2 * LANES],
             block[o + 6 * LANES], block[o + 7 * LANES], block[o + 8 * LANES],
             block[o + 12 * LANES], block[o + 13 * LANES], block[o + 14 * LANES])
        c = (block[o + 3 * LANES], block[o + 4 * LANES], block[o + 5 * LANES],
             block[o + 9 * LANES], block[o + 10 * LANES], block[o + 11 * LANES],
             block[o + 15 * LANES], block[o + 16 * LANES], block[o + 17 * LANES])
        b = (block[o + 18 * LANES], block[o + 19 * LANES], block[o + 20 * LANES],
             block[o + 24 * LANES], block[o + 25 * LANES], block[o + 26 * LANES],
             block[o + 30 * LANES], block[o + 31 * LANES], block[o + 32 * LANES])
        a = (block[o + 21 * LANES], block[o + 22 * LANES], block[o + 23 * LANES],
             block[o + 27 * LANES], block[o + 28 * LANES], block[o + 29 * LANES],
             block[o + 33 * LANES], block[o + 34 * LANES], block[o + 35 * LANES])
        r = rhs_row * LANES + lane
        v = (block[r], block[r + LANES], block[r + 2 * LANES])
        w = (block[r + 3 * LANES], block[r + 4 * LANES], block[r + 5 * LANES])
        a_inv, _, ratio_a = mat3_inverse(a)
        a_inv_b = mat3_product(a_inv, b)
        c_a_inv = mat3_product(c, a_inv)
        cab = mat3_product(c, a_inv_b)
        s = (d[0] - cab[0], d[1] - cab[1], d[2] - cab[2], d[3] - cab[3], d[4] - cab[4],
             d[5] - cab[5], d[6] - cab[6], d[7] - cab[7], d[8] - cab[8])
        s_inv, _, ratio_s = mat3_inverse(s)
        caw = mat3_vector(c_a_inv, w)
        x123 = mat3_vector(s_inv, (v[0] - caw[0], v[1] - caw[1], v[2] - caw[2]))
        bx = mat3_vector(b, x123)
        x456 = mat3_vector(a_inv, (w[0] - bx[0], w[1] - bx[1], w[2] - bx[2]))
        # J^-1 = [[A^-1 + A^-1 B S^-1 C A^-1, -A^-1 B S^-1], [-S^-1 C A^-1, S^-1]] in the
        # reordered variables; the Frobenius norm does not see the reordering.
        top_right = mat3_product(a_inv_b, s_inv)
        bottom_left = mat3_product(s_inv, c_a_inv)
        correction = mat3_product(top_right, c_a_inv)
        top_left = (a_inv[0] + correction[0], a_inv[1] + correction[1],
                    a_inv[2] + correction[2], a_inv[3] + correction[3],
                    a_inv[4] + correction[4], a_inv[5] + correction[5],
                    a_inv[6] + correction[6], a_inv[7] + correction[7],
                    a_inv[8] + correction[8])
        inverse_f2 = (_frobenius2(top_left) + _frobenius2(top_right) + _frobenius2(bottom_left)
                      + _frobenius2(s_inv))
        jac_f2 = _frobenius2(a) + _frobenius2(b) + _frobenius2(c) + _frobenius2(d)
        trusted = ratio_a >= _TRUSTED_RATIO and ratio_s >= _TRUSTED_RATIO
        x = x_row * LANES + lane
        block[x] = x123[0]
        block[x + LANES] = x123[1]
        block[x + 2 * LANES] = x123[2]
        block[x + 3 * LANES] = x456[0]
        block[x + 4 * LANES] = x456[1]
        block[x + 5 * LANES] = x456[2]
        block[kappa_row * LANES + lane] = math.sqrt(jac_f2 * inverse_f2)
        block[lu_row * LANES + lane] = 0.0 if trusted else 1.0


# Rows of a branch block (one lane per IK branch; see throwplan._lanes).
_B_THETA, _B_SIN, _B_COS, _B_RHS, _B_QD, _B_QDD, _B_TAU, _B_Q = 0, 6, 12, 18, 24, 30, 36, 42
_B_HA, _B_HB, _B_KAPPA, _B_LU, _B_VIOLATION, _B_TIMES = 48, 49, 50, 51, 52, 53
_B_JAC, _B_WORK = 56, 92
_B_ROWS = _B_WORK + max(RNEA_LANE_WORK_ROWS, JACOBIAN_LANE_WORK_ROWS)
# Rows of a sample block (one lane per whole-motion sample); the currents (6 motors, then
# the supplies) follow the last row.
_S_T, _S_HA, _S_HB, _S_QR, _S_QDR, _S_THETA, _S_SIN, _S_COS = 0, 1, 2, 3, 9, 15, 21, 27
_S_QD, _S_QDD, _S_TAU, _S_WORK = 33, 39, 45, 51
_S_CURRENT = _S_WORK + RNEA_LANE_WORK_ROWS

CHUNK = 64
"""Poses solved and evaluated together, at most (bounds the scratch)."""


@nb.njit(cache=True, error_model="numpy", **NO_RUNTIME)
def _violation_lanes(block, lower, upper, vel, acc, jerk):
    """The summed violation of (2)-(6) of every lane of a branch block, the sum of the
    negative margins :func:`_kinematic_margins` gives."""
    out = _B_VIOLATION * LANES
    # Per lane 2 h_a / 3, 2 h_b / 3 and 1 / min(h_a, h_b), so that the joints' loops
    # multiply: a multiplication vectorises at a fraction of a division's cost.
    to_start, to_end, per_h = _B_TIMES * LANES, (_B_TIMES + 1) * LANES, (_B_TIMES + 2) * LANES
    for lane in range(LANES):
        block[out + lane] = 0.0
        h_a, h_b = block[_B_HA * LANES + lane], block[_B_HB * LANES + lane]
        block[to_start + lane] = 2.0 * h_a / 3.0
        block[to_end + lane] = 2.0 * h_b / 3.0
        block[per_h + lane] = 1.0 / min(h_a, h_b)
    for j in range(6):
        lo, up = lower[j], upper[j]
        per_span, per_vel = 1.0 / (up - lo), 1.0 / vel[j]
        per_acc, per_jerk = 2.0 / acc[j], 2.0 / jerk[j]
        q_j, qd_j = (_B_Q + j) * LANES, (_B_QD + j) * LANES
        for lane in range(LANES):
            q_r, qd_r = block[q_j + lane], block[qd_j + lane]
            q0 = q_r - qd_r * block[to_start + lane]
            q1 = q_r + qd_r * block[to_end + lane]
            speed = abs(qd_r)
            rate = speed * block[per_h + lane]
            block[out + lane] += (max((max(q0, q1) - up) * per_span, 0.0)
                                  + max((lo - min(q0, q1)) * per_span, 0.0)
                                  + max(speed * per_vel - 1.0, 0.0)
                                  + max(rate * per_acc - 1.0, 0.0)
                                  + max(rate * block[per_h + lane] * per_jerk - 1.0, 0.0))


@nb.njit(cache=True, inline="always", error_model="numpy")
def _currents_lanes(block, k_b, k_m, feeds):
    """Eq. (9) in every lane of a sample block: motor currents, then each supply's sum."""
    current = _S_CURRENT * LANES
    for j in range(6):
        k_b_j, k_m_j = k_b[j], k_m[j]
        qd_j, tau_j, out = (_S_QD + j) * LANES, (_S_TAU + j) * LANES, current + j * LANES
        for lane in range(LANES):
            block[out + lane] = k_b_j * abs(block[qd_j + lane]) + k_m_j * abs(block[tau_j + lane])
    for k in range(feeds.shape[0]):
        out = current + (6 + k) * LANES
        for lane in range(LANES):
            block[out + lane] = 0.0
        for j in range(6):
            if feeds[k, j]:
                for lane in range(LANES):
                    block[out + lane] += block[current + j * LANES + lane]


@nb.njit(cache=True, error_model="numpy", **NO_RUNTIME)
def _release_rates_stage(block, c):
    """Step 3 on a branch block: the ball Jacobian J(q_r) of every lane and
    qd_r = J^-1 [v0; omega z_RF] with its condition number (lanes flagged in _B_LU need
    the pivoting solve)."""
    sincos_lanes(block, _B_THETA, _B_SIN, _B_COS, 6)
    jacobian_lanes(block, _B_SIN, _B_COS, _B_JAC, _B_WORK, c.ca, c.sa, c.a, c.d, c.t_ball)
    _solve_lanes(block, _B_JAC, _B_RHS, _B_QD, _B_KAPPA, _B_LU)


@nb.njit(cache=True, error_model="numpy", **NO_RUNTIME)
def _release_torques_stage(block, c):
    """The paper's quick current check on a branch block: the joint torques at h_a, where
    qdd = 0 exactly (_B_QDD stays zero)."""
    rnea_lanes(block, 6, _B_SIN, _B_COS, _B_QD, _B_QDD, _B_TAU, _B_WORK, c.ca, c.sa, c.a, c.d,
               c.mass, c.com, c.inertia, c.gravity)


@nb.njit(cache=True, inline="always")
def _eligible(flag, pinned, slot, sweep):
    """Whether a candidate slot enters a sweep: reachable, within the limits in sweep 0
    and outside them in sweep 1, and the pinned slot if one is."""
    if pinned >= 0 and slot != pinned:
        return False
    return not (flag & UNREACHABLE or (sweep == 0) == bool(flag & OUT_OF_LIMITS))


# Tiers of the branch choice's score (lower wins). A regular branch within the limits
# that satisfies (2)-(6) scores its peak current ratio (quick check), below 1 when the
# currents hold; the tiers above it order the others.
_SCORE_VIOLATES = 1e6
"""+ summed violation: regular, within the limits, violates (2)-(6)."""
_SCORE_OUTSIDE_LIMITS = 2e6
"""+ summed violation: regular, outside the joint limits (sweep 1)."""
_SCORE_SINGULAR = 3e6
"""+ min(kappa / kappa_max, 1e6): the Jacobian is too badly conditioned."""


@register_jitable
def _chunk_workspace(n_cand, n_sup, n_samples, chunk):
    """A :class:`~throwplan.throw.layout.ChunkWorkspace` for chunks of up to ``chunk`` poses.

    Of the lane blocks only the rows some lanes read before all are written are
    initialised (qdd stays zero: the quick check's state at h_a). Lanes without an
    evaluation keep a harmless state (at rest, h_a = h_b = 1).
    """
    branch_block = np.empty(_B_ROWS * LANES)
    twin_block = np.empty(_B_ROWS * LANES)
    for block in (branch_block, twin_block):
        block[_B_THETA * LANES:(_B_QDD + 6) * LANES] = 0.0  # theta, sin, cos, rhs, qd, qdd
        block[_B_Q * LANES:(_B_Q + 6) * LANES] = 0.0
        block[_B_HA * LANES:(_B_HB + 1) * LANES] = 1.0
        block[_B_KAPPA * LANES:(_B_KAPPA + 1) * LANES] = 1.0
    sample_block = np.empty((_S_CURRENT + 6 + n_sup) * LANES)
    sample_block[_S_T * LANES:(_S_QDR + 6) * LANES] = 0.0
    sample_block[_S_HA * LANES:(_S_HB + 1) * LANES] = 1.0
    lanes = np.empty((4, LANES), dtype=np.int64)
    twins = np.empty((3, chunk * n_cand), dtype=np.int64)
    return ChunkWorkspace(
        branch_block, twin_block, sample_block, lanes[0], lanes[1], lanes[2], lanes[3],
        twins[0], twins[1], twins[2], np.empty(n_cand, dtype=np.int64),
        np.empty(chunk * n_cand, dtype=np.int64), np.empty(chunk * n_cand, dtype=np.int64),
        np.empty(chunk), np.empty(chunk, dtype=np.bool_),
        np.empty((6 + n_sup, chunk * 2 * n_samples)), np.empty(chunk, dtype=np.int64),
        np.empty((n_sup + 6, n_samples)), np.empty((6, 6)), np.empty(6), np.empty(6),
        np.empty(6), np.empty(6 + n_sup), np.empty(KINEMATIC_COLUMNS), np.empty((6, 6)),
        np.empty(6, dtype=np.int64), np.empty(6))


@nb.njit(cache=True, inline="always", **NO_RUNTIME)
def _reset_outputs(reach, out, w):
    """Every output of the chunk as for an unreachable pose, the reach margin the IK's."""
    n_sup = out.peak_supply_current.shape[1]
    for n in range(reach.shape[0]):
        out.margins[n, :] = NOT_EVALUATED
        out.margins[n, SUPPLY_CURRENT + n_sup + 1] = reach[n]
        out.quick_currents[n, :] = 0.0
        out.peak_motor_current[n, :] = 0.0
        out.peak_supply_current[n, :] = 0.0
        out.q_release[n, :] = 0.0
        out.qd_release[n, :] = 0.0
        out.condition_number[n] = np.inf
        out.branch[n] = -1
        out.status[n] = STATUS_UNREACHABLE
        w.best_score[n] = np.inf
        w.has_current[n] = False


@nb.njit(cache=True, **NO_RUNTIME)
def _gather_branches(flags, pinned, sweep, twin_stride, w):
    """The branches a sweep evaluates, each with a lane (``lane_pose``, ``lane_slot``),
    and the wrist twins that take their partner's lane (``twin_*``)."""
    n_poses, n_cand = flags.shape
    count = 0
    n_twins = 0
    for n in range(n_poses):
        if sweep == 1 and w.best_score[n] < _SCORE_OUTSIDE_LIMITS:
            continue
        for s in range(n_cand):
            if not _eligible(flags[n, s], pinned[n], s, sweep):
                continue
            partner = s - twin_stride
            if (twin_stride > 0 and (s // twin_stride) % 2 == 1
                    and _eligible(flags[n, partner], pinned[n], partner, sweep)):
                w.twin_pose[n_twins] = n
                w.twin_slot[n_twins] = s
                w.twin_source[n_twins] = w.slot_lane[partner]
                n_twins += 1
                continue
            w.slot_lane[s] = count
            w.lane_pose[count] = n
            w.lane_slot[count] = s
            count += 1
    return SweepLanes(count, n_twins)


class SweepLanes(NamedTuple):
    """What :func:`_gather_branches` gathered for one sweep."""

    branches: int
    """Branches with a lane of their own."""
    twins: int
    """Wrist twins evaluated from their partner's lane."""


@nb.njit(cache=True, error_model="numpy", inline="always", **NO_RUNTIME)
def _release_state_block(h, v0, z_rf, q_cand, c, w, block_first, used):
    """Steps 2-3 for one branch block: its lanes' release configurations, the release
    rates and condition numbers, by 3x3 blocks and, where those are not trusted, by a
    pivoting LU solve."""
    block = w.branch_block
    for lane in range(used):
        n, s = w.lane_pose[block_first + lane], w.lane_slot[block_first + lane]
        w.block_pose[lane] = n
        w.block_slot[lane] = s
        h_b = h[n, 7] * h[n, 6]
        block[_B_HA * LANES + lane] = h[n, 6] - h_b
        block[_B_HB * LANES + lane] = h_b
        for j in range(6):
            block[(_B_Q + j) * LANES + lane] = q_cand[n, s, j]
            block[(_B_THETA + j) * LANES + lane] = q_cand[n, s, j] + c.offset[j]
        for i in range(3):
            block[(_B_RHS + i) * LANES + lane] = v0[n, i]
            block[(_B_RHS + 3 + i) * LANES + lane] = h[n, 4] * z_rf[n, i]
    _release_rates_stage(block, c)
    for lane in range(used):
        if block[_B_LU * LANES + lane] == 0.0:
            continue
        for r in range(6):
            w.rhs[r] = block[(_B_RHS + r) * LANES + lane]
            for col in range(6):
                w.jac[r, col] = block[(_B_JAC + 6 * r + col) * LANES + lane]
        block[_B_KAPPA * LANES + lane] = _lu_solve_with_condition(w.jac, w.rhs, w.qd, w.lu,
                                                                  w.perm, w.y)
        for j in range(6):
            block[(_B_QD + j) * LANES + lane] = w.qd[j]


@nb.njit(cache=True, inline="always", **NO_RUNTIME)
def _twin_block(q_cand, c, w, next_twin, n_twins, block_first, used):
    """The wrist twins of a branch block's lanes into the twin block, from their
    partners' lanes (no Jacobian of their own); returns how many it holds."""
    branch, twin = w.branch_block, w.twin_block
    sin_2o, cos_2o = math.sin(2.0 * c.offset[4]), math.cos(2.0 * c.offset[4])
    n_block_twins = 0
    while next_twin < n_twins and w.twin_source[next_twin] < block_first + used:
        lane = n_block_twins
        source = w.twin_source[next_twin] - block_first
        n, s = w.twin_pose[next_twin], w.twin_slot[next_twin]
        w.twin_block_pose[lane] = n
        w.twin_block_slot[lane] = s
        for row in (_B_HA, _B_HB, _B_KAPPA):
            twin[row * LANES + lane] = branch[row * LANES + source]
        for j in range(6):
            twin[(_B_Q + j) * LANES + lane] = q_cand[n, s, j]
            twin[(_B_QD + j) * LANES + lane] = branch[(_B_QD + j) * LANES + source]
            twin[(_B_SIN + j) * LANES + lane] = branch[(_B_SIN + j) * LANES + source]
            twin[(_B_COS + j) * LANES + lane] = branch[(_B_COS + j) * LANES + source]
        # q4 + pi and q6 + pi negate their sine and cosine; theta_5 of the twin is
        # 2 offset_5 - theta_5, and its rate is -qd_5.
        for j in (3, 5):
            twin[(_B_SIN + j) * LANES + lane] *= -1.0
            twin[(_B_COS + j) * LANES + lane] *= -1.0
        sin_5 = branch[(_B_SIN + 4) * LANES + source]
        cos_5 = branch[(_B_COS + 4) * LANES + source]
        twin[(_B_SIN + 4) * LANES + lane] = sin_2o * cos_5 - cos_2o * sin_5
        twin[(_B_COS + 4) * LANES + lane] = cos_2o * cos_5 + sin_2o * sin_5
        twin[(_B_QD + 4) * LANES + lane] *= -1.0
        n_block_twins += 1
        next_twin += 1
    return n_block_twins


@nb.njit(cache=True, error_model="numpy", inline="always", **NO_RUNTIME)
def _choose_branches(block, poses, slots, used, sweep, c, w, out):
    """Step 4 (the paper's step 3) on one block: each lane's score, kept where it beats
    its pose's best so far. Regular branches within the limits that satisfy (2)-(6)
    score their peak current ratio at h_a; the others a tier (``_SCORE_*``) plus how
    badly they fail."""
    _violation_lanes(block, c.lower, c.upper, c.velocity, c.acceleration, c.jerk)
    kappa_max = c.kappa_max
    n_sup = c.feeds.shape[0]
    # Torques only where the choice compares currents: regular branches within the
    # limits that satisfy (2)-(6). The chosen branches of the others get theirs later.
    compares = False
    for lane in range(used):
        compares |= (sweep == 0 and block[_B_KAPPA * LANES + lane] <= kappa_max
                     and block[_B_VIOLATION * LANES + lane] <= 0.0)
    if compares:
        _release_torques_stage(block, c)
    for lane in range(used):
        n, s = poses[lane], slots[lane]
        kappa = block[_B_KAPPA * LANES + lane]
        violation = block[_B_VIOLATION * LANES + lane]
        for j in range(6):
            w.qd[j] = block[(_B_QD + j) * LANES + lane]
        feasible = False
        if not kappa <= kappa_max:
            score = _SCORE_SINGULAR + min(kappa / kappa_max, 1e6)
        elif sweep == 1:
            score = _SCORE_OUTSIDE_LIMITS + violation
        elif violation > 0.0:
            score = _SCORE_VIOLATES + violation
        else:
            feasible = True
            for j in range(6):
                w.tau[j] = block[(_B_TAU + j) * LANES + lane]
            _currents(w.qd, w.tau, c.k_b, c.k_m, c.feeds, w.current)
            score = 0.0
            for j in range(6):
                score = max(score, w.current[j] / c.motor_limit[j])
            for k in range(n_sup):
                score = max(score, w.current[6 + k] / c.supply_limit[k])
        # Ties go to the lower slot, whatever the order of evaluation.
        if score < w.best_score[n] or (score == w.best_score[n] and s < out.branch[n]):
            w.best_score[n] = score
            out.condition_number[n] = kappa
            out.branch[n] = s
            copy_into(w.qd, out.qd_release[n])
            w.has_current[n] = feasible
            if feasible:
                copy_into(w.current, out.quick_currents[n])


@nb.njit(cache=True, error_model="numpy", **NO_RUNTIME)
def _quick_currents_of_chosen(q_cand, c, w, out):
    """The quick currents (at h_a) of the chosen regular branches that the choice did
    not compute."""
    count = 0
    for n in range(out.branch.shape[0]):
        if (out.branch[n] >= 0 and out.condition_number[n] <= c.kappa_max
                and not w.has_current[n]):
            w.lane_pose[count] = n
            count += 1
    block = w.branch_block
    for block_first in range(0, count, LANES):
        used = min(LANES, count - block_first)
        for lane in range(used):
            n = w.lane_pose[block_first + lane]
            for j in range(6):
                block[(_B_THETA + j) * LANES + lane] = (q_cand[n, out.branch[n], j]
                                                        + c.offset[j])
                block[(_B_QD + j) * LANES + lane] = out.qd_release[n, j]
        sincos_lanes(block, _B_THETA, _B_SIN, _B_COS, 6)
        _release_torques_stage(block, c)
        for lane in range(used):
            n = w.lane_pose[block_first + lane]
            for j in range(6):
                w.tau[j] = block[(_B_TAU + j) * LANES + lane]
            _currents(out.qd_release[n], w.tau, c.k_b, c.k_m, c.feeds, out.quick_currents[n])


@nb.njit(cache=True, error_model="numpy", **NO_RUNTIME)
def _kinematic_margins_and_samples(h, q_cand, flags, c, w, out):
    """Step 5 for each chosen branch: the status, the margins of (2)-(6) and of the
    conditioning, and (exact check) its whole-motion samples' currents into the stream,
    a sample block at a time."""
    n_sup = c.feeds.shape[0]
    sample_currents = w.sample_block[_S_CURRENT * LANES:].reshape(6 + n_sup, LANES)
    n_samples = c.n_samples
    sample_block = w.sample_block
    n_stream = 0
    for n in range(out.branch.shape[0]):
        s = out.branch[n]
        if s < 0:
            continue
        kappa = out.condition_number[n]
        out.margins[n, SUPPLY_CURRENT + n_sup] = (1.0 - kappa / c.kappa_max if kappa < np.inf
                                                  else -1e6)
        if not kappa <= c.kappa_max:
            out.status[n] = STATUS_SINGULAR
            out.qd_release[n, :] = 0.0
            out.quick_currents[n, :] = 0.0
            continue
        out.status[n] = STATUS_NO_IK_WITHIN_LIMITS if flags[n, s] & OUT_OF_LIMITS else STATUS_OK
        copy_into(q_cand[n, s], out.q_release[n])
        _kinematic_margins(out.q_release[n], out.qd_release[n], h[n, 6] - h[n, 7] * h[n, 6],
                           h[n, 7] * h[n, 6], c.lower, c.upper, c.velocity, c.acceleration,
                           c.jerk, w.kinematic)
        copy_into(w.kinematic, out.margins[n, 0:KINEMATIC_COLUMNS])
        if not c.exact:
            copy_into(out.quick_currents[n, 0:6], out.peak_motor_current[n])
            copy_into(out.quick_currents[n, 6:], out.peak_supply_current[n])
            continue
        # Segment a covers [0, h_a] with samples 0..n_samples-1, b covers [h_a, H_s]
        # with the next n_samples: a stream of sample lanes, block by block.
        w.stream_start[n] = n_stream
        h_b = h[n, 7] * h[n, 6]
        h_a = h[n, 6] - h_b
        for segment in range(2):
            for i in range(n_samples):
                frac = i / (n_samples - 1)
                lane = n_stream % LANES
                sample_block[_S_T * LANES + lane] = h_a * frac if segment == 0 else h_a + h_b * frac
                sample_block[_S_HA * LANES + lane] = h_a
                sample_block[_S_HB * LANES + lane] = h_b
                for j in range(6):
                    sample_block[(_S_QR + j) * LANES + lane] = out.q_release[n, j]
                    sample_block[(_S_QDR + j) * LANES + lane] = out.qd_release[n, j]
                n_stream += 1
                if lane == LANES - 1:
                    _sample_currents(sample_block, c)
                    for row in range(6 + n_sup):
                        copy_into(sample_currents[row], w.stream[row, n_stream - LANES:n_stream])
    if n_stream % LANES:
        _sample_currents(sample_block, c)
        done = n_stream - n_stream % LANES
        for row in range(6 + n_sup):
            copy_into(sample_currents[row, :n_stream - done], w.stream[row, done:n_stream])


@nb.njit(cache=True, error_model="numpy", **NO_RUNTIME)
def _current_margins(c, w, out):
    """Steps 5's currents: the whole-motion peaks (exact check: the largest stream
    sample of each segment, refined by a parabola) and the margins of (7)-(8)."""
    n_sup = c.feeds.shape[0]
    n_samples = c.n_samples
    samples = w.samples
    for n in range(out.branch.shape[0]):
        if not c.exact or out.branch[n] < 0 or out.status[n] == STATUS_SINGULAR:
            continue
        for segment in range(2):
            base = w.stream_start[n] + segment * n_samples
            knot = n_samples - 1 if segment == 0 else 0
            for row in range(6 + n_sup):
                copy_into(w.stream[row, base:base + n_samples], samples[row])
                # The segments meet at h_a, where the state is the release state with
                # qdd = 0: the quick check's.
                samples[row, knot] = out.quick_currents[n, row]
            for j in range(6):
                out.peak_motor_current[n, j] = max(out.peak_motor_current[n, j],
                                                   _refined_peak(samples[j], n_samples))
            for k in range(n_sup):
                out.peak_supply_current[n, k] = max(out.peak_supply_current[n, k],
                                                    _refined_peak(samples[6 + k], n_samples))
    for n in range(out.branch.shape[0]):
        if out.branch[n] < 0 or out.status[n] == STATUS_SINGULAR:
            continue
        for j in range(6):
            out.margins[n, MOTOR_CURRENT + j] = (1.0 - out.peak_motor_current[n, j]
                                                 / c.motor_limit[j])
        for k in range(n_sup):
            out.margins[n, SUPPLY_CURRENT + k] = (1.0 - out.peak_supply_current[n, k]
                                                  / c.supply_limit[k])


@nb.njit(cache=True, error_model="numpy", **NO_RUNTIME)
def _evaluate_chunk(h, v0, z_rf, q_cand, flags, reach, pinned, c, twin_stride, w, out):
    """Steps 3-5 of the model for up to ``CHUNK`` poses whose IK is solved, into ``out``
    (a :class:`~throwplan.throw.layout.ThrowOutputs` of the chunk's rows).

    The branches fill branch blocks, one lane each, where the Jacobian, the release
    rates, the condition number, the summed violation of (2)-(6) and the torques at h_a
    are computed for all lanes at once; the branch choice then reads them per pose. For
    the exact check the chosen branches' whole-motion samples fill sample blocks the same
    way.
    """
    _reset_outputs(reach, out, w)
    # Pass 0: branches within the joint limits. Pass 1, only for poses none of whose
    # branches is regular there: branches outside the limits, so that the margins
    # still point back. A pinned slot (the IK solved no other) is the only one
    # considered: slots keep their branch and 2 pi shift as the pose moves, so J and U
    # stay continuous.
    # With twin_stride > 0, slot s + twin_stride is the wrist twin (q4 + pi, -q5, q6 + pi)
    # of slot s (when (s // twin_stride) is even): the same hand pose with the joint-5
    # column of J negated, so its rates are qd with qd_5 negated and its condition number
    # is the same. A twin whose partner is evaluated gets no Jacobian lane of its own: it
    # goes to the twin block, with its trigonometry from the partner's.
    for sweep in range(2):
        gathered = _gather_branches(flags, pinned, sweep, twin_stride, w)
        count, n_twins = gathered.branches, gathered.twins
        next_twin = 0
        for block_first in range(0, count, LANES):
            used = min(LANES, count - block_first)
            _release_state_block(h, v0, z_rf, q_cand, c, w, block_first, used)
            n_block_twins = _twin_block(q_cand, c, w, next_twin, n_twins, block_first, used)
            next_twin += n_block_twins
            _choose_branches(w.branch_block, w.block_pose, w.block_slot, used, sweep, c, w,
                             out)
            if n_block_twins:
                _choose_branches(w.twin_block, w.twin_block_pose, w.twin_block_slot,
                                 n_block_twins, sweep, c, w, out)
    _quick_currents_of_chosen(q_cand, c, w, out)
    _kinematic_margins_and_samples(h, q_cand, flags, c, w, out)
    _current_margins(c, w, out)


@nb.njit(cache=True, error_model="numpy", **NO_RUNTIME)
def _sample_currents(block, c):
    """The motor and supply currents of every lane of a sample block (its states from the
    spline), into the rows from _S_CURRENT."""
    spline_lanes(block, _S_T, _S_HA, _S_HB, _S_QR, _S_QDR, _S_THETA, _S_QD, _S_QDD)
    for j in range(6):
        offset_j = c.offset[j]
        row = (_S_THETA + j) * LANES
        for lane in range(LANES):
            block[row + lane] += offset_j
    sincos_lanes(block, _S_THETA, _S_SIN, _S_COS, 6)
    rnea_lanes(block, 6, _S_SIN, _S_COS, _S_QD, _S_QDD, _S_TAU, _S_WORK, c.ca, c.sa, c.a, c.d,
               c.mass, c.com, c.inertia, c.gravity)
    _currents_lanes(block, c.k_b, c.k_m, c.feeds)


@nb.njit(cache=True)
def h_valid(h):
    """True when every h (N, 8) is finite with r, F_l, H_s > 0 and 0 < d_r < 1 (the
    compiled fast path of ``check_h``, which explains what is wrong otherwise)."""
    for n in range(h.shape[0]):
        for k in range(8):
            if not np.isfinite(h[n, k]):
                return False
        if not (h[n, 2] > 0.0 and h[n, 5] > 0.0 and h[n, 6] > 0.0 and 0.0 < h[n, 7] < 1.0):
            return False
    return True


@register_jitable
def kernel_workspace(n_cand, n_sup, n_samples, chunk):
    """A :class:`~throwplan.throw.layout.KernelWorkspace` for chunks of ``chunk`` poses
    (at most ``CHUNK``). Plain Python from Python (the SQP's buffers: a first run's helper
    then compiles no allocation kernels before the optimiser), compiled into the kernel
    that calls it (``run_kernel``)."""
    return KernelWorkspace(ik_workspace(), np.empty((chunk, 4, 4)), np.empty((chunk, 3)),
                           np.empty((chunk, n_cand, 6)),
                           np.empty((chunk, n_cand), dtype=np.uint8), np.empty(chunk),
                           _chunk_workspace(n_cand, n_sup, n_samples, chunk),
                           np.zeros(FLIGHT_LANE_ROWS * LANES), np.empty(chunk, dtype=np.int8),
                           (np.empty((6, 4, 4)), np.empty(6), np.empty(6), np.empty(3),
                            np.empty(3)), np.empty((chunk, 3)))


@nb.njit(cache=True, inline="always", **NO_RUNTIME)
def named_inputs(plain):
    """The KernelInputs of their plain tuple (:func:`~throwplan.throw.layout.plain_inputs`)."""
    return KernelInputs(plain[0], plain[1], plain[2], IKConstants(*plain[3]),
                        ThrowConstants(*plain[4]), plain[5], plain[6], named_drag(plain[7]),
                        plain[8], plain[9])


@nb.njit(cache=True)
def run_kernel(h, pinned, plain_inputs, plain_out):
    """:func:`run_kernel_in` for callers from Python: the inputs and outputs come as
    plain tuples (:func:`~throwplan.throw.layout.plain_inputs`, ``tuple(outputs)``) and
    are named here, and the workspace is allocated here (handing one across costs more)."""
    inputs = named_inputs(plain_inputs)
    out = ThrowOutputs(*plain_out)
    nrep = inputs.ik.nrep  # 2 pi shifts per joint: 8 prod(nrep) IK candidates
    n_cand = 8
    for j in range(6):
        n_cand *= nrep[j]
    workspace = kernel_workspace(n_cand, inputs.constants.feeds.shape[0],
                                 inputs.constants.n_samples, max(1, min(CHUNK, h.shape[0])))
    return run_kernel_in(h, pinned, inputs, workspace, out)


@nb.njit(cache=True, inline="always", **NO_RUNTIME)
def rows_of(out, first, last):
    """The rows first:last of a ThrowOutputs, as views."""
    return ThrowOutputs(
        out.ball_position[first:last], out.ball_velocity[first:last], out.rotation[first:last],
        out.n_valid_ik[first:last], out.status[first:last], out.branch[first:last],
        out.q_release[first:last], out.qd_release[first:last],
        out.condition_number[first:last], out.margins[first:last],
        out.quick_currents[first:last], out.peak_motor_current[first:last],
        out.peak_supply_current[first:last], out.objective[first:last],
        out.objective_terms[first:last])


@nb.njit(cache=True, **NO_RUNTIME)
def run_kernel_in(h, pinned, inputs, workspace, out):
    """The whole evaluation of a batch in one call: release point and velocity (step 1; with
    drag, the flight's two-point problem of :mod:`throwplan.throw.flight`), release frame, IK of the ball pose (step 2), :func:`_evaluate_chunk` (steps 3-5) and the
    objective terms k_T H_s, k_B d_r, k_J sum int jerk^2 (step 6) with the failure penalty.

    Args:
        h: Release vectors (N, 8).
        pinned: IK candidate slot per candidate (N,), -1 to choose.
        inputs: :class:`~throwplan.throw.layout.KernelInputs`.
        workspace: :class:`~throwplan.throw.layout.KernelWorkspace` (:func:`kernel_workspace`).
        out: :class:`~throwplan.throw.layout.ThrowOutputs` of N rows.

    The IK and steps 3-5 run chunk by chunk in ``workspace``, so their scratch (the IK
    candidates, the lane blocks) stays in the cache whatever the batch size, and a caller
    that evaluates small batches often allocates it once.

    Returns:
        The number of h whose release velocity is zero (no release frame; the caller raises).
    """
    n_poses = h.shape[0]
    target, gravity, weights, drag = inputs.target, inputs.gravity, inputs.weights, inputs.drag
    p0, v0, rotation = out.ball_position, out.ball_velocity, out.rotation
    _release_point_kernel(inputs.centre, h, p0)
    pose, z_rf, q_cand, flags, reach = (workspace.pose, workspace.z_rf,
                                        workspace.q_candidates, workspace.flags,
                                        workspace.reach)
    solved = workspace.flight_solved
    n_cand = flags.shape[1]
    chunk = pose.shape[0]
    # Wrist twins exist when the IK makes them (see throwplan.kinematics.ik.AnalyticIK).
    twin_stride = n_cand // 8 if inputs.ik.flip_twin else 0
    velocity, delay = inputs.motion[0], inputs.motion[1]
    aim = workspace.aim
    zero = 0
    for first in range(0, n_poses, chunk):
        last = min(first + chunk, n_poses)
        k = last - first
        for n in range(k):
            # The catch point of throwplan.throw.target: the target where it is when the
            # ball gets there (a still target: exactly the target).
            catch = delay + (1.0 - h[first + n, 7]) * h[first + n, 6] + h[first + n, 5]
            for i in range(3):
                aim[n, i] = target[i] + velocity[i] * catch
        drag_release_velocities(p0[first:last], aim[:k], h[first:last, 5], gravity, drag,
                                v0[first:last], solved[:k], workspace.flight_block)
        for n in range(first, last):
            flight = h[n, 5]
            speed2 = 0.0
            for i in range(3):
                if not has_drag(drag):
                    v0[n, i] = ((aim[n - first, i] - p0[n, i]) / flight
                                - gravity[i] * flight / 2.0)
                speed2 += v0[n, i] * v0[n, i]
            if speed2 <= 0.0:
                zero += 1
                v0[n, 2] = 1.0  # any direction: the caller refuses the batch
        _release_frame_kernel(v0[first:last], h[first:last, 3], rotation[first:last])
        for n in range(k):
            for i in range(3):
                for j in range(3):
                    pose[n, i, j] = rotation[first + n, i, j]
                pose[n, i, 3] = p0[first + n, i]
                pose[n, 3, i] = 0.0
                z_rf[n, i] = rotation[first + n, i, 2]
            pose[n, 3, 3] = 1.0
        _ik_kernel(pose[:k], pinned[first:last], inputs.ik, q_cand[:k], flags[:k], reach[:k],
                   workspace.ik)
        for n in range(k):
            valid = 0
            for s in range(n_cand):
                if flags[n, s] == 0:
                    valid += 1
            out.n_valid_ik[first + n] = valid
        _evaluate_chunk(h[first:last], v0[first:last], z_rf[:k], q_cand[:k], flags[:k],
                        reach[:k], pinned[first:last], inputs.constants, twin_stride,
                        workspace.chunk, rows_of(out, first, last))
        if has_drag(drag):
            for n in range(k):
                if not solved[n]:
                    out.status[first + n] = STATUS_NO_FLIGHT
                    out.margins[first + n, :] = NOT_EVALUATED
    status, qd_r = out.status, out.qd_release
    margins_of_window(h, out.q_release, qd_r, status, inputs.window, inputs.constants, target,
                      gravity, workspace.window, out.margins,
                      SUPPLY_CURRENT + out.peak_supply_current.shape[1] + 2)
    for n in range(n_poses):
        h_s = h[n, 6]
        h_b = h[n, 7] * h_s
        h_a = h_s - h_b
        rates2 = 0.0
        for j in range(6):
            rates2 += qd_r[n, j] * qd_r[n, j]
        out.objective_terms[n, 0] = weights[0] * h_s
        out.objective_terms[n, 1] = weights[1] * h[n, 7]
        out.objective_terms[n, 2] = weights[2] * 4.0 * rates2 * (1.0 / h_a ** 3 + 1.0 / h_b ** 3)
        out.objective[n] = (out.objective_terms[n, 0] + out.objective_terms[n, 1]
                            + out.objective_terms[n, 2])
        if (status[n] == STATUS_UNREACHABLE or status[n] == STATUS_SINGULAR
                or status[n] == STATUS_NO_FLIGHT):
            out.objective[n] += inputs.penalty
    return zero
