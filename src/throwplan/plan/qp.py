"""Dense strictly convex QP by the dual active-set method of Goldfarb and Idnani, compiled.

    minimise 1/2 x^T G x + a^T x   subject to   C x >= b,

with G symmetric positive definite (n, n), C (m, n). The SQP of :mod:`throwplan.plan.sqp`
solves one per iteration with n = 8 or 9 and m about 60, a size at which the products
are recomputed from G^-1 at every step instead of updating factorisations: O(n^3) per
step, a few microseconds in all.

The method starts at the unconstrained minimum and adds the most violated constraint at
a time, dropping active ones whose multipliers would turn negative (Goldfarb & Idnani,
Math. Programming 27, 1983). It needs no feasible start and proves infeasibility when a
violated constraint can be reached neither by a primal nor by a dual step.
``tests/plan/test_qp.py`` checks it against Clarabel (through cvxpy) on random problems.
"""

from __future__ import annotations

from enum import IntEnum

import numba as nb
import numpy as np

from throwplan._jit import NO_RUNTIME

class QpStatus(IntEnum):
    """How a QP solve ended."""

    OPTIMAL = 0
    INFEASIBLE = 1
    ITERATION_LIMIT = 2
    SINGULAR = 3
    """G is not positive definite."""


# QpStatus's codes as plain ints for the compiled solver.
QP_OPTIMAL = int(QpStatus.OPTIMAL)
QP_INFEASIBLE = int(QpStatus.INFEASIBLE)
QP_ITERATION_LIMIT = int(QpStatus.ITERATION_LIMIT)
QP_SINGULAR = int(QpStatus.SINGULAR)


@nb.njit(cache=True)
def qp_workspace(n, m):
    """Scratch of :func:`solve_qp_in` for up to n variables and m constraints."""
    return (np.empty((n, n)), np.empty((n, n)), np.empty((m, n)), np.empty(m, dtype=np.bool_),
            np.empty(m), np.empty((n, n)), np.empty((n, n)), np.empty(n), np.empty(n),
            np.empty(n))


@nb.njit(cache=True)
def solve_qp(g, a, c, b, x, multipliers, active):
    """Solve the QP above.

    Args:
        g: G, array (n, n), symmetric positive definite.
        a: Linear term (n,).
        c: Constraint rows (m, n).
        b: Right-hand sides (m,).
        x: Output, the minimiser (n,).
        multipliers: Output, one per constraint (m,), >= 0, zero for inactive ones.
        active: Scratch, int (m,).

    Returns:
        QP_OPTIMAL, QP_INFEASIBLE, QP_ITERATION_LIMIT, or QP_SINGULAR when G is not
        positive definite or finite (or an active set is degenerate beyond round-off).
    """
    return solve_qp_in(g, a, c, b, x, multipliers, active,
                       qp_workspace(g.shape[0], c.shape[0]))


@nb.njit(cache=True, **NO_RUNTIME)
def solve_qp_in(g, a, c, b, x, multipliers, active, workspace):
    """:func:`solve_qp` in a workspace of :func:`qp_workspace` (at least n and m), for
    callers that solve many (the SQP): no allocation."""
    n, m = g.shape[0], c.shape[0]
    g_inv, chol_g, w, is_active, scale, gram, chol, rhs, r, z = workspace
    for j in range(n):
        if not np.isfinite(a[j]):
            return QP_SINGULAR
    if not _cholesky_inverse(g, n, chol_g, g_inv):
        return QP_SINGULAR
    # w[i] = G^-1 c_i: every product the method needs is a dot product with these rows.
    for i in range(m):
        for j in range(n):
            total = 0.0
            for k in range(n):
                total += c[i, k] * g_inv[k, j]
            w[i, j] = total
    for j in range(n):
        total = 0.0
        for k in range(n):
            total += g_inv[j, k] * a[k]
        x[j] = -total
    for i in range(m):
        multipliers[i] = 0.0
        is_active[i] = False
        norm2 = 0.0
        for j in range(n):
            norm2 += c[i, j] * c[i, j]
        scale[i] = 1.0 + abs(b[i]) + np.sqrt(norm2)
    n_active = 0
    tol = 1e-12
    for _ in range(10 * (m + n)):
        # The most violated constraint (relative to its scale).
        worst, p = -tol, -1
        for i in range(m):
            if not is_active[i]:
                slack = -b[i]
                for j in range(n):
                    slack += c[i, j] * x[j]
                slack /= scale[i]
                if slack < worst:
                    worst, p = slack, i
        if p < 0:
            return QP_OPTIMAL
        u_new = 0.0
        while True:
            # Primal direction z = G^-1 n+ - G^-1 N r (the normal n+ = c_p projected off the
            # active normals N in the G^-1 metric), r solving (N^T G^-1 N) r = N^T G^-1 n+:
            # the change of the active multipliers.
            k_n = n_active
            for k in range(k_n):
                ak = active[k]
                for l in range(k + 1):
                    total = 0.0
                    for j in range(n):
                        total += c[ak, j] * w[active[l], j]
                    gram[k, l] = total
                total = 0.0
                for j in range(n):
                    total += c[ak, j] * w[p, j]
                rhs[k] = total
            if not _cholesky_solve(gram, chol, rhs, r, k_n):
                return QP_SINGULAR
            norm_w = 0.0
            norm_z = 0.0
            curvature = 0.0
            for j in range(n):
                value = w[p, j]
                for k in range(k_n):
                    value -= r[k] * w[active[k], j]
                z[j] = value
                norm_w += w[p, j] * w[p, j]
                norm_z += value * value
                curvature += value * c[p, j]
            t_dual, drop = np.inf, -1
            for k in range(k_n):
                if r[k] > 1e-14:
                    ratio = multipliers[active[k]] / r[k]
                    if ratio < t_dual:
                        t_dual, drop = ratio, k
            # z vanishes (to round-off) when the normal depends on the active ones, as it
            # must once n are active: then only a dual step can make room.
            if norm_z <= 1e-18 * norm_w or curvature <= 0.0 or k_n == n:
                t_primal = np.inf
            else:
                slack = -b[p]
                for j in range(n):
                    slack += c[p, j] * x[j]
                t_primal = -slack / curvature
            step = min(t_dual, t_primal)
            if step == np.inf:
                return QP_INFEASIBLE
            if t_primal < np.inf:
                for j in range(n):
                    x[j] += step * z[j]
            for k in range(k_n):
                # The ratio test keeps these >= 0; max() only removes round-off.
                multipliers[active[k]] = max(0.0, multipliers[active[k]] - step * r[k])
            u_new += step
            if t_primal <= t_dual:
                active[n_active] = p
                is_active[p] = True
                n_active += 1
                multipliers[p] = u_new
                break
            # A multiplier reached zero first: that constraint leaves the active set.
            multipliers[active[drop]] = 0.0
            is_active[active[drop]] = False
            for k in range(drop, n_active - 1):
                active[k] = active[k + 1]
            n_active -= 1
    return QP_ITERATION_LIMIT


@nb.njit(cache=True)
def _cholesky_solve(gram, chol, rhs, out, k):
    """out[:k] = gram[:k, :k]^-1 rhs[:k] for the lower triangle of an SPD gram; False when
    it is not positive definite (dependent active normals)."""
    if not cholesky(gram, k, chol, 1e-14):
        return False
    for i in range(k):
        total = rhs[i]
        for l in range(i):
            total -= chol[i, l] * out[l]
        out[i] = total / chol[i, i]
    for i in range(k - 1, -1, -1):
        total = out[i]
        for l in range(i + 1, k):
            total -= chol[l, i] * out[l]
        out[i] = total / chol[i, i]
    return True


@nb.njit(cache=True)
def cholesky(g, n, chol, pivot_tol=0.0):
    """The Cholesky factor of the symmetric g[:n, :n] (its lower triangle) into the lower
    triangle of chol; False when that triangle is not finite or a pivot is not above
    pivot_tol max(1, |g_ii|) (not positive definite, or nearly singular)."""
    for i in range(n):
        for j in range(i + 1):
            if not np.isfinite(g[i, j]):
                return False
    for i in range(n):
        for j in range(i + 1):
            total = g[i, j]
            for k in range(j):
                total -= chol[i, k] * chol[j, k]
            if i == j:
                if not total > pivot_tol * max(1.0, abs(g[i, i])):
                    return False
                chol[i, i] = np.sqrt(total)
            else:
                chol[i, j] = total / chol[j, j]
    return True


@nb.njit(cache=True)
def _cholesky_inverse(g, n, chol, out):
    """out[:n, :n] = g^-1 by :func:`cholesky` (chol: scratch); False when g is not finite
    or not positive definite."""
    if not cholesky(g, n, chol):
        return False
    # L^-1 into the lower triangle of out, then g^-1 = L^-T L^-1.
    for j in range(n):
        out[j, j] = 1.0 / chol[j, j]
        for i in range(j + 1, n):
            total = 0.0
            for k in range(j, i):
                total -= chol[i, k] * out[k, j]
            out[i, j] = total / chol[i, i]
    for i in range(n):
        for j in range(i + 1):
            total = 0.0
            for k in range(i, n):
                total += out[k, i] * out[k, j]
            out[j, i] = total
    for i in range(n):
        for j in range(i):
            out[i, j] = out[j, i]
    return True
