"""The release vector h and the ballistic release state it defines (Section IV, steps 1-2).

h = [theta, phi, r, gamma, omega, F_l, H_s, d_r]:

* (theta, phi, r): the release point p0 in spherical coordinates about the robot's
  release centre: theta azimuth from +x towards +y, phi elevation above the xy plane,
  r the radius. World frame = robot base frame, z up.
* gamma, omega: orientation and spin of the release frame about its z axis (see
  :func:`release_frame`).
* F_l: flight time from p0 to the target; H_s: duration of the whole motion; d_r: the
  deceleration ratio, h_b = d_r H_s. The paper's objective writes this term "b_r"; we
  read it as d_r, the ratio that k_B rewards being small ("slowly accelerating but fast
  decelerating").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from throwplan._arrays import as_batch, read_only
from throwplan.errors import InputError
from throwplan.kinematics._vecmath import sincos
from throwplan.robot import Robot

H_NAMES = (
    "theta_rad",
    "phi_rad",
    "radius_m",
    "gamma_rad",
    "omega_rad_s",
    "flight_time_s",
    "duration_s",
    "deceleration_ratio",
)
"""Names of the eight components of h, in order."""

PAPER_H_LOWER = np.array([-math.pi / 2, -math.pi / 2.5, 0.5, -math.pi, -math.pi / 2, 0.3, 0.2, 0.04])
PAPER_H_UPPER = np.array([math.pi / 2, math.pi / 2, 1.0, math.pi, math.pi / 2, 3.0, 2.0, 0.4])
for _bound in (PAPER_H_LOWER, PAPER_H_UPPER):
    _bound.setflags(write=False)

PAPER_REACH_M = 1.057
"""The reach (:func:`arm_reach_m`) of the paper's arm, powercube6: 0.29 + 0.5 + 0.217 m of
links beyond the shoulder and the ball 0.05 m beyond the flange. The paper's radius bounds
[0.5, 1.0] m are fractions of it, which the bounds of other arms keep."""


def arm_reach_m(robot: Robot) -> float:
    """A bound on the ball centre's distance from the release centre: the distance of
    frame 1's origin from it, the lengths |(a_{i-1}, d_i)| of links 2-6 and the ball's
    offset from the flange."""
    steps = np.hypot(robot.mdh_a_m[1:], robot.mdh_d_m[1:]).sum()
    origin1 = np.array([robot.mdh_a_m[0], -math.sin(robot.mdh_alpha_rad[0]) * robot.mdh_d_m[0],
                        math.cos(robot.mdh_alpha_rad[0]) * robot.mdh_d_m[0]])
    return float(np.linalg.norm(origin1 - robot.release_centre_m) + steps
                 + np.linalg.norm(robot.transform_ball_to_flange[:3, 3]))

VERTICAL_TOL = 1e-9
"""|v_hat x e_z| below which the release velocity counts as vertical (fallback z_RF = +y)."""


@dataclass(frozen=True)
class ReleaseVector:
    """One h with named fields (SI units, radians)."""

    theta_rad: float
    phi_rad: float
    radius_m: float
    gamma_rad: float
    omega_rad_s: float
    flight_time_s: float
    duration_s: float
    deceleration_ratio: float

    @classmethod
    def from_array(cls, h: np.ndarray) -> ReleaseVector:
        values = np.asarray(h, dtype=float).reshape(-1)
        if values.shape != (8,):
            raise InputError(f"h must have 8 components {H_NAMES}, got shape {np.shape(h)}")
        return cls(*(float(v) for v in values))

    def as_array(self) -> np.ndarray:
        return np.array([getattr(self, name) for name in H_NAMES])

    def as_dict(self) -> dict[str, float]:
        return {name: getattr(self, name) for name in H_NAMES}

    def __array__(self, dtype=None, copy=None):
        return np.array([getattr(self, name) for name in H_NAMES], dtype=dtype)


@dataclass(frozen=True)
class ReleaseBounds:
    """Box bounds on h; defaults are the paper's (Section VI.A), :meth:`for_robot` scales
    them to another arm."""

    lower: np.ndarray = field(default_factory=lambda: PAPER_H_LOWER.copy())
    upper: np.ndarray = field(default_factory=lambda: PAPER_H_UPPER.copy())

    @classmethod
    def for_robot(cls, robot: Robot) -> ReleaseBounds:
        """The paper's bounds with the radius bounds scaled by the arm's reach against the
        paper's arm (:data:`PAPER_REACH_M`); powercube6 gets the paper's exactly."""
        scale = arm_reach_m(robot) / PAPER_REACH_M
        lower, upper = PAPER_H_LOWER.copy(), PAPER_H_UPPER.copy()
        if abs(scale - 1.0) > 1e-9:
            i = H_NAMES.index("radius_m")
            lower[i] *= scale
            upper[i] *= scale
        return cls(lower, upper)

    def __post_init__(self) -> None:
        lower = np.asarray(self.lower, dtype=float)
        upper = np.asarray(self.upper, dtype=float)
        if lower.shape != (8,) or upper.shape != (8,):
            raise InputError(f"bounds must have 8 components {H_NAMES}")
        for i, name in enumerate(H_NAMES):
            if not (math.isfinite(lower[i]) and math.isfinite(upper[i]) and lower[i] < upper[i]):
                raise InputError(
                    f"bounds on {name}: lower {lower[i]} must be finite and below upper {upper[i]}"
                )
        for name, lo, allowed in (("radius_m", 0.0, "> 0"), ("flight_time_s", 0.0, "> 0"),
                                  ("duration_s", 0.0, "> 0"), ("deceleration_ratio", 0.0, "in (0, 1)")):
            i = H_NAMES.index(name)
            if lower[i] <= lo:
                raise InputError(f"lower bound on {name} is {lower[i]}; it must be {allowed}")
        i = H_NAMES.index("deceleration_ratio")
        if upper[i] >= 1.0:
            raise InputError(f"upper bound on deceleration_ratio is {upper[i]}; it must be < 1")
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)


def check_h(h: np.ndarray) -> tuple[np.ndarray, bool]:
    """Validate a batch of h: finite, positive times and radius, 0 < d_r < 1.

    Returns:
        (h as (N, 8), whether a single h was given).
    """
    batch, single = as_batch(h, (8,), "h")
    ratio = batch[:, 7]
    if ((batch[:, 2] > 0.0).all() and (batch[:, 5:7] > 0.0).all()
            and ((ratio > 0.0) & (ratio < 1.0)).all()):
        return batch, single
    for name, bad, allowed in (
        ("radius_m", batch[:, 2] <= 0.0, "> 0"),
        ("flight_time_s", batch[:, 5] <= 0.0, "> 0"),
        ("duration_s", batch[:, 6] <= 0.0, "> 0"),
        ("deceleration_ratio", (ratio <= 0.0) | (ratio >= 1.0), "in (0, 1)"),
    ):
        if np.any(bad):
            k = int(np.argmax(bad))
            value = batch[k, H_NAMES.index(name)]
            raise InputError(f"h[{k}].{name} = {value}; it must be {allowed}")
    return batch, single


@nb.njit(cache=True)
def _release_point_kernel(centre, h, out):
    for n in range(h.shape[0]):
        s_theta, c_theta = sincos(h[n, 0])
        s_phi, c_phi = sincos(h[n, 1])
        out[n, 0] = centre[0] + h[n, 2] * c_phi * c_theta
        out[n, 1] = centre[1] + h[n, 2] * c_phi * s_theta
        out[n, 2] = centre[2] + h[n, 2] * s_phi


@nb.njit(cache=True)
def _release_frame_kernel(v0, gamma, out):
    for n in range(v0.shape[0]):
        speed = np.sqrt(v0[n, 0] ** 2 + v0[n, 1] ** 2 + v0[n, 2] ** 2)
        vx, vy, vz = v0[n, 0] / speed, v0[n, 1] / speed, v0[n, 2] / speed
        # z = v_hat x e_z = (vy, -vx, 0), horizontal and perpendicular to v0.
        horizontal = np.sqrt(vx * vx + vy * vy)
        if horizontal < VERTICAL_TOL:
            zx, zy = 0.0, 1.0
            # v_hat made exactly perpendicular to the fallback z.
            px, py, pz = 0.0, 0.0, 1.0 if vz > 0.0 else -1.0
        else:
            zx, zy = vy / horizontal, -vx / horizontal
            px, py, pz = vx, vy, vz
        # x = cos(gamma) v_hat + sin(gamma) (z x v_hat); z x v = (zy vz, -zx vz, zx vy - zy vx)
        s, c = sincos(gamma[n])
        xx = c * px + s * (zy * pz)
        xy = c * py + s * (-zx * pz)
        xz = c * pz + s * (zx * py - zy * px)
        # y = z x x with z = (zx, zy, 0)
        out[n, 0, 0], out[n, 1, 0], out[n, 2, 0] = xx, xy, xz
        out[n, 0, 1], out[n, 1, 1], out[n, 2, 1] = zy * xz, -zx * xz, zx * xy - zy * xx
        out[n, 0, 2], out[n, 1, 2], out[n, 2, 2] = zx, zy, 0.0


def release_point(centre_m: np.ndarray, h: np.ndarray) -> np.ndarray:
    """p0 = centre + r [cos(phi) cos(theta), cos(phi) sin(theta), sin(phi)], array (N, 3)."""
    out = np.empty((h.shape[0], 3))
    _release_point_kernel(*read_only((np.asarray(centre_m, dtype=float),
                                      np.ascontiguousarray(h))), out)
    return out


def translated_release(centre_m: np.ndarray, h: np.ndarray, offset_m: np.ndarray) -> np.ndarray:
    """The release vectors of the same throws moved by offset_m, array (N, 8).

    The release point moves by the offset and (gamma, omega, F_l, H_s, d_r) stay, so for a
    target moved by the same offset the release velocity v0, hence the release frame and
    the hand's spin, are unchanged: only the release position differs. This is the natural
    repair of a stored throw for a nearby target (a drop, v0 near 0, keeps its frame,
    which re-aiming from the same release point would turn arbitrarily).

    Args:
        centre_m: Centre of the release coordinates, (3,).
        h: Release vectors, (N, 8).
        offset_m: Offsets, (3,) or (N, 3).

    Raises:
        InputError: when a moved release point falls on the centre (no spherical coordinates).
    """
    batch, _ = check_h(h)
    p0 = release_point(centre_m, batch) + np.asarray(offset_m, dtype=float)
    relative = p0 - np.asarray(centre_m, dtype=float)
    radius = np.linalg.norm(relative, axis=1)
    if np.any(radius <= 0.0):
        raise InputError("a moved release point falls on the release centre; offset_m "
                         f"{np.asarray(offset_m).tolist()} is not allowed for these h")
    moved = batch.copy()
    moved[:, 0] = np.arctan2(relative[:, 1], relative[:, 0])
    moved[:, 1] = np.arcsin(np.clip(relative[:, 2] / radius, -1.0, 1.0))
    moved[:, 2] = radius
    return moved


def release_velocity(p0_m: np.ndarray, target_m: np.ndarray, flight_time_s: np.ndarray,
                     gravity_m_s2: np.ndarray) -> np.ndarray:
    """Ballistic release velocity v0 = (p_tr - p0) / F_l - g F_l / 2, array (N, 3).

    g is the gravity vector (pointing down), so for g = [0, 0, -9.81] the vertical
    component gains +9.81 F_l / 2: the ball then passes p_tr at t = F_l.
    """
    fl = np.asarray(flight_time_s)[:, None]
    return (np.asarray(target_m)[None, :] - p0_m) / fl - np.asarray(gravity_m_s2)[None, :] * fl / 2.0


def ballistic_position(p0_m: np.ndarray, v0_m_s: np.ndarray, t_s: np.ndarray,
                       gravity_m_s2: np.ndarray) -> np.ndarray:
    """Drag-free ball position p0 + v0 t + g t^2 / 2, array (N, 3) for t of shape (N,)."""
    t = np.asarray(t_s)[:, None]
    return p0_m + v0_m_s * t + np.asarray(gravity_m_s2)[None, :] * t * t / 2.0


def release_frame(v0_m_s: np.ndarray, gamma_rad: np.ndarray) -> np.ndarray:
    """Rotation of the release frame RF in the world, columns [x_RF, y_RF, z_RF], (N, 3, 3).

    z_RF = unit(v_hat x e_z) is horizontal and perpendicular to v0; when v0 is vertical
    (|v_hat x e_z| < VERTICAL_TOL) z_RF = +y of the base frame. x_RF is v_hat turned by
    gamma about z_RF, y_RF = z_RF x x_RF. At release the ball frame equals RF and the hand
    spins at omega about z_RF.

    Raises:
        InputError: when a release velocity is zero (release point on the target).
    """
    v0 = np.ascontiguousarray(v0_m_s, dtype=float)
    if np.any(np.linalg.norm(v0, axis=1) <= 0.0):
        raise InputError("release velocity is zero: the release point coincides with the target")
    out = np.empty((v0.shape[0], 3, 3))
    _release_frame_kernel(v0, np.ascontiguousarray(gamma_rad, dtype=float), out)
    return out
