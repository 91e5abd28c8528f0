"""Optimal throw planning: a batched global stage, then SQP to a KKT point.

The problem is the paper's: minimise J(h) subject to U(h) >= 0 and h_min <= h <= h_max.

1. **Global stage** (the paper's random multi-start, done on a batch): evaluate
   ``global_samples`` seeded uniform samples of the box at once, plus any warm starts
   (the caller's, or else the arm's built-in azimuth table's best-known throws of the
   target's radius and height turned to its azimuth: :mod:`throwplan.plan.continuation`);
   rank them (feasible by objective, the rest by summed violation; the table's starts
   ahead of the samples, each moved first onto its IK slot's reach where that slot does
   not reach it at the target).
2. **Local stage**: SQP (:mod:`throwplan.plan.sqp`, compiled; SciPy's SLSQP takes over
   where it stops unconverged) from the ``local_starts`` best-ranked samples, on h scaled to the
   unit box, with gradients of J and U by forward differences computed as one batch of
   eight evaluations per iterate (a point the line search rejects costs one). Each run
   stays on the IK candidate slot chosen at its start
   (``ThrowProblem.evaluate(h, branch=...)``): the lowest-current choice switches
   branches inside a run, and J and U jump there. Both stages use the paper's quick
   current check, which is four times cheaper; the optimiser asks every constraint for a margin of
   ``safety_margin`` and the currents for ``current_safety_margin`` (above the stated
   accuracy of the sampled whole-motion maximum), so the returned plan holds with zero
   tolerance under the dense re-check.
3. **Acceptance** under the whole-motion current check: a local result that fails it is
   polished by SQP on the whole-motion model.
4. **Collisions** (:mod:`throwplan.collision`): a feasible local result whose arm, scene or
   ball collides is discarded and the next-ranked start tried, as the paper does; when
   every optimum collides, SciPy's SLSQP restarts from the best one with the throw's clearance as
   an extra constraint (and once more from its end, J scaled down and the margins
   widened, where that run's end is not a throw); when an optimum cheaper than the best
   throw collides, one clearance-constrained run from the best throw looks for the
   cheapest throw on the clearance's boundary. The best feasible, collision-free result
   wins; if its run stopped
   early, one more run from it (quick model, then the whole-motion check) either
   certifies it (status "optimal", a KKT point) or leaves it "feasible". A search whose
   every optimum collides is run once more on another seed's samples
   (``PlannerOptions.second_rounds``).

The method is SLSQP's. ``bench/bench_planner.py --compare-solvers`` runs the local stage
from the same starts with the compiled SQP, SciPy's SLSQP and trust-constr: the compiled
SQP reaches the same optima as often, an order of magnitude faster than SciPy's SLSQP
and two faster than trust-constr (the figures: docs/benchmarks.md).
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import NamedTuple

import numpy as np

from throwplan._arrays import read_only
from throwplan._threads import single_threaded_blas
from throwplan.collision import CollisionModel, CollisionReport, Scene, collision_model, load_scene
from throwplan.collision.sat import sphere_box_separation
from throwplan.errors import InputError, UnsupportedKinematicsError
from throwplan.plan.continuation import AzimuthTable, builtin_table, require_table_of
from throwplan.plan.result import (
    ACTIVE_MARGIN,
    ObjectiveTerms,
    PlanStatus,
    check_rate,
    ReleaseState,
    SolverStats,
    ThrowPlan,
    constraint_names_below,
    margins_of,
)
from throwplan.plan.sqp import PLATEAU_VIOLATION, SqpResult, SqpStatus, solve_sqp
from throwplan.robot import Robot, load_robot
from throwplan.throw import (
    H_NAMES,
    ObjectiveWeights,
    ReleaseBounds,
    ReleaseVector,
    ThrowEvaluation,
    ThrowModelOptions,
    ThrowProblem,
)
from throwplan.throw.ball import Air, Ball
from throwplan.throw.layout import KernelStatus
from throwplan.throw.drop import drop_release_vectors
from throwplan.throw.model import problem_for
from throwplan.throw.reach import provably_unreachable, unreachable_reason
from throwplan.throw.release_window import ReleaseWindow, check_window
from throwplan.throw.target import STILL, TargetMotion

PAPER_TARGET_M = np.array([1.0, 1.0, -1.0])
"""The paper's target (Section VI.A)."""

CLEARANCE_SCALE_M = 0.05
"""Clearance that counts as a margin of 1 when collision joins the constraints."""
SLSQP_ITERATIONS = 30
"""Default iteration limit of SLSQP's hand-overs (``PlannerOptions.slsqp_iterations``)."""
# Why 30: of 228 hand-overs on 240 seeded targets (powercube6 in bench_optimality.py's
# region, ur5 in bench_planner.py's and bench_no_throw.py's), 111 converged, 81 of them
# within 30 iterations, while 45 ran past 30 without converging, 14 to the limit of 100.
# At 30, no plan of bench_options.py's 900 powercube6 and ur5 targets was lost, 2 were
# better and 1 worse by more than 0.1 %; at 20, one of 150 powercube6 targets of
# bench_optimality.py's region was lost (docs/benchmarks.md).


@dataclass(frozen=True)
class PlannerOptions:
    """Options of :func:`plan_throw`.

    Attributes:
        seed: Seed of the global stage; equal seeds give equal plans.
        global_samples: Uniform samples of the h box evaluated in the global stage.
        local_starts: Local optimisations started from the best-ranked samples.
        max_iterations: SQP iteration limit per start.
        tolerance: SQP's convergence tolerance on the objective change and the summed
            violation (SLSQP's ftol).
        finite_difference_step: Forward-difference step on the unit-scaled h.
        safety_margin: Normalised margin every constraint must keep during optimisation.
        current_safety_margin: Margin the current constraints must keep (>= the sampled
            maximum's accuracy, 0.75 %).
        rate_hz: Sampling rate of the returned trajectory.
        check_collisions: Make a collision-free throw (arm, scene and ball) part of
            feasibility.
        collision_fallback_starts: Extra local starts tried when the optima collide.
        restart_samples: Fresh global samples drawn when every start failed (0: none).
        restart_starts: Local starts from those, at most.
        start_separation: Smallest max-norm distance, on the unit-scaled h box, between
            two local starts (so that they explore different basins).
        clearance_pad_m: Box padding (sampling step) of the clearance constraint used to
            steer a colliding optimum out of collision.
        model: Options of the throw model used for the local stage and the final check.
        screened_branches: The best throw's pose on each other IK slot (J there within
            ``BRANCH_SWEEP_RATIO`` of the best) gets a short SQP run of
            ``BRANCH_SCREEN_ITERATIONS``; this many of those ends, the best first, go on
            with full local runs (0: none). The same release pose on another branch has
            other joint rates and often a better optimum nearby (docs/benchmarks.md).
        azimuth_table: Start from the arm's built-in azimuth table where one is built for
            the problem (the built-in arm in its built-in scene, default weights and
            bounds; a drag-free throw to a still target, without caller's warm starts):
            its best-known throws of the target's (radius, height), turned to the target's
            azimuth, are the first local starts, ahead of the global samples
            (:func:`~throwplan.plan.continuation.builtin_table`).
        mirror_branches: Also optimise the best throw's pose on its other IK branches
            (slots whose J there is within ``BRANCH_SWEEP_RATIO`` of the best): more often
            the best-known throw, at a longer planning time (docs/benchmarks.md).
        time_limit_s: Wall time after which no further local start is begun (None: no
            limit). The limit is checked between starts, so a plan may overrun it by one
            local run; the best throw found by then is returned, or, without one, the
            closest partial solution with ``solver.time_limit_reached``.
        release_window: Plan a throw robust to the release instant
            (:class:`~throwplan.throw.release_window.ReleaseWindow`: every release within
            +-J of h_a lands within E of the target). Without such a throw the plan is the
            best nominal one, with its window checked (``plan.release_window.met`` False).
        slsqp_fallback_violation: Largest summed normalised violation of U at which a
            compiled SQP run that reached its iteration limit is handed to SciPy's SLSQP
            (inf: always). A run stopped that far from feasible is rarely rescued, and the
            rescue is the slowest part of a plan that makes many such runs, a "no" above
            all (docs/benchmarks.md; a 7R arm's held-value refinement caps it lower:
            :mod:`throwplan.plan.redundant`).
        slsqp_iterations: Iteration limit of SciPy's SLSQP where it continues a compiled
            run (the clearance-constrained rescue of a colliding optimum keeps its own).
            Most hand-overs that converge do so within 30 iterations; many of the others
            ran on to the limit, the slowest runs of a plan (docs/benchmarks.md).
        stall_violation: Summed normalised violation of U above which a compiled SQP run
            whose violation stops falling (by less than 10 % over 10 iterations) ends
            there, as far from feasible (inf, the default: every run gets its whole
            iteration limit). :data:`throwplan.plan.sqp.STALL_VIOLATION` makes a "no"
            faster and kept the plans of powercube6 and ur5 on the benchmarks, but
            changes a few of the Panda's, whose runs can leave a plateau late
            (docs/benchmarks.md).
        plateau_violation: Summed normalised violation of U above which a compiled SQP
            run that stands still ends there (neither its violation nor its objective
            moved by more than 1 % over each of its last two 10-iteration windows: an
            infeasible stationary point), without SLSQP's rescue (inf: never), which never
            made a throw from such a point on the benchmarks. The default,
            :data:`throwplan.plan.sqp.PLATEAU_VIOLATION`, makes a "no" much faster; it
            changes a few plans, through the later decisions of a plan that look at the
            violation its runs end at (a 7R arm's light plans above all;
            docs/benchmarks.md).
        second_rounds: When the search found no throw but its optima only collide (the
            closest partial solution fails collision constraints only, no proof), it is
            run again up to this many times on another seed's samples (derived from
            ``seed``), without the azimuth table, whose starts it has run (0: never). A
            cheap basin whose optimum collides draws the starts of one sample set; another
            set's often reach the throw beside it (docs/benchmarks.md, "Session 29"). The
            plan's ``solver.rounds`` counts the searches.
    """

    seed: int = 0
    global_samples: int = 4000
    local_starts: int = 3
    max_iterations: int = 100
    tolerance: float = 1e-6
    finite_difference_step: float = 1e-7
    safety_margin: float = 1e-6
    current_safety_margin: float = 0.01
    rate_hz: float = 1000.0
    check_collisions: bool = True
    collision_fallback_starts: int = 20
    restart_samples: int = 4000
    restart_starts: int = 3
    start_separation: float = 0.25
    clearance_pad_m: float = 0.02
    model: ThrowModelOptions = field(default_factory=ThrowModelOptions)
    screened_branches: int = 2
    mirror_branches: bool = False
    azimuth_table: bool = True
    time_limit_s: float | None = None
    release_window: ReleaseWindow | None = None
    slsqp_fallback_violation: float = 1.0
    slsqp_iterations: int = SLSQP_ITERATIONS
    stall_violation: float = math.inf
    plateau_violation: float = PLATEAU_VIOLATION
    second_rounds: int = 1

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.generic) and not isinstance(value, np.bool_):
                object.__setattr__(self, f.name, value.item())  # numpy scalars are numbers
        for name, minimum, maximum in (("global_samples", 1, 10_000_000),
                                       ("local_starts", 1, 10_000),
                                       ("max_iterations", 1, 100_000),
                                       ("slsqp_iterations", 1, 100_000),
                                       ("collision_fallback_starts", 0, 10_000),
                                       ("restart_samples", 0, 10_000_000),
                                       ("restart_starts", 0, 10_000),
                                       ("screened_branches", 0, 10_000),
                                       ("second_rounds", 0, 100)):
            # The maxima bound the memory a plan can take: 10^7 samples of h are 640 MB.
            value = getattr(self, name)
            if not (isinstance(value, int) and not isinstance(value, bool)
                    and minimum <= value <= maximum):
                raise InputError(f"{name} = {value!r}; it must be an integer in [{minimum}, "
                                 f"{maximum}]", field=name, value=value,
                                 allowed=f"[{minimum}, {maximum}]")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise InputError(f"seed = {self.seed!r}; it must be an integer >= 0")
        for name in ("tolerance", "finite_difference_step"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InputError(f"{name} = {value!r}; it must be a finite number > 0")
        check_rate(self.rate_hz)
        for name, meaning in (("slsqp_fallback_violation", "inf: always"),
                              ("stall_violation", "inf: never"),
                              ("plateau_violation", "inf: never")):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and not isinstance(value, bool)
                    and value >= 0.0):
                raise InputError(f"{name} = {value!r}; it must be a number >= 0 ({meaning})",
                                 field=name, value=value, allowed=">= 0 or inf")
        for name in ("mirror_branches", "azimuth_table"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(f"{name} = {getattr(self, name)!r}; it must be True or False",
                                 field=name, value=getattr(self, name))
        limit = self.time_limit_s
        if limit is not None and not (isinstance(limit, (int, float))
                                      and not isinstance(limit, bool)
                                      and math.isfinite(limit) and 0.0 < limit <= 3600.0):
            raise InputError(f"time_limit_s = {limit!r}; it must be None or in (0, 3600] s",
                             field="time_limit_s", value=limit, allowed="None or (0, 3600]")
        if self.release_window is not None and not isinstance(self.release_window,
                                                              ReleaseWindow):
            raise InputError(f"release_window = {self.release_window!r}; allowed: None or a "
                             "ReleaseWindow(jitter_s, tolerance_m)", field="release_window",
                             value=self.release_window)
        for name in ("safety_margin", "current_safety_margin"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0 <= value < 0.5):
                raise InputError(f"{name} = {value!r}; it must be in [0, 0.5)")


@dataclass
class _LocalResult:
    h: np.ndarray
    converged: bool
    iterations: int
    evaluations: int
    branch: int = -1
    ended_by: SqpStatus | None = None
    """The compiled run ended by the stall or the plateau rule
    (``PlannerOptions.stall_violation``, ``plateau_violation``): SqpStatus.STALLED or
    SqpStatus.PLATEAU."""


class _ScaledProblem:
    """J and U on the unit box, on one IK candidate slot, with batched finite-difference
    gradients (forward, backward on the upper face of the box) and a cache.

    A point the line search tries costs one evaluation; only a point whose derivatives
    SLSQP asks for costs the eight more of its differences.

    With a collision model, U gains one column: the throw's minimum clearance over
    CLEARANCE_SCALE_M (-1 where the release state cannot be evaluated).
    """

    def __init__(self, problem: ThrowProblem, options: PlannerOptions,
                 collisions: CollisionModel | None = None, branch: int = -1):
        self.problem = problem
        self.collisions = collisions
        self.branch = branch
        self.lower = problem.bounds.lower
        self.scale = problem.bounds.upper - problem.bounds.lower
        self.step = options.finite_difference_step
        layout = problem.layout
        required = np.full(layout.width, options.safety_margin)
        required[layout.group(layout.drive)] = options.current_safety_margin
        required[layout.supply_current] = options.current_safety_margin
        if collisions is not None:
            required = np.append(required, options.safety_margin)
        self.required = required
        self.reach_column = layout.reach
        self.evaluations = 0
        self._point_key = self._derivative_key = None
        self._point_value = self._derivative_value = None

    def h_of(self, x: np.ndarray) -> np.ndarray:
        return self.lower + np.clip(x, 0.0, 1.0) * self.scale

    def x_of(self, h: np.ndarray) -> np.ndarray:
        """h on the unit box, clipped into it."""
        return np.clip((h - self.lower) / self.scale, 0.0, 1.0)

    def compiled_run(self, x0: np.ndarray, options: PlannerOptions,
                     max_iterations: int, first_step: float = math.inf) -> SqpResult:
        """The compiled SQP (no collision model) from x0 on this slot, with ``options``'
        step, tolerance, stall and plateau rules and the run's first step bounded by
        ``first_step`` (:func:`~throwplan.plan.sqp.solve_sqp`)."""
        with single_threaded_blas():
            return solve_sqp(self.problem, x0, self.required, self.branch,
                             options.finite_difference_step, max_iterations,
                             options.tolerance, options.stall_violation,
                             options.plateau_violation, first_step)

    def _values(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """J (M,) and U - required (M, G) at unit-box points (M, 8)."""
        if self.collisions is None:
            f, c = self.problem.objective_and_constraints(self.h_of(points), self.branch)
        else:
            evaluation = self.problem.evaluate(self.h_of(points), self.branch)
            clearance = np.full(len(points), -1.0)
            for k in np.flatnonzero(evaluation.status == KernelStatus.OK):
                report = _check_collisions(self.collisions, self.problem, evaluation, k)
                clearance[k] = min(report.min_clearance_m / CLEARANCE_SCALE_M, 1.0)
            f = evaluation.objective
            c = np.column_stack([evaluation.constraints, clearance])
        self.evaluations += len(points)
        return f, c - self.required

    def _point(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """J and U - required at x alone: what SLSQP's line search asks for."""
        key = x.tobytes()
        if key != self._point_key:
            f, c = self._values(np.clip(x, 0.0, 1.0)[None])
            self._point_key = key
            self._point_value = (f[0], c[0])
        return self._point_value

    def _derivatives(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Forward differences of J (8,) and U (G, 8) at x, as one batch of eight points."""
        key = x.tobytes()
        if key != self._derivative_key:
            f0, c0 = self._point(x)
            x = np.clip(x, 0.0, 1.0)
            # On the upper face a forward step would be clipped away (a zero derivative).
            step = np.where(x + self.step <= 1.0, self.step, -self.step)
            f, c = self._values(x + np.diag(step))
            # A step across the edge of the reachable set lands on the "not evaluated"
            # values, a jump of order 1 that no derivative has: difference the other way.
            reach = self.reach_column
            if c0[reach] >= -self.required[reach]:
                across = np.flatnonzero(c[:, reach] < -self.required[reach])
                if across.size:
                    step[across] = -step[across]
                    f[across], c[across] = self._values(x + np.diag(step)[across])
            self._derivative_key = key
            self._derivative_value = ((f - f0) / step, ((c - c0).T / step))
        return self._derivative_value

    def objective(self, x):
        return self._point(x)[0]

    def gradient(self, x):
        return self._derivatives(x)[0]

    def constraints(self, x):
        return self._point(x)[1]

    def constraint_jacobian(self, x):
        return self._derivatives(x)[1]


def _local_solve(problem: ThrowProblem, h0: np.ndarray, options: PlannerOptions,
                 collisions: CollisionModel | None = None, branch: int | None = None,
                 first_step: float = math.inf, objective_scale: float = 1.0) -> _LocalResult:
    """SQP from h0 on one IK candidate slot: ``branch``, or the one chosen at h0; the
    compiled run's first step bounded by ``first_step`` (unit box, max-norm); SLSQP's
    objective J times ``objective_scale`` (its convergence test on J unchanged).

    The compiled SQP (:mod:`throwplan.plan.sqp`) runs first; where it stops without
    converging, and for the clearance-constrained problem (the collision model is Python),
    SciPy's SLSQP takes over from its last iterate for at most
    ``options.slsqp_iterations`` (not from an iteration-limited run
    further than ``options.slsqp_fallback_violation`` from feasible, nor from one the stall
    or plateau rule ended, nor from a locally infeasible basin), and the compiled run's
    feasible end is kept where SLSQP's is infeasible or costlier.
    """
    if branch is None:
        branch = int(problem.evaluate(h0).branch[0])
    scaled = _ScaledProblem(problem, options, collisions, branch)
    x0 = scaled.x_of(h0)
    iterations = evaluations = 0
    if collisions is None:
        compiled = scaled.compiled_run(x0, options, options.max_iterations, first_step)
        if compiled.converged:
            return _LocalResult(scaled.h_of(compiled.x), True, compiled.iterations,
                                compiled.evaluations, branch)
        if compiled.status in (SqpStatus.STALLED, SqpStatus.PLATEAU):
            # Far from feasible and no longer getting nearer (options.stall_violation), or
            # infeasible and not moving at all (options.plateau_violation): SLSQP would
            # continue from a locally infeasible basin.
            return _LocalResult(scaled.h_of(compiled.x), False, compiled.iterations,
                                compiled.evaluations, branch, ended_by=compiled.status)
        if compiled.status in (SqpStatus.NO_DESCENT, SqpStatus.QP_FAILED):
            # Stuck where no QP step reduces the violation: a locally infeasible basin,
            # from which SLSQP did not recover on the benchmarks either (bench_planner.py
            # --robot ur5: the same plans, median 22 -> 17 ms; powercube6's 100 plans
            # bitwise equal), so it is not run there. A QP that failed at a feasible
            # point still gets SLSQP.
            _, violation = scaled._point(compiled.x)
            if compiled.status is SqpStatus.NO_DESCENT or np.min(violation) < 0.0:
                return _LocalResult(scaled.h_of(compiled.x), False, compiled.iterations,
                                    compiled.evaluations + 1, branch)
        if (compiled.status is SqpStatus.ITERATION_LIMIT
                and options.slsqp_fallback_violation < math.inf):
            _, violation = scaled._point(compiled.x)
            if float(np.sum(np.maximum(-violation, 0.0))) > options.slsqp_fallback_violation:
                return _LocalResult(scaled.h_of(compiled.x), False, compiled.iterations,
                                    compiled.evaluations + 1, branch)
        x0, iterations, evaluations = compiled.x, compiled.iterations, compiled.evaluations
    # Imported here: SciPy's optimisers cost a quarter of a second to import, and most
    # plans never get here.
    from scipy.optimize import minimize

    k = objective_scale
    with single_threaded_blas():
        result = minimize(
            lambda x: k * scaled.objective(x), x0, jac=lambda x: k * scaled.gradient(x),
            method="SLSQP", bounds=[(0.0, 1.0)] * 8,
            constraints=[{"type": "ineq", "fun": scaled.constraints,
                          "jac": scaled.constraint_jacobian}],
            options={"maxiter": (options.slsqp_iterations if collisions is None
                                 else options.max_iterations),
                     "ftol": options.tolerance * k},
        )
    if collisions is None:
        # SLSQP can leave a feasible iterate for an infeasible or costlier end (10 of 185
        # handovers of 25 Panda throws ended infeasible from a feasible start): the
        # compiled run's end is kept then.
        f_start, c_start = scaled._point(x0)
        f_end, c_end = scaled._point(result.x)
        if np.min(c_start) >= 0.0 and (np.min(c_end) < 0.0 or f_end > f_start):
            return _LocalResult(scaled.h_of(x0), False, iterations + int(result.nit),
                                evaluations + scaled.evaluations, branch)
    return _LocalResult(scaled.h_of(result.x), bool(result.success),
                        iterations + int(result.nit), evaluations + scaled.evaluations, branch)


class _ShortRun(NamedTuple):
    """The end of a short compiled SQP run, ordered feasible first, then by J."""

    violation: float
    objective: float
    branch: int
    h: np.ndarray
    iterations: int
    evaluations: int


def _short_run(problem: ThrowProblem, h0: np.ndarray, options: PlannerOptions, branch: int,
               iterations: int) -> _ShortRun:
    """``iterations`` of the compiled SQP from h0 on ``branch`` (no SLSQP), and where they
    end: its summed violation of U (0: feasible) and J."""
    scaled = _ScaledProblem(problem, options, None, branch)
    run = scaled.compiled_run(scaled.x_of(h0), options, iterations)
    objective, violation = scaled._point(run.x)
    return _ShortRun(float(np.sum(np.maximum(-violation, 0.0))), float(objective), branch,
                     scaled.h_of(run.x), run.iterations, run.evaluations + 1)


def _slots_near(problem: ThrowProblem, h: np.ndarray,
                objective: float) -> list[tuple[int, float]]:
    """The IK slots that reach h within the joint limits with J there within
    ``BRANCH_SWEEP_RATIO`` of ``objective``, with that J, in slot order (the best throw's
    own slot among them: the callers leave it out)."""
    slots = problem.evaluate(np.repeat(h[None], problem.ik.n_candidates, axis=0),
                             np.arange(problem.ik.n_candidates))
    return [(int(slot), float(slots.objective[slot]))
            for slot in np.flatnonzero(slots.status == KernelStatus.OK)
            if float(slots.objective[slot]) <= BRANCH_SWEEP_RATIO * objective]


FLOOR_GAP = 1e-4
"""A search ends at a throw whose J is within this fraction of the least J any release
vector in the bounds can have (``ObjectiveWeights.floor``): no further local start (or,
for a 7R arm, held value) can better it by more. Many near targets take that cheapest
throw (J = 3.8 with the paper's weights and bounds)."""


def at_floor(objective: float, floor: float) -> bool:
    """Whether J = ``objective`` is within ``FLOOR_GAP`` of the ``floor`` no throw goes
    below: nothing can better it by more."""
    return objective - floor <= FLOOR_GAP * abs(objective)


RESOLVE_VIOLATION = 0.25
"""Largest summed normalised violation (quick model) of a local run's end from which the
whole-motion model gets a run of its own (see ``plan_throw``)."""


BRANCH_SWEEP_RATIO = 1.25
"""A slot of the best throw's pose is screened (``PlannerOptions.screened_branches``), or
with ``mirror_branches`` optimised, when its J there is within this factor of the best
(slots further off never won on the benchmark's targets)."""
BRANCH_SCREEN_ITERATIONS = 10
"""Iterations of a screened slot's short SQP run: enough to tell the slots whose optimum
nearby is better from those whose is not."""
TABLE_FIRST_STEP = 0.05
"""Bound on the first step (unit box, max-norm) of a local run from an azimuth table's
start: a neighbouring cell's throw turned to the target is a start inside the basin the
table found, often just outside the target's feasible set, and the first step of an
identity-Hessian SQP (SLSQP's) can leave the basin for another optimum (powercube6, a
target 4 mm beyond its cell's radius: the cell's start ended at 25.85 unbounded, at
24.72 with the bound, the best known 24.73). The value is the best of five measured on
bench_optimality.py's targets (docs/benchmarks.md, "Session 27")."""
RESTART_VIOLATION = 1.0
"""Largest summed normalised violation of the best local run's end (quick model) from
which the restart round still searches other basins (see ``plan_throw``)."""
CLEARANCE_RUN_ITERATIONS = 40
"""Iteration limit of a clearance-constrained run (SciPy's SLSQP with the throw's clearance
in U, its collision model in Python: each iteration costs a batch of collision sweeps)."""
RESCUE_OBJECTIVE_SCALE = 1e-3
"""Factor on J in the second clearance-constrained run of a colliding optimum (see
``plan_throw``): SLSQP's first step, with an identity Hessian, is -grad J subject to the
linearised constraints, and from a colliding optimum it jumped to a corner of the h box
where the throw cannot be evaluated (J ~ 1000), then stalled back at its start (a
powercube6 target whose every optimum collided). Scaled down, the first steps restore the
clearance and BFGS learns J's curvature after (the convergence test scaled alike)."""
RESCUE_SAFETY_MARGIN = 1e-5
"""Margin every constraint must keep in that second run: SLSQP meets its constraints only
to its own accuracy, and the first run's end on an active velocity limit was 1e-6 beyond
it, so not feasible; with 1e-5 asked, an end that accurate is inside."""


TABLE_NEARBY_RADIUS = 0.02
"""Half-width (unit box, max-norm) of the neighbourhood in which a table start its cell's
IK slot does not reach at the target is moved to a point the slot reaches
(:func:`_reach_table_starts`)."""
TABLE_NEARBY_POINTS = 128
"""Points of that neighbourhood evaluated, a fixed design (the same for every seed)."""
_TABLE_NEARBY_DESIGN = read_only(
    np.random.default_rng(0).uniform(-1.0, 1.0, size=(TABLE_NEARBY_POINTS, 8)))


def _reach_table_starts(problem: ThrowProblem, starts: np.ndarray, slots: np.ndarray) -> int:
    """Move each table start (rows of ``starts``, in place) that its cell's IK slot does not
    reach at the target (status not OK there) to the best-ranked of the fixed nearby points
    that slot reaches, where any does; returns the evaluations made.

    A cell's throw turned to the target is a start in the basin of its slot, and it can
    land just outside where that slot reaches the pose (its wrist or elbow branch does not
    exist there): a run on the slot from it stays on the "not evaluated" values until its
    plateau rule ends it (ur5, a target whose one table start held the exhaustive run's
    throw: "no" after 0.8 s; moved, planned at that throw in 20 ms).
    """
    status = problem.evaluate(starts, slots).status
    evaluations = len(starts)
    lower, upper = problem.bounds.lower, problem.bounds.upper
    offsets = TABLE_NEARBY_RADIUS * (upper - lower) * _TABLE_NEARBY_DESIGN
    for i in np.flatnonzero((status != KernelStatus.OK) & (slots >= 0)):
        nearby = np.clip(starts[i] + offsets, lower, upper)
        evaluation = problem.evaluate(nearby, np.full(len(nearby), slots[i]))
        evaluations += len(nearby)
        reached = np.flatnonzero(evaluation.status == KernelStatus.OK)
        if reached.size:
            order, _ = _merit_order(evaluation.objective[reached],
                                    evaluation.constraints[reached])
            starts[i] = nearby[reached[order[0]]]
    return evaluations


def _violation(problem: ThrowProblem, local: _LocalResult) -> float:
    """Summed normalised violation of U at a local run's end, on its IK slot."""
    _, constraints = problem.objective_and_constraints(local.h[None], local.branch)
    return float(np.sum(np.maximum(-constraints[0], 0.0)))


def rank_candidates(problem: ThrowProblem, h: np.ndarray,
                    branch: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Evaluate h (N, 8) (on the IK slots ``branch``, (N,), -1 or None: each chosen as
    ``ThrowProblem.evaluate`` does) and order it: feasible by objective first, then by
    violation.

    Returns:
        (order, summed violation) with order indexing h.
    """
    return _merit_order(*problem.objective_and_constraints(h, branch))


def _merit_order(objective: np.ndarray, constraints: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`rank_candidates`' order and summed violations of evaluated J (N,) and U."""
    violation = np.sum(np.maximum(-constraints, 0.0), axis=1)
    merit = np.where(violation == 0.0, objective, 1e6 + violation)
    return np.argsort(merit, kind="stable"), violation


DROP_CHECKS = 4
"""Most drop candidates a plan checks for collisions (the cheapest feasible ones)."""


class _Drop(NamedTuple):
    """The best drop candidate of a target (None: none holds) and what it cost."""

    local: _LocalResult | None
    objective: float
    evaluations: int


def _drop(problem: ThrowProblem, floor: float, collision_free) -> _Drop:
    """The least-J drop candidate (:func:`~throwplan.throw.drop.drop_release_vectors`)
    feasible over the whole motion and, with ``collision_free`` (a one-row evaluation's
    check) given, collision-free: of the ``DROP_CHECKS`` cheapest feasible ones. It counts
    as converged at the floor (J within FLOOR_GAP of it: nothing is cheaper by more)."""
    candidates = drop_release_vectors(problem.robot.release_centre_m, problem.target_m,
                                      problem.gravity_m_s2, problem.bounds, problem.drag,
                                      problem.target_motion)
    if not len(candidates):
        return _Drop(None, math.inf, 0)
    evaluation = problem.evaluate(candidates)
    feasible = np.flatnonzero(evaluation.feasible)
    cheapest = feasible[np.argsort(evaluation.objective[feasible], kind="stable")]
    for k in cheapest[:DROP_CHECKS]:
        row = evaluation.take(k)
        if collision_free is None or collision_free(row):
            objective = float(row.objective[0])
            return _Drop(_LocalResult(row.h[0].copy(), converged=at_floor(objective, floor),
                                      iterations=0, evaluations=0, branch=int(row.branch[0])),
                         objective, len(candidates))
    return _Drop(None, math.inf, len(candidates))


def _diverse(order: np.ndarray, samples: np.ndarray, lower: np.ndarray, upper: np.ndarray,
             count: int, separation: float, avoid=()):
    """Yield up to count indices from order, each at least ``separation`` (max-norm on the
    unit-scaled box) away from those yielded before and from the points ``avoid`` (h's,
    e.g. the starts already run): starts in different basins."""
    chosen: list[np.ndarray] = [(np.asarray(h) - lower) / (upper - lower) for h in avoid]
    count += len(chosen)
    scaled = (samples - lower) / (upper - lower)
    for index in order:
        if len(chosen) >= count:
            return
        x = scaled[index]
        if all(np.max(np.abs(x - y)) >= separation for y in chosen):
            chosen.append(x)
            yield index


def _check_collisions(model: CollisionModel, problem: ThrowProblem, evaluation: ThrowEvaluation,
                      k: int = 0) -> CollisionReport:
    spline = evaluation.spline()
    return model.check_throw(
        evaluation.q_release_rad[k], evaluation.qd_release_rad_s[k],
        float(spline.accel_duration_s[k]), float(spline.decel_duration_s[k]),
        evaluation.ball_position_m[k], evaluation.ball_velocity_m_s[k],
        float(evaluation.h[k, 5]), problem.catch_point_m(evaluation.h[k]),
        problem.gravity_m_s2, problem.drag,
        problem.ball.radius_m if problem.ball is not None else None)


def no_throw_proof(problem: ThrowProblem, collisions: CollisionModel | None) -> str | None:
    """A reason, proven, why no throw of the problem exists, or None when none is known.

    Two proofs, each exact: the target is beyond the ball speed bound of
    :mod:`throwplan.throw.reach` for every flight time within the bounds; or (with a
    collision model) the target lies deeper than two ball radii inside an obstacle, where
    the ball cannot get without touching it (the flight is checked against obstacles until
    the ball is within two radii of the target). Both are of a still target: for a moving
    one (whose catch point depends on the throw) none is made.
    """
    if problem.target_motion.moving:
        return None
    robot, target = problem.robot, problem.target_m
    # The speed bound's proof is of the drag-free flight; with drag it is not made.
    if problem.drag.steps == 0 and provably_unreachable(robot, target, problem.bounds,
                                                        problem.gravity_m_s2)[0]:
        return (f"out of reach: {unreachable_reason(robot, problem.bounds)} gets to "
                f"{np.round(target, 4).tolist()} m")
    if collisions is not None and collisions.obstacle_names:
        n = len(collisions.obstacle_names)
        depth = sphere_box_separation(np.repeat(target[None], n, axis=0), np.zeros(n),
                                      collisions.obstacle_centre, collisions.obstacle_rotation,
                                      collisions.obstacle_half)
        inside = int(np.argmin(depth))
        if depth[inside] < -2.0 * collisions.ball_radius_m:
            return (f"the target {np.round(target, 4).tolist()} m is inside obstacle "
                    f"'{collisions.obstacle_names[inside]}' of scene '{collisions.scene.name}' "
                    f"({-depth[inside]:.3f} m deep; the ball, of radius "
                    f"{collisions.ball_radius_m:g} m, cannot get there)")
        below = _slab_between(problem, collisions)
        if below is not None:
            return (f"the target {np.round(target, 4).tolist()} m is below obstacle "
                    f"'{below}' of scene '{collisions.scene.name}', every release point "
                    "above it: the ball would have to pass through it")
    return None


def _slab_between(problem: ThrowProblem, collisions: CollisionModel) -> str | None:
    """The name of an axis-aligned obstacle that every throw's ball would pass through.

    Under vertical gravity the ball's horizontal path is the straight segment from the
    release point to the target. When every admissible release point (within r_max of the
    release centre) lies above the box, the target more than two ball radii below it (the
    flight is checked until then), and both inside its horizontal footprint (a convex
    set, so the whole segment is), the ball's centre crosses the box's height inside it.
    """
    gravity = problem.gravity_m_s2
    if not (gravity[0] == 0.0 and gravity[1] == 0.0 and gravity[2] < 0.0):
        return None
    radius = collisions.ball_radius_m
    centre, target = problem.robot.release_centre_m, problem.target_m
    r_max = problem.bounds.upper[2]
    for k, name in enumerate(collisions.obstacle_names):
        if not np.allclose(collisions.obstacle_rotation[k], np.eye(3), rtol=0.0, atol=1e-12):
            continue
        c, half = collisions.obstacle_centre[k], collisions.obstacle_half[k]
        releases_above = (centre[2] - r_max - radius > c[2] + half[2]
                          and all(abs(centre[i] - c[i]) + r_max <= half[i] for i in (0, 1)))
        target_below = (target[2] < c[2] - half[2] - 2.0 * radius
                        and all(abs(target[i] - c[i]) <= half[i] for i in (0, 1)))
        if releases_above and target_below:
            return name
    return None


def _coerce_inputs(robot, options, scene) -> tuple[Robot, PlannerOptions, Scene | None]:
    """The robot, options and scene from the forms a caller naturally has: a Robot or a
    built-in name or file; PlannerOptions, None or a mapping of its fields; a Scene, None
    or a built-in name or file."""
    if isinstance(robot, (str, Path)):
        robot = load_robot(robot)
    elif not isinstance(robot, Robot):
        raise InputError(f"robot must be a Robot, a built-in name or a file, got "
                         f"{type(robot).__name__}", field="robot", value=robot)
    if options is None:
        options = PlannerOptions()
    elif isinstance(options, dict):
        known = {f.name for f in fields(PlannerOptions)}
        unknown = sorted(set(options) - known)
        if unknown:
            raise InputError(f"options has unknown fields {unknown}; allowed: "
                             f"{', '.join(sorted(known))}", field="options", value=unknown)
        options = PlannerOptions(**options)
    elif not isinstance(options, PlannerOptions):
        raise InputError(f"options must be PlannerOptions or a mapping of its fields, got "
                         f"{type(options).__name__}", field="options", value=options)
    if isinstance(scene, (str, Path)):
        scene = load_scene(scene)
    elif scene is not None and not isinstance(scene, Scene):
        raise InputError(f"scene must be a Scene, a built-in name or a file, got "
                         f"{type(scene).__name__}", field="scene", value=scene)
    return robot, options, scene


def plan_throw(robot: Robot | str, target_m=PAPER_TARGET_M, weights: ObjectiveWeights | None = None,
               options: PlannerOptions | None = None, bounds: ReleaseBounds | None = None,
               warm_starts: np.ndarray | None = None, scene: Scene | None = None,
               warm_branch: np.ndarray | None = None, ball: Ball | str | None = None,
               air: Air | None = None, target_velocity_m_s=None, start=None,
               end=None, table: AzimuthTable | None = None):
    """Plan an optimal, collision-free throw of the ball to target_m.

    Args:
        robot: The arm, or a built-in robot name or description file.
        target_m: Target point in the base frame, (3,).
        weights: Objective weights (paper's defaults): ObjectiveWeights, (k_T, k_B, k_J)
            or a mapping of those names.
        options: Planner options, or a mapping of their fields.
        bounds: Box bounds on h (paper's defaults).
        warm_starts: Release vectors (M, 8) to rank alongside the global samples, e.g.
            from a knowledge base of earlier solutions.
        scene: Obstacles, or a built-in scene name or file (default: the built-in
            ``floor``); used when
            ``options.check_collisions``.
        warm_branch: IK candidate slot of each warm start (M,) (-1: choose), as stored
            with them (``ThrowPlan.release.ik_candidate``).
        ball: The thrown ball (:class:`~throwplan.throw.ball.Ball`, a built-in name such as
            ``"tennis"`` or a ball file); with drag the release velocity lands it through
            the air, and the collision checks give it its radius. None: the paper's
            drag-free point ball.
        air: The air of the ball's drag (default: 20 degC at sea level).
        target_velocity_m_s: The target's velocity (3,) m/s (a conveyor), or a
            :class:`~throwplan.throw.target.TargetMotion`: ``target_m`` is where it is
            when the throw starts, and the ball is caught where it is when the ball gets
            there (``plan.target_m``). None: a still target.
        start, end: Where the arm is and where it returns to
            (:class:`~throwplan.plan.cycle.JointState`): the plan is then the whole
            pick-and-throw cycle, approach, throw and return, on the cycle objective
            (:func:`~throwplan.plan.cycle.plan_cycle`, which takes its further options;
            drag-free, without bounds, warm starts or a release window).
        table: An azimuth table of this problem (``throwplan table build``; the same arm,
            scene, weights and bounds): its starts for the target, each on its cell's IK
            slot, begin the search as a built-in arm's own table's do (whatever
            ``options.azimuth_table``, which governs the built-in table only). A 6R arm's
            drag-free throw to a still target, without warm starts, a release window or a
            cycle.

    Returns:
        A ThrowPlan; check ``plan.found`` (status "optimal" or "feasible"). With
        ``start``: a :class:`~throwplan.plan.cycle.CyclePlan` (its ``throw`` the ThrowPlan,
        ``found`` whether the whole cycle holds). For a 7R arm: the throw with one joint
        held, searched over where (:mod:`throwplan.plan.redundant`; ``plan.held_joint``,
        ``plan.robot`` the 6R arm of the other joints).
    """
    if isinstance(robot, (str, Path)):
        robot = load_robot(robot)
    if isinstance(robot, Robot) and robot.redundant:
        if table is not None:
            raise UnsupportedKinematicsError(
                f"robot '{robot.name}' has 7 joints; an azimuth table is of a 6R arm's "
                "problem: drop table=", field="table", value=robot.n_joints,
                allowed="6R arms")
        if start is not None or end is not None or warm_branch is not None:
            raise UnsupportedKinematicsError(
                f"robot '{robot.name}' has 7 joints; its throws are planned from rest, "
                "without start=, end= or warm_branch= (cycles take 6R arms only)",
                field="start", value=robot.n_joints, allowed="6R arms")
        from throwplan.plan.redundant import plan_held

        _, held_options, held_scene = _coerce_inputs(robot, options, scene)

        def plan_6r(arm, warm, caps):
            warm = (warm if warm_starts is None else
                    np.asarray(warm_starts) if warm is None else np.vstack([warm_starts, warm]))
            capped = {name: min(cap, getattr(held_options, name)
                                if getattr(held_options, name) is not None else math.inf)
                      for name, cap in caps.items()}
            return plan_throw(arm, target_m, weights, replace(held_options, **capped), bounds,
                              warm, held_scene, None, ball, air, target_velocity_m_s)

        # The least J any release vector can have ends the held-value search early.
        floor = (ObjectiveWeights.coerce(weights).floor(
            bounds if bounds is not None else ReleaseBounds.for_robot(robot))
            if bounds is None or isinstance(bounds, ReleaseBounds) else -math.inf)
        return plan_held(robot, target_m, plan_6r, objective_floor=floor)
    if start is not None or end is not None:
        from throwplan.plan.cycle import plan_cycle

        given = [name for name, value in (("bounds", bounds), ("warm_starts", warm_starts),
                                          ("ball", ball), ("air", air), ("table", table))
                 if value is not None]
        if given or start is None:
            raise InputError(f"a cycle (start= given) is planned drag-free with the default "
                             f"bounds and without warm starts; drop {', '.join(given)}"
                             if given else "end= needs start= (the cycle's start state)",
                             field="start", value=given or None)
        return plan_cycle(robot, target_m, start, end, weights=weights, options=options,
                          scene=scene, target_velocity_m_s=target_velocity_m_s)
    robot, options, scene = _coerce_inputs(robot, options, scene)
    motion = TargetMotion.coerce(target_velocity_m_s)
    if options.release_window is None:
        return _search_rounds(robot, target_m, weights, options, bounds, warm_starts, scene,
                              warm_branch, ball, air, motion, table)
    if table is not None:
        raise InputError("a table's starts begin a search without a release window; drop "
                         "table= or the window", field="table", value=table.robot)
    if motion.moving:
        raise InputError("a release window is checked for a still target; plan the moving "
                         "target without one", field="release_window",
                         value=options.release_window)
    return _plan_with_window(robot, target_m, weights, options, bounds, warm_starts, scene,
                             warm_branch, ball, air)


def only_collides(plan: ThrowPlan) -> bool:
    """Whether a plan without a throw has no proof and its closest partial solution fails
    collision constraints only (optima that collide: a near miss)."""
    return (not plan.found and plan.infeasibility_proof is None and bool(plan.failing)
            and all(name.startswith("collision:") for name in plan.failing))


def _search_rounds(robot, target_m, weights, options, bounds, warm_starts, scene, warm_branch,
                   ball, air, motion, table) -> ThrowPlan:
    """:func:`_search`, then, while its answer only collides, up to
    ``options.second_rounds`` searches more on other seeds' samples without the azimuth
    table (the first round has run its starts), within what is left of the time limit;
    the first throw found, or else the first round's closest partial solution, with the
    solver statistics of every round."""
    plan = _search(robot, target_m, weights, options, bounds, warm_starts, scene,
                   warm_branch, ball, air, motion, table)
    first, rounds, limit = plan, 1, options.time_limit_s
    totals = {name: getattr(plan.solver, name)
              for name in ("starts", "iterations", "evaluations", "wall_time_s")}
    while only_collides(plan) and rounds <= options.second_rounds:
        elapsed = totals["wall_time_s"]
        if plan.solver.time_limit_reached or (limit is not None and elapsed >= limit):
            break
        # Another seed of the same stream family, one per round: a plan stays the same for
        # a seed.
        seed = int(np.random.SeedSequence(options.seed, spawn_key=(rounds,))
                   .generate_state(1)[0])
        again = replace(options, seed=seed, azimuth_table=False,
                        time_limit_s=None if limit is None else limit - elapsed)
        plan = _search(robot, target_m, weights, again, bounds, warm_starts, scene,
                       warm_branch, ball, air, motion, None)
        rounds += 1
        for name in totals:
            totals[name] += getattr(plan.solver, name)
    if rounds == 1:
        return plan
    chosen = plan if plan.found else first
    return replace(chosen, solver=replace(
        chosen.solver, seed=options.seed, rounds=rounds, **totals,
        time_limit_reached=plan.solver.time_limit_reached or first.solver.time_limit_reached))


def _plan_with_window(robot, target_m, weights, options, bounds, warm_starts, scene,
                      warm_branch, ball, air) -> ThrowPlan:
    """A throw meeting ``options.release_window``: the nominal plan first, then the search
    with the window's columns in U, the nominal optimum among its warm starts (the window
    tightens a feasible set the nominal search has already found the best of; from random
    starts alone the tighter windows were missed: on the paper's target, windows its own
    optimum meets). Without a throw meeting the window: the nominal plan, its window
    checked, its reason saying so. The solver statistics count both searches."""
    window = options.release_window
    nominal = _search_rounds(robot, target_m, weights, replace(options, release_window=None),
                             bounds, warm_starts, scene, warm_branch, ball, air, STILL, None)
    if not nominal.found:
        return nominal
    warm = np.asarray(nominal.h)[None]
    branches = np.array([nominal.release.ik_candidate], dtype=np.int64)
    if warm_starts is not None:
        given = np.atleast_2d(np.asarray(warm_starts, dtype=float))
        warm = np.vstack([warm, given])
        branches = np.concatenate([branches, np.broadcast_to(
            np.asarray(warm_branch if warm_branch is not None else -1, dtype=np.int64),
            (given.shape[0],))])
    robust = _search(robot, target_m, weights, options, bounds, warm, scene, branches, ball, air)
    both = nominal.solver
    solver = replace(robust.solver, starts=robust.solver.starts + both.starts,
                     iterations=robust.solver.iterations + both.iterations,
                     evaluations=robust.solver.evaluations + both.evaluations,
                     wall_time_s=robust.solver.wall_time_s + both.wall_time_s)
    if robust.found:
        return replace(robust, solver=solver)
    check = check_window(nominal.robot, nominal.spline, nominal.target_m, nominal.gravity_m_s2,
                         window)
    reason = (f"no throw found that lands within {1000 * window.tolerance_m:g} mm for every "
              f"release within +-{1000 * window.jitter_s:g} ms; this nominal throw lands "
              f"within {1000 * check.worst_error_m:.2f} mm over the window; {nominal.reason}")
    return replace(nominal, reason=reason, solver=solver, release_window=check)


def _check_table(table: AzimuthTable, problem: ThrowProblem, scene, callers_starts: bool,
                 motion: TargetMotion) -> None:
    """Refuse a caller's azimuth table that is not of this problem, or given where a table's
    starts are not used (warm starts, a moving target, a ball with drag)."""
    if not isinstance(table, AzimuthTable):
        raise InputError(f"table must be an AzimuthTable (throwplan table build; "
                         f"AzimuthTable.read), got {type(table).__name__}", field="table",
                         value=type(table).__name__, allowed="AzimuthTable")
    for what, given in (("the warm starts", callers_starts),
                        ("the target's velocity", motion.moving),
                        ("the ball's drag", problem.drag.steps != 0)):
        if given:
            raise InputError(f"a table's starts begin a drag-free throw's search to a still "
                             f"target without the caller's warm starts; drop the table or "
                             f"{what}", field="table", value=table.robot, allowed=f"not {what}")
    require_table_of(table, problem.robot, scene, problem.weights, problem.bounds)


def _search(robot, target_m, weights, options, bounds, warm_starts, scene, warm_branch, ball,
            air, motion: TargetMotion = STILL, table: AzimuthTable | None = None) -> ThrowPlan:
    """The planner of :func:`plan_throw` on coerced inputs, with ``options.release_window``
    (if any) as constraints of U, and the caller's azimuth table (if any) instead of the
    built-in one."""
    start_time = time.perf_counter()
    air = air if air is not None else Air()
    window = options.release_window

    def problem_of(model_options, ball_of, window_of) -> ThrowProblem:
        # A still target's problem shares its target-free part with earlier plans of the
        # robot (a 7R search plans the same held arms for every target).
        if window_of is None and not motion.moving:
            return problem_for(robot, target_m, weights=weights, bounds=bounds,
                               options=model_options, ball=ball_of, air=air)
        return ThrowProblem(robot, target_m, weights=weights, bounds=bounds,
                            options=model_options, ball=ball_of, air=air, window=window_of,
                            target_motion=motion)

    problem = problem_of(options.model, ball, window)
    callers_starts = warm_starts is not None
    if table is not None:
        _check_table(table, problem, scene, callers_starts or warm_branch is not None, motion)
    collisions = collision_model(robot, scene) if options.check_collisions else None
    proof = no_throw_proof(problem, collisions)
    if proof is not None:
        # Nothing to search: the answer is a proof, at the cost of one evaluation.
        h = (problem.bounds.lower + problem.bounds.upper) / 2.0
        solver = SolverStats(method="proof", seed=options.seed, starts=0, iterations=0,
                             evaluations=1, wall_time_s=time.perf_counter() - start_time,
                             converged=False)
        return build_plan(problem, h, PlanStatus.INFEASIBLE, proof, solver, options.rate_hz,
                          None, infeasibility_proof=proof)
    quick_options = replace(options.model, current_check="quick")
    quick = problem_of(quick_options, problem.ball, window)
    # The global samples are ranked drag-free even for a ball with drag: they only order
    # the local starts, which then run on the drag model. On 30 seeded powercube6
    # targets this halved the planning time of ranking through the drag flight's Newton
    # solves for as good objectives (pingpong: 4 plans worse by > 0.1 %, 3 better).
    ranking = quick if problem.drag.steps == 0 else problem_of(quick_options, None, None)
    lower, upper = problem.bounds.lower, problem.bounds.upper
    floor = problem.weights.floor(problem.bounds)
    rng = np.random.default_rng(options.seed)

    coarse = (collision_model(robot, collisions.scene, pad_m=options.clearance_pad_m)
              if collisions is not None else None)
    # The clearance-constrained runs' options (the colliding optima's rescue, the boundary).
    clearance_options = replace(options, max_iterations=CLEARANCE_RUN_ITERATIONS)

    fine_reports: dict[tuple[bytes, int], CollisionReport] = {}

    def collision_free(evaluation: ThrowEvaluation) -> bool:
        # Coarsely padded boxes that do not meet are a proof too, at a quarter of the
        # samples; only a throw they cannot clear needs the fine check, whose report the
        # plan then reuses.
        if _check_collisions(coarse, problem, evaluation).collision_free:
            return True
        report = _check_collisions(collisions, problem, evaluation)
        fine_reports[evaluation.h[0].tobytes(), int(evaluation.branch[0])] = report
        return report.collision_free

    # A drop (throwplan.throw.drop) at the floor: no throw is cheaper by more than
    # FLOOR_GAP, so without the caller's warm starts to compete (a plan is never worse
    # than its seed; the table's are only starts) nothing more is searched.
    drop = _drop(problem, floor, collision_free if collisions is not None else None)
    done = drop.local is not None and drop.local.converged and not callers_starts
    n_table, table_slots = 0, np.zeros(0, dtype=np.int64)
    if (not done and table is None and not callers_starts and warm_branch is None
            and options.azimuth_table and window is None and not motion.moving
            and problem.drag.steps == 0):
        table = builtin_table(robot, scene, problem.weights, problem.bounds)
    if not done and table is not None:
        # The arm's best-known throws of this (radius, height), turned to the target's
        # azimuth, start the search (plan/continuation.py; docs/benchmarks.md, "Session 25").
        # (Not the cells' drops: the target's own was checked above.)
        turned = table.candidates_for(problem.target_m, floor_objective=floor)
        warm_starts = turned.h if len(turned.h) else None
        n_table = len(turned.h)
        table_slots = turned.ik_candidate
    samples = rng.uniform(lower, upper, size=(0 if done else options.global_samples, 8))
    n_warm = 0
    if warm_starts is not None:
        warm = np.atleast_2d(np.asarray(warm_starts, dtype=float))
        if warm.ndim != 2 or warm.shape[1] != 8 or not np.all(np.isfinite(warm)):
            raise InputError(f"warm_starts must be finite, shape (M, 8), got {warm.shape}")
        warm = np.clip(warm, lower, upper)
        n_warm = warm.shape[0]
        samples = np.vstack([warm, samples])
    warm_branches = np.full(n_warm, -1, dtype=np.int64)
    if warm_branch is not None:
        warm_branches = np.broadcast_to(np.asarray(warm_branch, dtype=np.int64), (n_warm,))
    if n_table:
        # The table's starts go first, every one of them, ranked among themselves on their
        # cells' IK slots, on which their runs go (docs/benchmarks.md, "Session 27"): a
        # neighbouring cell's throw is seldom feasible as it is at this target, and ranked
        # with the samples it came after every feasible one and went untried ("Session
        # 26"). The samples are ranked only if the search gets to them ("Session 29").
        # A start its cell's slot does not reach here is moved to a nearby point it does
        # (powercube6 700 and ur5/ur10 260 stored targets: 2 and 1 more within 0.1 % of
        # the best known, none lost; bench_optimality.py --robot ur5 --seed 8642: 88 ->
        # 90 %, one "no" fewer; the median unchanged: docs/benchmarks.md, "Session 30").
        ranked = n_table + _reach_table_starts(ranking, samples[:n_table], table_slots)
        order = rank_candidates(ranking, samples[:n_table], table_slots)[0]
    else:
        ranked = samples.shape[0]
        order = (rank_candidates(ranking, samples)[0] if len(samples)
                 else np.zeros(0, np.int64))
    stats = {"evaluations": ranked + drop.evaluations, "iterations": 0,
             "stalled_runs": 0, "plateau_runs": 0, "screened_slots": 0}
    best: _LocalResult | None = drop.local
    best_objective = drop.objective
    colliding: list[tuple[float, _LocalResult]] = []
    seen = [samples[order[0]]] if len(order) else [drop.local.h]

    def consider(local: _LocalResult, evaluation: ThrowEvaluation | None = None) -> None:
        nonlocal best, best_objective
        stats["evaluations"] += local.evaluations + 1
        stats["iterations"] += local.iterations
        seen.append(local.h)
        if evaluation is None:
            evaluation = problem.evaluate(local.h, local.branch)
        if not evaluation.feasible[0]:
            return
        objective = float(evaluation.objective[0])
        local.branch = int(evaluation.branch[0])
        if objective >= best_objective:
            # It cannot win, and the colliding ones are only needed while nothing has won:
            # no collision check.
            return
        if collisions is not None and not collision_free(evaluation):
            colliding.append((objective, local))
            return
        best, best_objective = local, objective

    # The paper's way: a colliding optimum is discarded and the next start tried, up to
    # collision_fallback_starts extra starts.
    limit = options.local_starts + (options.collision_fallback_starts if collisions else 0)
    starts = []
    table_runs = 0  # of the starts, the table's

    deadline = (start_time + options.time_limit_s if options.time_limit_s is not None
                else math.inf)
    timed_out = False

    def out_of_time() -> bool:
        nonlocal timed_out
        timed_out = timed_out or time.perf_counter() >= deadline
        return timed_out

    closest = math.inf  # the smallest quick-model violation a start has ended with

    def local_solve(*args, **kwargs) -> _LocalResult:
        local = _local_solve(*args, **kwargs)
        stats["stalled_runs"] += local.ended_by is SqpStatus.STALLED
        stats["plateau_runs"] += local.ended_by is SqpStatus.PLATEAU
        return local

    def start_from(h0: np.ndarray, branch: int | None = None,
                   first_step: float = math.inf) -> None:
        nonlocal closest
        starts.append(h0)
        local = local_solve(quick, h0, options, branch=branch, first_step=first_step)
        evaluation = problem.evaluate(local.h, local.branch)
        if not evaluation.feasible[0]:
            violation = _violation(quick, local)
            closest = min(closest, violation)
            # The whole-motion model is stricter than the quick one only in its currents:
            # a quick run's throw that is not feasible gets a run on it, unless nothing
            # feasible (colliding or not) has been found yet and the run ended far from
            # feasible even for the quick model (summed violation above
            # RESOLVE_VIOLATION).
            if best is None and not colliding and violation > RESOLVE_VIOLATION:
                consider(local, evaluation)
                return
            # Nor once a throw is found, when the quick run's J already costs at least as
            # much: the run on the whole-motion model (the same J; the currents' maximum
            # over the motion instead of their value at h_a) is there to make that throw
            # feasible, which has never made it cheaper (powercube6, ur5
            # and ur10, 960 stored targets: no plan changed by more than 0.1 %, the
            # median planning time 0.78-0.87 times; docs/benchmarks.md, "Session 29").
            if best is not None and float(evaluation.objective[0]) >= best_objective:
                consider(local, evaluation)
                return
            stats["evaluations"] += local.evaluations + 1
            stats["iterations"] += local.iterations
            local = local_solve(problem, local.h, options, branch=local.branch)
            evaluation = None
        consider(local, evaluation)

    def counted_starts() -> int:
        # The table's runs count among local_starts once they found a throw; until then
        # the samples get local_starts starts of their own.
        return len(starts) - (table_runs if best is None else 0)

    def sample_starts():
        if n_table:
            if best is not None and counted_starts() >= options.local_starts:
                return  # the search ends at the first sample: no need to rank them
            stats["evaluations"] += samples.shape[0] - n_table
            rest = (n_table + rank_candidates(ranking, samples[n_table:])[0]
                    if samples.shape[0] > n_table else np.zeros(0, np.int64))
        else:
            rest = order
        # (kept apart from the table's starts too: ur5 and powercube6, 52 targets whose
        # default plan was a colliding "no": 2 of their 7 throws planned, 1 without)
        yield from _diverse(rest, samples, lower, upper, limit, options.start_separation,
                            avoid=starts)

    for index in itertools.chain(order if n_table else (), sample_starts()):
        # Past local_starts, the fallback starts go on while the optima only collide (the
        # paper's fallback) or a start ended near feasible (a near miss earns the search);
        # a target whose every start ended far from feasible goes to the restart round.
        # On 600 seeded targets of powercube6 and ur5 this lost no plan and cut the time
        # of a "no" by nine tenths (docs/benchmarks.md).
        if index >= n_table and counted_starts() >= options.local_starts and (
                best is not None or not (colliding or closest <= RESOLVE_VIOLATION)):
            break
        if starts and out_of_time():
            break
        if best is not None and at_floor(best_objective, floor):
            break  # no start can better this throw by more than the gap
        if index < n_table:
            # A table's start runs on its cell's IK slot (unknown: the one chosen at the
            # start), its first step bounded (TABLE_FIRST_STEP).
            slot = int(table_slots[index])
            table_runs += 1
            start_from(samples[index], branch=slot if slot >= 0 else None,
                       first_step=TABLE_FIRST_STEP)
        else:
            start_from(samples[index])
    # The fallback starts ran out while the search still wanted more (a near miss): a plan
    # with more of them could differ (the 7R search re-plans its middle value then).
    starts_exhausted = (len(starts) - table_runs >= limit and best is None
                        and bool(colliding or closest <= RESOLVE_VIOLATION))
    # A warm start that is itself feasible competes too (on the slot it was stored with,
    # when known): a plan is never worse than its seed.
    for index in range(n_warm):
        consider(_LocalResult(samples[index], converged=False, iterations=0, evaluations=0,
                              branch=int(warm_branches[index])))
    if best is None and colliding and collisions is not None and not out_of_time():
        # Beyond the paper: the clearance (boxes padded coarsely, which is still a proof)
        # joins U as a smooth constraint, so SQP steers the best colliding optimum out.
        worst = min(colliding, key=lambda item: item[0])[1]
        rescue = local_solve(problem, worst.h, clearance_options, coarse, branch=worst.branch)
        consider(rescue)
        if best is None and not out_of_time():
            # Once more from that run's end (from the colliding optimum again where it ended
            # where the throw cannot be evaluated), J scaled down and the margins widened:
            # the first run's two ways of failing were a first step out of the evaluable set
            # (then it wanders or stalls at its start) and an end a hair outside an active
            # limit (RESCUE_OBJECTIVE_SCALE, RESCUE_SAFETY_MARGIN). On 57 colliding "no"s
            # of powercube6 and ur5 this planned 7 more (2 of them targets other runs had
            # planned), the first run's plans all kept; bench_no_throw.py: powercube6
            # 62 -> 63 planned, ur5 45 -> 48, the "no"s' median unchanged
            # (docs/benchmarks.md, "Session 30").
            careful = replace(clearance_options, safety_margin=max(options.safety_margin,
                                                                   RESCUE_SAFETY_MARGIN))
            evaluable = problem.evaluate(rescue.h, worst.branch).status[0] == KernelStatus.OK
            stats["evaluations"] += 1
            consider(local_solve(problem, rescue.h if evaluable else worst.h, careful, coarse,
                                 branch=worst.branch, objective_scale=RESCUE_OBJECTIVE_SCALE))
    if (best is None and options.restart_samples > 0 and not out_of_time()
            and (colliding or closest <= RESTART_VIOLATION)):
        # Beyond the paper: every start failed, so a fresh batch of global samples (the
        # seeded stream, drawn on) offers the local stage other basins. Plans found before
        # this point are unchanged by it. (bench_planner.py --robot ur5: 3 of the 200
        # targets a 60-start run solves were missed without it; all 3 solved with 8000
        # samples in one batch.) Only for a target some start came near (optima that
        # collide, or a quick-model violation <= RESTART_VIOLATION): one whose every start
        # ended far from feasible is answered "no" at once.
        extra = rng.uniform(lower, upper, size=(options.restart_samples, 8))
        stats["evaluations"] += extra.shape[0]
        extra_order, _ = rank_candidates(ranking, extra)
        for index in _diverse(extra_order, extra, lower, upper, options.restart_starts,
                              options.start_separation):
            start_from(extra[index])
            if best is not None or out_of_time():
                break
    if (best is not None and options.screened_branches and not options.mirror_branches
            and not at_floor(best_objective, floor) and not out_of_time()):
        # The best throw's pose on the other slots: a short run on each tells which have a
        # better optimum nearby, and the best of those ends go on as local starts (an
        # offline screen of bench_optimality.py's 40 powercube6 targets, collisions not
        # checked: BRANCH_SCREEN_ITERATIONS = 5 improved 1 target where 10 improved 4, and
        # 20 no more than 10). It also
        # takes on a best throw stopped on its slot's reach boundary (the elbow straight,
        # where two branches meet, which a run cannot cross): there the other branch's
        # slot, a few hundredths of a radian away, descends on.
        # A slot with the best throw's own J there (its wrist twin or a shoulder flip of
        # it, whose joint rates are the best's up to sign) is left out: their runs stayed
        # at the best throw (powercube6, 40 targets of bench_optimality.py's region: none
        # of 30 such runs found better).
        screened = []
        for slot, objective in _slots_near(quick, best.h, best_objective):
            if (slot != best.branch
                    and abs(objective - best_objective) > 1e-12 * abs(best_objective)):
                end = _short_run(quick, best.h, options, slot, BRANCH_SCREEN_ITERATIONS)
                stats["iterations"] += end.iterations
                stats["evaluations"] += end.evaluations
                screened.append(end)
        stats["screened_slots"] = len(screened)
        # Only an end already cheaper than the best throw by more than FLOOR_GAP goes on:
        # the others' runs went back to costlier optima or to the best throw itself, which
        # other slots often reach with the same J (ur5, 40 targets of bench_optimality.py's
        # region: all 14 better throws kept, 8 ms less of median planning time).
        cheaper = [end for end in screened
                   if end.objective < best_objective - FLOOR_GAP * abs(best_objective)]
        for end in sorted(cheaper)[:options.screened_branches]:
            if out_of_time():
                break
            start_from(end.h, branch=end.branch)
    if best is not None and options.mirror_branches and not out_of_time():
        # The best throw's mirrors: the same release pose reached on another IK branch
        # (another slot within the limits) has other joint rates and another optimum
        # nearby, sometimes a better one; each slot whose J at the best h is within
        # BRANCH_SWEEP_RATIO of the best is optimised on its own.
        for slot, objective in _slots_near(quick, best.h, best_objective):
            # (against the best so far: a mirror's run can better it)
            if (slot != best.branch and not out_of_time()
                    and objective <= BRANCH_SWEEP_RATIO * best_objective):
                consider(local_solve(quick, best.h, options, branch=slot))
    if (best is not None and collisions is not None and not out_of_time()
            and any(objective < best_objective - FLOOR_GAP * abs(best_objective)
                    for objective, _ in colliding)):
        # An optimum cheaper than the best throw collides: the cheapest throw often lies
        # between them, on the clearance's boundary (the gripper or wrist just above the
        # floor), where no run without the clearance ends. One clearance-constrained run
        # from the best throw (feasible, so SLSQP descends along the boundary) finds it:
        # ur10, 60 stored targets: 93.3 -> 100 % within 0.1 % of the best known (4 gained,
        # none lost), ur5 200: 97.0 -> 97.5 %, powercube6 700 unchanged; the medians
        # unchanged, ur10's p95 309 -> 507 ms (docs/benchmarks.md, "Session 30").
        consider(local_solve(problem, best.h, clearance_options, coarse, branch=best.branch))
    if best is not None and not best.converged and not out_of_time():
        # The best throw came from a run that stopped early (iteration limit, or a line
        # search at a kink of the reach or conditioning boundary): one more run from it
        # either certifies it as a KKT point or improves it. It runs on the quick model,
        # as the local stage does: the sampled whole-motion peak has kinks where its
        # maximising sample changes, on which SQP rarely converges; the whole-motion
        # check then decides.
        polish = local_solve(quick, best.h, options, branch=best.branch)
        stats["evaluations"] += polish.evaluations
        stats["iterations"] += polish.iterations
        evaluation = problem.evaluate(polish.h, polish.branch)
        if (polish.converged and evaluation.feasible[0]
                and float(evaluation.objective[0]) <= best_objective + 1e-9 * abs(best_objective)
                and (collisions is None or collision_free(evaluation))):
            polish.branch = int(evaluation.branch[0])
            best = polish
    dropped = best is not None and best is drop.local
    if best is not None:
        h, branch, converged = best.h, best.branch, best.converged
        status = PlanStatus.OPTIMAL if converged else PlanStatus.FEASIBLE
        reason = ("SQP converged to a KKT point; every constraint holds over the whole motion"
                  + (" and the throw is collision-free" if collisions is not None else "")
                  if converged else "feasible, but SQP stopped before convergence")
        if dropped:
            reason = ("a drop: the ball let go at rest above the target, the arm still; "
                      + ("J is within 1e-4 of the least any throw has, "
                         if converged else "")
                      + "every constraint holds over the whole motion"
                      + (" and it is collision-free" if collisions is not None else ""))
    else:
        converged = False
        branch = -1
        status = PlanStatus.INFEASIBLE
        candidates = np.array(seen)
        sub_order, _ = rank_candidates(problem, candidates)
        h = candidates[sub_order[0]]
        reason = (f"no feasible{' collision-free' if collisions else ''} throw found from "
                  f"{len(starts)} local starts")
        if timed_out:
            reason += (f" before the time limit of {options.time_limit_s:g} s stopped the "
                       "search")
    solver = SolverStats(method="drop" if dropped else "SQP",
                         seed=options.seed, starts=len(starts),
                         iterations=stats["iterations"], evaluations=stats["evaluations"],
                         wall_time_s=time.perf_counter() - start_time, converged=converged,
                         warm_starts=n_warm, time_limit_reached=timed_out,
                         starts_exhausted=starts_exhausted, stalled_runs=stats["stalled_runs"],
                         plateau_runs=stats["plateau_runs"],
                         screened_slots=stats["screened_slots"])
    return build_plan(problem, h, status, reason, solver, options.rate_hz, collisions,
                      report=fine_reports.get((np.asarray(h, dtype=float).tobytes(), branch)),
                      branch=branch)


def _active_bounds(problem: ThrowProblem, h: np.ndarray) -> list[str]:
    """Names like "bound:deceleration_ratio=max" of the h components on their bounds."""
    lower, upper = problem.bounds.lower, problem.bounds.upper
    tol = 1e-6 * (upper - lower)
    names = []
    for i, name in enumerate(H_NAMES):
        if h[i] <= lower[i] + tol[i]:
            names.append(f"bound:{name}=min")
        elif h[i] >= upper[i] - tol[i]:
            names.append(f"bound:{name}=max")
    return names


def build_plan(problem: ThrowProblem, h: np.ndarray, status: PlanStatus | str, reason: str,
               stats: SolverStats, rate_hz: float,
               collisions: CollisionModel | None = None,
               report: CollisionReport | None = None, branch: int = -1,
               evaluation: ThrowEvaluation | None = None,
               infeasibility_proof: str | None = None) -> ThrowPlan:
    """Assemble the ThrowPlan of one release vector (evaluated with the whole-motion model).

    ``report`` is the collision check of h by ``collisions`` and ``evaluation`` the
    one-row evaluation of (h, branch) by ``problem``, when the caller has them already;
    ``branch`` is the IK candidate slot the plan was optimised on (-1: choose);
    ``infeasibility_proof`` why no throw exists, when that is proven.
    """
    if evaluation is None:
        evaluation = problem.evaluate(h, branch)
    margins = margins_of(evaluation)
    failing = constraint_names_below(margins, 0.0)
    status = PlanStatus(status)
    if status is PlanStatus.INFEASIBLE and evaluation.status[0] != 0:
        failing = [evaluation.status_names[0], *failing]
    if report is None and collisions is not None and evaluation.status[0] == 0:
        report = _check_collisions(collisions, problem, evaluation)
    if report is not None:
        if not report.collision_free:
            closest = report.closest
            failing.append(f"collision:{closest.first}/{closest.second}")
    spline = evaluation.spline()
    active = constraint_names_below(margins, ACTIVE_MARGIN) + _active_bounds(problem, h)
    weights = problem.weights
    release = ReleaseState(
        t_s=float(spline.accel_duration_s[0]), q_rad=evaluation.q_release_rad[0],
        qd_rad_s=evaluation.qd_release_rad_s[0], ball_position_m=evaluation.ball_position_m[0],
        ball_velocity_m_s=evaluation.ball_velocity_m_s[0], ik_candidate=int(evaluation.branch[0]))
    return ThrowPlan(
        status=status, reason=reason, robot=problem.robot,
        target_m=problem.catch_point_m(evaluation.h[0]),
        gravity_m_s2=problem.gravity_m_s2,
        weights=weights,
        h=ReleaseVector.from_array(evaluation.h[0]),
        objective=ObjectiveTerms(total=float(evaluation.objective[0]),
                                 time=float(evaluation.objective_time[0]),
                                 deceleration=float(evaluation.objective_deceleration[0]),
                                 jerk=float(evaluation.objective_jerk[0])),
        margins=margins, active=active, failing=failing,
        release=release, spline=spline, solver=stats, collision=report, rate_hz=rate_hz,
        scene=collisions.scene if collisions is not None else None,
        acceleration_limit_rad_s2=problem.acceleration_limit_rad_s2,
        infeasibility_proof=infeasibility_proof, ball=problem.ball, air=problem.air,
        target_motion=problem.target_motion if problem.target_motion.moving else None,
        target_at_start_m=problem.target_m if problem.target_motion.moving else None,
        release_window=(check_window(problem.robot, spline, problem.target_m,
                                     problem.gravity_m_s2, problem.window)
                        if problem.window is not None and evaluation.status[0] == 0 else None))
