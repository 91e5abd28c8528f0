"""The throw model of Section IV: release vector, release state, splines, J(h) and U(h)."""

from throwplan.throw.layout import PER_JOINT_GROUPS
from throwplan.throw.model import (
    STATUS_NAMES,
    ObjectiveWeights,
    ThrowEvaluation,
    ThrowModelOptions,
    ThrowProblem,
)
from throwplan.throw.release import (
    H_NAMES,
    PAPER_H_LOWER,
    PAPER_H_UPPER,
    ReleaseBounds,
    ReleaseVector,
    ballistic_position,
    release_frame,
    release_point,
    release_velocity,
    translated_release,
)
from throwplan.throw.spline import TwoSegmentSpline

__all__ = [
    "H_NAMES",
    "PAPER_H_LOWER",
    "PAPER_H_UPPER",
    "PER_JOINT_GROUPS",
    "STATUS_NAMES",
    "ObjectiveWeights",
    "ReleaseBounds",
    "ReleaseVector",
    "ThrowEvaluation",
    "ThrowModelOptions",
    "ThrowProblem",
    "TwoSegmentSpline",
    "ballistic_position",
    "release_frame",
    "release_point",
    "release_velocity",
    "translated_release",
]
