"""Compiled SQP for the throw problem: one call runs a whole local optimisation.

    minimise J(h(x))  subject to  U(h(x)) - required >= 0,  0 <= x <= 1,

on the unit-scaled release vector x (h = lower + x * scale) and one pinned IK candidate
slot. It is the method of SLSQP (Kraft 1988), Han-Powell SQP: each iteration solves a QP
on a damped-BFGS model of the Lagrangian's Hessian (:mod:`throwplan.plan.qp`) for the
step, and an Armijo backtracking search on the l1 merit function J + sum mu_i max(0, -c_i)
with Powell's penalty update takes it (its tenth trial when none passes, as SLSQP does). When the linearised constraints are inconsistent
(an iterate outside the reachable set, say) the QP is solved in elastic mode, every
constraint relaxed by one slack t >= 0 at a price rho t + t^2 / 2.

Gradients are forward differences (backward on the upper face of the box, and the other
way where a step crosses the edge of the reachable set), as in the SciPy path of
:mod:`throwplan.plan.optimize`; a point the line search tries costs one evaluation, an
accepted one eight more.

Why not SciPy's SLSQP: with the model compiled, SciPy's Python wrapper and our callbacks
were most of an iteration; here the whole run is one compiled call, and an iteration costs
its evaluations and a QP (``bench/bench_planner.py --compare-solvers``: 44 against 187 us
per iteration, same starts). The planner still runs SciPy's SLSQP from where this one
stops without converging, and ``tests/plan/test_sqp.py`` holds its optima against SciPy's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from throwplan.plan.qp import QP_OPTIMAL, solve_qp
from throwplan.throw import _kernel

SQP_CONVERGED = 0
SQP_ITERATION_LIMIT = 1
SQP_NO_DESCENT = 2
SQP_QP_FAILED = 3
SQP_ZERO_RELEASE_VELOCITY = 4

_STATUS_NAMES = ("converged", "iteration limit", "no descent", "QP failed",
                 "zero release velocity")


@dataclass(frozen=True)
class SqpResult:
    """Outcome of :func:`solve_sqp`.

    Attributes:
        x: Final iterate on the unit box, (8,).
        status: One of "converged", "iteration limit", "no descent" (the QP step does not
            decrease the merit at an infeasible point, even from a fresh Hessian model),
            "QP failed", "zero release velocity".
        iterations: Major (QP) iterations.
        evaluations: Model evaluations (points).
    """

    x: np.ndarray
    status: str
    iterations: int
    evaluations: int

    @property
    def converged(self) -> bool:
        return self.status == "converged"


@nb.njit(cache=True)
def _values(points, k, lower, scale, required, inputs, pinned, out, f, c):
    """J (k,) into f and U - required (k, G) into c at the first k unit-box points.

    ``out`` is an (8, 8) buffer for h, ``ThrowProblem.kernel_workspace(8)`` and
    ``ThrowProblem.kernel_outputs(8)``.
    """
    (centre, target, gravity, ik_args, kernel_args, weights, penalty) = inputs
    (h, workspace, p0, v0, rotation, n_valid, status, chosen, q_r, qd_r, kappa, margins, quick,
     peak, peak_supply, objective, objective_terms) = out
    for i in range(k):
        for j in range(8):
            h[i, j] = lower[j] + min(1.0, max(0.0, points[i, j])) * scale[j]
    zero = _kernel.run_kernel_in(
        h[:k], centre, target, gravity, pinned[:k], ik_args, kernel_args,
        weights, penalty, workspace, p0[:k], v0[:k], rotation[:k], n_valid[:k], status[:k], chosen[:k],
        q_r[:k], qd_r[:k], kappa[:k], margins[:k], quick[:k], peak[:k], peak_supply[:k],
        objective[:k], objective_terms[:k])
    for i in range(k):
        f[i] = objective[i]
        for g in range(required.shape[0]):
            c[i, g] = margins[i, g] - required[g]
    return zero


@nb.njit(cache=True)
def _derivatives(x, f0, c0, fd_step, reach_column, required, lower, scale, inputs, pinned,
                 out, points, f, c, step, grad, jac):
    """Forward differences of J into grad (8,) and of U into jac (G, 8); returns the
    number of evaluations, or -1 for a zero release velocity."""
    for j in range(8):
        step[j] = fd_step if x[j] + fd_step <= 1.0 else -fd_step
        points[j, :] = x
        points[j, j] += step[j]
    if _values(points, 8, lower, scale, required, inputs, pinned, out, f, c):
        return -1
    count = 8
    # A step across the edge of the reachable set lands on the "not evaluated" values, a
    # jump of order 1 that no derivative has: difference the other way.
    if c0[reach_column] >= -required[reach_column]:
        flipped = 0
        for j in range(8):
            if c[j, reach_column] < -required[reach_column]:
                step[j] = -step[j]
                points[flipped, :] = x
                points[flipped, j] += step[j]
                flipped += 1
        if flipped:
            f_flip = np.empty(flipped)
            c_flip = np.empty((flipped, c.shape[1]))
            if _values(points, flipped, lower, scale, required, inputs, pinned, out, f_flip,
                       c_flip):
                return -1
            count += flipped
            row = 0
            for j in range(8):
                if (step[j] > 0.0) != (x[j] + fd_step <= 1.0):
                    f[j] = f_flip[row]
                    c[j, :] = c_flip[row]
                    row += 1
    for j in range(8):
        grad[j] = (f[j] - f0) / step[j]
        for g in range(c.shape[1]):
            jac[g, j] = (c[j, g] - c0[g]) / step[j]
    return count


@nb.njit(cache=True)
def _violation(c, weights):
    """sum_g weights_g max(0, -c_g)."""
    total = 0.0
    for g in range(c.shape[0]):
        if c[g] < 0.0:
            total -= weights[g] * c[g]
    return total


@nb.njit(cache=True)
def _sqp_kernel(x0, lower, scale, required, reach_column, fd_step, max_iterations, tol,
                inputs, branch, out, x_out):
    n, n_g = 8, required.shape[0]
    pinned = np.full(8, branch, dtype=np.int64)
    points = np.empty((8, 8))
    f_buf = np.empty(8)
    c_buf = np.empty((8, n_g))
    step = np.empty(8)
    ones = np.ones(n_g)
    x = np.empty(n)
    for j in range(n):
        x[j] = min(1.0, max(0.0, x0[j]))
    points[0, :] = x
    if _values(points, 1, lower, scale, required, inputs, pinned, out, f_buf, c_buf):
        return SQP_ZERO_RELEASE_VELOCITY, 0, 1
    f = f_buf[0]
    c = c_buf[0].copy()
    grad = np.empty(n)
    jac = np.empty((n_g, n))
    count = _derivatives(x, f, c, fd_step, reach_column, required, lower, scale, inputs,
                         pinned, out, points, f_buf, c_buf, step, grad, jac)
    if count < 0:
        return SQP_ZERO_RELEASE_VELOCITY, 0, 9
    evaluations = 1 + count
    hessian = np.eye(n)
    mu = np.zeros(n_g)
    # QP data: n_g linearised constraints, then x + d >= 0 and x + d <= 1.
    m = n_g + 2 * n
    qp_c = np.zeros((m, n))
    qp_b = np.empty(m)
    d = np.empty(n)
    lam = np.empty(m)
    active = np.empty(m + 1, dtype=np.int64)
    # Elastic mode: variables (d, t), one more row for t >= 0.
    el_g = np.zeros((n + 1, n + 1))
    el_a = np.empty(n + 1)
    el_c = np.zeros((m + 1, n + 1))
    el_b = np.empty(m + 1)
    el_x = np.empty(n + 1)
    el_lam = np.empty(m + 1)
    x_trial = np.empty(n)
    grad_new = np.empty(n)
    jac_new = np.empty((n_g, n))
    reset = False
    status = SQP_ITERATION_LIMIT
    iteration = 0
    while iteration < max_iterations:
        iteration += 1
        for g in range(n_g):
            qp_c[g, :] = jac[g]
            qp_b[g] = -c[g]
        for j in range(n):
            qp_c[n_g + j, j] = 1.0
            qp_b[n_g + j] = -x[j]
            qp_c[n_g + n + j, j] = -1.0
            qp_b[n_g + n + j] = x[j] - 1.0
        # A stall (no QP step, or no descent for the merit at an infeasible point) is
        # retried once from a fresh Hessian model before the run gives up.
        stall = -1
        if solve_qp(hessian, grad, qp_c, qp_b, d, lam, active) != QP_OPTIMAL:
            rho = 1e3 * (1.0 + np.max(np.abs(grad)) + np.max(mu))
            el_g[:n, :n] = hessian
            el_g[n, n] = 1.0
            el_a[:n] = grad
            el_a[n] = rho
            el_c[:m, :n] = qp_c
            el_b[:m] = qp_b
            for g in range(n_g):
                el_c[g, n] = 1.0
            el_c[m, n] = 1.0
            el_b[m] = 0.0
            if solve_qp(el_g, el_a, el_c, el_b, el_x, el_lam, active) == QP_OPTIMAL:
                d[:] = el_x[:n]
                lam[:m] = el_lam[:m]
            else:
                stall = SQP_QP_FAILED
        if stall < 0:
            # Powell's penalty update, as in SLSQP.
            for g in range(n_g):
                mu[g] = max(abs(lam[g]), 0.5 * (mu[g] + abs(lam[g])))
            violation = _violation(c, mu)
            merit = f + violation
            slope = grad @ d - violation
            if slope >= -1e-14 * (1.0 + abs(f)):
                if _violation(c, ones) < tol:
                    status = SQP_CONVERGED
                    break
                stall = SQP_NO_DESCENT
        if stall >= 0:
            if reset:
                status = stall
                break
            hessian[:, :] = np.eye(n)
            reset = True
            continue
        # Armijo backtracking; as in SLSQP, the tenth trial is taken when none satisfies
        # the test (at a kink of the reach or conditioning margins the linear model can
        # promise a decrease no step delivers; SLSQP then moves on by a short step).
        alpha = 1.0
        f_trial = 0.0
        for _ in range(10):
            for j in range(n):
                x_trial[j] = min(1.0, max(0.0, x[j] + alpha * d[j]))
            points[0, :] = x_trial
            if _values(points, 1, lower, scale, required, inputs, pinned, out, f_buf, c_buf):
                return SQP_ZERO_RELEASE_VELOCITY, iteration, evaluations + 1
            evaluations += 1
            f_trial = f_buf[0]
            merit_trial = f_trial + _violation(c_buf[0], mu)
            if merit_trial <= merit + 0.1 * alpha * slope:
                break
            # Backtrack by the minimiser of the interpolating parabola, within [0.1, 0.5].
            curvature = merit_trial - merit - alpha * slope
            guess = -0.5 * slope * alpha * alpha / curvature if curvature > 0.0 else 0.1 * alpha
            alpha = min(0.5 * alpha, max(0.1 * alpha, guess))
        c_trial = c_buf[0].copy()
        if abs(f_trial - f) < tol and _violation(c_trial, ones) < tol:
            x[:] = x_trial
            status = SQP_CONVERGED
            break
        count = _derivatives(x_trial, f_trial, c_trial, fd_step, reach_column, required, lower,
                             scale, inputs, pinned, out, points, f_buf, c_buf, step, grad_new,
                             jac_new)
        if count < 0:
            return SQP_ZERO_RELEASE_VELOCITY, iteration, evaluations + 8
        evaluations += count
        # Damped BFGS on the Lagrangian L = J - lam^T c (Powell 1978).
        s = x_trial - x
        y = grad_new - grad
        for g in range(n_g):
            for j in range(n):
                y[j] -= lam[g] * (jac_new[g, j] - jac[g, j])
        hs = hessian @ s
        shs = s @ hs
        sy = s @ y
        if shs > 1e-300:
            if sy < 0.2 * shs:
                theta = 0.8 * shs / (shs - sy)
                y = theta * y + (1.0 - theta) * hs
                sy = s @ y
            if sy > 1e-300:
                hessian += np.outer(y, y) / sy - np.outer(hs, hs) / shs
        # The QP needs a positive definite model; round-off in the updates can take that
        # away, and then the model starts afresh.
        if not np.all(np.isfinite(hessian)) or np.linalg.eigvalsh(hessian)[0] <= 0.0:
            hessian[:, :] = np.eye(n)
        x[:] = x_trial
        f = f_trial
        c[:] = c_trial
        grad[:] = grad_new
        jac[:, :] = jac_new
        reset = False
    x_out[:] = x
    return status, iteration, evaluations


def solve_sqp(problem, x0: np.ndarray, required: np.ndarray, branch: int,
              finite_difference_step: float, max_iterations: int,
              tolerance: float) -> SqpResult:
    """Minimise J subject to U >= required on ``problem``'s box, from x0 on the unit box.

    Args:
        problem: A :class:`throwplan.throw.ThrowProblem`.
        x0: Start on the unit-scaled box, (8,).
        required: Margin each constraint of U must keep, (38 + n_supplies,).
        branch: IK candidate slot every evaluation is pinned to.
        finite_difference_step: Forward-difference step on the unit box.
        max_iterations: Major iteration limit.
        tolerance: Convergence test on the objective change and the summed violation
            (SLSQP's ftol).
    """
    lower = problem.bounds.lower
    scale = problem.bounds.upper - lower
    x = np.empty(8)
    status, iterations, evaluations = _sqp_kernel(
        np.ascontiguousarray(x0, dtype=float), lower, scale,
        np.ascontiguousarray(required, dtype=float), 37 + problem.n_supplies,
        float(finite_difference_step), int(max_iterations), float(tolerance),
        problem.kernel_inputs(), int(branch),
        (np.empty((8, 8)), problem.kernel_workspace(8), *problem.kernel_outputs(8)), x)
    return SqpResult(x=x, status=_STATUS_NAMES[status], iterations=int(iterations),
                     evaluations=int(evaluations))
