"""What the analytic IK solvers of every arm family share: the candidate flags, the
tolerances and the placement of an angle into a joint's range."""

from __future__ import annotations

import math
from enum import IntEnum

import numba as nb
import numpy as np

class KinematicFamily(IntEnum):
    """The geometry classes of 6R arms, by their joint axes."""

    SPHERICAL_WRIST = 0
    """Axes 4, 5, 6 meet in one point (Pieper; OPW-type industrial arms, the PowerCube)."""
    THREE_PARALLEL = 1
    """Axes 2, 3, 4 are parallel (the UR family)."""
    GENERAL = 2
    """Neither: no closed form here."""

    def describe(self) -> str:
        """A human-readable name."""
        return {0: "spherical wrist (Pieper)", 1: "three parallel axes (UR family)",
                2: "general 6R"}[int(self)]


class IKSolver(IntEnum):
    """The closed forms, by the arm's geometry (:class:`~throwplan.kinematics.AnalyticIK`)."""

    SPHERICAL_LANES = 0
    """Spherical wrist with a_1 = 0 or axes 1 and 2 parallel (Craig 4.7; lane blocks)."""
    THREE_PARALLEL = 1
    """Axes 2, 3, 4 parallel (:mod:`throwplan.kinematics.ik_parallel`)."""
    OPW = 2
    """Spherical wrist, axes 2 and 3 parallel, any shoulder offset
    (:mod:`throwplan.kinematics.ik_opw`)."""


OUT_OF_LIMITS = np.uint8(1)
"""Flag: the branch exists but a joint angle (this 2*pi shift of it) is outside its limits."""
UNREACHABLE = np.uint8(2)
"""Flag: the pose is outside the workspace for this branch; q is zeros."""
SHOULDER_SINGULAR = np.uint8(4)
"""Flag: the wrist point is on joint 1's axis; q1 is arbitrary (one is returned)."""
ELBOW_SINGULAR = np.uint8(8)
"""Flag: the two elbow branches coincide (arm stretched or folded)."""
WRIST_SINGULAR = np.uint8(16)
"""Flag: axes 4 and 6 are aligned; only a combination of the wrist angles is determined
(one split is returned)."""

INVALID = OUT_OF_LIMITS | UNREACHABLE
TWO_PI = 2.0 * math.pi
REACH_TOL = 1e-12  # admissible round-off on a cosine or sine argument
LIMIT_TOL_RAD = 1e-12
# Distances (m) and sines below which a branch is flagged singular. Near a singularity
# the angles that the pose barely determines lose digits, so the flagged candidates
# reproduce the pose only to about 1e-16 / distance; unflagged ones to 1e-9 or better.
SINGULAR_TOL = 1e-6


@nb.njit(cache=True, inline="always", error_model="numpy")
def place_angle(theta, offset, lower):
    """q = theta - offset, shifted by whole turns into [lower, lower + 2 pi) (less the
    limit tolerance)."""
    lo = lower - LIMIT_TOL_RAD
    span = theta - (offset + lo)
    span = span - TWO_PI * np.floor(span / TWO_PI)
    # floor's round-off can leave span == 2 pi.
    span = 0.0 if span >= TWO_PI else span
    return lo + span
