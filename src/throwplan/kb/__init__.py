"""Knowledge base of planned throws: store, build, warm starts (paper Section IV.C)."""

from throwplan.kb.build import build, grid_targets, plan_rows, problem_of, warm_plan
from throwplan.kb.query import KnowledgePlanner
from throwplan.kb.store import (
    ALL_GROUPS,
    GROUPS,
    KnowledgeBase,
    KnowledgeBaseError,
    StoredSolution,
    fingerprint,
    groups_of,
)

__all__ = [
    "ALL_GROUPS",
    "GROUPS",
    "KnowledgeBase",
    "KnowledgeBaseError",
    "KnowledgePlanner",
    "StoredSolution",
    "build",
    "fingerprint",
    "grid_targets",
    "groups_of",
    "plan_rows",
    "problem_of",
    "warm_plan",
]
