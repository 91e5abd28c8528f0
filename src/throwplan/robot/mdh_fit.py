"""MDH frames fitted to a serial chain's joint axis lines, and the description mappings of
those frames: what the URDF import (:mod:`throwplan.robot.urdf`) and a held joint's arm
(:mod:`throwplan.robot.lock`) build their MDH rows and poses from."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from throwplan._arrays import cross

AXIS_TOL = 1e-9
"""|sin| of the angle between two axes below which they are parallel."""
_LENGTH_TOL_M = 1e-12


def rpy_deg(rotation: np.ndarray) -> list[float]:
    """Roll, pitch, yaw (deg) of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    pitch = math.atan2(-rotation[2, 0], math.hypot(rotation[0, 0], rotation[1, 0]))
    if math.cos(pitch) > 1e-12:
        roll = math.atan2(rotation[2, 1], rotation[2, 2])
        yaw = math.atan2(rotation[1, 0], rotation[0, 0])
    else:  # gimbal lock: yaw absorbs the roll
        roll, yaw = 0.0, math.atan2(-rotation[0, 1], rotation[1, 1])
    return [math.degrees(roll), math.degrees(pitch), math.degrees(yaw)]


def pose_mapping(matrix: np.ndarray) -> dict[str, list[float]]:
    """The mapping of a :class:`~throwplan.robot.description.Pose` (validated with the
    whole description, so that a value it refuses is named in the description's own
    error)."""
    return {"translation_m": [float(v) for v in matrix[:3, 3]],
            "rpy_deg": rpy_deg(matrix[:3, :3])}


def fit_mdh_frames(points: np.ndarray, axes: np.ndarray, tip_origin: np.ndarray) -> list:
    """Frames 0..n (4x4, base frame) of the MDH convention fitted to the n axis lines."""
    frames = [np.eye(4)]
    x_prev = np.array([1.0, 0.0, 0.0])
    origins = []
    xs = []
    n = len(axes)
    for i in range(n):
        z, p = axes[i], points[i]
        if i == n - 1:
            # The flange frame n: origin the point of axis n nearest the tip link, x frame
            # n - 1's x.
            origin = p + z * float(z @ (tip_origin - p))
            x = x_prev - z * float(z @ x_prev)
            norm = np.linalg.norm(x)
            x = x / norm if norm > 1e-9 else cross(z, [1.0, 0.0, 0.0]) / np.linalg.norm(
                cross(z, [1.0, 0.0, 0.0]))
            origins.append(origin)
            xs.append(x)
            break
        z_next, p_next = axes[i + 1], points[i + 1]
        normal = cross(z, z_next)
        sin = np.linalg.norm(normal)
        if sin < AXIS_TOL:
            # Parallel: the origin where the previous normal meets this axis (the foot
            # of the previous origin), x towards the next axis.
            anchor = origins[-1] if origins else np.zeros(3)
            origin = p + z * float(z @ (anchor - p))
            offset = (p_next - origin) - z * float(z @ (p_next - origin))
            length = np.linalg.norm(offset)
            x = offset / length if length > _LENGTH_TOL_M else x_prev - z * float(z @ x_prev)
        else:
            # The common normal: points of the two lines closest to each other.
            w = p - p_next
            b = float(z @ z_next)
            s_this = (b * float(z_next @ w) - float(z @ w)) / (1.0 - b * b)
            s_next = (float(z_next @ w) - b * float(z @ w)) / (1.0 - b * b)
            origin = p + s_this * z
            # The common normal is along z x z_next whatever the distance; its sign is the
            # offset's (a_i >= 0). The offset's own direction would lose digits for axes
            # that nearly meet.
            offset = (p_next + s_next * z_next) - origin
            x = normal / sin if float(normal @ offset) >= 0.0 else -normal / sin
        x = x / np.linalg.norm(x)
        origins.append(origin)
        xs.append(x)
        x_prev = x
    for origin, x, z in zip(origins, xs, axes):
        frame = np.eye(4)
        frame[:3, 0], frame[:3, 2] = x, z
        frame[:3, 1] = cross(z, x)
        frame[:3, 3] = origin
        frames.append(frame)
    return frames


def mdh_row(previous: np.ndarray, frame: np.ndarray) -> dict[str, float]:
    """alpha_{i-1}, a_{i-1}, d_i, theta offset of Rx(alpha) Tx(a) Rz(theta) Tz(d) = prev^-1 frame."""
    local = np.linalg.inv(previous) @ frame
    r, p = local[:3, :3], local[:3, 3]
    alpha = math.atan2(-r[1, 2], r[2, 2])
    theta = math.atan2(-r[0, 1], r[0, 0])
    d = -math.sin(alpha) * p[1] + math.cos(alpha) * p[2]
    # Only the MDH form has these zero: the frames were fitted so that they are.
    if abs(r[0, 2]) > 1e-9 or abs(math.cos(alpha) * p[1] + math.sin(alpha) * p[2]) > 1e-9:
        raise AssertionError("the fitted frames are not in MDH form")
    # + 0.0 writes -0.0 as 0.0.
    return {"alpha_deg": math.degrees(alpha) + 0.0, "a_m": float(p[0]) + 0.0,
            "d_m": float(d) + 0.0, "theta_offset_deg": math.degrees(theta) + 0.0}


class RoundedValue(NamedTuple):
    """One MDH value made ideal by :func:`round_mdh_rows`.

    Attributes:
        joint: Its row, 1-based.
        field: ``alpha_deg``, ``a_m``, ``d_m`` or ``theta_offset_deg``.
        fitted: The value fitted to the URDF's axes.
        value: The ideal value it became: 0 m, or a multiple of 90 deg.
    """

    joint: int
    field: str
    fitted: float
    value: float


ROUND_LENGTH_M = 1e-5
"""Default of the overlay's ``round_mdh.length_m``."""
ROUND_ANGLE_DEG = 1e-3
"""Default of the overlay's ``round_mdh.angle_deg``."""
_NOISE = 1e-12
"""A value this near the ideal (m or deg) is the fit's round-off, left as fitted."""


def round_mdh_rows(rows: list[dict[str, float]], length_m: float, angle_deg: float
                   ) -> tuple[list[dict[str, float]], tuple[RoundedValue, ...]]:
    """MDH rows with each length within ``length_m`` of 0 made 0 and each angle (twist,
    theta offset) within ``angle_deg`` of a multiple of 90 deg made that multiple: a URDF's
    rounded numbers (an ``rpy`` of 1.5708 for pi/2 leaves a twist 3.7e-6 rad off and, 0.3 m
    on, an offset of a micrometre) otherwise hide the geometry a closed-form IK needs.

    Values within ``_NOISE`` of the ideal are the fit's round-off: left, and not reported.

    Returns:
        The rows (new dictionaries) and what changed, in row order.
    """
    out, changed = [], []
    for k, row in enumerate(rows):
        row = dict(row)
        for field in ("alpha_deg", "theta_offset_deg"):
            ideal = 90.0 * round(row[field] / 90.0) + 0.0
            if _NOISE < abs(row[field] - ideal) <= angle_deg:
                changed.append(RoundedValue(k + 1, field, row[field], ideal))
                row[field] = ideal
        for field in ("a_m", "d_m"):
            if _NOISE < abs(row[field]) <= length_m:
                changed.append(RoundedValue(k + 1, field, row[field], 0.0))
                row[field] = 0.0
        out.append(row)
    return out, tuple(changed)


def near_ideal_values(robot) -> tuple[RoundedValue, ...]:
    """The arm's MDH values that :func:`round_mdh_rows` would make ideal at the default
    tolerances: a URDF's rounded numbers, to point a user at the overlay's ``round_mdh``
    when they cost the arm its closed-form IK."""
    rows = [{"alpha_deg": math.degrees(alpha), "a_m": float(a), "d_m": float(d),
             "theta_offset_deg": math.degrees(offset)}
            for alpha, a, d, offset in zip(robot.mdh_alpha_rad, robot.mdh_a_m, robot.mdh_d_m,
                                           robot.mdh_theta_offset_rad)]
    return round_mdh_rows(rows, ROUND_LENGTH_M, ROUND_ANGLE_DEG)[1]


def rounding_hint(robot) -> str:
    """A sentence for an error or a summary when the arm has :func:`near_ideal_values`
    (empty when it has none)."""
    near = near_ideal_values(robot)
    if not near:
        return ""
    first = near[0]
    return (f"{len(near)} of its MDH values lie within {ROUND_LENGTH_M:g} m or "
            f"{ROUND_ANGLE_DEG:g} deg of the ideal (row {first.joint} {first.field} = "
            f"{first.fitted:.6g}), as a URDF's rounded numbers leave them: the overlay's "
            "'round_mdh: {}' makes them ideal")
