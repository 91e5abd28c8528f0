"""The ball's flight with air drag, and the release velocity that lands it on the target.

The flight obeys dp/dt = v, dv/dt = g - (c_q |v| + c_l) v (:mod:`throwplan.throw.ball`).
Without drag the release velocity of a flight time F_l is the paper's closed form
v0 = (p_tr - p0) / F_l - g F_l / 2. With drag it solves the two-point problem
x(F_l; p0, v0) = p_tr by Newton's method on the shooting function, started from the
drag-free v0:

* x(F_l) from classical RK4 with ``steps`` equal steps of F_l / steps. A fixed count per
  problem (:func:`flight_drag`) keeps x a smooth function of h, so that the planner's
  finite-difference gradients see no jumps;
* the Jacobian dx(F_l)/dv0 from the variational equations integrated alongside the
  velocity on a quarter of the steps (its error only slows Newton, never moves the
  solution: the residual is the full integration's), for all lanes of a block at once;
* iterations until |x(F_l) - p_tr| <= ``RESIDUAL_TOL_M``. A candidate fails (the throw
  model's ``no_flight`` status) when Newton has not converged in ``MAX_ITERATIONS`` or
  an iterate leaves the speeds where the step is accurate (c_q |v0| F_l / steps <= 1/2)
  or that the arm could approach (``SPEED_CAP_FACTOR`` times its ball speed bound).

The solve runs on lane blocks (:mod:`throwplan._lanes`): one RK4 step of 16 candidates is
one straight-line loop the compiler vectorises, which hides the square root's latency
that a one-candidate loop waits on. Each lane iterates on its own residual only, so a
candidate's v0 does not depend on the batch it came in.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np
from numba.extending import overload

from throwplan._arrays import as_batch, as_point, read_only
from throwplan._jit import NO_RUNTIME
from throwplan._lanes import LANES
from throwplan.dynamics.rnea import GRAVITY_M_S2
from throwplan.errors import InputError
from throwplan.throw.ball import Air, Ball

RESIDUAL_TOL_M = 1e-11
"""Landing residual at which Newton stops: far below any accuracy that matters, and far
above the round-off of the integration (~1e-14 m), so that the finite differences of a
planner step (v0 changes of ~1e-6 m/s) see noise of a few parts per million at most."""
MAX_ITERATIONS = 30
"""Newton iterations before a candidate counts as failed."""
STEP_ACCURACY = 0.1
"""c_q V F_max / steps: the drag's relative change of the velocity over one step at the
robot's ball speed bound V and the longest flight. 0.1 lands within 0.01 mm of a
10x finer integration (tests/throw/test_flight.py)."""
MIN_STEPS, MAX_STEPS = 16, 64
"""Bounds on the step count of one flight."""
SPEED_STEP_LIMIT = 0.5
"""Largest c_q |v0| h of a solved flight: beyond, RK4's step is too coarse to trust."""
SPEED_CAP_FACTOR = 2.0
"""Newton gives up on a candidate whose iterate needs more than this many times the
robot's ball speed bound: such a throw is far beyond the arm's joint velocities, and
pursuing it would cost a lane block the most iterations."""


class FlightDrag(NamedTuple):
    """The drag of one problem's flights, as the kernels read it.

    Attributes:
        quadratic_per_m: c_q, 1/m (0: drag-free, the closed form).
        linear_per_s: c_l, 1/s.
        steps: RK4 steps of a whole flight (0 when drag-free).
        max_speed_m_s: Release speed beyond which Newton gives up on a candidate.
    """

    quadratic_per_m: float
    linear_per_s: float
    steps: int
    max_speed_m_s: float


DRAG_FREE = FlightDrag(0.0, 0.0, 0, math.inf)
"""The paper's ballistic flight."""


def flight_drag(ball: Ball | None, max_flight_time_s: float, max_speed_m_s: float,
                air: Air = Air()) -> FlightDrag:
    """The kernels' drag of ``ball`` (None or a drag-free ball: :data:`DRAG_FREE`), with
    steps for flights up to ``max_flight_time_s`` at speeds up to ``max_speed_m_s`` (the
    robot's ball speed bound), and Newton's speed cap ``SPEED_CAP_FACTOR`` times it."""
    if ball is None or not ball.has_drag:
        return DRAG_FREE
    c_q = ball.quadratic_drag_per_m(air)
    if c_q <= 0.0:
        return DRAG_FREE
    steps = math.ceil(c_q * max_speed_m_s * max_flight_time_s / STEP_ACCURACY)
    return FlightDrag(c_q, ball.linear_drag_per_s(air),
                      int(min(MAX_STEPS, max(MIN_STEPS, steps))),
                      SPEED_CAP_FACTOR * max_speed_m_s)


def kernel_drag(drag: FlightDrag) -> tuple:
    """``drag`` as the throw kernel takes it: its fields, or ``()`` for a drag-free flight.

    The kernels specialise on the tuple's type, so a drag-free problem's compiled code has
    no drag flight in it (:func:`drag_release_velocities`): a process that throws only
    drag-free balls never compiles the Newton solve.
    """
    return tuple(drag) if drag.steps > 0 else ()


def named_drag(plain: tuple):
    """The :class:`FlightDrag` of a :func:`kernel_drag` tuple (``()`` stays ``()``)."""
    return FlightDrag(*plain) if len(plain) > 0 else plain


@overload(named_drag, inline="always")
def _named_drag_typed(plain):
    if len(plain) == 0:
        return lambda plain: plain
    return lambda plain: FlightDrag(plain[0], plain[1], plain[2], plain[3])


def has_drag(drag) -> bool:
    """Whether a kernel's drag (:func:`named_drag`) has any: a constant to compiled code."""
    return len(drag) > 0


@overload(has_drag, inline="always")
def _has_drag_typed(drag):
    value = len(drag) > 0
    return lambda drag: value


def drag_release_velocities(p0, target, flight_time, gravity, drag, v0, solved, block):
    """:func:`solve_release_velocities` for a kernel's drag; nothing for ``()``, whose
    callers use the drag-free closed form."""
    if has_drag(drag):
        solve_release_velocities(p0, target, flight_time, gravity, drag, v0, solved, block)


@overload(drag_release_velocities, inline="always")
def _drag_release_velocities_typed(p0, target, flight_time, gravity, drag, v0, solved, block):
    if len(drag) == 0:
        def drag_free(p0, target, flight_time, gravity, drag, v0, solved, block):
            pass
        return drag_free

    def with_drag(p0, target, flight_time, gravity, drag, v0, solved, block):
        solve_release_velocities(p0, target, flight_time, gravity, drag, v0, solved, block)
    return with_drag


# Rows of a flight lane block (quantity r of lane l at [r * LANES + l]): the candidates,
# the integration, and the Jacobian's RK4 (its velocity, S_p, S_v, a stage's velocity
# and S_v, their slopes and the slopes' weighted sums).
_P0, _FLIGHT, _STEP, _V0, _P, _V, _ACTIVE, _JH = 0, 3, 4, 5, 8, 11, 14, 15
_JV, _SP, _SV, _U, _ST, _ACC, _SLOPE, _SUMV, _SUMP, _SUMS = (
    16, 19, 28, 37, 40, 49, 52, 61, 64, 73)
FLIGHT_LANE_ROWS = 82
"""Rows of the lane block :func:`solve_release_velocities` works in."""


@nb.njit(cache=True, inline="always", **NO_RUNTIME)
def _acceleration(vx, vy, vz, g0, g1, g2, c_q, c_l):
    k = c_q * math.sqrt(vx * vx + vy * vy + vz * vz) + c_l
    return g0 - k * vx, g1 - k * vy, g2 - k * vz


@nb.njit(cache=True, inline="always", **NO_RUNTIME)
def _rk4_step(px, py, pz, vx, vy, vz, h, g0, g1, g2, c_q, c_l):
    """One classical RK4 step of the flight, (p, v) -> (p, v) after h."""
    a1x, a1y, a1z = _acceleration(vx, vy, vz, g0, g1, g2, c_q, c_l)
    b2x, b2y, b2z = vx + 0.5 * h * a1x, vy + 0.5 * h * a1y, vz + 0.5 * h * a1z
    a2x, a2y, a2z = _acceleration(b2x, b2y, b2z, g0, g1, g2, c_q, c_l)
    b3x, b3y, b3z = vx + 0.5 * h * a2x, vy + 0.5 * h * a2y, vz + 0.5 * h * a2z
    a3x, a3y, a3z = _acceleration(b3x, b3y, b3z, g0, g1, g2, c_q, c_l)
    b4x, b4y, b4z = vx + h * a3x, vy + h * a3y, vz + h * a3z
    a4x, a4y, a4z = _acceleration(b4x, b4y, b4z, g0, g1, g2, c_q, c_l)
    sixth = h / 6.0
    return (px + sixth * (vx + 2.0 * b2x + 2.0 * b3x + b4x),
            py + sixth * (vy + 2.0 * b2y + 2.0 * b3y + b4y),
            pz + sixth * (vz + 2.0 * b2z + 2.0 * b3z + b4z),
            vx + sixth * (a1x + 2.0 * a2x + 2.0 * a3x + a4x),
            vy + sixth * (a1y + 2.0 * a2y + 2.0 * a3y + a4y),
            vz + sixth * (a1z + 2.0 * a2z + 2.0 * a3z + a4z))


@nb.njit(cache=True, **NO_RUNTIME)
def _integrate_block(block, steps, gravity, c_q, c_l):
    """(p, v) of every lane from (p0, v0) over its flight, in ``steps`` RK4 steps."""
    g0, g1, g2 = gravity[0], gravity[1], gravity[2]
    for lane in range(LANES):
        for i in range(3):
            block[(_P + i) * LANES + lane] = block[(_P0 + i) * LANES + lane]
            block[(_V + i) * LANES + lane] = block[(_V0 + i) * LANES + lane]
    for _ in range(steps):
        for lane in range(LANES):
            px, py, pz, vx, vy, vz = _rk4_step(
                block[_P * LANES + lane], block[(_P + 1) * LANES + lane],
                block[(_P + 2) * LANES + lane], block[_V * LANES + lane],
                block[(_V + 1) * LANES + lane], block[(_V + 2) * LANES + lane],
                block[_STEP * LANES + lane], g0, g1, g2, c_q, c_l)
            block[_P * LANES + lane] = px
            block[(_P + 1) * LANES + lane] = py
            block[(_P + 2) * LANES + lane] = pz
            block[_V * LANES + lane] = vx
            block[(_V + 1) * LANES + lane] = vy
            block[(_V + 2) * LANES + lane] = vz


@nb.njit(cache=True, **NO_RUNTIME)
def _jacobian_block(block, steps, gravity, c_q, c_l):
    """dx(F_l)/dv0 of every lane into rows _SP (row-major 3x3): RK4 of (v, S_p, S_v) in
    ``steps`` steps, S_p = dp/dv0, S_v = dv/dv0, S_p' = S_v, S_v' = A(v) S_v with
    A(v) = -(c_q |v| + c_l) I - c_q v v^T / |v|. Every quantity is a row of lanes, so
    each line below is a loop the compiler vectorises."""
    for lane in range(LANES):
        block[_JH * LANES + lane] = block[_FLIGHT * LANES + lane] / steps
        for i in range(3):
            block[(_JV + i) * LANES + lane] = block[(_V0 + i) * LANES + lane]
        for i in range(9):
            block[(_SP + i) * LANES + lane] = 0.0
            block[(_SV + i) * LANES + lane] = 1.0 if i % 4 == 0 else 0.0
    for _ in range(steps):
        for stage in range(4):
            shift = 0.0 if stage == 0 else (1.0 if stage == 3 else 0.5)
            weight = 1.0 if stage == 0 or stage == 3 else 2.0
            for lane in range(LANES):
                dt = shift * block[_JH * LANES + lane]
                for i in range(3):
                    block[(_U + i) * LANES + lane] = (block[(_JV + i) * LANES + lane]
                                                      + dt * block[(_ACC + i) * LANES + lane])
                for i in range(9):
                    block[(_ST + i) * LANES + lane] = (block[(_SV + i) * LANES + lane]
                                                       + dt * block[(_SLOPE + i) * LANES + lane])
            for lane in range(LANES):
                ux = block[_U * LANES + lane]
                uy = block[(_U + 1) * LANES + lane]
                uz = block[(_U + 2) * LANES + lane]
                speed = math.sqrt(ux * ux + uy * uy + uz * uz)
                k = c_q * speed + c_l
                w = c_q / max(speed, 1e-300)
                block[(_ACC) * LANES + lane] = gravity[0] - k * ux
                block[(_ACC + 1) * LANES + lane] = gravity[1] - k * uy
                block[(_ACC + 2) * LANES + lane] = gravity[2] - k * uz
                for j in range(3):
                    dot = w * (ux * block[(_ST + j) * LANES + lane]
                               + uy * block[(_ST + 3 + j) * LANES + lane]
                               + uz * block[(_ST + 6 + j) * LANES + lane])
                    block[(_SLOPE + j) * LANES + lane] = (
                        -k * block[(_ST + j) * LANES + lane] - ux * dot)
                    block[(_SLOPE + 3 + j) * LANES + lane] = (
                        -k * block[(_ST + 3 + j) * LANES + lane] - uy * dot)
                    block[(_SLOPE + 6 + j) * LANES + lane] = (
                        -k * block[(_ST + 6 + j) * LANES + lane] - uz * dot)
            for lane in range(LANES):
                first = stage == 0
                for i in range(3):
                    value = weight * block[(_ACC + i) * LANES + lane]
                    block[(_SUMV + i) * LANES + lane] = value if first else (
                        block[(_SUMV + i) * LANES + lane] + value)
                for i in range(9):
                    value_p = weight * block[(_ST + i) * LANES + lane]
                    value_s = weight * block[(_SLOPE + i) * LANES + lane]
                    block[(_SUMP + i) * LANES + lane] = value_p if first else (
                        block[(_SUMP + i) * LANES + lane] + value_p)
                    block[(_SUMS + i) * LANES + lane] = value_s if first else (
                        block[(_SUMS + i) * LANES + lane] + value_s)
        for lane in range(LANES):
            sixth = block[_JH * LANES + lane] / 6.0
            for i in range(3):
                block[(_JV + i) * LANES + lane] += sixth * block[(_SUMV + i) * LANES + lane]
            for i in range(9):
                block[(_SP + i) * LANES + lane] += sixth * block[(_SUMP + i) * LANES + lane]
                block[(_SV + i) * LANES + lane] += sixth * block[(_SUMS + i) * LANES + lane]


@nb.njit(cache=True, inline="always", **NO_RUNTIME)
def _solve3(block, lane, r0, r1, r2):
    """x with S_p x = r for the lane's S_p (rows _SP), by Cramer's rule; (0, 0, 0) when
    S_p is singular."""
    a, b, c = (block[_SP * LANES + lane], block[(_SP + 1) * LANES + lane],
               block[(_SP + 2) * LANES + lane])
    d, e, f = (block[(_SP + 3) * LANES + lane], block[(_SP + 4) * LANES + lane],
               block[(_SP + 5) * LANES + lane])
    g, h, i = (block[(_SP + 6) * LANES + lane], block[(_SP + 7) * LANES + lane],
               block[(_SP + 8) * LANES + lane])
    co0, co1, co2 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * co0 + b * co1 + c * co2
    if det == 0.0 or not math.isfinite(det):
        return 0.0, 0.0, 0.0
    x0 = (co0 * r0 + (c * h - b * i) * r1 + (b * f - c * e) * r2) / det
    x1 = (co1 * r0 + (a * i - c * g) * r1 + (c * d - a * f) * r2) / det
    x2 = (co2 * r0 + (b * g - a * h) * r1 + (a * e - b * d) * r2) / det
    return x0, x1, x2


@nb.njit(cache=True, **NO_RUNTIME)
def solve_release_velocities(p0, target, flight_time, gravity, drag, v0, solved, block):
    """The release velocities that land the ball on ``target`` after its flight time.

    Args:
        p0: Release points, (N, 3).
        target: The point each candidate lands on, (N, 3).
        flight_time: F_l of each candidate, (N,).
        gravity: (3,).
        drag: :class:`FlightDrag` with steps > 0.
        v0: (N, 3), written: the solution (the drag-free v0 where unsolved).
        solved: (N,) int8, written: 1 where Newton converged, else 0.
        block: Lane block of ``FLIGHT_LANE_ROWS * LANES`` floats.

    Returns:
        The number of unsolved candidates.
    """
    c_q, c_l, steps = drag.quadratic_per_m, drag.linear_per_s, drag.steps
    max_speed2 = drag.max_speed_m_s * drag.max_speed_m_s
    coarse = max(4, steps // 4)
    n = p0.shape[0]
    unsolved = 0
    for first in range(0, n, LANES):
        used = min(LANES, n - first)
        for lane in range(LANES):
            k = first + (lane if lane < used else 0)  # idle lanes repeat the first one
            fl = flight_time[k]
            block[_FLIGHT * LANES + lane] = fl
            block[_STEP * LANES + lane] = fl / steps
            for i in range(3):
                block[(_P0 + i) * LANES + lane] = p0[k, i]
                block[(_V0 + i) * LANES + lane] = ((target[k, i] - p0[k, i]) / fl
                                                   - gravity[i] * fl / 2.0)
                block[(_ACC + i) * LANES + lane] = 0.0
            for i in range(9):
                block[(_SLOPE + i) * LANES + lane] = 0.0
            block[_ACTIVE * LANES + lane] = 1.0 if lane < used else 0.0
        for lane in range(used):
            solved[first + lane] = 0
        for _ in range(MAX_ITERATIONS):
            _integrate_block(block, steps, gravity, c_q, c_l)
            any_active = False
            for lane in range(used):
                if block[_ACTIVE * LANES + lane] == 0.0:
                    continue
                k = first + lane
                r0 = block[_P * LANES + lane] - target[k, 0]
                r1 = block[(_P + 1) * LANES + lane] - target[k, 1]
                r2 = block[(_P + 2) * LANES + lane] - target[k, 2]
                residual = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
                if residual <= RESIDUAL_TOL_M:
                    block[_ACTIVE * LANES + lane] = 0.0
                    solved[first + lane] = 1
                elif not math.isfinite(residual):
                    block[_ACTIVE * LANES + lane] = 0.0
                else:
                    any_active = True
            if not any_active:
                break
            _jacobian_block(block, coarse, gravity, c_q, c_l)
            for lane in range(used):
                if block[_ACTIVE * LANES + lane] == 0.0:
                    continue
                k = first + lane
                d0, d1, d2 = _solve3(block, lane, block[_P * LANES + lane] - target[k, 0],
                                     block[(_P + 1) * LANES + lane] - target[k, 1],
                                     block[(_P + 2) * LANES + lane] - target[k, 2])
                speed2 = 0.0
                for i, d in enumerate((d0, d1, d2)):
                    value = block[(_V0 + i) * LANES + lane] - d
                    block[(_V0 + i) * LANES + lane] = value
                    speed2 += value * value
                if (d0 == 0.0 and d1 == 0.0 and d2 == 0.0) or speed2 > max_speed2 or (
                        c_q * math.sqrt(speed2) * block[_STEP * LANES + lane]
                        > SPEED_STEP_LIMIT):
                    # Singular, beyond the speed cap, or beyond the step's accuracy.
                    block[_ACTIVE * LANES + lane] = 0.0
        for lane in range(used):
            k = first + lane
            fl = flight_time[k]
            for i in range(3):
                if solved[k]:
                    v0[k, i] = block[(_V0 + i) * LANES + lane]
                else:
                    v0[k, i] = (target[k, i] - p0[k, i]) / fl - gravity[i] * fl / 2.0
            if not solved[k]:
                unsolved += 1
    return unsolved


@nb.njit(cache=True, **NO_RUNTIME)
def _advance(state, duration, max_step, gravity, c_q, c_l):
    """state (6,) = (p, v) moved on by ``duration`` >= 0 in equal RK4 steps <= max_step."""
    if duration <= 0.0:
        return
    count = int(math.ceil(duration / max_step - 1e-9))
    count = max(count, 1)
    h = duration / count
    px, py, pz, vx, vy, vz = state[0], state[1], state[2], state[3], state[4], state[5]
    for _ in range(count):
        px, py, pz, vx, vy, vz = _rk4_step(px, py, pz, vx, vy, vz, h, gravity[0],
                                           gravity[1], gravity[2], c_q, c_l)
    state[0], state[1], state[2], state[3], state[4], state[5] = px, py, pz, vx, vy, vz


@nb.njit(cache=True)
def _fly_kernel(p0, v0, times, gravity, c_q, c_l, max_step, out):
    state = np.empty(6)
    for n in range(p0.shape[0]):
        for i in range(3):
            state[i] = p0[n, i]
            state[3 + i] = v0[n, i]
        _advance(state, times[n], max_step[n], gravity, c_q, c_l)
        for i in range(6):
            out[n, i] = state[i]


class FlightSolution(NamedTuple):
    """Release velocities of a batch of flights.

    Attributes:
        velocity_m_s: v0, (N, 3) (the drag-free one where unsolved).
        solved: Whether Newton converged, (N,).
    """

    velocity_m_s: np.ndarray
    solved: np.ndarray


def _drag_of(ball: Ball | None, drag: FlightDrag | None, flight: np.ndarray, air: Air,
             speed_bound_m_s: float) -> FlightDrag:
    if drag is not None:
        return drag
    return flight_drag(ball, float(np.max(flight, initial=0.0)), speed_bound_m_s, air)


def release_velocities(p0_m, target_m, flight_time_s, ball: Ball | None,
                       gravity_m_s2=GRAVITY_M_S2, air: Air = Air(),
                       drag: FlightDrag | None = None,
                       speed_bound_m_s: float = 10.0) -> FlightSolution:
    """The release velocities landing ``ball`` from p0 (N, 3) on the target after F_l (N,).

    Args:
        p0_m: Release points, (N, 3) or (3,).
        target_m: Target, (3,).
        flight_time_s: Flight times, (N,) or a number, > 0.
        ball: The ball (None or no drag: the closed form).
        gravity_m_s2: Gravity, (3,).
        air: The air.
        drag: The kernels' drag, which sets the steps (default: :func:`flight_drag` for
            the longest of these flights at ``speed_bound_m_s``).
        speed_bound_m_s: See ``drag``.

    Raises:
        InputError: for non-finite points or non-positive flight times.
    """
    p0, _ = as_batch(p0_m, (3,), "p0_m")
    target, gravity = as_point(target_m, "target_m"), as_point(gravity_m_s2, "gravity_m_s2")
    flight = np.ascontiguousarray(np.broadcast_to(np.asarray(flight_time_s, dtype=float),
                                                  (p0.shape[0],)))
    if not np.all(np.isfinite(flight) & (flight > 0.0)):
        raise InputError("flight_time_s must be finite and > 0", field="flight_time_s",
                         value=flight[~(np.isfinite(flight) & (flight > 0.0))][:3].tolist())
    drag = _drag_of(ball, drag, flight, air, speed_bound_m_s)
    v0 = (target[None] - p0) / flight[:, None] - gravity[None] * flight[:, None] / 2.0
    if drag.steps == 0:
        return FlightSolution(v0, np.ones(p0.shape[0], dtype=bool))
    solved = np.zeros(p0.shape[0], dtype=np.int8)
    # Read-only inputs: one kernel type whatever the caller's arrays (_arrays.read_only).
    solve_release_velocities(*read_only((np.ascontiguousarray(p0),
                                         np.ascontiguousarray(np.broadcast_to(target, p0.shape)),
                                         flight, gravity, drag)),
                             v0, solved, np.zeros(FLIGHT_LANE_ROWS * LANES))
    return FlightSolution(v0, solved.astype(bool))


def flight_states(p0_m, v0_m_s, t_s, ball: Ball | None, gravity_m_s2=GRAVITY_M_S2,
                  air: Air = Air(), max_step_s: float | None = None) -> np.ndarray:
    """Position and velocity (N, 6) of flights from (p0, v0) (N, 3) after t (N,) >= 0.

    Drag-free: the closed form. With drag: RK4 in equal steps of at most ``max_step_s``
    (default: t / ``MAX_STEPS``, finer than any planner flight).
    """
    p0, _ = as_batch(p0_m, (3,), "p0_m")
    v0, _ = as_batch(v0_m_s, (3,), "v0_m_s")
    gravity = as_point(gravity_m_s2, "gravity_m_s2")
    t = np.ascontiguousarray(np.broadcast_to(np.asarray(t_s, dtype=float), (p0.shape[0],)))
    if p0.shape != v0.shape or not np.all(np.isfinite(t) & (t >= 0.0)):
        raise InputError("flight_states needs p0 and v0 of one shape and finite t >= 0",
                         field="t_s")
    if ball is None or not ball.has_drag:
        return np.hstack((p0 + v0 * t[:, None] + gravity * t[:, None] ** 2 / 2.0,
                          v0 + gravity * t[:, None]))
    step = (np.maximum(t, 1e-12) / MAX_STEPS if max_step_s is None
            else np.full(t.shape, float(max_step_s)))
    out = np.empty((p0.shape[0], 6))
    _fly_kernel(*read_only((np.ascontiguousarray(p0), np.ascontiguousarray(v0), t, gravity)),
                ball.quadratic_drag_per_m(air), ball.linear_drag_per_s(air), read_only(step), out)
    return out


def real_cubic_roots(a: float, b: float, c: float, d: float) -> list[float]:
    """The real roots of a t^3 + b t^2 + c t + d (of the quadratic or line when a = 0).

    One root from Cardano's form (one real root) or the trigonometric one (three), the
    largest in magnitude, polished by Newton steps; the other two from the deflated
    quadratic, solved without cancellation; each polished again on the cubic itself. A
    double root is found to about the square root of the precision, as by any method.
    Plain floats: ``np.roots`` (a companion eigenproblem; the tests' oracle) costs tens of
    microseconds.
    """
    if a == 0.0:
        return _real_quadratic_roots(b, c, d)
    shift = b / (3.0 * a)
    p = c / a - b / a * shift
    q = d / a - shift * (c / a - 2.0 * shift * shift)  # 2 b^3 / 27 - b c / 3 + d, monic
    disc = (q / 2.0) ** 2 + (p / 3.0) ** 3
    if disc > 0.0:
        u = -math.copysign(math.cbrt(abs(q / 2.0) + math.sqrt(disc)), q)
        first = (u - p / (3.0 * u) if u != 0.0 else 0.0) - shift
    elif p == 0.0:
        first = -shift
    else:
        m = 2.0 * math.sqrt(-p / 3.0)
        angle = math.acos(max(-1.0, min(1.0, 3.0 * q / (p * m)))) / 3.0
        first = max((m * math.cos(angle - 2.0 * math.pi * k / 3.0) - shift for k in range(3)),
                    key=abs)
    first = _newton_polished(a, b, c, d, first)
    # a t^3 + b t^2 + c t + d = (t - first) (a t^2 + e t + f); f from the product of the
    # roots (exact for a large first root), or from c when first = 0.
    e = b + a * first
    f = -d / first if first != 0.0 else c
    return [first] + [_newton_polished(a, b, c, d, t) for t in _real_quadratic_roots(a, e, f)]


def _real_quadratic_roots(a: float, b: float, c: float) -> list[float]:
    """The real roots of a t^2 + b t + c (of the line when a = 0), without cancellation; a
    discriminant negative by rounding only (a double root) counts as zero."""
    if a == 0.0:
        return [] if b == 0.0 else [-c / b]
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        if disc < -1e-12 * b * b:
            return []
        disc = 0.0  # a double root, moved off the axis by rounding
    big = -(b + math.copysign(math.sqrt(disc), b)) / 2.0
    return [0.0, -b / a] if big == 0.0 else [big / a, c / big]


def _newton_polished(a: float, b: float, c: float, d: float, t: float) -> float:
    """t after Newton steps on the cubic, each kept only if it lowers the residual."""
    value = ((a * t + b) * t + c) * t + d
    for _ in range(4):
        slope = (3.0 * a * t + 2.0 * b) * t + c
        if value == 0.0 or slope == 0.0:
            break
        trial = t - value / slope
        trial_value = ((a * trial + b) * trial + c) * trial + d
        if not abs(trial_value) < abs(value):
            break
        t, value = trial, trial_value
    return t


def closest_approach(p0_m, v0_m_s, target_m, ball: Ball | None, gravity_m_s2=GRAVITY_M_S2,
                     air: Air = Air(), flight_time_s: float | None = None) -> float:
    """The smallest distance between the target and the ball's centre on its flight from
    (p0, v0), (3,) each, m.

    Drag-free: the real roots of d/dt |p(t) - target|^2 = 0, a cubic. With drag: Newton on
    (p(t) - target) . v(t) = 0 from t = ``flight_time_s`` (default: the drag-free
    flight's closest instant), each state from RK4 in steps of at most 1 ms.
    """
    p0, v0 = as_point(p0_m, "p0_m"), as_point(v0_m_s, "v0_m_s")
    target, g = as_point(target_m, "target_m"), as_point(gravity_m_s2, "gravity_m_s2")
    r = p0 - target
    times = [0.0] + [t for t in real_cubic_roots(0.5 * float(g @ g), 1.5 * float(v0 @ g),
                                                 float(v0 @ v0 + r @ g), float(r @ v0))
                     if t > 0.0]
    if ball is None or not ball.has_drag:
        return float(min(np.linalg.norm(r + v0 * t + 0.5 * g * t * t) for t in times))
    c_q, c_l = ball.quadratic_drag_per_m(air), ball.linear_drag_per_s(air)
    t = float(flight_time_s) if flight_time_s is not None else max(times[1:], default=0.0)
    state = np.empty((1, 6))
    start = read_only((p0[None], v0[None]))
    g, rk_step = read_only((g, np.array([1e-3])))  # RK4 steps of at most 1 ms
    for _ in range(50):
        _fly_kernel(*start, read_only(np.array([t])), g, c_q, c_l, rk_step, state)
        p, v = state[0, :3], state[0, 3:]
        speed = np.linalg.norm(v)
        a = g - (c_q * speed + c_l) * v
        value, slope = (p - target) @ v, v @ v + (p - target) @ a
        if slope <= 0.0:
            break
        step = value / slope
        t = max(0.0, t - step)
        if abs(step) < 1e-12:
            break
    _fly_kernel(*start, read_only(np.array([t])), g, c_q, c_l, rk_step, state)
    return float(min(np.linalg.norm(state[0, :3] - target), np.linalg.norm(r)))


@nb.njit(cache=True)
def _landing_kernel(p0, v0, target, up, gravity, c_q, c_l, step, horizon, out):
    """The state (position, velocity) where each flight comes down through the plane
    through ``target`` normal to ``up``: RK4 steps of ``step`` until the height above the
    plane turns negative while falling, then the secant method on the last step (each
    trial an RK4 substep). NaN where the flight does not come down within ``horizon``."""
    state, trial = np.empty(6), np.empty(6)
    for n in range(p0.shape[0]):
        for i in range(3):
            state[i] = p0[n, i]
            state[3 + i] = v0[n, i]
        for i in range(6):
            out[n, i] = np.nan
        t = 0.0
        while t < horizon:
            for i in range(6):
                trial[i] = state[i]
            _advance(trial, step, step, gravity, c_q, c_l)
            before = _height(state, target, up)
            after = _height(trial, target, up)
            if before >= 0.0 > after:
                low, high, f_low, f_high = 0.0, step, before, after
                tau = step * before / (before - after)
                for _ in range(60):
                    for i in range(6):
                        trial[i] = state[i]
                    _advance(trial, tau, step, gravity, c_q, c_l)
                    value = _height(trial, target, up)
                    if abs(value) < 1e-13:
                        break
                    if value > 0.0:
                        low, f_low = tau, value
                    else:
                        high, f_high = tau, value
                    tau = low + (high - low) * f_low / (f_low - f_high)
                for i in range(6):
                    out[n, i] = trial[i]
                break
            for i in range(6):
                state[i] = trial[i]
            t += step


@nb.njit(cache=True, inline="always")
def _height(state, target, up):
    """Height of a flight state's position above the plane through target normal to up."""
    return ((state[0] - target[0]) * up[0] + (state[1] - target[1]) * up[1]
            + (state[2] - target[2]) * up[2])


def landing_states(p0_m, v0_m_s, target_m, ball: Ball | None, gravity_m_s2=GRAVITY_M_S2,
                   air: Air = Air(), horizon_s: float = 10.0) -> np.ndarray:
    """Position and velocity (N, 6) where flights from (p0, v0) (N, 3) come down through
    the target's height: the plane through the target normal to gravity, crossed while
    falling; NaN rows for flights that do not come down within ``horizon_s``.

    Drag-free: the later root of the parabola's height. With drag: RK4 in 1 ms steps and
    the secant method on the crossing step.
    """
    p0, _ = as_batch(p0_m, (3,), "p0_m")
    v0, _ = as_batch(v0_m_s, (3,), "v0_m_s")
    target, g = as_point(target_m, "target_m"), as_point(gravity_m_s2, "gravity_m_s2")
    if not float(np.linalg.norm(g)) > 0.0:
        raise InputError("landing points need gravity", field="gravity_m_s2", value=g.tolist())
    return checked_landing_states(p0, v0, target, ball, g, air, horizon_s)


def checked_landing_states(p0: np.ndarray, v0: np.ndarray, target: np.ndarray,
                           ball: Ball | None, gravity: np.ndarray, air: Air,
                           horizon_s: float = 10.0) -> np.ndarray:
    """:func:`landing_states` of inputs already checked: finite float64 arrays p0 and v0
    (N, 3), target and a non-zero gravity (3,) (a plan's own, as its robustness flies
    them; the checks were a tenth of that)."""
    g = gravity
    g_norm = float(np.linalg.norm(g))
    up = -g / g_norm
    if ball is not None and ball.has_drag:
        out = np.empty((p0.shape[0], 6))
        _landing_kernel(np.ascontiguousarray(p0), np.ascontiguousarray(v0), target, up, g,
                        ball.quadratic_drag_per_m(air), ball.linear_drag_per_s(air), 1e-3,
                        float(horizon_s), out)
        return out
    height = (p0 - target) @ up
    rate = v0 @ up
    # height + rate t - |g| t^2 / 2 = 0, the later root.
    disc = rate * rate + 2.0 * g_norm * height
    t = np.where(disc >= 0.0, (rate + np.sqrt(np.maximum(disc, 0.0))) / g_norm, np.nan)
    t = np.where(t > horizon_s, np.nan, t)[:, None]
    return np.hstack((p0 + v0 * t + g * t ** 2 / 2.0, v0 + g * t))


def landing_points(p0_m, v0_m_s, target_m, ball: Ball | None, gravity_m_s2=GRAVITY_M_S2,
                   air: Air = Air(), horizon_s: float = 10.0) -> np.ndarray:
    """The positions (N, 3) of :func:`landing_states`."""
    return landing_states(p0_m, v0_m_s, target_m, ball, gravity_m_s2, air, horizon_s)[:, :3]
