"""Which targets no throw can reach: a proof from the arm's speed and the release bounds.

Every point of the hand moves at most V = sum_k |qd_k|max R_k, R_k bounding the distance
from joint k's axis to the ball centre (the chain of |(a, d)| offsets beyond joint k plus
|T_ball|'s offset, whatever the configuration). |qd_k|max is the least of what the
constraints allow the release rate: the velocity limit (4); the acceleration step
2 |qd_r| / min(h_a, h_b) of the spline (:mod:`throwplan.throw.spline`) within the
acceleration limit (5), so |qd_r| <= a_max m / 2; and the jerk 2 |qd_r| / min(h_a, h_b)^2
within the jerk limit (6), so |qd_r| <= j_max m^2 / 2, with m the largest min(h_a, h_b)
the bounds on H_s and the deceleration ratio allow. A throw released from p0, within r_max of
the release centre c (the radius bound of h), reaches the target t at flight time F only
with v0 = (t - p0) / F - g F / 2, so |v0| <= V needs

    f(F) = |t - c - g F^2 / 2| - r_max - V F <= 0

for some F in the flight-time bounds. f has slope at most |g| F_max + V, so f above that
slope times half a grid step at every point of a grid of F proves f > 0 on the whole
interval: no throw within the bounds reaches t. The test is one-sided: a target it does
not refuse may still be out of reach of the joint limits.
"""

from __future__ import annotations

import numpy as np

from throwplan._arrays import as_batch
from throwplan.dynamics.rnea import GRAVITY_M_S2
from throwplan.robot import Robot
from throwplan.throw.release import ReleaseBounds

_GRID = 2001


def release_rate_bound_rad_s(robot: Robot, bounds: ReleaseBounds) -> np.ndarray:
    """The largest |qd_r| per joint (n,) any spline within the bounds can release with
    under constraints (4)-(6): min(velocity limit, a_max m / 2, j_max m^2 / 2), m the
    largest min(h_a, h_b) = H_s min(r, 1 - r) over H_s and the deceleration ratio r in
    their bounds."""
    ratio = min(max(0.5, float(bounds.lower[7])), float(bounds.upper[7]))
    shortest = float(bounds.upper[6]) * min(ratio, 1.0 - ratio)
    return np.minimum.reduce([robot.velocity_limit_rad_s,
                              robot.acceleration_limit_rad_s2 * shortest / 2.0,
                              robot.jerk_limit_rad_s3 * shortest ** 2 / 2.0])


def ball_speed_bound_m_s(robot: Robot, bounds: ReleaseBounds | None = None) -> float:
    """V = sum_k |qd_k|max R_k: no configuration moves the ball centre faster, |qd_k|max
    the velocity limits, or with ``bounds`` the release rates those bounds' splines allow
    (:func:`release_rate_bound_rad_s`)."""
    step = np.hypot(robot.mdh_a_m, robot.mdh_d_m)  # |o_m - o_(m-1)|, m = 1..n
    offset = float(np.linalg.norm(robot.transform_ball_to_flange[:3, 3]))
    radius = np.array([step[k:].sum() for k in range(1, robot.n_joints + 1)]) + offset
    rates = (robot.velocity_limit_rad_s if bounds is None
             else release_rate_bound_rad_s(robot, bounds))
    return float(np.sum(rates * radius))


def unreachable_reason(robot: Robot, bounds: ReleaseBounds) -> str:
    """What :func:`provably_unreachable`'s proof rests on, for a message: "no throw within
    the h bounds (release radius, flight time and ball speed bounds)"."""
    return (f"no throw within the h bounds (release radius <= {bounds.upper[2]:g} m, flight "
            f"time <= {bounds.upper[5]:g} s, ball speed <= "
            f"{ball_speed_bound_m_s(robot, bounds):.2f} m/s at the release rates the joint "
            "velocity, acceleration and jerk limits allow)")


def provably_unreachable(robot: Robot, targets_m, bounds: ReleaseBounds | None = None,
                         gravity_m_s2=GRAVITY_M_S2) -> np.ndarray:
    """True for every target (N, 3) that no throw within the bounds can reach, (N,)."""
    targets, _ = as_batch(targets_m, (3,), "targets_m")
    bounds = bounds or ReleaseBounds.for_robot(robot)
    gravity = np.asarray(gravity_m_s2, dtype=float)
    speed = ball_speed_bound_m_s(robot, bounds)
    r_max = float(bounds.upper[2])
    f_lo, f_hi = float(bounds.lower[5]), float(bounds.upper[5])
    flight = np.linspace(f_lo, f_hi, _GRID)
    slope = float(np.linalg.norm(gravity)) * f_hi + speed
    tolerance = slope * (flight[1] - flight[0]) / 2.0
    centre = robot.release_centre_m

    def all_excess_above(points, times):
        relative = (points - centre)[:, None, :] - (
            gravity[None, None, :] * times[None, :, None] ** 2 / 2.0)
        excess = np.linalg.norm(relative, axis=2) - r_max - speed * times[None, :]
        return np.all(excess > tolerance, axis=1)

    # Every 100th flight time first: a target one of them already fails to exclude (the
    # common, reachable case) needs no more; the others get the whole grid, so the answer
    # is the whole grid's either way.
    proven = all_excess_above(targets, flight[::100])
    if proven.any():
        proven[proven] = all_excess_above(targets[proven], flight)
    return proven

