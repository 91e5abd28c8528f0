"""Real-time planning from a knowledge base: repair the nearest stored throws.

For a new target the stored release vectors of the nearest built targets are evaluated
as they are (one batch of the whole-motion model; the release velocity, frame and joint
rates follow the new target), the feasible ones checked for collisions with coarsely
padded boxes (still a proof, just more conservative), and the best one returned. That is
the fast, feasible answer; ``refine=True`` then runs one SLSQP from it. Outside the built
region (nearest stored target farther than ``max_distance_m``) the planner plans cold and
says so in the plan's reason.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
from scipy.spatial import cKDTree

from throwplan.collision import Scene, collision_model, load_scene
from throwplan.errors import InputError
from throwplan.kb.store import KnowledgeBase
from throwplan.plan import PlannerOptions, ThrowPlan, build_plan, plan_throw
from throwplan.plan.optimize import _check_collisions, _local_solve
from throwplan.plan.result import SolverStats
from throwplan.robot import Robot
from throwplan.throw import ObjectiveWeights, ThrowProblem

REPAIR_PAD_M = 0.02


class KnowledgePlanner:
    """Plans from the complete solutions stored in a knowledge base.

    Args:
        kb: The open knowledge base (its rows must be complete solutions of this problem).
        robot, scene, weights: The problem the base was built for.
        neighbours: Stored solutions tried per query.
        max_distance_m: Farther than this from every stored target, plan cold.
    """

    def __init__(self, kb: KnowledgeBase, robot: Robot, scene: Scene | None = None,
                 weights: ObjectiveWeights | None = None, neighbours: int = 8,
                 max_distance_m: float = 0.2):
        self.robot = robot
        self.scene = scene if scene is not None else load_scene()
        self.weights = weights or ObjectiveWeights()
        rows = kb.solutions(complete_only=True)
        if not rows:
            raise InputError(f"knowledge base '{kb.path}' holds no complete solution yet")
        self.targets = np.array([row.target_m for row in rows])
        self.h = np.array([row.h for row in rows])
        self.ik_candidate = np.array([row.ik_candidate for row in rows], dtype=np.int64)
        self.tree = cKDTree(self.targets)
        self.neighbours = min(neighbours, len(rows))
        self.max_distance_m = max_distance_m
        self.collisions = collision_model(robot, self.scene)
        self.repair_collisions = collision_model(robot, self.scene, pad_m=REPAIR_PAD_M)

    def plan(self, target_m, refine: bool = False, rate_hz: float = 1000.0) -> ThrowPlan:
        """A feasible, collision-free plan for target_m, repaired from stored solutions."""
        start = time.perf_counter()
        target = np.asarray(target_m, dtype=float)
        distance, index = self.tree.query(target, k=self.neighbours)
        index = np.atleast_1d(index)
        distance = np.atleast_1d(distance)
        problem = ThrowProblem(self.robot, target, weights=self.weights)
        if distance[0] > self.max_distance_m:
            plan = plan_throw(self.robot, target, weights=self.weights, scene=self.scene,
                              warm_starts=self.h[index], warm_branch=self.ik_candidate[index])
            return _with_reason(plan, f"outside the knowledge base's region (nearest stored "
                                      f"target {distance[0]:.3f} m away): planned cold; "
                                      + plan.reason)
        evaluation = problem.evaluate(self.h[index], self.ik_candidate[index])
        order = np.argsort(np.where(evaluation.feasible, evaluation.objective, np.inf))
        chosen, report, source_distance = None, None, 0.0
        for k in order:
            if not evaluation.feasible[k]:
                break
            report = _check_collisions(self.repair_collisions, problem, evaluation, k)
            if report.collision_free:
                chosen, branch, source_distance = evaluation.h[k], int(evaluation.branch[k]), \
                    distance[k]
                break
        if chosen is None:
            plan = plan_throw(self.robot, target, weights=self.weights, scene=self.scene,
                              warm_starts=self.h[index], warm_branch=self.ik_candidate[index])
            return _with_reason(plan, "no stored neighbour repaired feasibly: planned with "
                                      "them as warm starts; " + plan.reason)
        # The fast answer keeps the coarse collision proof it was accepted with.
        collisions = self.repair_collisions
        status, reason, iterations, evaluations = "feasible", (
            f"repaired from the stored solution for a target {source_distance:.3f} m away"), 0, \
            len(index)
        if refine:
            local = _local_solve(problem, chosen, PlannerOptions(), branch=branch)
            refined = problem.evaluate(local.h, local.branch)
            iterations, evaluations = local.iterations, evaluations + local.evaluations
            better = (refined.feasible[0]
                      and refined.objective[0] <= problem.evaluate(chosen, branch).objective[0])
            refined_report = _check_collisions(self.collisions, problem, refined) if better else None
            if better and refined_report.collision_free:
                chosen, branch = local.h, int(refined.branch[0])
                report, collisions = refined_report, self.collisions
                status = "optimal" if local.converged else "feasible"
                reason += "; refined by SLSQP"
        stats = SolverStats(method="kb-repair" + ("+SLSQP" if refine else ""), seed=0, starts=1,
                            iterations=iterations, evaluations=evaluations,
                            wall_time_s=time.perf_counter() - start,
                            converged=status == "optimal", warm_starts=len(index))
        return build_plan(problem, chosen, status, reason, stats, rate_hz, collisions, report,
                          branch=branch)


def _with_reason(plan: ThrowPlan, reason: str) -> ThrowPlan:
    return replace(plan, reason=reason)
