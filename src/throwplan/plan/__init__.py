"""Planning: from a target to an optimal, verified throw."""

from throwplan.plan.optimize import PAPER_TARGET_M, PlannerOptions, build_plan, plan_throw
from throwplan.plan.result import ReleaseState, SampledTrajectory, SolverStats, ThrowPlan

__all__ = [
    "PAPER_TARGET_M",
    "PlannerOptions",
    "ReleaseState",
    "SampledTrajectory",
    "SolverStats",
    "ThrowPlan",
    "build_plan",
    "plan_throw",
]
