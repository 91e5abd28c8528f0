"""The throw kernel's lane functions against independent references: the block solve
against numpy's LU, the lane violation sum against the scalar margins, the spline lanes
against the paper's polynomials (through TwoSegmentSpline)."""

import numba as nb
import numpy as np

from tests.helpers import random_configurations
from throwplan._lanes import LANES
from throwplan.kinematics import ball_jacobian
from throwplan.throw import TwoSegmentSpline
from throwplan.throw import _kernel
from throwplan.throw.spline import spline_lanes

# Row layout of the test blocks.
_JAC, _RHS, _X, _KAPPA, _LU = 0, 36, 42, 48, 49


@nb.njit(error_model="numpy")
def _solve_blocks(jac, rhs, x, kappa, lu_flag):
    block = np.zeros(50 * LANES)
    for first in range(0, jac.shape[0], LANES):
        used = min(LANES, jac.shape[0] - first)
        for lane in range(used):
            for r in range(6):
                block[(_RHS + r) * LANES + lane] = rhs[first + lane, r]
                for c in range(6):
                    block[(_JAC + 6 * r + c) * LANES + lane] = jac[first + lane, r, c]
        _kernel._solve_lanes(block, _JAC, _RHS, _X, _KAPPA, _LU)
        for lane in range(used):
            for r in range(6):
                x[first + lane, r] = block[(_X + r) * LANES + lane]
            kappa[first + lane] = block[_KAPPA * LANES + lane]
            lu_flag[first + lane] = block[_LU * LANES + lane] != 0.0


def _solve(jac, rhs):
    n = len(jac)
    x, kappa, flag = np.empty((n, 6)), np.empty(n), np.empty(n, dtype=bool)
    _solve_blocks(np.ascontiguousarray(jac), np.ascontiguousarray(rhs), x, kappa, flag)
    return x, kappa, flag


def test_block_solve_matches_lu_on_the_arm_s_jacobians(robot):
    q = random_configurations(robot, 5000, seed=60)
    jac = ball_jacobian(robot, q)
    rhs = np.random.default_rng(61).normal(size=(5000, 6))
    x, kappa, flag = _solve(jac, rhs)
    expected = np.linalg.solve(jac, rhs[:, :, None])[..., 0]
    expected_kappa = np.linalg.cond(jac, "fro")
    trusted = ~flag
    # The block solve is trusted on nearly all configurations, and where it is trusted it
    # agrees with LU to the rounding of a condition number below 1e4.
    assert trusted.mean() > 0.9
    well = trusted & (expected_kappa < 1e4)
    scale = np.abs(expected).max(axis=1, keepdims=True)
    assert np.abs(x - expected)[well].max() <= 1e-10 * scale[well].max()
    np.testing.assert_allclose(kappa[well], expected_kappa[well], rtol=1e-10)


def test_block_solve_flags_a_wrist_singular_block_for_lu():
    rng = np.random.default_rng(62)
    jac = rng.normal(size=(200, 6, 6))
    # Rows 3-5, columns 3-5 (the wrist block A) of rank 2 while J stays regular.
    jac[:, 3:, 5] = jac[:, 3:, 3] + 1e-9 * rng.normal(size=(200, 3))
    rhs = rng.normal(size=(200, 6))
    assert np.all(np.linalg.cond(jac) < 1e8)
    _, _, flag = _solve(jac, rhs)
    assert flag.all()


def test_block_solve_trusted_lanes_are_exact_on_random_matrices():
    rng = np.random.default_rng(63)
    jac = rng.normal(size=(3000, 6, 6))
    rhs = rng.normal(size=(3000, 6))
    x, kappa, flag = _solve(jac, rhs)
    expected = np.linalg.solve(jac, rhs[:, :, None])[..., 0]
    cond = np.linalg.cond(jac, "fro")
    ok = ~flag & (cond < 1e3)
    assert ok.sum() > 1000
    np.testing.assert_allclose(x[ok], expected[ok], rtol=1e-9, atol=1e-11)
    np.testing.assert_allclose(kappa[ok], cond[ok], rtol=1e-10)
    # A flagged lane is never silently wrong: its result is left to the LU.
    assert flag.any()


@nb.njit(error_model="numpy")
def _violations(q, qd, h_a, h_b, lower, upper, vel, acc, jerk, out):
    block = np.zeros(_kernel._B_ROWS * LANES)
    for first in range(0, q.shape[0], LANES):
        used = min(LANES, q.shape[0] - first)
        for lane in range(LANES):
            k = first + min(lane, used - 1)
            block[_kernel._B_HA * LANES + lane] = h_a[k]
            block[_kernel._B_HB * LANES + lane] = h_b[k]
            for j in range(6):
                block[(_kernel._B_Q + j) * LANES + lane] = q[k, j]
                block[(_kernel._B_QD + j) * LANES + lane] = qd[k, j]
        _kernel._violation_lanes(block, lower, upper, vel, acc, jerk)
        for lane in range(used):
            out[first + lane] = block[_kernel._B_VIOLATION * LANES + lane]


def test_lane_violation_is_the_sum_of_the_negative_scalar_margins(robot):
    rng = np.random.default_rng(64)
    n = 2000
    q = random_configurations(robot, n, seed=65)
    qd = rng.normal(0.0, 1.5, size=(n, 6))
    h_s = rng.uniform(0.2, 2.0, n)
    d_r = rng.uniform(0.04, 0.4, n)
    h_a, h_b = h_s * (1 - d_r), h_s * d_r
    limits = (robot.position_lower_rad, robot.position_upper_rad, robot.velocity_limit_rad_s,
              robot.acceleration_limit_rad_s2, robot.jerk_limit_rad_s3)
    got = np.empty(n)
    _violations(q, qd, h_a, h_b, *limits, got)
    kin = np.empty(30)
    expected = np.array([_kernel._kinematic_margins(q[k], qd[k], h_a[k], h_b[k], *limits, kin)
                         for k in range(n)])
    assert (expected > 0).mean() > 0.5 and (expected == 0).any()
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15)


@nb.njit(error_model="numpy")
def _spline_blocks(t, q_r, qd_r, h_a, h_b, q, qd, qdd):
    block = np.zeros(33 * LANES)
    for first in range(0, t.shape[0], LANES):
        used = min(LANES, t.shape[0] - first)
        for lane in range(LANES):
            k = first + min(lane, used - 1)
            block[lane] = t[k]
            block[LANES + lane] = h_a[k]
            block[2 * LANES + lane] = h_b[k]
            for j in range(6):
                block[(3 + j) * LANES + lane] = q_r[k, j]
                block[(9 + j) * LANES + lane] = qd_r[k, j]
        spline_lanes(block, 0, 1, 2, 3, 9, 15, 21, 27)
        for lane in range(used):
            for j in range(6):
                q[first + lane, j] = block[(15 + j) * LANES + lane]
                qd[first + lane, j] = block[(21 + j) * LANES + lane]
                qdd[first + lane, j] = block[(27 + j) * LANES + lane]


def test_spline_lanes_match_the_spline_on_both_segments():
    rng = np.random.default_rng(66)
    n = 3000
    h_s = rng.uniform(0.2, 2.0, n)
    d_r = rng.uniform(0.04, 0.4, n)
    spline = TwoSegmentSpline(rng.uniform(-2, 2, (n, 6)), rng.uniform(-4, 4, (n, 6)),
                              h_s * (1 - d_r), h_s * d_r)
    t = rng.uniform(0.0, 1.0, n) * h_s
    t[:10] = spline.accel_duration_s[:10]  # the knot
    q, qd, qdd = np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6))
    _spline_blocks(t, spline.q_release_rad, spline.qd_release_rad_s, spline.accel_duration_s,
                   spline.decel_duration_s, q, qd, qdd)
    # The paper's coefficients, in absolute time, evaluated by numpy.
    coefficients = spline.coefficients()
    on_a = (t <= spline.accel_duration_s)[:, None]
    a, b, c, d = (np.where(on_a, coefficients[f"{k}_a"], coefficients[f"{k}_b"]) for k in "abcd")
    tt = t[:, None]
    np.testing.assert_allclose(q, a * tt**3 + b * tt**2 + c * tt + d, atol=1e-11)
    np.testing.assert_allclose(qd, 3 * a * tt**2 + 2 * b * tt + c, atol=1e-10)
    np.testing.assert_allclose(qdd, 6 * a * tt + 2 * b, atol=1e-9)


def _types(dispatcher, values) -> tuple:
    return tuple(dispatcher.typeof_pyval(value) for value in values)


def test_kernel_argument_types_do_not_depend_on_where_the_arrays_came_from(robot):
    # Numba compiles once per argument types, writability included: a read-only target
    # (a robot's frozen array, a broadcast) must not compile the throw kernels again.
    from throwplan.throw import ThrowProblem

    writable = np.array([2.0, 0.3, 0.1])
    frozen = writable.copy()
    frozen.flags.writeable = False
    problems = [ThrowProblem(robot, writable), ThrowProblem(robot, frozen),
                ThrowProblem(robot, [1.0, 1.0, 1.0]).with_target(frozen)]
    inputs = [_types(_kernel.run_kernel, [p.kernel_inputs()]) for p in problems]
    assert inputs[0] == inputs[1] == inputs[2]

    def arrays(tree):
        if isinstance(tree, np.ndarray):
            yield tree
        elif isinstance(tree, tuple):
            for item in tree:
                yield from arrays(item)

    assert all(not a.flags.writeable for a in arrays(problems[0].kernel_inputs()))
    assert all(not a.flags.writeable for a in arrays(problems[0].ik.kernel_arguments()))
    problem = problems[0]
    pinned = [problem._pinned(None, 3), problem._pinned(2, 3),
              problem._pinned(np.int64(2), 3), problem._pinned(np.array(2), 3),
              problem._pinned(np.array([0, 1, 2]), 3),
              problem._pinned(np.broadcast_to(np.array([1]), (3,)), 3)]
    assert len({_types(_kernel.run_kernel, [p]) for p in pinned}) == 1
