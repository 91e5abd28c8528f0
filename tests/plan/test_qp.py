"""The compiled dual active-set QP against Clarabel (through cvxpy) on random problems."""

import cvxpy as cp
import numpy as np
import pytest

from throwplan.plan.qp import (QP_INFEASIBLE, QP_OPTIMAL, QP_SINGULAR, qp_workspace, solve_qp,
                               solve_qp_in)


def _random_qp(rng, n, m):
    root = rng.normal(size=(n, n))
    g = root @ root.T + 0.1 * np.eye(n)
    a = rng.normal(size=n)
    c = rng.normal(size=(m, n))
    # Feasible by construction: b below C at a random point.
    point = rng.normal(size=n)
    b = c @ point - rng.exponential(size=m) * (rng.uniform(size=m) < 0.7)
    return g, a, c, b


def _solve(g, a, c, b):
    n, m = len(a), len(b)
    x, multipliers = np.empty(n), np.empty(m)
    status = solve_qp(g, a, c, b, x, multipliers, np.empty(m, dtype=np.int64))
    return status, x, multipliers


@pytest.mark.parametrize("seed", range(200))
def test_matches_clarabel_on_random_feasible_qps(seed):
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(2, 10)), int(rng.integers(1, 70))
    g, a, c, b = _random_qp(rng, n, m)
    status, x, multipliers = _solve(g, a, c, b)
    assert status == QP_OPTIMAL
    var = cp.Variable(n)
    problem = cp.Problem(cp.Minimize(0.5 * cp.quad_form(var, cp.psd_wrap(g)) + a @ var),
                         [c @ var >= b])
    problem.solve(solver=cp.CLARABEL)
    objective = 0.5 * x @ g @ x + a @ x
    assert objective == pytest.approx(problem.value, rel=1e-6, abs=1e-7)
    assert np.all(c @ x - b >= -1e-9 * (1 + np.abs(b)))
    # KKT: stationarity, dual feasibility, complementarity.
    assert np.allclose(g @ x + a, c.T @ multipliers, atol=1e-7 * (1 + np.abs(a).max()))
    assert np.all(multipliers >= 0)
    assert np.allclose(multipliers * (c @ x - b), 0.0, atol=1e-7)


def test_infeasible_qp_is_reported():
    g, a = np.eye(2), np.zeros(2)
    c = np.array([[1.0, 0.0], [-1.0, 0.0]])
    b = np.array([1.0, 0.0])  # x0 >= 1 and x0 <= 0
    status, _, _ = _solve(g, a, c, b)
    assert status == QP_INFEASIBLE


@pytest.mark.parametrize("seed", range(50))
def test_duplicated_and_dependent_constraints(seed):
    rng = np.random.default_rng(1000 + seed)
    n, m = 8, 30
    g, a, c, b = _random_qp(rng, n, m)
    # Each row twice, and sums of pairs: dependent active sets.
    pairs = c[:10] + c[10:20]
    c2 = np.vstack([c, c, pairs])
    b2 = np.concatenate([b, b, b[:10] + b[10:20] - 1.0])
    status, x, _ = _solve(g, a, c2, b2)
    assert status == QP_OPTIMAL
    _, x_ref, _ = _solve(g, a, c, b)
    assert np.allclose(x, x_ref, atol=1e-7)
    assert np.all(c2 @ x - b2 >= -1e-9 * (1 + np.abs(b2)))


def test_indefinite_or_nonfinite_hessian_is_reported():
    c, b = np.eye(2), np.zeros(2)
    for g in (np.diag([1.0, -1.0]), np.array([[1.0, np.nan], [np.nan, 1.0]])):
        status, _, _ = _solve(g, np.zeros(2), c, b)
        assert status == QP_SINGULAR


@pytest.mark.parametrize("seed", range(20))
def test_degenerate_vertex_more_active_than_variables(seed):
    # m > n constraints through one vertex, which the unconstrained minimum lies beyond.
    # The pure-Python body is run, so that an index beyond the scratch arrays would raise.
    rng = np.random.default_rng(2000 + seed)
    n, m = 3, 12
    vertex = rng.normal(size=n)
    c = rng.normal(size=(m, n))
    c[:, 0] = np.abs(c[:, 0]) + 0.5  # every normal leans the same way: the vertex is tight
    b = c @ vertex
    # The unconstrained minimum, vertex - 5 e_0, violates every constraint.
    g, a = np.eye(n), -(vertex - 5.0 * np.eye(n)[0])
    x, multipliers = np.empty(n), np.empty(m)
    status = solve_qp_in.py_func(g, a, c, b, x, multipliers, np.empty(m, dtype=np.int64),
                                 qp_workspace.py_func(n, m))
    assert status == QP_OPTIMAL
    assert np.all(c @ x - b >= -1e-9)
    assert np.allclose(g @ x + a, c.T @ multipliers, atol=1e-7)


def test_cholesky_inverse_against_numpy():
    from throwplan.plan.qp import _cholesky_inverse

    rng = np.random.default_rng(77)
    for trial in range(500):
        n = int(rng.integers(1, 10))
        root = rng.normal(size=(n, n))
        g = root @ root.T + 1e-3 * np.eye(n)
        out, chol = np.empty((9, 9)), np.empty((9, 9))
        assert _cholesky_inverse(g, n, chol, out)
        np.testing.assert_allclose(out[:n, :n], np.linalg.inv(g), rtol=1e-8,
                                   atol=1e-8 * np.abs(np.linalg.inv(g)).max())
        # An indefinite matrix (one negative eigenvalue) is refused.
        values, vectors = np.linalg.eigh(g)
        values[0] = -abs(values[0]) - 1e-6
        assert not _cholesky_inverse((vectors * values) @ vectors.T, n, chol, out)
        bad = g.copy()
        bad[n - 1, 0] = np.nan
        assert not _cholesky_inverse(bad, n, chol, out)
