"""Moving targets: a target carried at constant velocity (a conveyor) is caught where it is
when the ball gets there.

The plan's clock starts at t = 0, where the target is at ``position_m``. The throw starts
``delay_s`` later (0 for a throw alone; the approach's duration in a pick-and-throw cycle,
:mod:`throwplan.plan.cycle`), releases the ball after h_a = (1 - d_r) H_s and the ball
flies for F_l, so the catch instant and point of a release vector h are

    t_c(h) = delay_s + (1 - d_r) H_s + F_l,    p_c(h) = position_m + v t_c(h).

The throw kernel aims each candidate at its own p_c(h) (the release velocity of
:func:`~throwplan.throw.release.release_velocity` towards p_c), which is smooth in h: the
optimiser moves the release timing and the flight time together with the catch point. A
still target (v = 0) gives p_c = position_m exactly, so plans for it are bitwise unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from throwplan._arrays import as_point
from throwplan.errors import InputError

__all__ = ["MAX_TARGET_DISTANCE_M", "MAX_TARGET_SPEED_M_S", "STILL", "TargetMotion",
           "target_point", "targets_within_bound"]

MAX_TARGET_DISTANCE_M = 1e6
"""The farthest target accepted, from the base: beyond any throw (the speed-bound proof
answers "out of reach" for targets past a few metres) and far below where the release
velocity's squares overflow (a target at 1e308 m made the closest partial solution's
landing computation fail)."""

MAX_TARGET_SPEED_M_S = 10.0
"""The fastest target accepted: an order above industrial conveyors (0.1-2 m/s)."""

MAX_DELAY_S = 60.0
"""The longest delay before the throw accepted (an approach of a minute is no cycle)."""


def targets_within_bound(points: np.ndarray) -> np.ndarray:
    """Whether each point of ``points`` (N, 3) is finite and within
    ``MAX_TARGET_DISTANCE_M`` of the base, (N,) booleans: the bound of :func:`target_point`
    for many points at once (a knowledge base's stored targets)."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    # The largest coordinate first: the norm of a far point overflows.
    near = np.all(np.isfinite(points), axis=1) & (
        np.max(np.abs(points), axis=1, initial=0.0) <= MAX_TARGET_DISTANCE_M)
    return near & (np.linalg.norm(np.where(near[:, None], points, 0.0), axis=1)
                   <= MAX_TARGET_DISTANCE_M)


def target_point(values: object, name: str = "target_m") -> np.ndarray:
    """A target point (3,): finite and within ``MAX_TARGET_DISTANCE_M`` of the base.

    Raises:
        InputError: naming ``name`` otherwise.
    """
    point = as_point(values, name)
    # math.hypot scales: no overflow for a far point (a finite one: as_point checked).
    if not math.hypot(*point.tolist()) <= MAX_TARGET_DISTANCE_M:
        raise InputError(f"{name} = {point.tolist()} is farther than "
                         f"{MAX_TARGET_DISTANCE_M:g} m from the base; allowed: within "
                         f"{MAX_TARGET_DISTANCE_M:g} m", field=name, value=point.tolist(),
                         allowed=f"|target| <= {MAX_TARGET_DISTANCE_M:g} m")
    return point


@dataclass(frozen=True)
class TargetMotion:
    """How the target moves: at ``velocity_m_s`` (3,) in the base frame, the throw starting
    ``delay_s`` after the target was at the plan's target point."""

    velocity_m_s: np.ndarray
    delay_s: float = 0.0

    def __post_init__(self) -> None:
        velocity = as_point(self.velocity_m_s, "target_velocity_m_s")
        # The largest component first: the norm of an absurd velocity overflows.
        speed = (float(np.linalg.norm(velocity))
                 if np.max(np.abs(velocity)) <= MAX_TARGET_SPEED_M_S else math.inf)
        if speed > MAX_TARGET_SPEED_M_S:
            raise InputError(f"target_velocity_m_s = {velocity.tolist()} ({speed:.3g} m/s); "
                             f"allowed: a speed <= {MAX_TARGET_SPEED_M_S:g} m/s",
                             field="target_velocity_m_s", value=velocity.tolist(),
                             allowed=f"|v| <= {MAX_TARGET_SPEED_M_S:g} m/s")
        delay = self.delay_s
        if (isinstance(delay, bool) or not isinstance(delay, (int, float, np.floating))
                or not (math.isfinite(delay) and 0.0 <= delay <= MAX_DELAY_S)):
            raise InputError(f"target delay_s = {delay!r}; allowed: a number in "
                             f"[0, {MAX_DELAY_S:g}] s", field="delay_s", value=delay,
                             allowed=f"[0, {MAX_DELAY_S:g}]")
        velocity.setflags(write=False)
        object.__setattr__(self, "velocity_m_s", velocity)
        object.__setattr__(self, "delay_s", float(delay))

    @classmethod
    def coerce(cls, motion, delay_s: float = 0.0) -> TargetMotion:
        """A TargetMotion from None (a still target), a velocity (3,) or a TargetMotion."""
        if motion is None:
            return cls(np.zeros(3), delay_s)
        if isinstance(motion, TargetMotion):
            return motion
        return cls(motion, delay_s)

    @property
    def moving(self) -> bool:
        return bool(np.any(self.velocity_m_s != 0.0))

    def with_delay(self, delay_s: float) -> TargetMotion:
        return TargetMotion(self.velocity_m_s, delay_s)

    def catch_time_s(self, h: np.ndarray) -> np.ndarray:
        """t_c of release vectors h (N, 8) or (8,): from the plan's t = 0 to the catch."""
        h = np.asarray(h, dtype=float)
        return self.delay_s + (1.0 - h[..., 7]) * h[..., 6] + h[..., 5]

    def catch_point_m(self, position_m: np.ndarray, h: np.ndarray) -> np.ndarray:
        """p_c of release vectors h (N, 8) or (8,), the target at t = 0 at ``position_m``;
        the same arithmetic as the kernel's (bitwise equal)."""
        t = self.catch_time_s(h)
        return np.asarray(position_m, dtype=float) + self.velocity_m_s * np.asarray(t)[..., None]

    def kernel_argument(self) -> tuple[np.ndarray, float]:
        """(v, delay) as the throw kernel reads them."""
        return (np.ascontiguousarray(self.velocity_m_s, dtype=float), float(self.delay_s))

    def as_dict(self) -> dict:
        return {"velocity_m_s": self.velocity_m_s.tolist(), "delay_s": self.delay_s}


STILL = TargetMotion(np.zeros(3))
"""A target that does not move."""
