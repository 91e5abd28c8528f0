"""The throw model of Section IV: release vector, release state (with the ball's drag
flight), splines, J(h) and U(h)."""

from throwplan.throw.ball import BUILTIN_BALLS, Air, Ball, load_ball
from throwplan.throw.flight import FlightDrag, closest_approach, flight_states, release_velocities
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
from throwplan.throw.release_window import ReleaseWindow, WindowCheck
from throwplan.throw.spline import TwoSegmentSpline
from throwplan.throw.target import TargetMotion

__all__ = [
    "BUILTIN_BALLS",
    "Air",
    "Ball",
    "FlightDrag",
    "closest_approach",
    "flight_states",
    "load_ball",
    "release_velocities",
    "H_NAMES",
    "PAPER_H_LOWER",
    "PAPER_H_UPPER",
    "PER_JOINT_GROUPS",
    "STATUS_NAMES",
    "ObjectiveWeights",
    "ReleaseBounds",
    "ReleaseVector",
    "ReleaseWindow",
    "WindowCheck",
    "ThrowEvaluation",
    "ThrowModelOptions",
    "ThrowProblem",
    "TwoSegmentSpline",
    "TargetMotion",
    "ballistic_position",
    "release_frame",
    "release_point",
    "release_velocity",
    "translated_release",
]
