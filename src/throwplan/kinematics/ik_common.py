"""What the analytic IK solvers of every arm family share: the candidate flags, the
tolerances and the placement of an angle into a joint's range."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numba as nb
import numpy as np

class KinematicFamily(IntEnum):
    """The geometry classes of 6R and 7R arms, by their joint axes."""

    SPHERICAL_WRIST = 0
    """Axes 4, 5, 6 meet in one point (Pieper; OPW-type industrial arms, the PowerCube)."""
    THREE_PARALLEL = 1
    """Axes 2, 3, 4 are parallel (the UR family)."""
    GENERAL = 2
    """None of the other 6R classes: solved by elimination
    (:class:`~throwplan.kinematics.GeneralIK`)."""
    SPHERICAL_SHOULDER = 3
    """7R: axes 1, 2, 3 meet, axes 5 and 6 meet (the Franka Panda); redundancy q7."""
    SRS = 4
    """7R: spherical shoulder and wrist, a revolute elbow (the KUKA LBR iiwa); redundancy
    the arm angle."""
    GENERAL_7R = 5
    """A 7R arm of neither 7R class: no closed form here."""
    SPHERICAL_SHOULDER_6R = 6
    """6R: axes 1, 2, 3 meet and axes 5 and 6 meet (a Panda with joint 7 held)."""
    PIEPER = 7
    """6R: three consecutive axes meet in a point or are parallel, but none of the closed
    forms' arrangements: solved by elimination (:class:`~throwplan.kinematics.GeneralIK`)."""

    def describe(self) -> str:
        """A human-readable name."""
        return {0: "spherical wrist (Pieper)", 1: "three parallel axes (UR family)",
                2: "general 6R (solved by elimination)",
                3: "7R, spherical shoulder, axes 5 and 6 meet (Panda type; redundancy q7)",
                4: "7R, S-R-S (iiwa type; redundancy the arm angle)",
                5: "general 7R",
                6: "spherical shoulder, axes 5 and 6 meet (a Panda with joint 7 held)",
                7: "other Pieper type: three consecutive axes meet or are parallel (solved by "
                   "elimination)"}[int(self)]


class IKSolver(IntEnum):
    """The closed forms, by the arm's geometry (:class:`~throwplan.kinematics.AnalyticIK`)."""

    SPHERICAL_LANES = 0
    """Spherical wrist with a_1 = 0 or axes 1 and 2 parallel (Craig 4.7; lane blocks)."""
    THREE_PARALLEL = 1
    """Axes 2, 3, 4 parallel (:mod:`throwplan.kinematics.ik_parallel`)."""
    OPW = 2
    """Spherical wrist, axes 2 and 3 parallel, any shoulder offset
    (:mod:`throwplan.kinematics.ik_opw`)."""
    SPHERICAL_SHOULDER = 3
    """Axes 1-3 meet, axes 5 and 6 meet (:mod:`throwplan.kinematics.ik_shoulder`)."""
    SEEDED_NEWTON = 4
    """No closed form: Newton's method from eight seeds, the planning IK of
    :class:`~throwplan.kinematics.ik.SeededIK` (:mod:`throwplan.kinematics.ik_seeded`)."""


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
JACOBIAN_SINGULAR = np.uint8(32)
"""Flag (general 6R arms): the 6 x 6 ball Jacobian's smallest singular value is below
SINGULAR_TOL, where two solutions merge."""

INVALID = OUT_OF_LIMITS | UNREACHABLE
TWO_PI = 2.0 * math.pi
REACH_TOL = 1e-12  # admissible round-off on a cosine or sine argument
LIMIT_TOL_RAD = 1e-12
# Distances (m) and sines below which a branch is flagged singular. Near a singularity
# the angles that the pose barely determines lose digits, so the flagged candidates
# reproduce the pose only to about 1e-16 / distance; unflagged ones to 1e-9 or better.
SINGULAR_TOL = 1e-6


@dataclass(frozen=True)
class IKSolutions:
    """All IK branches of a batch of poses.

    Attributes:
        q_rad: Joint positions of every candidate, array (N, S, n) (n joints); zeros where
            unreachable.
        flags: Bit flags per candidate (OUT_OF_LIMITS, UNREACHABLE, *_SINGULAR), (N, S) uint8.
        reach_margin: How far inside the workspace each pose is, array (N,): the smallest
            of 1 - |cos| / 1 - |sin| over the sub-problems' arguments on the best branch.
            >= 0 exactly when reachable, negative (and continuous) outside.
    """

    q_rad: np.ndarray
    flags: np.ndarray
    reach_margin: np.ndarray

    @property
    def valid(self) -> np.ndarray:
        """Candidates that reproduce the pose and lie within the joint limits, bool (N, S)."""
        return (self.flags & INVALID) == 0

    @property
    def singular(self) -> np.ndarray:
        """Valid candidates at a shoulder, elbow or wrist singularity, bool (N, S)."""
        sing = SHOULDER_SINGULAR | ELBOW_SINGULAR | WRIST_SINGULAR | JACOBIAN_SINGULAR
        return self.valid & ((self.flags & sing) != 0)

    @property
    def reachable(self) -> np.ndarray:
        """Poses with at least one branch inside the workspace (limits ignored), bool (N,)."""
        return np.any((self.flags & UNREACHABLE) == 0, axis=1)

    @property
    def n_valid(self) -> np.ndarray:
        """Number of valid candidates per pose, int (N,)."""
        return self.valid.sum(axis=1)


def shift_counts(robot) -> np.ndarray:
    """How many 2 pi shifts of an angle each joint's range holds (at least 1), int64 (6,):
    every solver's candidate slots enumerate their combinations."""
    width = robot.position_upper_rad - robot.position_lower_rad
    return np.maximum(1, np.ceil(width / TWO_PI - 1e-12)).astype(np.int64)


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


@nb.njit(cache=True, inline="always")
def twist_table(alpha, twist):
    """cos and sin of the MDH twists into ``twist`` (2, 6); returns its two rows."""
    for j in range(6):
        twist[0, j] = math.cos(alpha[j])
        twist[1, j] = math.sin(alpha[j])
    return twist[0], twist[1]


@nb.njit(cache=True, inline="always")
def flange_of(ball, t_ball_inv, flange):
    """The flange pose (ball pose @ T_ball^-1) as a 12-tuple, rotation row-major then
    position; ``flange`` (3, 4) is scratch."""
    for r in range(3):
        for c in range(4):
            flange[r, c] = (ball[r, 0] * t_ball_inv[0, c] + ball[r, 1] * t_ball_inv[1, c]
                            + ball[r, 2] * t_ball_inv[2, c] + ball[r, 3] * t_ball_inv[3, c])
    return (flange[0, 0], flange[0, 1], flange[0, 2], flange[1, 0], flange[1, 1],
            flange[1, 2], flange[2, 0], flange[2, 1], flange[2, 2],
            flange[0, 3], flange[1, 3], flange[2, 3])


@nb.njit(cache=True, inline="always", error_model="numpy")
def branch_pair(argument):
    """The clamped sine or cosine argument, the other of the pair sqrt(1 - argument^2)
    (either sign gives a branch) and the margin 1 - |argument|."""
    clamped = min(1.0, max(-1.0, argument))
    return clamped, math.sqrt(1.0 - clamped * clamped), 1.0 - abs(argument)


@nb.njit(cache=True, inline="always", error_model="numpy")
def shoulder_pair(point, ca, sa, a, d, c_n):
    """Joint 1 of an arm whose axis 2 keeps ``point`` (base frame, 3-tuple) at height c_n
    along its direction n(q1): n . (point - o1) = c_n, i.e. sin(theta_1 - phi) = (c_n -
    cos(alpha_1) w_z) / (sin(alpha_1) rho) with w the point in frame 1's base-rotated
    coordinates.

    Returns:
        (cos phi, sin phi, sin beta, |cos beta|, margin, shoulder flag): theta_1 = phi +
        beta with cos(beta) = +/-|cos beta|, margin = 1 - |sin beta| (< 0: out of reach).
    """
    wx = point[0] - a[0]
    wy = ca[0] * point[1] + sa[0] * point[2]
    wz = -sa[0] * point[1] + ca[0] * point[2] - d[0]
    rho = math.sqrt(wx * wx + wy * wy)
    flag = SHOULDER_SINGULAR if rho < SINGULAR_TOL else np.uint8(0)
    cphi, sphi = (wx / rho, wy / rho) if rho >= 1e-300 else (1.0, 0.0)
    numerator = c_n - ca[1] * wz
    argument = numerator / (sa[1] * rho) if rho >= 1e-300 else (
        0.0 if abs(numerator) < 1e-300 else math.copysign(np.inf, numerator))
    sb, cb_abs, margin = branch_pair(argument)
    return cphi, sphi, sb, cb_abs, margin, flag


@nb.njit(cache=True, inline="always")
def write_unreachable(q_out, flags_out, n, first, last):
    """Slots first..last-1 of pose n: unreachable, zeros."""
    for k in range(first, last):
        flags_out[n, k] = UNREACHABLE
        for j in range(6):
            q_out[n, k, j] = 0.0


@nb.njit(cache=True, inline="always")
def write_branch(angles, row, flag, upper, nrep, q_out, flags_out, n, base):
    """One branch's placed angles (angles[row:row + 6]) and every combination of 2 pi
    shifts of them into slots base.. of pose n, flagged out of limits where a joint
    exceeds its upper limit."""
    n_shift = q_out.shape[1] // 8
    if n_shift == 1:
        # One-turn joints (the usual case): no shift combinations to enumerate.
        for j in range(6):
            value = angles[row + j]
            if value > upper[j] + LIMIT_TOL_RAD:
                flag |= OUT_OF_LIMITS
            q_out[n, base, j] = value
        flags_out[n, base] = flag
        return
    for k in range(n_shift):
        rem = k
        shifted_flag = flag
        for j in range(6):
            shift = rem % nrep[j]
            rem //= nrep[j]
            value = angles[row + j] + TWO_PI * shift
            if value > upper[j] + LIMIT_TOL_RAD:
                shifted_flag |= OUT_OF_LIMITS
                value = angles[row + j]
            q_out[n, base + k, j] = value
        flags_out[n, base + k] = shifted_flag
