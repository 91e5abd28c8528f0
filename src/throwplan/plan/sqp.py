"""Compiled SQP for the throw problem: one call runs a whole local optimisation.

    minimise J(h(x))  subject to  U(h(x)) - required >= 0,  0 <= x <= 1,

on the unit-scaled release vector x (h = lower + x * scale) and one pinned IK candidate
slot. It is the method of SLSQP (Kraft 1988), Han-Powell SQP: each iteration solves a QP
on a damped-BFGS model of the Lagrangian's Hessian (:mod:`throwplan.plan.qp`) for the
step, and an Armijo backtracking search on the l1 merit function J + sum mu_i max(0, -c_i)
with Powell's penalty update takes it (its tenth trial when none passes, as SLSQP does).
When the linearised constraints are inconsistent (an iterate outside the reachable set,
say) the QP is solved in elastic mode, every constraint relaxed by one slack t >= 0 at a
price rho t + t^2 / 2.

Gradients are forward differences (backward on the upper face of the box, and the other
way where a step crosses the edge of the reachable set), as in the SciPy path of
:mod:`throwplan.plan.optimize`; a point the line search tries costs one evaluation, an
accepted one eight more.

Why not SciPy's SLSQP: with the model compiled, SciPy's Python wrapper and our callbacks
were most of an iteration; here the whole run is one compiled call, and an iteration costs
its evaluations and a QP, several times less than SciPy's SLSQP from the same starts
(``bench/bench_planner.py --compare-solvers``; docs/benchmarks.md). The run allocates its
scratch once (:func:`_sqp_workspace`) and iterates without Numba's runtime
(:mod:`throwplan._jit`), as the model's kernel does. The planner still runs SciPy's SLSQP
from where this one stops without converging, and ``tests/plan/test_sqp.py`` holds its
optima against SciPy's.
"""

from __future__ import annotations

import threading
import weakref
from dataclasses import dataclass
from enum import IntEnum
from typing import NamedTuple

import numba as nb
import numpy as np

from throwplan._jit import NO_RUNTIME, copy_into
from throwplan.errors import InputError
from throwplan.kinematics.ik import IKWorkspace
from throwplan.plan.qp import QP_OPTIMAL, cholesky, qp_workspace, solve_qp_in
from throwplan.throw import _kernel
from throwplan.throw.layout import (
    ChunkWorkspace,
    KernelWorkspace,
    ThrowOutputs,
    plain_workspace,
)

class SqpStatus(IntEnum):
    """How an SQP run ended."""

    CONVERGED = 0
    ITERATION_LIMIT = 1
    NO_DESCENT = 2
    """The QP step does not decrease the merit at an infeasible point, even from a fresh
    Hessian model."""
    QP_FAILED = 3
    ZERO_RELEASE_VELOCITY = 4
    STALLED = 5
    """Far from feasible (summed violation above the run's ``stall_violation``) and the
    violation fell by less than ``STALL_PROGRESS`` over the last ``STALL_WINDOW``
    iterations."""
    PLATEAU = 6
    """Infeasible (summed violation above the run's ``plateau_violation``), and neither
    the violation nor the objective moved by more than ``PLATEAU_PROGRESS`` over each of
    the last ``PLATEAU_WINDOWS`` windows: at an infeasible stationary point."""


# SqpStatus's codes as plain ints for the compiled run.
SQP_CONVERGED = int(SqpStatus.CONVERGED)
SQP_ITERATION_LIMIT = int(SqpStatus.ITERATION_LIMIT)
SQP_NO_DESCENT = int(SqpStatus.NO_DESCENT)
SQP_QP_FAILED = int(SqpStatus.QP_FAILED)
SQP_ZERO_RELEASE_VELOCITY = int(SqpStatus.ZERO_RELEASE_VELOCITY)
SQP_STALLED = int(SqpStatus.STALLED)
SQP_PLATEAU = int(SqpStatus.PLATEAU)

STALL_WINDOW = 10
"""Iterations between two looks at a run's progress towards feasibility; the first look
is after 2 windows."""
STALL_VIOLATION = 2.0
"""Summed violation of U - required above which a run that stopped progressing may be
ended (``stall_violation``): twice the largest violation a later decision of the planner
looks at (its restart round's and SLSQP's hand-over's 1.0), so that a run the rule ends
rarely would have crossed one of those by going on."""
# Why a run may stop so: of 180 compiled runs from the planner's starts for 60 seeded
# targets of bench_no_throw.py's box (100 iterations each), the 33 that ended feasible had
# a summed violation of at most 0.09 after 20 iterations and had lost 70-100 % of it from
# iteration 10 to 20; the 147 that did not had a median of 3.4 at 20 and had lost a median
# 0.5 % of it from 10 to 20 (0.2 % from 20 to 40). The rule ends 101 of the 180 (all that
# ended above 2.0). Ending runs above 0.25 instead would have ended one whose violation
# went 0.59, 0.44, ..., 1.8 and then 0.20 at iteration 100. On the Panda (joint 7 held at
# mid-range, 180 runs of 60 bench_redundant.py targets) 2 of the 29 runs it ends would have
# ended below 1.0, one after a plateau at 2.4 for 40 iterations: why it is not the
# planner's default. docs/benchmarks.md has the plans.
STALL_PROGRESS = 0.1
"""Least fraction by which such a run's violation must fall per window to go on."""
PLATEAU_VIOLATION = 0.01
"""Summed violation above which a run on a plateau ends (``plateau_violation``, the
planner's default): below it SciPy's SLSQP, handed such a run, sometimes made it feasible;
above it, never on the benchmarks."""
# The measurement: of SLSQP's hand-overs on 40 Panda and 100 powercube6 targets, 25 of 112
# from below 0.01 ended feasible, none of 409 from above (docs/benchmarks.md, session 19).
PLATEAU_PROGRESS = 0.01
"""A run is on a plateau when neither its summed violation nor its objective moved by
more than this fraction over each of the last ``PLATEAU_WINDOWS`` windows."""
PLATEAU_WINDOWS = 2
"""Windows in a row a run must stand still for before the plateau rule ends it."""


@dataclass(frozen=True)
class SqpResult:
    """Outcome of :func:`solve_sqp`.

    Attributes:
        x: Final iterate on the unit box, (8,).
        status: How the run ended (:class:`SqpStatus`).
        iterations: Major (QP) iterations.
        evaluations: Model evaluations (points).
    """

    x: np.ndarray
    status: SqpStatus
    iterations: int
    evaluations: int

    @property
    def converged(self) -> bool:
        return self.status is SqpStatus.CONVERGED


class SqpEvaluation(NamedTuple):
    """The buffers of the SQP's model evaluations, for up to eight points at once.

    Attributes:
        h: The points on the h box, (8, 8).
        workspace: ``ThrowProblem.kernel_workspace(8)``.
        outputs: ``ThrowProblem.kernel_outputs(8)``.
    """

    h: np.ndarray
    workspace: tuple
    outputs: tuple


class SqpWorkspace(NamedTuple):
    """Scratch of :func:`_sqp_run` (:func:`_sqp_workspace`); G constraints, n = 8.

    Attributes:
        points, f_buf, c_buf, f_flip, c_flip: Evaluation points and their J and U.
        c, c_trial: U - required at the iterate and the trial point, (G,).
        mu, ones: Merit penalties and unit weights, (G,).
        jac, jac_new: Constraint Jacobians, (G, n).
        hessian, chol: The BFGS model and its Cholesky factor, (n, n).
        qp_c, qp_b, lam, active: The QP's rows, right side, multipliers, active set.
        el_g, el_a, el_c, el_b, el_x, el_lam: The elastic-mode QP's.
        vectors: x, x_trial, d, step, grad, grad_new, s, y, hs, (9, n).
        qp: The QP solver's workspace.
    """

    points: np.ndarray
    f_buf: np.ndarray
    c_buf: np.ndarray
    f_flip: np.ndarray
    c_flip: np.ndarray
    c: np.ndarray
    c_trial: np.ndarray
    mu: np.ndarray
    ones: np.ndarray
    jac: np.ndarray
    jac_new: np.ndarray
    hessian: np.ndarray
    chol: np.ndarray
    qp_c: np.ndarray
    qp_b: np.ndarray
    lam: np.ndarray
    active: np.ndarray
    el_g: np.ndarray
    el_a: np.ndarray
    el_c: np.ndarray
    el_b: np.ndarray
    el_x: np.ndarray
    el_lam: np.ndarray
    vectors: np.ndarray
    qp: tuple


@nb.njit(cache=True)
def _values(points, lower, scale, required, inputs, pinned, out, f, c):
    """J (k,) into f and U - required (k, G) into c at the k unit-box points (k, 8).

    Callers pass a slice of their points (not a count), so that Numba compiles this once
    rather than once per literal count. ``out`` is a :class:`SqpEvaluation`.
    """
    h, outputs = out.h, out.outputs
    k = points.shape[0]
    for i in range(k):
        for j in range(8):
            h[i, j] = lower[j] + min(1.0, max(0.0, points[i, j])) * scale[j]
    zero = _kernel.run_kernel_in(h[:k], pinned[:k], inputs, out.workspace,
                                 _kernel.rows_of(outputs, 0, k))
    for i in range(k):
        f[i] = outputs.objective[i]
        for g in range(required.shape[0]):
            c[i, g] = outputs.margins[i, g] - required[g]
    return zero


@nb.njit(cache=True, **NO_RUNTIME)
def _derivatives(x, f0, c0, fd_step, reach_column, required, lower, scale, inputs, pinned,
                 out, points, f, c, f_flip, c_flip, step, grad, jac):
    """Forward differences of J into grad (8,) and of U into jac (G, 8); returns the
    number of evaluations, or -1 for a zero release velocity. f_flip (8,) and c_flip
    (8, G) are scratch."""
    for j in range(8):
        step[j] = fd_step if x[j] + fd_step <= 1.0 else -fd_step
        for k in range(8):
            points[j, k] = x[k]
        points[j, j] += step[j]
    if _values(points, lower, scale, required, inputs, pinned, out, f, c):
        return -1
    count = 8
    # A step across the edge of the reachable set lands on the "not evaluated" values, a
    # jump of order 1 that no derivative has: difference the other way.
    if c0[reach_column] >= -required[reach_column]:
        flipped = 0
        for j in range(8):
            if c[j, reach_column] < -required[reach_column]:
                step[j] = -step[j]
                for k in range(8):
                    points[flipped, k] = x[k]
                points[flipped, j] += step[j]
                flipped += 1
        if flipped:
            if _values(points[:flipped], lower, scale, required, inputs, pinned, out, f_flip,
                       c_flip):
                return -1
            count += flipped
            row = 0
            for j in range(8):
                if (step[j] > 0.0) != (x[j] + fd_step <= 1.0):
                    f[j] = f_flip[row]
                    copy_into(c_flip[row], c[j])
                    row += 1
    for j in range(8):
        grad[j] = (f[j] - f0) / step[j]
        for g in range(c.shape[1]):
            jac[g, j] = (c[j, g] - c0[g]) / step[j]
    return count


@nb.njit(cache=True, inline="always")
def _dot(u, v):
    total = 0.0
    for i in range(u.shape[0]):
        total += u[i] * v[i]
    return total


@nb.njit(cache=True, inline="always")
def _set_identity(matrix):
    for i in range(matrix.shape[0]):
        for j in range(matrix.shape[1]):
            matrix[i, j] = 1.0 if i == j else 0.0


@nb.njit(cache=True)
def _violation(c, weights):
    """sum_g weights_g max(0, -c_g)."""
    total = 0.0
    for g in range(c.shape[0]):
        if c[g] < 0.0:
            total -= weights[g] * c[g]
    return total


def _sqp_workspace(n_g: int) -> SqpWorkspace:
    """Scratch of :func:`_sqp_run` for G = n_g constraints, its QPs' included: numpy
    from Python, its only caller (a compiled allocation would be one more kernel to
    compile on a first run and to load in every process; the QP's own allocation runs
    as plain Python here for the same reason)."""
    n = 8
    m = n_g + 2 * n
    vectors = np.empty((9, n))
    return SqpWorkspace(
        np.empty((8, 8)), np.empty(8), np.empty((8, n_g)), np.empty(8), np.empty((8, n_g)),
        np.empty(n_g), np.empty(n_g), np.empty(n_g), np.empty(n_g), np.empty((n_g, n)),
        np.empty((n_g, n)), np.empty((n, n)), np.empty((n, n)), np.empty((m, n)), np.empty(m),
        np.empty(m), np.empty(m + 1, dtype=np.int64), np.empty((n + 1, n + 1)),
        np.empty(n + 1), np.empty((m + 1, n + 1)), np.empty(m + 1), np.empty(n + 1),
        np.empty(m + 1), vectors, qp_workspace.py_func(n + 1, m + 1))


@nb.njit(cache=True, **NO_RUNTIME)
def _sqp_run(x0, lower, scale, required, reach_column, fd_step, max_iterations, tol,
             stall_violation, plateau_violation, plain_inputs, plain_out, x_out,
             plain_workspace, pinned, first_step):
    """The SQP run. Its structures come from Python as plain tuples of their fields
    (:class:`~throwplan.throw.layout.KernelInputs`, :class:`SqpEvaluation`,
    :class:`SqpWorkspace`; Numba unboxes those at half the cost of named tuples) and are
    named here."""
    inputs = _kernel.named_inputs(plain_inputs)
    kw = plain_out[1]
    out = SqpEvaluation(plain_out[0],
                        KernelWorkspace(IKWorkspace(*kw[0]), kw[1], kw[2], kw[3], kw[4],
                                        kw[5], ChunkWorkspace(*kw[6]), kw[7], kw[8],
                                        kw[9], kw[10]),
                        ThrowOutputs(*plain_out[2]))
    n, n_g = 8, required.shape[0]
    w = SqpWorkspace(*plain_workspace)
    points, f_buf, c_buf, f_flip, c_flip = w.points, w.f_buf, w.c_buf, w.f_flip, w.c_flip
    c, c_trial, mu, ones, jac, jac_new = w.c, w.c_trial, w.mu, w.ones, w.jac, w.jac_new
    hessian, chol, qp_c, qp_b, lam, active = (w.hessian, w.chol, w.qp_c, w.qp_b, w.lam,
                                              w.active)
    el_g, el_a, el_c, el_b, el_x, el_lam = w.el_g, w.el_a, w.el_c, w.el_b, w.el_x, w.el_lam
    vectors, qp_scratch = w.vectors, w.qp
    x, x_trial, d, step, grad = vectors[0], vectors[1], vectors[2], vectors[3], vectors[4]
    grad_new, s, y, hs = vectors[5], vectors[6], vectors[7], vectors[8]
    for g in range(n_g):
        ones[g] = 1.0
        mu[g] = 0.0
    for j in range(n):
        x[j] = min(1.0, max(0.0, x0[j]))
        points[0, j] = x[j]
    if _values(points[:1], lower, scale, required, inputs, pinned, out, f_buf, c_buf):
        return SQP_ZERO_RELEASE_VELOCITY, 0, 1
    f = f_buf[0]
    copy_into(c_buf[0], c)
    count = _derivatives(x, f, c, fd_step, reach_column, required, lower, scale, inputs,
                         pinned, out, points, f_buf, c_buf, f_flip, c_flip, step, grad, jac)
    if count < 0:
        return SQP_ZERO_RELEASE_VELOCITY, 0, 9
    evaluations = 1 + count
    _set_identity(hessian)
    # The first model is the identity scaled so that its unconstrained step, -grad /
    # factor, is at most first_step in every component (inf: SLSQP's identity).
    largest = 0.0
    for j in range(n):
        largest = max(largest, abs(grad[j]))
    factor = max(1.0, largest / first_step)
    for j in range(n):
        hessian[j, j] = factor
    # QP data: n_g linearised constraints, then x + d >= 0 and x + d <= 1.
    m = n_g + 2 * n
    for i in range(m):
        for j in range(n):
            qp_c[i, j] = 0.0
    for j in range(n):
        qp_c[n_g + j, j] = 1.0
        qp_c[n_g + n + j, j] = -1.0
    # Elastic mode: variables (d, t), one more row for t >= 0.
    for i in range(m + 1):
        el_c[i, n] = 1.0 if i < n_g or i == m else 0.0
        for j in range(n):
            el_c[i, j] = qp_c[i, j] if i < m else 0.0
    for i in range(n + 1):
        for j in range(n + 1):
            el_g[i, j] = 0.0
    el_g[n, n] = 1.0
    el_b[m] = 0.0
    reset = False
    status = SQP_ITERATION_LIMIT
    iteration = 0
    marked = np.inf  # the summed violation at the last look (STALL_WINDOW)
    f_marked = np.inf  # the objective then
    flat = 0  # looks in a row on a plateau
    while iteration < max_iterations:
        iteration += 1
        for g in range(n_g):
            for j in range(n):
                qp_c[g, j] = jac[g, j]
            qp_b[g] = -c[g]
        for j in range(n):
            qp_b[n_g + j] = -x[j]
            qp_b[n_g + n + j] = x[j] - 1.0
        # A stall (no QP step, or no descent for the merit at an infeasible point) is
        # retried once from a fresh Hessian model before the run gives up.
        stall = -1
        if solve_qp_in(hessian, grad, qp_c, qp_b, d, lam, active, qp_scratch) != QP_OPTIMAL:
            largest = 0.0
            for j in range(n):
                largest = max(largest, abs(grad[j]))
            largest_mu = mu[0]
            for g in range(n_g):
                largest_mu = max(largest_mu, mu[g])
            rho = 1e3 * (1.0 + largest + largest_mu)
            for i in range(n):
                for j in range(n):
                    el_g[i, j] = hessian[i, j]
                el_a[i] = grad[i]
            el_a[n] = rho
            for g in range(n_g):
                for j in range(n):
                    el_c[g, j] = jac[g, j]
            for i in range(m):
                el_b[i] = qp_b[i]
            if solve_qp_in(el_g, el_a, el_c, el_b, el_x, el_lam, active,
                           qp_scratch) == QP_OPTIMAL:
                for j in range(n):
                    d[j] = el_x[j]
                for i in range(m):
                    lam[i] = el_lam[i]
            else:
                stall = SQP_QP_FAILED
        if stall < 0:
            # Powell's penalty update, as in SLSQP.
            for g in range(n_g):
                mu[g] = max(abs(lam[g]), 0.5 * (mu[g] + abs(lam[g])))
            violation = _violation(c, mu)
            merit = f + violation
            slope = _dot(grad, d) - violation
            if slope >= -1e-14 * (1.0 + abs(f)):
                if _violation(c, ones) < tol:
                    status = SQP_CONVERGED
                    break
                stall = SQP_NO_DESCENT
        if stall >= 0:
            if reset:
                status = stall
                break
            _set_identity(hessian)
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
                points[0, j] = x_trial[j]
            if _values(points[:1], lower, scale, required, inputs, pinned, out, f_buf, c_buf):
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
        copy_into(c_buf[0], c_trial)
        if abs(f_trial - f) < tol and _violation(c_trial, ones) < tol:
            copy_into(x_trial, x)
            status = SQP_CONVERGED
            break
        count = _derivatives(x_trial, f_trial, c_trial, fd_step, reach_column, required, lower,
                             scale, inputs, pinned, out, points, f_buf, c_buf, f_flip, c_flip,
                             step, grad_new, jac_new)
        if count < 0:
            return SQP_ZERO_RELEASE_VELOCITY, iteration, evaluations + 8
        evaluations += count
        # Damped BFGS on the Lagrangian L = J - lam^T c (Powell 1978).
        for j in range(n):
            s[j] = x_trial[j] - x[j]
            y[j] = grad_new[j] - grad[j]
        for g in range(n_g):
            for j in range(n):
                y[j] -= lam[g] * (jac_new[g, j] - jac[g, j])
        for i in range(n):
            hs[i] = _dot(hessian[i], s)
        shs = _dot(s, hs)
        sy = _dot(s, y)
        if shs > 1e-300:
            if sy < 0.2 * shs:
                theta = 0.8 * shs / (shs - sy)
                for j in range(n):
                    y[j] = theta * y[j] + (1.0 - theta) * hs[j]
                sy = _dot(s, y)
            if sy > 1e-300:
                for i in range(n):
                    for j in range(n):
                        hessian[i, j] += y[i] * y[j] / sy - hs[i] * hs[j] / shs
        # The QP needs a positive definite model; round-off in the updates can take that
        # away, and then the model starts afresh.
        if not cholesky(hessian, n, chol):
            _set_identity(hessian)
        copy_into(x_trial, x)
        f = f_trial
        copy_into(c_trial, c)
        copy_into(grad_new, grad)
        for g in range(n_g):
            copy_into(jac_new[g], jac[g])
        reset = False
        if iteration % STALL_WINDOW == 0:
            # Far from feasible and not getting nearer: a locally infeasible basin, which
            # the remaining iterations would only confirm.
            now = _violation(c, ones)
            if (iteration >= 2 * STALL_WINDOW and now > stall_violation
                    and now > (1.0 - STALL_PROGRESS) * marked):
                status = SQP_STALLED
                break
            # Infeasible and neither nearer feasible nor cheaper: an infeasible stationary
            # point, from which neither the remaining iterations nor SLSQP's rescue made
            # a throw above PLATEAU_VIOLATION (docs/benchmarks.md).
            if (now > plateau_violation and marked < np.inf
                    and abs(now - marked) <= PLATEAU_PROGRESS * marked
                    and abs(f - f_marked) <= PLATEAU_PROGRESS * max(abs(f_marked), 1.0)):
                flat += 1
                if flat >= PLATEAU_WINDOWS:
                    status = SQP_PLATEAU
                    break
            else:
                flat = 0
            marked = now
            f_marked = f
    copy_into(x, x_out)
    return status, iteration, evaluations


_BUFFERS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
"""The SQP's scratch per problem, thread and constraint count (see :func:`_buffers`)."""


def _buffers(problem, n_g: int) -> tuple[tuple, tuple]:
    """The evaluation buffers and workspace of the SQP runs on ``problem`` in this thread,
    as plain tuples, allocated on the first run and reused by the next (a plan makes
    several runs on one problem). Allocated by a compiled wrapper instead, they would
    make that wrapper link in, and generate machine code again for, the whole SQP and
    throw kernel: seconds of a first run, against microseconds here."""
    per_problem = _BUFFERS.setdefault(problem, {})
    key = (threading.get_ident(), n_g)
    if key not in per_problem:
        evaluation = (np.empty((8, 8)), plain_workspace(problem.kernel_workspace(8)),
                      tuple(problem.kernel_outputs(8)))
        per_problem[key] = (evaluation, tuple(_sqp_workspace(n_g)))
    return per_problem[key]


def solve_sqp(problem, x0: np.ndarray, required: np.ndarray, branch: int,
              finite_difference_step: float, max_iterations: int,
              tolerance: float, stall_violation: float = np.inf,
              plateau_violation: float = np.inf, first_step: float = np.inf) -> SqpResult:
    """Minimise J subject to U >= required on ``problem``'s box, from x0 on the unit box.

    Args:
        problem: A :class:`throwplan.throw.ThrowProblem`.
        x0: Start on the unit-scaled box, (8,).
        required: Margin each constraint of U must keep, (``problem.layout.width``,).
        branch: IK candidate slot every evaluation is pinned to.
        finite_difference_step: Forward-difference step on the unit box.
        max_iterations: Major iteration limit.
        tolerance: Convergence test on the objective change and the summed violation
            (SLSQP's ftol).
        stall_violation: Summed violation above which a run whose violation stops
            falling ends as :attr:`SqpStatus.STALLED` (inf, the default: never;
            :data:`STALL_VIOLATION` is the measured choice).
        plateau_violation: Summed violation above which a run on a plateau ends as
            :attr:`SqpStatus.PLATEAU` (inf, the default: never; the planner's default is
            :data:`PLATEAU_VIOLATION`).
        first_step: Bound on the first QP step where no constraint is active (max-norm
            on the unit box): the first Hessian model is max(1, |grad|_inf /
            first_step) I instead of I (inf, the default: I, as SLSQP). Later models are
            the BFGS updates of it; a reset starts from I.
    """
    if not first_step > 0.0:
        raise InputError(f"first_step = {first_step!r}; it must be > 0 (inf: unbounded)",
                         field="first_step", value=first_step, allowed="> 0")
    lower = problem.bounds.lower
    scale = problem.bounds.upper - lower
    x = np.empty(8)
    required = np.ascontiguousarray(required, dtype=float)
    evaluation, workspace = _buffers(problem, required.shape[0])
    status, iterations, evaluations = _sqp_run(
        np.ascontiguousarray(x0, dtype=float), lower, scale, required, problem.layout.reach,
        float(finite_difference_step), int(max_iterations), float(tolerance),
        float(stall_violation), float(plateau_violation), problem.kernel_inputs(), evaluation,
        x, workspace,
        np.full(8, int(branch), dtype=np.int64), float(first_step))
    return SqpResult(x=x, status=SqpStatus(status), iterations=int(iterations),
                     evaluations=int(evaluations))
