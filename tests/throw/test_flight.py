"""The drag flight and its two-point problem, against SciPy's DOP853 and finite
differences, on seeded random flights of every built-in ball."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from throwplan.robot import load_robot
from throwplan.throw import BUILTIN_BALLS, Air, Ball, ThrowProblem, flight_states
from throwplan.throw.flight import (
    DRAG_FREE,
    FLIGHT_LANE_ROWS,
    _FLIGHT,
    _SP,
    _V0,
    LANES,
    _jacobian_block,
    closest_approach,
    flight_drag,
    has_drag,
    kernel_drag,
    named_drag,
    real_cubic_roots,
    release_velocities,
)
from throwplan.throw.layout import KernelStatus
from throwplan.throw.reach import ball_speed_bound_m_s

GRAVITY = np.array([0.0, 0.0, -9.81])
SPEED_BOUND = ball_speed_bound_m_s(load_robot("powercube6"))


def _random_flights(n, seed):
    rng = np.random.default_rng(seed)
    p0 = rng.uniform([-0.6, -0.6, 0.2], [0.6, 0.6, 1.2], (n, 3))
    target = np.array([1.2, 0.4, -0.5])
    flight = rng.uniform(0.3, 3.0, n)
    return p0, target, flight


def _scipy_state(p0, v0, t, ball, air=Air()):
    c_q, c_l = ball.quadratic_drag_per_m(air), ball.linear_drag_per_s(air)

    def slope(_, y):
        return np.concatenate((y[3:], GRAVITY - (c_q * np.linalg.norm(y[3:]) + c_l) * y[3:]))

    return solve_ivp(slope, (0.0, t), np.concatenate((p0, v0)), method="DOP853", rtol=1e-12,
                     atol=1e-13).y[:, -1]


@pytest.mark.parametrize("name", sorted(BUILTIN_BALLS))
def test_the_bvp_solution_lands_on_the_target_at_a_ten_times_finer_step_and_in_scipy(name):
    ball = BUILTIN_BALLS[name]
    p0, target, flight = _random_flights(400, 1)
    drag = flight_drag(ball, 3.0, SPEED_BOUND)
    solution = release_velocities(p0, target, flight, ball, GRAVITY, drag=drag)
    speed = np.linalg.norm(solution.velocity_m_s, axis=1)
    # Flights the arm can throw (within its ball speed bound) are all solved.
    reachable = speed <= SPEED_BOUND
    assert reachable.sum() > 100
    assert np.all(solution.solved[reachable])
    # Ten times finer steps than the planner's:
    steps = flight[reachable] / (10 * drag.steps)
    finer = np.array([flight_states(p, v, f, ball, GRAVITY, max_step_s=s)[0]
                      for p, v, f, s in zip(p0[reachable], solution.velocity_m_s[reachable],
                                            flight[reachable], steps)])
    miss = np.linalg.norm(finer[:, :3] - target, axis=1)
    assert miss.max() < 0.05e-3  # the issue asks 0.5 mm
    for k in np.flatnonzero(reachable)[::10]:
        state = _scipy_state(p0[k], solution.velocity_m_s[k], flight[k], ball)
        assert np.linalg.norm(state[:3] - target) < 0.05e-3


def test_without_drag_the_closed_form_is_returned_exactly():
    p0, target, flight = _random_flights(50, 2)
    for ball in (None, Ball(0.1, 0.03)):
        solution = release_velocities(p0, target, flight, ball, GRAVITY)
        closed = (target - p0) / flight[:, None] - GRAVITY * flight[:, None] / 2.0
        assert np.array_equal(solution.velocity_m_s, closed) and solution.solved.all()


def test_a_candidates_v0_does_not_depend_on_its_batch():
    ball = BUILTIN_BALLS["pingpong"]
    p0, target, flight = _random_flights(37, 3)
    drag = flight_drag(ball, 3.0, SPEED_BOUND)
    batch = release_velocities(p0, target, flight, ball, GRAVITY, drag=drag)
    for k in (0, 5, 16, 36):
        alone = release_velocities(p0[k], target, flight[k:k + 1], ball, GRAVITY, drag=drag)
        assert np.array_equal(alone.velocity_m_s[0], batch.velocity_m_s[k])


def test_v0_is_smooth_in_the_flight_time_for_the_planners_finite_differences():
    ball = BUILTIN_BALLS["tennis"]
    p0, target, flight = _random_flights(20, 4)
    drag = flight_drag(ball, 3.0, SPEED_BOUND)

    def v0(f):
        return release_velocities(p0, target, f, ball, GRAVITY, drag=drag).velocity_m_s

    coarse = (v0(flight + 1e-5) - v0(flight - 1e-5)) / 2e-5
    fine = (v0(flight + 1e-6) - v0(flight - 1e-6)) / 2e-6
    assert np.abs(coarse - fine).max() < 1e-4 * np.abs(coarse).max()


def test_the_newton_jacobian_equals_finite_differences_of_the_flight():
    ball = BUILTIN_BALLS["pingpong"]
    rng = np.random.default_rng(5)
    c_q, c_l = ball.quadratic_drag_per_m(), ball.linear_drag_per_s()
    for _ in range(20):
        p0, v0, t = rng.uniform(-1, 1, 3), rng.uniform(-6, 6, 3), rng.uniform(0.3, 2.0)
        block = np.zeros(FLIGHT_LANE_ROWS * LANES)
        block[_FLIGHT * LANES] = t
        for i in range(3):
            block[(_V0 + i) * LANES] = v0[i]
        _jacobian_block(block, 400, GRAVITY, c_q, c_l)
        jacobian = block[_SP * LANES:(_SP + 9) * LANES:LANES].reshape(3, 3)
        fd = np.empty((3, 3))
        for j in range(3):
            step = np.zeros(3)
            step[j] = 1e-6
            fd[:, j] = (_scipy_state(p0, v0 + step, t, ball)[:3]
                        - _scipy_state(p0, v0 - step, t, ball)[:3]) / 2e-6
        assert np.abs(jacobian - fd).max() < 1e-6


def test_flight_states_and_closest_approach_agree_with_scipy():
    rng = np.random.default_rng(6)
    for name, ball in BUILTIN_BALLS.items():
        p0, v0, t = rng.uniform(-1, 1, 3), rng.uniform(-6, 6, 3), rng.uniform(0.2, 1.5)
        ours = flight_states(p0, v0, t, ball, GRAVITY)[0]
        assert np.abs(ours - _scipy_state(p0, v0, t, ball)).max() < 1e-6, name
        target = _scipy_state(p0, v0, t, ball)[:3] + np.array([0.0, 0.0, 0.01])
        miss = closest_approach(p0, v0, target, ball, GRAVITY, flight_time_s=t)
        assert 0.0 < miss <= 0.01 + 1e-9


def test_a_flight_that_needs_too_fast_a_ball_is_no_flight_in_the_model():
    robot = load_robot("powercube6")
    problem = ThrowProblem(robot, [6.0, 0.0, 2.0], ball="pingpong")
    h = np.array([0.0, 0.5, 0.8, 0.0, 0.0, 3.0, 1.0, 0.3])
    evaluation = problem.evaluate(h)
    assert evaluation.status[0] == KernelStatus.NO_FLIGHT
    assert np.all(evaluation.constraint_matrix[0] == -1.0)
    assert math.isfinite(evaluation.objective[0])
    # The same h without drag is evaluated.
    assert ThrowProblem(robot, [6.0, 0.0, 2.0]).evaluate(h).status[0] != KernelStatus.NO_FLIGHT


def test_kernel_drag_is_empty_for_a_drag_free_flight_only():
    assert kernel_drag(DRAG_FREE) == () and not has_drag(named_drag(kernel_drag(DRAG_FREE)))
    drag = flight_drag(BUILTIN_BALLS["tennis"], 2.0, 10.0)
    assert named_drag(kernel_drag(drag)) == drag and has_drag(drag)


def test_real_cubic_roots_find_every_real_root_numpy_finds():
    # np.roots (the companion matrix's eigenvalues) is the oracle: every real root it finds
    # is among ours, and each of ours is a root (residual at rounding level), on 20 000
    # seeded cubics with coefficients over six decades, quadratics (a = 0) and double roots.
    rng = np.random.default_rng(17)
    for k in range(20_000):
        a, b, c, d = rng.normal(size=4) * 10.0 ** rng.uniform(-3, 3, 4)
        if k % 10 == 0:
            a = 0.0
        elif k % 10 == 1:  # (t - r)^2 (t - s)
            r, s_ = rng.normal(size=2) * 10.0
            a, b, c, d = 1.0, -(2 * r + s_), r * r + 2 * r * s_, -r * r * s_
        ours = real_cubic_roots(a, b, c, d)
        reference = np.roots([a, b, c, d] if a != 0.0 else [b, c, d])
        for root in reference[np.abs(reference.imag) <= 1e-7 * np.maximum(1, abs(reference))]:
            gap = min(abs(t - root.real) for t in ours)
            assert gap <= 1e-6 * max(1.0, abs(root.real)), (a, b, c, d, ours, reference)
        for t in ours:
            scale = abs(a * t ** 3) + abs(b * t * t) + abs(c * t) + abs(d)
            assert abs(((a * t + b) * t + c) * t + d) <= 1e-14 * scale, (a, b, c, d, t)


def test_drag_free_closest_approach_is_the_least_distance_of_the_flight():
    # Oracle: the distance on a dense grid of the flight's first 4 s (and t = 0), refined by
    # bounded scalar minimisation around the grid's least points; 2000 seeded flights.
    from scipy.optimize import minimize_scalar

    rng = np.random.default_rng(18)
    grid = np.linspace(0.0, 4.0, 4001)
    for _ in range(2000):
        p0, v0 = rng.uniform(-1, 1, 3), rng.uniform(-8, 8, 3)
        target = rng.uniform([-2, -2, -3], [2, 2, 1])

        def distance(t):
            return np.linalg.norm(p0 + v0 * t + 0.5 * GRAVITY * t * t - target)

        dense = np.linalg.norm(p0 + v0 * grid[:, None] + 0.5 * GRAVITY * grid[:, None] ** 2
                               - target, axis=1)
        best = dense.min()
        for k in np.argsort(dense)[:3]:
            low, high = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
            best = min(best, minimize_scalar(distance, bounds=(low, high), method="bounded",
                                             options={"xatol": 1e-12}).fun)
        miss = closest_approach(p0, v0, target, None, GRAVITY)
        assert abs(miss - best) <= 1e-9, (p0, v0, target, miss, best)
