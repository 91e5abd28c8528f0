"""Real-time planning from a knowledge base: repair the nearest stored throws.

For a new target the stored throws of the nearest built targets are first moved onto it
(release point shifted by the target offset, so v0 and the release frame stay), then, only
if none of those works, taken as stored (re-aimed from the same release point). Each set,
on the IK candidate slots the throws were optimised on, is evaluated in one batch of the
whole-motion model, the feasible ones are checked for collisions with coarsely padded boxes
(still a proof, just more conservative), and the best one is returned. That is the fast,
feasible answer; ``refine=True`` then runs one SQP from it. When no stored throw works as
it is, one SQP run starts from the candidate nearest to feasible (the least summed
violation) on its slot: a neighbour's throw is usually a few SQP steps from a throw of the
new target, where a search would start over (a "solved" repair, checked as a repair is).
Only when that fails too does the planner plan with the neighbours as warm starts (a small
global stage first). Outside the built
region (nearest stored target farther than ``max_distance_m``) it plans cold and says so in
the plan's reason.

A 7R arm's base stores each throw with the angle its held joint was held at
(:mod:`throwplan.plan.redundant`). A repair is the 6R repair on the arm held where a
neighbour's throw held it, for the nearest neighbours' angles (``REPAIR_HOLDS`` of them),
each trying all neighbours' throws (a release vector means the same whatever the held
angle); the best repair is answered, its held joint's torque checked densely by the 7R
arm's dynamics as the search's throws are.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from throwplan.collision import Scene, collision_model
from throwplan.collision.model import CollisionModel, CollisionReport
from throwplan.errors import InputError
from throwplan.kb.build import bounds_of, cycle_states
from throwplan.kb.store import KnowledgeBase
from throwplan.plan import PlannerOptions, ThrowPlan, build_plan, plan_throw
from throwplan.plan.optimize import FLOOR_GAP, _check_collisions, _local_solve
from throwplan.plan import redundant
from throwplan.plan.redundant import HeldJoint, held_joint_of, held_peak_torque_nm
from throwplan.plan.result import PlanStatus, SolverStats
from throwplan.robot import Robot, robot_from_mapping
from throwplan.throw import ObjectiveWeights, ThrowEvaluation, ThrowProblem, translated_release
from throwplan.throw.release import H_NAMES

REPAIR_PAD_M = 0.02
REPAIR_HOLDS = 3
"""A 7R base: the held angles a repair tries (of the nearest neighbours, distinct), the best
repair answered. The first angle's repair is often not the best; all eight neighbours'
angles repair more targets, but answer many worse than planning them would
(docs/benchmarks.md)."""
HELD_ARMS_KEPT = 32
"""A 7R base: held arms kept built (problem and collision models), least recently used
dropped; a robot cell's targets come back to the same neighbours."""


class HeldArm(NamedTuple):
    """A 7R arm held at one angle, built for repairs: its throw problem (the base's weights
    and bounds; ``problem.robot`` is the 6R arm) and its collision models (exact, and padded
    for repairs)."""

    position_rad: float
    problem: ThrowProblem
    collisions: CollisionModel
    repair_collisions: CollisionModel


class Repair(NamedTuple):
    """A stored throw made a throw of the new target (:meth:`KnowledgePlanner._repair`).

    Attributes:
        evaluation: Its one-row evaluation (feasible).
        report: Its collision report (collision-free with the padded boxes).
        source_distance_m: How far the stored target it came from is from the new one.
        evaluations: Model evaluations spent.
        solved: True: one SQP run from the stored throw nearest to feasible made it; False:
            the stored throw works moved onto the target or as stored.
        iterations: That SQP run's iterations (0 for the others).
        converged: Whether that SQP run converged (False for the others).
    """

    evaluation: ThrowEvaluation
    report: CollisionReport
    source_distance_m: float
    evaluations: int
    solved: bool = False
    iterations: int = 0
    converged: bool = False


class _Nearest(NamedTuple):
    """The stored candidate nearest to feasible (least summed violation of U), where a
    solved repair starts, and the evaluations its search spent."""

    violation: float
    h: np.ndarray
    slot: int
    source_distance_m: float
    evaluations: int


class KnowledgePlanner:
    """Plans from the complete solutions stored in a knowledge base.

    Args:
        kb: The open knowledge base; the robot, scene, weights and bounds it was built for
            come from it (``kb.problem``), so ``KnowledgePlanner(kb).plan(target)`` is all
            a caller needs.
        robot, scene, weights: The same problem as objects, when the caller has them
            already (they are not re-derived then).
        neighbours: Stored solutions tried per query.
        max_distance_m: Farther than this from every stored target, plan cold.
    """

    def __init__(self, kb: KnowledgeBase, robot: Robot | None = None, scene: Scene | None = None,
                 weights: ObjectiveWeights | None = None, neighbours: int = 8,
                 max_distance_m: float = 0.2):
        problem = kb.problem
        self.robot = robot if robot is not None else robot_from_mapping(problem["robot"])
        self.scene = scene if scene is not None else Scene.model_validate(problem["scene"])
        self.weights = weights or ObjectiveWeights(*problem["weights"])
        self.bounds = bounds_of(problem)
        self.start, self.end = cycle_states(problem)
        """The cycles' start and end states of a cycle base (None: free-start throws)."""
        robot = self.robot
        rows = kb.solutions(complete_only=True)
        if not rows:
            raise InputError(f"knowledge base '{kb.path}' holds no complete solution yet")
        self.held_joint = held_joint_of(robot) if robot.redundant else None
        """The joint a 7R base's throws hold (1-based); None for a 6R arm."""
        self.targets = np.array([row.target_m for row in rows])
        stored = np.array([row.h for row in rows])
        self.h = np.ascontiguousarray(stored[:, :len(H_NAMES)])
        self.held_rad = stored[:, len(H_NAMES)] if self.held_joint is not None else None
        """A 7R base: the angle each row's throw held its joint at, rad (N,)."""
        self.ik_candidate = np.array([row.ik_candidate for row in rows], dtype=np.int64)
        from scipy.spatial import cKDTree  # here: SciPy's spatial costs 0.5 s to import

        self.tree = cKDTree(self.targets)
        self.neighbours = min(neighbours, len(rows))
        self.max_distance_m = max_distance_m
        self._held_arms: OrderedDict[float, HeldArm] = OrderedDict()
        self.floor = self.weights.floor(self.bounds)
        """The least objective any release vector in the bounds has (a repair there is
        the best any held angle gives)."""
        if self.held_joint is not None:
            self.problem = self.held_arm(float(self.held_rad[0])).problem
            return
        self.problem = ThrowProblem(robot, self.targets[0], weights=self.weights,
                                    bounds=self.bounds)
        self.collisions = collision_model(robot, self.scene)
        self.repair_collisions = collision_model(robot, self.scene, pad_m=REPAIR_PAD_M)

    def held_arm(self, position_rad: float) -> HeldArm:
        """A 7R base: the arm held at ``position_rad``, built once (``HELD_ARMS_KEPT``)."""
        held = self._held_arms.get(position_rad)
        if held is not None:
            self._held_arms.move_to_end(position_rad)
            return held
        arm = redundant.held_arm(self.robot, self.held_joint, position_rad)
        held = HeldArm(position_rad,
                       ThrowProblem(arm, self.targets[0], weights=self.weights,
                                    bounds=self.bounds),
                       collision_model(arm, self.scene),
                       collision_model(arm, self.scene, pad_m=REPAIR_PAD_M))
        self._held_arms[position_rad] = held
        if len(self._held_arms) > HELD_ARMS_KEPT:
            self._held_arms.popitem(last=False)
        return held

    def _repair(self, problem: ThrowProblem, repair_collisions: CollisionModel,
                index: np.ndarray, distance: np.ndarray,
                solve_with: PlannerOptions | None = None) -> Repair | None:
        """The best feasible, collision-free candidate on ``problem``'s arm, or None; with
        ``solve_with``, when no candidate is, the SQP run (those options) from the one
        nearest to feasible."""
        repaired, nearest = self._stored_repair(problem, repair_collisions, index, distance)
        if repaired is None and solve_with is not None and nearest is not None:
            repaired = self._solved_repair(problem, repair_collisions, nearest, solve_with)
        return repaired

    def _stored_repair(self, problem: ThrowProblem, repair_collisions: CollisionModel,
                       index: np.ndarray, distance: np.ndarray
                       ) -> tuple[Repair | None, _Nearest | None]:
        """The best feasible, collision-free stored candidate, or None and the candidate
        nearest to feasible (None: no candidate inside the h box)."""
        target = problem.target_m
        stored = self.h[index]
        slots = self.ik_candidate[index]
        # Each neighbour's throw moved onto the new target (same v0, frame and spin:
        # usually feasible and better) is preferred to it as stored (same release point,
        # re-aimed). Both sets go through the model in one call: 16 rows cost about a
        # fifth more than 8, a second call all of it, and the moved set fails on about 4
        # targets in 10 (docs/benchmarks.md). Only candidates inside the h box count.
        try:
            moved = translated_release(problem.robot.release_centre_m, stored,
                                       target - self.targets[index])
            sets = (moved, stored)
        except InputError:  # a moved release point on the centre: only with a huge max distance
            sets = (stored,)
        candidates = np.concatenate(sets)
        preference = np.repeat(np.arange(len(sets)), len(stored))  # 0: moved, 1: as stored
        slots, distance = np.tile(slots, len(sets)), np.tile(distance, len(sets))
        inside = np.all((candidates >= self.bounds.lower) & (candidates <= self.bounds.upper),
                        axis=1)
        if not inside.any():
            return None, None
        slots, distance, preference = slots[inside], distance[inside], preference[inside]
        evaluation = problem.evaluate(candidates[inside], slots)
        evaluations = int(inside.sum())
        feasible = np.flatnonzero(evaluation.feasible)
        for k in feasible[np.lexsort((evaluation.objective[feasible], preference[feasible]))]:
            report = _check_collisions(repair_collisions, problem, evaluation, k)
            if report.collision_free:
                return Repair(evaluation.take(k), report, float(distance[k]), evaluations), None
        violation = -np.minimum(evaluation.constraints, 0.0).sum(axis=1)
        k = int(np.argmin(violation))
        return None, _Nearest(float(violation[k]), evaluation.h[k], int(slots[k]),
                              float(distance[k]), evaluations)

    @staticmethod
    def _solved_repair(problem: ThrowProblem, repair_collisions: CollisionModel,
                       nearest: _Nearest, options: PlannerOptions) -> Repair | None:
        """One SQP run from ``nearest`` on its slot, its end checked as a repair's."""
        local = _local_solve(problem, nearest.h, options, branch=nearest.slot)
        evaluation = problem.evaluate(local.h, local.branch)
        if not evaluation.feasible[0]:
            return None
        report = _check_collisions(repair_collisions, problem, evaluation, 0)
        if not report.collision_free:
            return None
        return Repair(evaluation, report, nearest.source_distance_m,
                      nearest.evaluations + local.evaluations + 1, solved=True,
                      iterations=local.iterations, converged=local.converged)

    def plan_cycle(self, target_m, rate_hz: float = 1000.0,
                   options: PlannerOptions | None = None):
        """The pick-and-throw cycle to target_m from the base's start state (a base built
        with one, :func:`~throwplan.kb.build.problem_of`), its stored cycles for the
        nearest targets as warm starts (:func:`~throwplan.plan.cycle.plan_cycle`).

        Raises:
            InputError: for a base of free-start throws (no start state).
        """
        from throwplan.plan.cycle import plan_cycle

        if self.start is None:
            raise InputError("this knowledge base holds free-start throws (built without a "
                             "start state): plan_cycle needs a base built with one",
                             field="start")
        target = self.problem.with_target(target_m).target_m
        _, index = self.tree.query(target, k=self.neighbours)
        index = np.atleast_1d(index)
        options = replace(options or PlannerOptions(), rate_hz=rate_hz)
        return plan_cycle(self.robot, target, self.start, self.end, weights=self.weights,
                          options=options, scene=self.scene, warm_starts=self.h[index],
                          warm_branch=self.ik_candidate[index])

    def _plan_from(self, target: np.ndarray, index: np.ndarray,
                   options: PlannerOptions | None = None) -> ThrowPlan:
        """plan_throw with the stored solutions at index as warm starts, on their slots (a
        7R arm: its held-joint search, the stored release vectors among each value's
        starts)."""
        branch = self.ik_candidate[index] if self.held_joint is None else None
        return plan_throw(self.robot, target, weights=self.weights, options=options,
                          bounds=self.bounds, warm_starts=self.h[index], scene=self.scene,
                          warm_branch=branch)

    def plan(self, target_m, refine: bool = False, rate_hz: float = 1000.0,
             options: PlannerOptions | None = None) -> ThrowPlan:
        """A feasible, collision-free plan for target_m, repaired from stored solutions.

        ``options`` are those of the plans made when no stored neighbour repairs (their
        seed, time limit, ...; default: PlannerOptions()), and give their rate.
        """
        start = time.perf_counter()
        options = options or PlannerOptions()
        if options.rate_hz != rate_hz:
            options = replace(options, rate_hz=rate_hz)
        problem = self.problem.with_target(target_m)
        target = problem.target_m
        distance, index = self.tree.query(target, k=self.neighbours)
        index = np.atleast_1d(index)
        distance = np.atleast_1d(distance)
        if distance[0] > self.max_distance_m:
            plan = self._plan_from(target, index, options)
            return _with_reason(plan, f"outside the knowledge base's region (nearest stored "
                                      f"target {distance[0]:.3f} m away): planned cold; "
                                      + plan.reason)
        if self.held_joint is None:
            repaired = self._repair(problem, self.repair_collisions, index, distance,
                                    solve_with=options)
            if repaired is not None:
                return self._repaired_plan(problem, repaired, self.collisions,
                                           self.repair_collisions, refine, rate_hz,
                                           len(index), start)
        else:
            # The nearest neighbours' held angles, each trying every neighbour's throw; the
            # best repair is answered (its held joint's torque checked, the next best
            # answered when that is over its limit).
            holds = list(dict.fromkeys(self.held_rad[index].tolist()))[:REPAIR_HOLDS]
            repairs, tried, first_nearest = [], [], None
            for position in holds:
                tried.append(position)
                held = self.held_arm(position)
                problem = held.problem.with_target(target)
                repaired, nearest = self._stored_repair(problem, held.repair_collisions, index,
                                                        distance)
                if position == holds[0]:
                    first_nearest = (held, problem, nearest)
                if repaired is None:
                    continue
                objective = float(repaired.evaluation.objective[0])
                repairs.append((objective, len(repairs), position, held, problem, repaired))
                if objective - self.floor <= FLOOR_GAP * abs(objective):
                    break  # no other held angle can better it
            if not repairs and first_nearest is not None and first_nearest[2] is not None:
                # No throw works as stored at any of those angles: one SQP run at the
                # nearest neighbour's, from its candidate nearest to feasible.
                held, problem, nearest = first_nearest
                repaired = self._solved_repair(problem, held.repair_collisions, nearest,
                                               options)
                if repaired is not None:
                    repairs.append((float(repaired.evaluation.objective[0]), 0, holds[0], held,
                                    problem, repaired))
            for _, _, position, held, problem, repaired in sorted(repairs):
                plan = self._repaired_plan(problem, repaired, held.collisions,
                                           held.repair_collisions, refine, rate_hz,
                                           len(index), start)
                plan = self._with_held_joint(plan, position, tuple(tried), start)
                if plan.found:  # else its held joint is over its torque limit
                    return plan
        # The neighbours are good starts: a small global stage first (as warm_plan), the
        # full cold one only if that finds nothing.
        plan = self._plan_from(target, index, replace(options, global_samples=500,
                                                      local_starts=2, restart_samples=0))
        if not plan.found and not plan.solver.time_limit_reached:
            plan = self._plan_from(target, index, options)
        return _with_reason(plan, "no stored neighbour repaired feasibly: planned with "
                                  "them as warm starts; " + plan.reason)

    def _repaired_plan(self, problem: ThrowProblem, repaired: Repair, collisions: CollisionModel,
                       repair_collisions: CollisionModel, refine: bool, rate_hz: float,
                       warm_starts: int, start: float) -> ThrowPlan:
        """The plan of a repaired throw (:meth:`_repair`'s answer), refined by one SQP run
        from it when ``refine``."""
        evaluation, report = repaired.evaluation, repaired.report
        evaluations, iterations = repaired.evaluations, repaired.iterations
        # The fast answer keeps the coarse collision proof it was accepted with.
        collisions_used = repair_collisions
        if repaired.solved:
            method = "kb-solve"
            status = "optimal" if repaired.converged else "feasible"
            reason = (f"solved by SQP from the stored solution for a target "
                      f"{repaired.source_distance_m:.3f} m away (no stored throw repaired "
                      "as it was)")
        else:
            method = "kb-repair" + ("+SQP" if refine else "")
            status = "feasible"
            reason = (f"repaired from the stored solution for a target "
                      f"{repaired.source_distance_m:.3f} m away")
        if refine and not repaired.solved:
            local = _local_solve(problem, evaluation.h[0], PlannerOptions(),
                                 branch=int(evaluation.branch[0]))
            refined = problem.evaluate(local.h, local.branch)
            iterations, evaluations = local.iterations, evaluations + local.evaluations
            better = refined.feasible[0] and refined.objective[0] <= evaluation.objective[0]
            refined_report = _check_collisions(collisions, problem, refined) if better else None
            if better and refined_report.collision_free:
                evaluation, report, collisions_used = refined, refined_report, collisions
                status = "optimal" if local.converged else "feasible"
                reason += "; refined by SQP"
        stats = SolverStats(method=method, seed=0, starts=1,
                            iterations=iterations, evaluations=evaluations,
                            wall_time_s=time.perf_counter() - start,
                            converged=status == "optimal", warm_starts=warm_starts)
        return build_plan(problem, evaluation.h[0], status, reason, stats, rate_hz,
                          collisions_used, report, branch=int(evaluation.branch[0]),
                          evaluation=evaluation)

    def _with_held_joint(self, plan: ThrowPlan, position_rad: float, tried: tuple[float, ...],
                         start: float) -> ThrowPlan:
        """A 7R base's repaired plan with its held joint's torque checked densely (by the 7R
        arm's dynamics); infeasible when over the joint's limit."""
        joint = self.held_joint
        trajectory = plan.trajectory
        peak = held_peak_torque_nm(self.robot, joint, position_rad, trajectory.q_rad,
                                   trajectory.qd_rad_s, trajectory.qdd_rad_s2,
                                   plan.gravity_m_s2)
        held = HeldJoint(self.robot, joint, position_rad, peak, tried_rad=tried,
                         search_wall_time_s=time.perf_counter() - start)
        if held.torque_margin < 0.0:
            limit = self.robot.joint_torque_limit_nm[joint - 1]
            return replace(plan, held_joint=held, status=PlanStatus.INFEASIBLE,
                           reason=f"joint {joint} held at {math.degrees(position_rad):.2f} deg "
                                  f"carries {peak:.1f} N m, over its {limit:.1f}")
        return replace(plan, held_joint=held)


def _with_reason(plan: ThrowPlan, reason: str) -> ThrowPlan:
    return replace(plan, reason=reason)
