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

import numba as nb
import numpy as np

QP_OPTIMAL = 0
QP_INFEASIBLE = 1
QP_ITERATION_LIMIT = 2
QP_SINGULAR = 3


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
    n, m = g.shape[0], c.shape[0]
    if not np.all(np.isfinite(g)) or not np.all(np.isfinite(a)):
        return QP_SINGULAR
    try:
        np.linalg.cholesky(g)
        g_inv = np.linalg.inv(g)
    except Exception:  # noqa: BLE001 - numba raises LinAlgError, caught as Exception
        return QP_SINGULAR
    x[:] = -(g_inv @ a)
    multipliers[:] = 0.0
    n_active = 0
    scale = np.empty(m)
    for i in range(m):
        scale[i] = 1.0 + abs(b[i]) + np.sqrt(np.sum(c[i] * c[i]))
    tol = 1e-12
    for _ in range(10 * (m + n)):
        # The most violated constraint (relative to its scale).
        worst, p = -tol, -1
        for i in range(m):
            inactive = True
            for k in range(n_active):
                if active[k] == i:
                    inactive = False
            if inactive:
                slack = (c[i] @ x - b[i]) / scale[i]
                if slack < worst:
                    worst, p = slack, i
        if p < 0:
            return QP_OPTIMAL
        normal = c[p]
        u_new = 0.0
        while True:
            # Primal direction z (normal projected off the active normals in the G^-1
            # metric) and the dual change r of the active multipliers.
            ginv_n = g_inv @ normal
            r = np.zeros(n_active)
            z = ginv_n.copy()
            if n_active > 0:
                nmat = np.empty((n, n_active))
                for k in range(n_active):
                    nmat[:, k] = c[active[k]]
                ginv_nmat = g_inv @ nmat
                try:
                    r = np.linalg.solve(nmat.T @ ginv_nmat, nmat.T @ ginv_n)
                except Exception:  # noqa: BLE001
                    return QP_SINGULAR
                z = ginv_n - ginv_nmat @ r
            t_dual, drop = np.inf, -1
            for k in range(n_active):
                if r[k] > 1e-14:
                    ratio = multipliers[active[k]] / r[k]
                    if ratio < t_dual:
                        t_dual, drop = ratio, k
            # z vanishes (to round-off) when the normal depends on the active ones: then
            # only a dual step can make room.
            curvature = z @ normal
            if (np.sqrt(np.sum(z * z)) <= 1e-9 * np.sqrt(np.sum(ginv_n * ginv_n))
                    or curvature <= 0.0):
                t_primal = np.inf
            else:
                t_primal = -(normal @ x - b[p]) / curvature
            step = min(t_dual, t_primal)
            if step == np.inf:
                return QP_INFEASIBLE
            if t_primal < np.inf:
                x += step * z
            for k in range(n_active):
                # The ratio test keeps these >= 0; max() only removes round-off.
                multipliers[active[k]] = max(0.0, multipliers[active[k]] - step * r[k])
            u_new += step
            if t_primal <= t_dual:
                active[n_active] = p
                n_active += 1
                multipliers[p] = u_new
                break
            # A multiplier reached zero first: that constraint leaves the active set.
            multipliers[active[drop]] = 0.0
            for k in range(drop, n_active - 1):
                active[k] = active[k + 1]
            n_active -= 1
    return QP_ITERATION_LIMIT
