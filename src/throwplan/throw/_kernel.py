"""Compiled inner loop of the throw model: release state, IK-branch choice, margins.

Called by :meth:`throwplan.throw.model.ThrowProblem.evaluate` after the batched IK; see
there for the meaning of every output. Column layout of ``margins`` (G = 38 + n_supply):
position upper 0:6, position lower 6:12, velocity 12:18, acceleration 18:24, jerk 24:30,
motor current 30:36, supply current 36:36+n_s, conditioning, reach.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from throwplan.dynamics.rnea import rnea_one, rnea_trig, rnea_workspace
from throwplan.kinematics._vecmath import sincos_batch
from throwplan.kinematics.ik import OUT_OF_LIMITS, UNREACHABLE, _ik_kernel
from throwplan.kinematics.jacobian import _jacobian_from_frames
from throwplan.kinematics.mdh import _chain_frames
from throwplan.throw.release import _release_frame_kernel, _release_point_kernel
from throwplan.throw.spline import spline_state

STATUS_OK = 0
STATUS_UNREACHABLE = 1
STATUS_NO_IK_WITHIN_LIMITS = 2
STATUS_SINGULAR = 3

NOT_EVALUATED = -1.0
"""Margin given to constraints that cannot be evaluated (the paper's 'high predefined value')."""

_PIVOT_TOL = 1e-13


@nb.njit(cache=True, inline="always")
def _lu_solve_with_condition(jac, rhs, x, lu, perm, y):
    """Solve jac x = rhs (6x6) by LU with partial pivoting; return the Frobenius-norm
    condition number ||J||_F ||J^-1||_F.

    The Frobenius number is smooth wherever J is invertible (the 1- and 2-norm ones have
    kinks where the maximising column or singular value changes), so the conditioning
    margin built on it has the derivatives an optimiser needs; it bounds the 2-norm number
    from above, kappa_2 <= kappa_F <= 6 kappa_2. lu (6, 6), perm (6,) int and y (6,) are
    scratch. Returns inf (and x = 0) when a pivot vanishes.
    """
    lu[:, :] = jac
    for i in range(6):
        perm[i] = i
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
            x[:] = y
        else:
            for i in range(6):
                inv_norm_f2 += y[i] * y[i]
    return np.sqrt(norm_f2 * inv_norm_f2)


@nb.njit(cache=True, inline="always")
def _kinematic_margins(q_r, qd_r, h_a, h_b, lower, upper, vel, acc, jerk, out):
    """Margins of (2)-(6) into out[0:30]; returns the summed violation."""
    violation = 0.0
    for j in range(6):
        span = upper[j] - lower[j]
        q0 = q_r[j] - 2.0 * qd_r[j] * h_a / 3.0
        q1 = q_r[j] + 2.0 * qd_r[j] * h_b / 3.0
        speed = abs(qd_r[j])
        out[j] = (upper[j] - max(q0, q1)) / span
        out[6 + j] = (min(q0, q1) - lower[j]) / span
        out[12 + j] = 1.0 - speed / vel[j]
        out[18 + j] = 1.0 - 2.0 * speed / min(h_a, h_b) / acc[j]
        out[24 + j] = 1.0 - 2.0 * speed / (min(h_a, h_b) ** 2) / jerk[j]
    for i in range(30):
        if out[i] < 0.0:
            violation -= out[i]
    return violation


@nb.njit(cache=True, inline="always")
def _currents(qd, start, tau, k_b, k_m, feeds, out):
    """Eq. (9) per motor into out[0:6], and each supply's sum into out[6:6 + n]; the
    rates are qd[start:start + 6]."""
    for j in range(6):
        out[j] = k_b[j] * abs(qd[start + j]) + k_m[j] * abs(tau[j])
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


@nb.njit(cache=True)
def evaluate_kernel(h, v0, z_rf, q_cand, flags, reach, pinned, twin_stride, ca, sa, a, d, offset,
                    t_ball, lower, upper, vel, acc, jerk, k_b, k_m, c_max, feeds, c_supply, mass,
                    com, inertia, gravity, kappa_max, n_samples, exact, status, chosen, q_r_out,
                    qd_r_out, kappa_out, margins, quick_current, peak_current, peak_supply):
    n_poses, n_cand = flags.shape
    # With twin_stride > 0, slot s + twin_stride is the wrist twin (q4 + pi, -q5, q6 + pi)
    # of slot s (when (s // twin_stride) is even): the same hand pose with the joint-5
    # column of J negated, so its rates are qd with qd_5 negated and its condition number
    # is the same; only the positions and the dynamics differ.
    twin_qd = np.empty((n_cand, 6))
    twin_kappa = np.empty(n_cand)
    twin_done = np.zeros(n_cand, dtype=np.bool_)
    n_sup = feeds.shape[0]
    g_cond = 36 + n_sup
    g_reach = g_cond + 1
    frames = np.empty((6, 4, 4))
    jac = np.empty((6, 6))
    rhs = np.empty(6)
    qd_c = np.empty(6)
    best_qd = np.empty(6)
    tau = np.empty(6)
    zeros6 = np.zeros(6)
    kin = np.empty(30)
    samples = np.empty((n_sup + 6, n_samples))
    current = np.empty(6 + n_sup)
    best_current = np.empty(6 + n_sup)
    work = rnea_workspace()
    lu = np.empty((6, 6))
    perm = np.empty(6, dtype=np.int64)
    y = np.empty(6)
    # Whole-motion samples: per sample, the joint angles theta = q + offset, rates and
    # accelerations (6 each), flat.
    theta_s = np.empty(12 * n_samples)
    qds = np.empty(12 * n_samples)
    qdds = np.empty(12 * n_samples)
    sin_s = np.empty(12 * n_samples)
    cos_s = np.empty(12 * n_samples)
    for n in range(n_poses):
        h_s = h[n, 6]
        h_b = h[n, 7] * h_s
        h_a = h_s - h_b
        omega = h[n, 4]
        for i in range(3):
            rhs[i] = v0[n, i]
            rhs[3 + i] = omega * z_rf[n, i]
        margins[n, :] = NOT_EVALUATED
        margins[n, g_reach] = reach[n]
        quick_current[n, :] = 0.0
        peak_current[n, :] = 0.0
        peak_supply[n, :] = 0.0
        q_r_out[n, :] = 0.0
        qd_r_out[n, :] = 0.0
        kappa_out[n] = np.inf
        chosen[n] = -1
        status[n] = STATUS_UNREACHABLE
        best_score = np.inf
        best_kappa = np.inf
        # A pinned candidate slot is the only one considered (the IK solved no other):
        # slots keep their branch and 2 pi shift as the pose moves, so J and U stay
        # continuous; where the pose does not reach it the candidate is unreachable, with
        # the branch's own reach margin pointing back.
        only = pinned[n]
        # Pass 0: branches within the joint limits. Pass 1, only if none of them is
        # regular: branches outside the limits, so that the margins still point back.
        for sweep in range(2):
            if sweep == 1 and best_score < 2e6:
                break
            twin_done[:] = False
            for s in range(n_cand):
                if only >= 0 and s != only:
                    continue
                flag = flags[n, s]
                if flag & UNREACHABLE or (sweep == 0) == bool(flag & OUT_OF_LIMITS):
                    continue
                q = q_cand[n, s]
                first = twin_stride == 0 or (s // twin_stride) % 2 == 0
                if not first and twin_done[s - twin_stride]:
                    qd_c[:] = twin_qd[s - twin_stride]
                    qd_c[4] = -qd_c[4]
                    kappa = twin_kappa[s - twin_stride]
                else:
                    _chain_frames(q, ca, sa, a, d, offset, frames)
                    _jacobian_from_frames(frames, t_ball, jac)
                    kappa = _lu_solve_with_condition(jac, rhs, qd_c, lu, perm, y)
                    if first and twin_stride > 0:
                        twin_qd[s] = qd_c
                        twin_kappa[s] = kappa
                        twin_done[s] = True
                if not kappa <= kappa_max:
                    score = 3e6 + min(kappa / kappa_max, 1e6)
                else:
                    violation = _kinematic_margins(q, qd_c, h_a, h_b, lower, upper, vel, acc,
                                                   jerk, kin)
                    if sweep == 1:
                        score = 2e6 + violation
                    elif violation > 0.0:
                        score = 1e6 + violation
                    else:
                        # The paper's step 3: the lowest current (quick check) among
                        # branches that satisfy (2)-(6).
                        rnea_one(q, qd_c, zeros6, ca, sa, a, d, offset, mass, com, inertia,
                                 gravity, tau, work)
                        _currents(qd_c, 0, tau, k_b, k_m, feeds, current)
                        score = 0.0
                        for j in range(6):
                            score = max(score, current[j] / c_max[j])
                        for k in range(n_sup):
                            score = max(score, current[6 + k] / c_supply[k])
                if score < best_score:
                    best_score = score
                    best_kappa = kappa
                    chosen[n] = s
                    best_qd[:] = qd_c
                    if score < 1e6:  # the choice computed this branch's quick currents
                        best_current[:] = current
        if chosen[n] < 0:
            continue
        s = chosen[n]
        q = q_cand[n, s]
        q_r_out[n, :] = q
        kappa_out[n] = best_kappa
        margins[n, g_cond] = 1.0 - best_kappa / kappa_max if best_kappa < np.inf else -1e6
        if not best_kappa <= kappa_max:
            status[n] = STATUS_SINGULAR
            continue
        status[n] = STATUS_NO_IK_WITHIN_LIMITS if flags[n, s] & OUT_OF_LIMITS else STATUS_OK
        qd_r_out[n, :] = best_qd
        _kinematic_margins(q, best_qd, h_a, h_b, lower, upper, vel, acc, jerk, kin)
        margins[n, 0:30] = kin
        # The paper's quick check: the state at h_a, where qdd = 0 exactly (already
        # computed when the branch choice compared currents).
        if best_score < 1e6:
            quick_current[n, :] = best_current
        else:
            rnea_one(q, best_qd, zeros6, ca, sa, a, d, offset, mass, com, inertia, gravity,
                     tau, work)
            _currents(best_qd, 0, tau, k_b, k_m, feeds, quick_current[n])
        if not exact:
            peak_current[n, :] = quick_current[n, 0:6]
            peak_supply[n, :] = quick_current[n, 6:]
        else:
            # Segment a covers [0, h_a] with samples 0..n_samples-1, b covers [h_a, H_s]
            # with the next n_samples. First every sample's state, then the sines and
            # cosines of all their joint angles in one vectorised pass, then RNEA.
            for segment in range(2):
                for i in range(n_samples):
                    frac = i / (n_samples - 1)
                    t = h_a * frac if segment == 0 else h_a + h_b * frac
                    base = (segment * n_samples + i) * 6
                    for j in range(6):
                        theta_s[base + j], qds[base + j], qdds[base + j], _ = spline_state(
                            t, q[j], best_qd[j], h_a, h_b)
                        theta_s[base + j] += offset[j]
            sincos_batch(theta_s, sin_s, cos_s)
            for segment in range(2):
                for i in range(n_samples):
                    # The segments meet at h_a, where the state is the release state with
                    # qdd = 0: the quick check's.
                    if (segment == 0 and i == n_samples - 1) or (segment == 1 and i == 0):
                        samples[:, i] = quick_current[n]
                        continue
                    base = (segment * n_samples + i) * 6
                    rnea_trig(cos_s, sin_s, qds, qdds, base, ca, sa, a, d, mass, com, inertia,
                              gravity, tau, work)
                    _currents(qds, base, tau, k_b, k_m, feeds, current)
                    samples[:, i] = current
                for j in range(6):
                    peak_current[n, j] = max(peak_current[n, j], _refined_peak(samples[j], n_samples))
                for k in range(n_sup):
                    peak_supply[n, k] = max(peak_supply[n, k],
                                            _refined_peak(samples[6 + k], n_samples))
        for j in range(6):
            margins[n, 30 + j] = 1.0 - peak_current[n, j] / c_max[j]
        for k in range(n_sup):
            margins[n, 36 + k] = 1.0 - peak_supply[n, k] / c_supply[k]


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


@nb.njit(cache=True)
def run_kernel(h, centre, target, gravity, pinned, twin_stride, ik_args, kernel_args, weights,
               penalty,
               p0, v0, rotation, pose, z_rf, q_cand, flags, reach, status, chosen, q_r, qd_r,
               kappa, margins, quick, peak, peak_supply, objective, objective_terms):
    """The whole evaluation of a batch in one call: release point and velocity (step 1),
    release frame, IK of the ball pose (step 2), :func:`evaluate_kernel` (steps 3-5) and the
    objective terms k_T H_s, k_B d_r, k_J sum int jerk^2 (step 6) with the failure penalty.

    Returns:
        The number of h whose release velocity is zero (no release frame; the caller raises).
    """
    n_poses = h.shape[0]
    _release_point_kernel(centre, h, p0)
    zero = 0
    for n in range(n_poses):
        flight = h[n, 5]
        speed2 = 0.0
        for i in range(3):
            v0[n, i] = (target[i] - p0[n, i]) / flight - gravity[i] * flight / 2.0
            speed2 += v0[n, i] * v0[n, i]
        if speed2 <= 0.0:
            zero += 1
            v0[n, 2] = 1.0  # any direction: the caller refuses the batch
    gamma = np.empty(n_poses)
    for n in range(n_poses):
        gamma[n] = h[n, 3]
    _release_frame_kernel(v0, gamma, rotation)
    for n in range(n_poses):
        for i in range(3):
            for j in range(3):
                pose[n, i, j] = rotation[n, i, j]
            pose[n, i, 3] = p0[n, i]
            pose[n, 3, i] = 0.0
            z_rf[n, i] = rotation[n, i, 2]
        pose[n, 3, 3] = 1.0
    (t_ball_inv, alpha, a_ik, d_ik, offset_ik, lower_ik, upper_ik, nrep, case,
     flip_twin) = ik_args
    _ik_kernel(pose, pinned, t_ball_inv, alpha, a_ik, d_ik, offset_ik, lower_ik, upper_ik, nrep,
               case, flip_twin, q_cand, flags, reach)
    (ca, sa, a, d, offset, t_ball, lower, upper, vel, acc, jerk, k_b, k_m, c_max, feeds,
     c_supply, mass, com, inertia, gravity_dyn, kappa_max, n_samples, exact) = kernel_args
    evaluate_kernel(h, v0, z_rf, q_cand, flags, reach, pinned, twin_stride, ca, sa, a, d, offset,
                    t_ball, lower, upper, vel, acc, jerk, k_b, k_m, c_max, feeds, c_supply,
                    mass, com, inertia, gravity_dyn, kappa_max, n_samples, exact, status,
                    chosen, q_r, qd_r, kappa, margins, quick, peak, peak_supply)
    for n in range(n_poses):
        h_s = h[n, 6]
        h_b = h[n, 7] * h_s
        h_a = h_s - h_b
        rates2 = 0.0
        for j in range(6):
            rates2 += qd_r[n, j] * qd_r[n, j]
        objective_terms[n, 0] = weights[0] * h_s
        objective_terms[n, 1] = weights[1] * h[n, 7]
        objective_terms[n, 2] = weights[2] * 4.0 * rates2 * (1.0 / h_a ** 3 + 1.0 / h_b ** 3)
        objective[n] = objective_terms[n, 0] + objective_terms[n, 1] + objective_terms[n, 2]
        if status[n] == STATUS_UNREACHABLE or status[n] == STATUS_SINGULAR:
            objective[n] += penalty
    return zero
