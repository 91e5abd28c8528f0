"""Throws from where the robot is: approach, throw, return (issue 20, items 1 and 2).

The paper's throw starts at rest at q(0) = q_r - (2/3) h_a qd_r, which the optimiser
chooses freely. In a cell the arm stands at some ``start`` (just after a pick): the cycle
is an **approach** from there to the throw's start, the **throw**, and an optional
**return** to ``end``.

**Approach and return: Ruckig.** Time-optimal, jerk-limited motions between two states
under the joints' velocity, acceleration (the throw's, less the feedback headroom) and
jerk limits, computed in microseconds (pip ``ruckig``, the reference implementation of
Berscheid & Kröger 2021). The approach ends in the throw's first state: q(0), zero
velocity, and the spline's acceleration q''(0) = 2 qd_r / h_a, so that position, velocity
and acceleration are continuous at the joint; the return starts from q(H_s), zero
velocity and q''(H_s). Ruckig keeps the kinematic limits; the currents (or torques) are
checked along the samples by the same inverse dynamics as the throw's, and where they are
exceeded the approach's limits are scaled down (bisection) until they hold.

**The objective sees the approach.** ``objective="cycle"`` minimises
k_T (T_approach + H_s + T_return) + k_B d_r + k_J jerk, T_approach and T_return being
Ruckig's exact times for each candidate h. The free-start optimum and the best global
samples, each on every IK slot (branches and 2 pi shifts), are ranked by it; SciPy's
SLSQP runs on it from the best two, with U(h) from the throw kernel as the constraints;
and the cheapest candidate whose throw, approach and return are collision-free is kept.
So the throw's start moves towards ``start`` instead of an approach being fitted to the
free-start optimum afterwards.

**Moving targets** (:mod:`throwplan.throw.target`). The target moves at a constant
velocity from where it is at the cycle's start; the throw is aimed at where it will be
when the ball gets there, which depends on the approach's duration. The throw's delay tau
(the target's travel before the throw starts) is then a ninth variable of the SLSQP, with
tau >= T_approach(h, tau) as a constraint, and the approach is stretched to tau (Ruckig's
minimum duration), so that each solution is exact rather than a converged iteration; the
starts are the free-start throw re-planned for the delay its approach takes, and the
samples. Where that finds no cycle, the target may first have to come within reach: a
grid of delays (:data:`WAIT_GRID_STEP_S` up to :data:`WAIT_GRID_MAX_S`) is tried in turn.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import NamedTuple

import numpy as np
from scipy.optimize import minimize

from throwplan.collision import CollisionReport, collision_model
from throwplan.dynamics.rnea import inverse_dynamics
from throwplan.errors import InputError, enum_member, require
from throwplan.plan.optimize import PlannerOptions, _coerce_inputs, plan_throw
from throwplan.plan.result import ThrowPlan
from throwplan.robot import Robot
from throwplan.throw import ThrowModelOptions, ThrowProblem, TwoSegmentSpline
from throwplan.throw.target import MAX_DELAY_S, TargetMotion

SCALE_BISECTIONS = 10
"""Bisection steps on the approach's limit scale when its currents exceed their limits."""
MIN_SCALE = 0.05
SEGMENT_RATE_HZ = 1000.0
LIMIT_ROUND_OFF = 1e-9
"""Ruckig's time-optimal profiles ride their limits exactly; sampled, round-off leaves a
margin of -1e-16 or so, which is not a violation."""
CYCLE_CANDIDATES = 100
"""Feasible global samples (by J) whose cycle cost ranks the cycle objective's starts."""
FD_STEP = 1e-7
"""Forward-difference step on the unit box (the planner's)."""
SLSQP_ITERATIONS = 15
MOVING_SLSQP_ITERATIONS = 50
"""A moving target's SLSQP: its timing constraint, a fixed point of the approach's
duration, takes longer to meet than the still target's bounds (15 iterations left it
0.2 ms short on seeded cases)."""
SCREENED_CANDIDATES = 12
"""Candidates, cheapest first, whose paths are checked for collisions before giving up."""
WAIT_GRID_STEP_S = 0.2
WAIT_GRID_MAX_S = 4.0
"""The delays a moving target's throw is tried at when the timed search finds none."""
PRE_TIMING_ROUNDS = 2
"""Re-plans of a moving target's free-start throw with its approach's duration as the
delay, before the cycle's SLSQP (which then times the throw exactly)."""
TIMING_POLISH = 8
"""Raises of a candidate's delay to its approach's duration before it is given up."""
UNTIMED_S = 100.0
"""The approach or return time of a candidate Ruckig finds no motion for (a finite cost)."""
DELAY_SCALE_S = 5.0
"""A moving target's delay tau enters the cycle's SLSQP as tau / DELAY_SCALE_S (the other
variables are h on the unit box; a delay of seconds then takes steps like theirs)."""
TIMING_SLACK_S = 1e-4
"""Added to a sample's approach time to make its delay: the approach, stretched to it,
then fits (its aim, and so its approach, moves a little with the delay)."""
SCREEN_RATE_HZ = 250.0
"""Sampling of the candidates' approach and return for the collision screen (the chosen
cycle is then checked at ``rate_hz``)."""


class Objective(StrEnum):
    """What the cycle minimises."""

    THROW = "throw"
    """The paper's J; the approach and return are fitted to its optimum."""
    CYCLE = "cycle"
    """k_T (T_approach + H_s + T_return) + k_B d_r + k_J jerk."""


@dataclass(frozen=True)
class JointState:
    """A robot state: joint positions (6,), rad, and velocities (6,), rad/s (default 0).

    Raises:
        InputError: for a state that is not six finite numbers each.
    """

    q_rad: np.ndarray
    qd_rad_s: np.ndarray = field(default_factory=lambda: np.zeros(6))

    def __post_init__(self) -> None:
        for name in ("q_rad", "qd_rad_s"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (6,) or not np.all(np.isfinite(value)):
                raise InputError(f"{name} = {getattr(self, name)!r}; allowed: six finite "
                                 "numbers", field=name, value=getattr(self, name))
            object.__setattr__(self, name, value)

    def check(self, robot: Robot, what: str) -> None:
        """Refuse a state outside the robot's position or velocity limits, naming the
        joint (1-based), its value and the limit."""
        for j in range(6):
            low, high = robot.position_lower_rad[j], robot.position_upper_rad[j]
            if not low <= self.q_rad[j] <= high:
                raise InputError(
                    f"{what} joint {j + 1} = {math.degrees(self.q_rad[j]):.3f} deg is outside "
                    f"its limits [{math.degrees(low):.3f}, {math.degrees(high):.3f}] deg",
                    field=f"{what}.q[{j + 1}]", value=float(self.q_rad[j]),
                    allowed=f"[{low}, {high}] rad")
            limit = robot.velocity_limit_rad_s[j]
            if abs(self.qd_rad_s[j]) > limit:
                raise InputError(
                    f"{what} joint {j + 1} velocity {self.qd_rad_s[j]:.4f} rad/s exceeds its "
                    f"limit {limit:.4f} rad/s", field=f"{what}.qd[{j + 1}]",
                    value=float(self.qd_rad_s[j]), allowed=f"|qd| <= {limit}")


class Segment(NamedTuple):
    """A named part of the cycle, in cycle time."""

    name: str
    t_start_s: float
    t_end_s: float


class CycleSamples(NamedTuple):
    """The whole cycle sampled: times (K,), q, qd, qdd (K, 6), and the drive load (K, 6)
    (currents or torques, ``Robot.drive_load``)."""

    t_s: np.ndarray
    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    qdd_rad_s2: np.ndarray
    drive_load: np.ndarray


@dataclass(frozen=True)
class CyclePlan:
    """A throw from ``start``: approach, throw, optional return.

    Attributes:
        throw: The throw (its times start at its own 0).
        start, end: The states the cycle starts from and returns to (end None: none).
        segments: approach, throw, return (if any), in cycle time.
        approach_limit_scale, return_limit_scale: The factor the segment's velocity,
            acceleration and jerk limits were scaled by for its currents to hold (1: none).
        objective: What was minimised, and ``cycle_objective`` its value
            k_T (cycle time) + k_B d_r + k_J jerk.
        samples: The whole cycle at ``rate_hz``.
        margins: The whole cycle's worst normalised margins (>= 0 holds), by group:
            ``position`` (Ruckig does not bound positions: an approach may overshoot),
            ``velocity``, ``acceleration`` and ``drive`` (currents or torques), on the
            samples.
        drive_margin: ``margins["drive"]``.
        collision: The approach's and return's path check (None when not checked).
        wall_time_s: Planning time, the throw's included.
    """

    throw: ThrowPlan
    start: JointState
    end: JointState | None
    segments: tuple[Segment, ...]
    approach_limit_scale: float
    return_limit_scale: float
    objective: Objective
    cycle_objective: float
    samples: CycleSamples
    margins: dict[str, float]
    collision: CollisionReport | None
    wall_time_s: float

    @property
    def drive_margin(self) -> float:
        """min over the cycle of 1 - load / limit."""
        return self.margins["drive"]

    @property
    def cycle_time_s(self) -> float:
        """Approach + throw + return."""
        return self.segments[-1].t_end_s

    @property
    def found(self) -> bool:
        """The throw was found, the currents hold over the cycle and it is collision-free."""
        return (self.throw.found and min(self.margins.values()) >= -LIMIT_ROUND_OFF
                and (self.collision is None or self.collision.collision_free))


def _ruckig():
    return require("ruckig", "cycle", "approach and return motions")


class _Limits(NamedTuple):
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray


def _limits(robot: Robot, acceleration: np.ndarray) -> _Limits:
    return _Limits(robot.velocity_limit_rad_s, np.asarray(acceleration), robot.jerk_limit_rad_s3)


class _Motions:
    """Ruckig's time-optimal trajectories between two states under ``limits`` scaled by
    ``scale``; one Ruckig instance, input and trajectory reused across calls (the cycle
    objective asks thousands of times per plan)."""

    def __init__(self, limits: _Limits, scale: float = 1.0):
        ruckig = _ruckig()
        self._ruckig = ruckig
        self._otg = ruckig.Ruckig(6)
        self._input = ruckig.InputParameter(6)
        self._input.max_velocity = list(scale * limits.velocity)
        self._input.max_acceleration = list(scale * limits.acceleration)
        self._input.max_jerk = list(scale * limits.jerk)

    def between(self, q0, qd0, qdd0, q1, qd1, qdd1, minimum_duration_s=None):
        """The trajectory between the two states, lasting at least ``minimum_duration_s``
        (None where Ruckig finds none)."""
        inp = self._input
        inp.minimum_duration = minimum_duration_s
        inp.current_position, inp.current_velocity = q0.tolist(), qd0.tolist()
        inp.current_acceleration = qdd0.tolist()
        inp.target_position, inp.target_velocity = q1.tolist(), qd1.tolist()
        inp.target_acceleration = qdd1.tolist()
        trajectory = self._ruckig.Trajectory(6)
        try:
            result = self._otg.calculate(inp, trajectory)
        except self._ruckig.RuckigError:
            return None  # a state outside the limits (an infeasible throw's)
        if result not in (self._ruckig.Result.Working, self._ruckig.Result.Finished):
            return None
        return trajectory


def _motion(limits: _Limits, scale: float, q0, qd0, qdd0, q1, qd1, qdd1,
            minimum_duration_s=None):
    """Ruckig's time-optimal trajectory between two states, at least
    ``minimum_duration_s`` long (None where it fails)."""
    return _Motions(limits, scale).between(*(np.asarray(x, dtype=float) for x in
                                             (q0, qd0, qdd0, q1, qd1, qdd1)),
                                           minimum_duration_s=minimum_duration_s)


def _sample(trajectory, rate_hz: float) -> tuple[np.ndarray, ...]:
    duration = float(trajectory.duration)
    count = max(int(math.ceil(duration * rate_hz - 1e-9)) + 1, 2)
    t = np.linspace(0.0, duration, count)
    states = [trajectory.at_time(float(x)) for x in t]
    q, qd, qdd = (np.array([s[i] for s in states]) for i in range(3))
    return t, q, qd, qdd


def _segment_with_load(robot, limits, gravity, states, rate_hz, minimum_duration_s=None):
    """Ruckig's motion between ``states``, at least ``minimum_duration_s`` long, whose
    drive load holds, scaling its limits down by bisection where the full limits overload
    a joint; (trajectory, scale, samples)."""
    def load_margin(trajectory):
        t, q, qd, qdd = _sample(trajectory, rate_hz)
        load = robot.drive_load_of(qd, inverse_dynamics(robot, q, qd, qdd, gravity))
        return float(np.min(1.0 - load / robot.drive_load.limit)), (t, q, qd, qdd, load)

    def motion(scale):
        return _motion(limits, scale, *states, minimum_duration_s=minimum_duration_s)

    trajectory = motion(1.0)
    if trajectory is None:
        return None, 0.0, None
    margin, samples = load_margin(trajectory)
    if margin >= 0.0:
        return trajectory, 1.0, samples
    low, high, best = MIN_SCALE, 1.0, None
    for _ in range(SCALE_BISECTIONS):
        scale = (low + high) / 2.0
        candidate = motion(scale)
        if candidate is None:
            low = scale
            continue
        margin, candidate_samples = load_margin(candidate)
        if margin >= 0.0:
            best, low = (candidate, scale, candidate_samples), scale
        else:
            high = scale
    if best is None:
        return trajectory, 1.0, samples  # overloaded: reported by the drive margin
    return best


def _legs(spline: TwoSegmentSpline, start: JointState, end: JointState | None):
    """The approach's and the return's (from, to) states for the throws of ``spline`` (N of
    them): (q, qd, qdd) of ``start`` to (q(0), 0, qdd(0+)) of each throw, and (q(H_s), 0,
    qdd(H_s-)) to ``end`` (None without one); each state's arrays (N, 6)."""
    zero = np.zeros_like(spline.q_release_rad)
    approach = (np.broadcast_to(start.q_rad, zero.shape), np.broadcast_to(start.qd_rad_s,
                                                                         zero.shape), zero,
                spline.start_position_rad(), zero, spline.start_acceleration_rad_s2())
    back = None if end is None else (
        spline.end_position_rad(), zero, spline.end_acceleration_rad_s2(),
        np.broadcast_to(end.q_rad, zero.shape), np.broadcast_to(end.qd_rad_s, zero.shape),
        zero)
    return approach, back


def _row(leg, n: int = 0):
    """The n-th motion of a leg of :func:`_legs`: its six state vectors."""
    return tuple(state[n] for state in leg)


def plan_cycle(robot: Robot | str, target_m, start: JointState, end: JointState | None = None,
               objective: Objective | str = Objective.CYCLE, weights=None,
               options: PlannerOptions | None = None, scene=None,
               cycle_starts: int = 2, rate_hz: float = SEGMENT_RATE_HZ,
               target_velocity_m_s=None, warm_starts=None, warm_branch=None) -> CyclePlan:
    """Plan a throw from ``start`` (module docstring): approach, throw, return to ``end``.

    Args:
        robot: The arm.
        target_m: The target (3,); where it is at the cycle's start when it moves.
        start: Where the arm is (positions within limits, velocities within limits).
        end: Where it returns to (None: it stays at the throw's end).
        objective: ``cycle`` (default) or ``throw`` (:class:`Objective`).
        weights, options, scene: As for :func:`~throwplan.plan.optimize.plan_throw`.
        cycle_starts: Local SLSQP runs on the cycle objective.
        rate_hz: Sampling rate of the approach and return for their load and collision
            checks.
        target_velocity_m_s: The target's velocity (3,) m/s (a conveyor; None: still):
            the ball is caught where the target is when it gets there, the approach's
            duration included (module docstring).
        warm_starts, warm_branch: Release vectors (M, 8) and their IK slots (M,) to start
            from besides the global samples (a knowledge base's cycles for nearby targets):
            the free-start throw's warm starts, and candidates of the cycle objective.

    Raises:
        InputError: for a start or end outside the limits or in collision, an unknown
            objective.
    """
    began = time.perf_counter()
    robot, options, scene = _coerce_inputs(robot, options, scene)
    objective = enum_member(Objective, objective, "objective")
    if not isinstance(start, JointState) or (end is not None and not isinstance(end, JointState)):
        raise InputError("start and end must be JointState(q_rad, qd_rad_s)", field="start")
    start.check(robot, "start")
    if end is not None:
        end.check(robot, "end")
    collisions = collision_model(robot, scene) if options.check_collisions else None
    if collisions is not None:
        for what, state in (("start", start), ("end", end)):
            if state is None:
                continue
            report = collisions.check_path(np.zeros(1), state.q_rad[None], np.zeros(6))
            if not report.collision_free:
                c = report.closest
                raise InputError(f"the {what} state is in collision: {c.first} / {c.second} "
                                 f"overlap by {-1000 * c.separation_m:.1f} mm",
                                 field=f"{what}.q", value=state.q_rad.tolist())
    motion = TargetMotion.coerce(target_velocity_m_s)
    throw = plan_throw(robot, target_m, weights=weights, options=options, scene=scene,
                       target_velocity_m_s=motion, warm_starts=warm_starts,
                       warm_branch=warm_branch)
    warm = _warm_pairs(warm_starts, warm_branch)
    if throw.found and (objective is Objective.CYCLE or motion.moving):
        # A moving target's throw is timed by its approach whatever the objective.
        limits = _limits(robot, throw.acceleration_limit_rad_s2)
        for _ in range(PRE_TIMING_ROUNDS if motion.moving else 0):
            # The free-start throw for the delay its approach takes, as the cycle's
            # SLSQP's first start (the throw for no delay aims where the target was).
            duration = _approach_duration_s(robot, throw, start, limits, SCREEN_RATE_HZ)
            if not math.isfinite(duration):
                break
            retimed = plan_throw(robot, target_m, weights=weights, options=options, scene=scene,
                                 target_velocity_m_s=motion.with_delay(min(duration, MAX_DELAY_S)),
                                 warm_starts=np.asarray(throw.h)[None],
                                 warm_branch=np.array([throw.release.ik_candidate]))
            if not retimed.found:
                break
            throw = retimed
        optimised = _optimise_cycle(robot, throw, start, end, limits, options, cycle_starts,
                                    collisions, objective, warm)
        if motion.moving and not optimised.found:
            optimised = _wait_for_target(robot, target_m, weights, options, scene, motion,
                                         start, end, limits, cycle_starts, collisions,
                                         objective, warm, optimised)
        throw = optimised
    return _assemble(robot, throw, start, end, objective, collisions, rate_hz, began)


def _wait_for_target(robot, target_m, weights, options, scene, motion, start, end, limits,
                     cycle_starts, collisions, objective, warm, fallback) -> ThrowPlan:
    """A moving target that may first have to come within reach: the delays of a grid,
    shortest first, each with its free-start throw; where the approach reaches that throw
    in time (stretched to it), or overruns it by less than a grid step (which the cycle's
    SLSQP, timing the throw itself, then closes), the cycle objective's search runs from
    it, and its first cycle found is the answer (``fallback`` where none is)."""
    count = int(round(WAIT_GRID_MAX_S / WAIT_GRID_STEP_S))
    for delay in np.arange(1, count + 1) * WAIT_GRID_STEP_S:
        # No restart of plan_throw's search: a delay that needs one is one of many tried.
        # (Its collision fallback stays: the cycles of seeded cases that only it found
        # were lost without it.)
        waiting = plan_throw(robot, target_m, weights=weights,
                             options=replace(options, restart_samples=0),
                             scene=scene, target_velocity_m_s=motion.with_delay(delay))
        if not waiting.found or _approach_duration_s(
                robot, waiting, start, limits, SCREEN_RATE_HZ) > delay + WAIT_GRID_STEP_S:
            continue
        optimised = _optimise_cycle(robot, waiting, start, end, limits, options, cycle_starts,
                                    collisions, objective, warm)
        if optimised.found:
            return optimised
    return fallback


def _warm_pairs(warm_starts, warm_branch) -> list[tuple[np.ndarray, int]]:
    """(h, slot) of each warm start (slot -1: choose)."""
    if warm_starts is None:
        return []
    h = np.atleast_2d(np.asarray(warm_starts, dtype=float))
    slots = np.broadcast_to(np.asarray(-1 if warm_branch is None else warm_branch,
                                       dtype=np.int64), (h.shape[0],))
    return [(h[k], int(slots[k])) for k in range(h.shape[0])]


def _approach_duration_s(robot, throw: ThrowPlan, start, limits, rate_hz) -> float:
    """How long the approach to ``throw`` takes, its drive load held (inf: none found)."""
    approach, _ = _legs(throw.spline, start, None)
    trajectory, _, _ = _segment_with_load(robot, limits, throw.gravity_m_s2, _row(approach),
                                          rate_hz)
    return float(trajectory.duration) if trajectory is not None else math.inf


def _problem_of(robot, throw: ThrowPlan, model: ThrowModelOptions) -> ThrowProblem:
    """The throw problem ``throw`` was planned on (its target's motion included)."""
    if throw.target_motion is None:
        return ThrowProblem(robot, throw.target_m, weights=throw.weights, options=model)
    return ThrowProblem(robot, throw.target_at_start_m, weights=throw.weights, options=model,
                        target_motion=throw.target_motion)


def _optimise_cycle(robot, throw: ThrowPlan, start, end, limits, options,
                    cycle_starts: int, collisions, objective: Objective = Objective.CYCLE,
                    warm=()) -> ThrowPlan:
    """SLSQP on the cycle objective from the free-start optimum, the warm starts ``warm``
    ((h, slot) pairs) and the best global samples; the best feasible, collision-free
    result as a ThrowPlan.

    For a moving target the throw's delay tau (the approach's duration) is a ninth
    variable, with the constraint that the approach fits in it, tau >= T_approach(h, tau):
    each candidate aims where the target is at its own catch instant, the approach
    stretched to tau (Ruckig's minimum duration). The objective is then J +
    k_T (tau + T_return) for ``cycle``, J for ``throw``.
    """
    from throwplan.plan.optimize import build_plan, rank_candidates
    from throwplan.plan.result import PlanStatus, SolverStats

    problem = _problem_of(robot, throw, _quick_model(options.model))
    full = _problem_of(robot, throw, options.model)
    motion = throw.target_motion
    moving = motion is not None
    lower, upper = problem.bounds.lower, problem.bounds.upper
    scale = upper - lower
    k_t = throw.weights.k_time if objective is Objective.CYCLE else 0.0
    required = options.safety_margin
    motions = _Motions(limits)

    def times(evaluation):
        """T_approach and T_return (N,) of an evaluated batch, Ruckig's at full limits (the
        throw's end accelerations clipped into the limits: an infeasible candidate, which
        the constraints refuse, still gets a finite, continuous time); 100 s where the
        candidate cannot be evaluated or Ruckig finds no motion."""
        there, back_legs = _legs(evaluation.spline(), start, end)
        bound = 0.999 * limits.acceleration
        there = (*there[:5], np.clip(there[5], -bound, bound))
        if back_legs is not None:
            back_legs = (*back_legs[:2], np.clip(back_legs[2], -bound, bound), *back_legs[3:])
        n_rows = len(evaluation.status)
        approach = np.full(n_rows, UNTIMED_S)
        back = np.zeros(n_rows) if end is None else np.full(n_rows, UNTIMED_S)
        for n in np.flatnonzero(evaluation.status == 0):
            motion_n = motions.between(*_row(there, n))
            if motion_n is not None:
                approach[n] = min(float(motion_n.duration), UNTIMED_S)
            if back_legs is not None:
                motion_n = motions.between(*_row(back_legs, n))
                if motion_n is not None:
                    back[n] = min(float(motion_n.duration), UNTIMED_S)
        return approach, back

    def at_delay(prob, tau):
        return prob.with_target_motion(motion.with_delay(tau)) if moving else prob

    def cycle_cost(prob, h_batch, branch, tau=None):
        """The objective of a batch, with its U(h) and the approach's slack tau - T_a
        (moving targets; 0 otherwise)."""
        evaluation = at_delay(prob, tau).evaluate(h_batch, branch)
        approach, back = times(evaluation)
        ok = evaluation.status == 0
        waited = np.full(len(approach), tau) if moving else approach
        costs = np.where(ok, evaluation.objective + k_t * (waited + back),
                         evaluation.objective + 1e3)
        slack = (tau - approach - TIMING_SLACK_S) if moving else np.zeros(len(approach))
        return costs, evaluation, slack, approach

    rng = np.random.default_rng(options.seed + 1)
    samples = rng.uniform(lower, upper, size=(max(options.global_samples // 4, 250), 8))
    tau0 = motion.delay_s if moving else None
    order, violation = rank_candidates(at_delay(problem, tau0), samples)
    feasible = order[violation[order] == 0.0][:CYCLE_CANDIDATES]
    # Every IK slot of each candidate (branches and 2 pi shifts): the slot nearest the
    # start shortens the approach most, and the free-start plan's slot is the one with
    # the lowest currents, not that one.
    # Warm starts clipped into the box (their slots are tried with every other).
    pool = np.vstack([np.asarray(throw.h)[None],
                      *(np.clip(h, lower, upper)[None] for h, _ in warm), samples[feasible]])
    n_slots = problem.ik.n_candidates
    h_all = np.repeat(pool, n_slots, axis=0)
    slots = np.tile(np.arange(n_slots), len(pool))
    usable = np.flatnonzero(at_delay(problem, tau0).evaluate(h_all, slots).feasible)
    candidates = []  # (cost, h, branch, tau)
    if usable.size:
        costs, evaluation, _, approach = cycle_cost(problem, h_all[usable], slots[usable], tau0)
        if moving:
            # Ranked as if each waited its own approach (the delay it will be given).
            costs = np.where(evaluation.status == 0, costs + k_t * (approach - tau0), costs)
        for c, k, t_a in zip(costs, usable, approach):
            candidates.append((float(c), h_all[k], int(slots[k]),
                               min(float(t_a) + TIMING_SLACK_S, MAX_DELAY_S) if moving else None))
    starts = [item for item in sorted(candidates, key=lambda item: item[0])
              ][:max(cycle_starts, 1)]
    own_tau = motion.delay_s if moving else None
    own = (float(cycle_cost(problem, np.asarray(throw.h)[None], throw.release.ik_candidate,
                            own_tau)[0][0]), np.asarray(throw.h), throw.release.ik_candidate,
           own_tau)
    candidates.append(own)
    n_x = 9 if moving else 8
    x_upper = np.r_[np.ones(8), MAX_DELAY_S / DELAY_SCALE_S] if moving else np.ones(8)
    evaluations = 0
    for _, h0, branch, tau_start in starts:
        x0 = (h0 - lower) / scale
        if moving:
            x0 = np.r_[x0, tau_start / DELAY_SCALE_S]
        cache: dict[bytes, tuple] = {}

        def point(x, branch=branch, cache=cache):
            """Cost, its gradient, the constraints (U - required, and the approach's slack
            for a moving target) and their Jacobian at x, by forward differences (backward
            on the box's upper face)."""
            key = np.asarray(x, dtype=float).tobytes()
            if key not in cache:
                x = np.clip(x, 0.0, x_upper)
                step = np.where(x + FD_STEP <= x_upper, FD_STEP, -FD_STEP)
                h = lower + np.vstack([x[:8], x[:8] + np.diag(step[:8])]) * scale
                tau = x[8] * DELAY_SCALE_S if moving else None
                costs, evaluation, slack, _ = cycle_cost(problem, h, branch, tau)
                constraints = evaluation.constraints - required
                if moving:
                    # The ninth derivative: the same h at tau + step.
                    c9, e9, s9, _ = cycle_cost(problem, h[:1], branch,
                                               tau + step[8] * DELAY_SCALE_S)
                    costs = np.r_[costs, c9]
                    constraints = np.vstack([constraints, e9.constraints - required])
                    slack = np.r_[slack, s9]
                    constraints = np.column_stack([constraints, slack])
                cache.clear()
                cache[key] = (costs[0], (costs[1:] - costs[0]) / step, constraints[0],
                              ((constraints[1:] - constraints[0]) / step[:, None]).T)
            return cache[key]

        result = minimize(lambda x: point(x)[0], x0, jac=lambda x: point(x)[1],
                          bounds=list(zip(np.zeros(n_x), x_upper)), method="SLSQP",
                          constraints=[{"type": "ineq", "fun": lambda x: point(x)[2],
                                        "jac": lambda x: point(x)[3]}],
                          options={"maxiter": MOVING_SLSQP_ITERATIONS if moving
                                   else SLSQP_ITERATIONS, "ftol": 1e-7})
        evaluations += (n_x + 1) * int(result.nfev)
        x = np.clip(result.x, 0.0, x_upper)
        h = lower + x[:8] * scale
        tau = float(x[8] * DELAY_SCALE_S) if moving else None
        if at_delay(full, tau).evaluate(h, branch).feasible[0]:
            candidates.append((float(cycle_cost(problem, h[None], branch, tau)[0][0]), h,
                               branch, tau))
    # The cheapest candidate whose throw, approach and return are collision-free (Ruckig's
    # motions are not collision-aware: another throw start often clears what one hits),
    # and, for a moving target, whose approach fits in its delay.
    candidates.sort(key=lambda item: item[0])
    screened = candidates[:SCREENED_CANDIDATES]
    if not any(item is own for item in screened):
        screened.append(own)  # the throw it started from, whose cycle may be the one clear
    chosen = None
    for cost, h, branch, tau in screened:
        plan = None
        for _ in range(TIMING_POLISH if moving else 1):
            # A delay the approach overruns (by the SLSQP's tolerance) is raised to it: the
            # aim moves a little, and so does the approach; repeated until it fits.
            problem_at = at_delay(full, tau)
            evaluation = problem_at.evaluate(h, branch)
            if not evaluation.feasible[0]:
                plan = None
                break
            plan = build_plan(problem_at, h, PlanStatus.FEASIBLE, "", throw.solver,
                              throw.rate_hz, collisions, branch=branch, evaluation=evaluation)
            if not moving:
                break
            duration = _approach_duration_s(robot, plan, start, limits, SCREEN_RATE_HZ)
            if duration <= tau:
                break
            plan = None
            if not math.isfinite(duration) or duration > MAX_DELAY_S:
                break
            tau = min(duration + TIMING_SLACK_S, MAX_DELAY_S)
        if plan is None:
            continue
        if collisions is None or (plan.collision.collision_free and _paths_clear(
                plan, start, end, limits, motions, collisions)):
            chosen = (cost, h, branch, plan)
            break
    if chosen is None:
        if not moving:
            return throw
        return replace(throw, status=PlanStatus.INFEASIBLE,
                       reason="no throw found whose approach from the start state gets the "
                              "ball to the moving target in time, within every limit and "
                              "collision-free")
    _, best_h, best_branch, plan = chosen
    if (not moving and np.array_equal(best_h, np.asarray(throw.h))
            and best_branch == throw.release.ik_candidate):
        return throw
    stats = SolverStats(method="SQP + cycle SLSQP", seed=options.seed,
                        starts=throw.solver.starts + len(starts),
                        iterations=throw.solver.iterations,
                        evaluations=throw.solver.evaluations + evaluations,
                        wall_time_s=throw.solver.wall_time_s, converged=False)
    return replace(plan, solver=stats,
                   reason="feasible: the cycle objective's best from the free-start throw, the "
                          "best global samples on every IK slot and SLSQP on them")


def _paths_clear(plan: ThrowPlan, start, end, limits, motions, collisions) -> bool:
    """Whether the approach to ``plan`` and its return clear the scene and the arm,
    screened at ``SCREEN_RATE_HZ`` (boxes padded for that step)."""
    legs = [_row(leg) for leg in _legs(plan.spline, start, end) if leg is not None]
    for leg in legs:
        trajectory = motions.between(*leg)
        if trajectory is None:
            return False
        t, q, _, _ = _sample(trajectory, SCREEN_RATE_HZ)
        if not collisions.check_path(t, q, limits.velocity).collision_free:
            return False
    return True


def _quick_model(model: ThrowModelOptions) -> ThrowModelOptions:
    """The quick-current model of the local stage (as the planner's)."""
    return replace(model, current_check="quick")


def _assemble(robot, throw, start, end, objective, collisions, rate_hz, began):
    gravity = throw.gravity_m_s2
    if not throw.found:
        empty = CycleSamples(np.zeros(0), np.zeros((0, 6)), np.zeros((0, 6)), np.zeros((0, 6)),
                             np.zeros((0, 6)))
        return CyclePlan(throw, start, end, (), 0.0, 0.0, objective, math.inf, empty,
                         {"drive": -math.inf}, None, time.perf_counter() - began)
    limits = _limits(robot, throw.acceleration_limit_rad_s2)
    h_a = float(throw.spline.accel_duration_s[0])
    h_b = float(throw.spline.decel_duration_s[0])
    there, back_leg = _legs(throw.spline, start, end)
    # A moving target's throw starts at its delay: the approach is stretched to it.
    delay = throw.target_motion.delay_s if throw.target_motion is not None else None
    approach, approach_scale, a_samples = _segment_with_load(
        robot, limits, gravity, _row(there), rate_hz, minimum_duration_s=delay)
    if approach is None:
        raise InputError("Ruckig finds no approach from the start state to the throw",
                         field="start", value=start.q_rad.tolist())
    parts = [a_samples]
    t_a = float(approach.duration)
    traj = throw.trajectory
    throw_load = robot.drive_load_of(traj.qd_rad_s, traj.joint_torque_nm)
    parts.append((traj.t_s + t_a, traj.q_rad, traj.qd_rad_s, traj.qdd_rad_s2, throw_load))
    segments = [Segment("approach", 0.0, t_a), Segment("throw", t_a, t_a + h_a + h_b)]
    return_scale = 1.0
    if end is not None:
        back, return_scale, r_samples = _segment_with_load(
            robot, limits, gravity, _row(back_leg), rate_hz)
        if back is None:
            raise InputError("Ruckig finds no return from the throw to the end state",
                             field="end", value=end.q_rad.tolist())
        t0 = t_a + h_a + h_b
        t, q, qd, qdd, load = r_samples
        parts.append((t + t0, q, qd, qdd, load))
        segments.append(Segment("return", t0, t0 + float(back.duration)))
    # Joints appear twice (end of one part, start of the next): keep the later part's.
    pieces = [[], [], [], [], []]
    for k, part in enumerate(parts):
        cut = 1 if k < len(parts) - 1 else 0
        for i in range(5):
            pieces[i].append(part[i][:len(part[i]) - cut])
    samples = CycleSamples(*(np.concatenate(p) for p in pieces))
    low, high = robot.position_lower_rad, robot.position_upper_rad
    margins = {
        "position": float(np.min(np.minimum(samples.q_rad - low, high - samples.q_rad)
                                 / (high - low))),
        "velocity": float(np.min(1.0 - np.abs(samples.qd_rad_s) / robot.velocity_limit_rad_s)),
        "acceleration": float(np.min(1.0 - np.abs(samples.qdd_rad_s2)
                                     / throw.acceleration_limit_rad_s2)),
        "drive": float(np.min(1.0 - samples.drive_load / robot.drive_load.limit)),
    }
    if delay is not None:
        # The throw was aimed for a start at ``delay``: an approach that takes longer
        # (not expected after the re-timing) would have the target gone by, s.
        margins["catch_timing_s"] = -abs(t_a - delay) if abs(t_a - delay) > 1e-9 else 0.0
    collision = None
    if collisions is not None:
        # Every ``stride``-th sample: boxes padded for that step prove the path between
        # them as well (the sampling argument of the throw's sweep), at a quarter the cost.
        bound = robot.velocity_limit_rad_s
        stride = max(int(round(rate_hz / SCREEN_RATE_HZ)), 1)

        def check(samples):
            t, q = samples[0], samples[1]
            keep = np.unique(np.r_[np.arange(0, len(t), stride), len(t) - 1])
            return collisions.check_path(t[keep], q[keep], bound)

        reports = [check(a_samples)]
        if end is not None:
            reports.append(check(r_samples))
        collision = min(reports, key=lambda r: r.min_clearance_m)
    k_t = throw.weights.k_time
    cycle_value = throw.objective.total + k_t * (segments[-1].t_end_s - (h_a + h_b))
    return CyclePlan(throw, start, end, tuple(segments), approach_scale, return_scale,
                     objective, cycle_value, samples, margins, collision,
                     time.perf_counter() - began)


def cycle_to_dict(cycle: CyclePlan) -> dict:
    """The cycle as the plan file's ``cycle`` section (SI units, radians)."""
    samples = cycle.samples
    collision = None
    if cycle.collision is not None:
        from throwplan.plan.io import collision_to_dict

        collision = collision_to_dict(cycle.collision)
    return {
        "start": {"q": cycle.start.q_rad.tolist(), "qd": cycle.start.qd_rad_s.tolist()},
        "end": ({"q": cycle.end.q_rad.tolist(), "qd": cycle.end.qd_rad_s.tolist()}
                if cycle.end is not None else None),
        "objective": str(cycle.objective), "cycle_objective": cycle.cycle_objective,
        "cycle_time_s": cycle.cycle_time_s,
        "segments": [s._asdict() for s in cycle.segments],
        "limit_scales": {"approach": cycle.approach_limit_scale,
                         "return": cycle.return_limit_scale},
        "margins": cycle.margins, "found": cycle.found, "collision": collision,
        "samples": {"t": samples.t_s.tolist(), "q": samples.q_rad.tolist(),
                    "qd": samples.qd_rad_s.tolist(), "qdd": samples.qdd_rad_s2.tolist(),
                    "drive_load": samples.drive_load.tolist()},
    }


def cycle_csv_text(cycle: CyclePlan) -> str:
    """One row per cycle sample: t, the segment's name, q, qd, qdd and the drive load."""
    import csv
    import io

    samples = cycle.samples
    unit = "a" if cycle.throw.robot.drive_load.unit == "A" else "nm"
    header = (["t_s", "segment"] + [f"q{j}_rad" for j in range(1, 7)]
              + [f"qd{j}_rad_s" for j in range(1, 7)]
              + [f"qdd{j}_rad_s2" for j in range(1, 7)]
              + [f"drive{j}_load_{unit}" for j in range(1, 7)])
    names = np.empty(samples.t_s.size, dtype=object)
    for segment in cycle.segments:
        names[(samples.t_s >= segment.t_start_s - 1e-12)] = segment.name
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    values = np.column_stack([samples.q_rad, samples.qd_rad_s, samples.qdd_rad_s2,
                              samples.drive_load])
    for t, name, row in zip(samples.t_s, names, values):
        writer.writerow([repr(float(t)), name] + [repr(float(v)) for v in row])
    return buffer.getvalue()
