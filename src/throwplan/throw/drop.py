"""Drops: the ball let go at rest above the target, the cheapest throws there are.

J = k_T H_s + k_B d_r + k_J (jerk integral) is least for the shortest motion (H_s at its
lower bound), braking at the smallest ratio (d_r at its lower bound) and no jerk: the arm
standing still, its release rates zero. A release at rest reaches the target when the
release point is straight above it by g F_l^2 / 2, so wherever such a point lies inside
the release bounds (radius, azimuth, elevation) for a flight time within its bounds, a
drop from it has J at the lower bound of every throw's
(:meth:`~throwplan.throw.model.ObjectiveWeights.floor`) if the arm holds that pose within
its limits and clear of everything. A local run that starts far from such a point may
not find it (the objective's descent leads to throws; docs/benchmarks.md).

The release frame needs a release velocity (``release_frame`` refuses zero), so a
candidate's release point sits ``DROP_OFFSET_M`` beside the exact one, which leaves a
release velocity of DROP_OFFSET_M / F_l, horizontal: its direction and gamma together
set the hand's orientation, and the candidates cover both on grids. A ball with drag
falls less far from rest (:func:`fall_m`), and its drop point is that much lower.
"""

from __future__ import annotations

import numpy as np

from throwplan.throw.flight import DRAG_FREE, FlightDrag
from throwplan.throw.release import H_NAMES, ReleaseBounds
from throwplan.throw.target import STILL, TargetMotion

DROP_FLIGHT_TIMES = 4
"""Flight times per target, spread over those whose exact drop point is within bounds."""
DROP_DIRECTIONS = 8
"""Directions of the release point's offset (hence of the release velocity), horizontal."""
DROP_GAMMAS = 8
"""Values of gamma, the release frame's turn about its z axis."""
DROP_OFFSET_M = 1e-7
"""How far a candidate's release point sits beside the exact drop point. The braking
segment's jerk grows as the release rates over h_b^2 (h_b = 8 ms at the bounds' least
H_s and d_r), so the release velocity must be tiny: 1e-4 m put J 4 % above the floor on a
powercube6 drop, 1e-7 m leaves 1e-7 of it; the velocity's direction is still exact to
about 1e-9 (rounding of the flight's v0 is ~1e-16 m/s)."""
_FLIGHT_GRID = 271
"""Flight times tried for a drop point within bounds (0.01 s apart on the paper's bounds)."""
_GAUSS_NODES, _GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(32)


def fall_m(flight_time_s: np.ndarray, gravity_m_s2: float,
           drag: FlightDrag = DRAG_FREE) -> np.ndarray:
    """How far a ball let go at rest falls in each flight time, m: |g| F^2 / 2 without
    drag; with the flights' drag (a = g - (c_q |v| + c_l) v) the closed-form speed from
    rest, v(t) = v_t (1 - e^(-lambda t)) / (1 - (v_t / v_2) e^(-lambda t)) with v_t > 0 >
    v_2 the roots of c_q v^2 + c_l v = |g| and lambda = c_q (v_t - v_2), integrated by
    32-point Gauss-Legendre quadrature (exact to rounding on these smooth speeds)."""
    flights = np.asarray(flight_time_s, dtype=float)
    if drag.steps == 0:
        return gravity_m_s2 * flights ** 2 / 2.0
    c_q, c_l = drag.quadratic_per_m, drag.linear_per_s
    root = np.sqrt(c_l * c_l + 4.0 * c_q * gravity_m_s2)
    terminal, other = (-c_l + root) / (2.0 * c_q), (-c_l - root) / (2.0 * c_q)
    rate = c_q * (terminal - other)
    times = flights[..., None] * (_GAUSS_NODES + 1.0) / 2.0
    decay = np.exp(-rate * times)
    speed = terminal * (1.0 - decay) / (1.0 - terminal / other * decay)
    return flights / 2.0 * (speed @ _GAUSS_WEIGHTS)


def drop_release_vectors(centre_m: np.ndarray, target_m: np.ndarray,
                         gravity_m_s2: np.ndarray, bounds: ReleaseBounds,
                         drag: FlightDrag = DRAG_FREE,
                         motion: TargetMotion = STILL) -> np.ndarray:
    """The drop candidates, release vectors (N, 8) within ``bounds`` (N = 0 where no drop
    point is, or where omega = 0 is out of bounds).

    Args:
        centre_m: The release centre, (3,).
        target_m: The target (a moving one's position at the plan's t = 0), (3,).
        gravity_m_s2: Gravity, (3,), not zero.
        bounds: The release bounds.
        drag: The flights' drag (:func:`~throwplan.throw.flight.flight_drag`).
        motion: The target's motion: each candidate drops onto its catch point (where the
            target is at the catch instant of its H_s, d_r and F_l).
    """
    lower, upper = bounds.lower, bounds.upper
    omega = H_NAMES.index("omega_rad_s")
    if not lower[omega] <= 0.0 <= upper[omega]:
        return np.zeros((0, 8))
    gravity = np.asarray(gravity_m_s2, dtype=float)
    centre, target = np.asarray(centre_m, dtype=float), np.asarray(target_m, dtype=float)
    # A still target's exact drop points lie on the segment above it from the fall
    # heights at the flight-time bounds: none is inside the radius bounds (most targets)
    # unless the segment meets the shell between them.
    g_norm = float(np.linalg.norm(gravity))
    up, offset = -gravity / g_norm, target - centre
    if not motion.moving:
        heights = fall_m(np.array([lower[5], upper[5]]), g_norm, drag)
        nearest = min(max(-float(offset @ up), heights[0]), heights[1])
        squared = [float(np.sum((offset + height * up) ** 2))
                   for height in (*heights, nearest)]
        if min(squared) > upper[2] ** 2 or max(squared) < lower[2] ** 2:
            return np.zeros((0, 8))

    def catch_points(flights):
        # The kernel's catch point of each flight time at the bounds' least H_s and d_r.
        h = np.zeros((len(flights), 8))
        h[:, 5], h[:, 6], h[:, 7] = flights, lower[6], lower[7]
        return motion.catch_point_m(target, h)

    flights = np.linspace(lower[5], upper[5], _FLIGHT_GRID)
    exact = catch_points(flights) + fall_m(flights, g_norm, drag)[:, None] * up
    inside = _inside(_spherical(exact - centre), lower, upper)
    if not inside.any():
        return np.zeros((0, 8))
    admissible = np.flatnonzero(inside)
    chosen = admissible[np.unique(np.linspace(0, len(admissible) - 1,
                                              DROP_FLIGHT_TIMES).round().astype(int))]
    flights, exact = flights[chosen], exact[chosen]
    # Horizontal unit directions: a basis of the plane normal to gravity.
    first = np.cross(up, [1.0, 0.0, 0.0] if abs(up[0]) < 0.9 else [0.0, 1.0, 0.0])
    first /= np.linalg.norm(first)
    second = np.cross(up, first)
    angles = 2.0 * np.pi * np.arange(DROP_DIRECTIONS) / DROP_DIRECTIONS
    directions = np.cos(angles)[:, None] * first + np.sin(angles)[:, None] * second
    points = exact[:, None] + DROP_OFFSET_M * directions[None]  # (flight, direction, 3)
    spherical = _spherical(points.reshape(-1, 3) - centre)
    gammas = -np.pi + (np.arange(DROP_GAMMAS) + 0.5) * 2.0 * np.pi / DROP_GAMMAS
    count = spherical.shape[0] * DROP_GAMMAS
    h = np.empty((count, 8))
    h[:, :3] = np.repeat(spherical, DROP_GAMMAS, axis=0)
    h[:, 3] = np.tile(gammas, spherical.shape[0])
    h[:, 4] = 0.0
    h[:, 5] = np.repeat(np.repeat(flights, DROP_DIRECTIONS), DROP_GAMMAS)
    h[:, 6] = lower[6]
    h[:, 7] = lower[7]
    return h[np.all((h >= lower) & (h <= upper), axis=1)]


def _spherical(relative: np.ndarray) -> np.ndarray:
    """(theta, phi, r) of points (N, 3) relative to the release centre (r > 0 assumed:
    the release bounds' radius is positive, so r = 0 is out of bounds either way)."""
    radius = np.linalg.norm(relative, axis=1)
    safe = np.where(radius > 0.0, radius, 1.0)
    return np.column_stack((np.arctan2(relative[:, 1], relative[:, 0]),
                            np.arcsin(np.clip(relative[:, 2] / safe, -1.0, 1.0)), radius))


def _inside(spherical: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    return np.all((spherical >= lower[:3]) & (spherical <= upper[:3]), axis=1)
