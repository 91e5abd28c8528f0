"""How robust a plan is: what release timing, tracking errors and the target's height do
to where the ball lands (issue 19, item 1).

The landing point is where the ball comes down through the target's height (the plane
through the target normal to gravity), with the plan's ball (drag where it has drag):
:func:`throwplan.throw.flight.landing_points`. Released at the planned instant it is the
target (to the planner's accuracy); the figures are of its displacement:

* **release timing**: the ball leaves the hand at h_a + delta, in the state of the
  hand then (the spline's q, qd through forward kinematics and the ball Jacobian).
  First order: |dL/d delta| by central differences of +-0.1 ms; and the landing errors of
  a sweep delta in ``TIMING_SWEEP_MS`` (released from the spline; after H_s the hand
  rests);
* **tracking errors**: dL/d(q, qd) at the release state, by central differences of
  1e-6 rad and 1e-6 rad/s: its largest singular values, in mm per mrad and mm per
  mrad/s, and the joint-space directions that reach them;
* **the target's height**: how far from the target's vertical the ball passes a plane
  higher by dz, per mm (|v_horizontal| / |v_vertical| at the landing).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from throwplan.kinematics import ball_pose_and_jacobian
from throwplan.throw.flight import checked_landing_states

TIMING_SWEEP_MS = (-10.0, -5.0, -2.0, 2.0, 5.0, 10.0)
"""The release-time offsets of the sweep, ms."""
_TIMING_STEP_S = 1e-4
_STATE_STEP = 1e-6
_OFFSETS_S = np.concatenate(([-_TIMING_STEP_S, _TIMING_STEP_S],
                             np.array(TIMING_SWEEP_MS) / 1000.0))
"""Release-time offsets flown: the central difference's two, then the sweep's, s."""
_STATE_STEPS = np.concatenate((np.eye(12), -np.eye(12))) * _STATE_STEP
"""The central differences' steps over (q, qd), one row each, (24, 12)."""


@dataclass(frozen=True)
class Robustness:
    """Sensitivities of a plan's landing point.

    Attributes:
        timing_mm_per_ms: |dL/d delta| at delta = 0, mm per ms of late release.
        timing_sweep_ms: The offsets of the sweep, ms.
        timing_sweep_mm: Landing error at each offset, mm.
        tracking_mm_per_mrad: Largest singular value of dL/dq, mm per mrad.
        tracking_position_direction: The unit joint-space direction reaching it, (6,).
        tracking_mm_per_mrad_s: Largest singular value of dL/dqd, mm per mrad/s.
        tracking_rate_direction: Its unit direction, (6,).
        height_mm_per_mm: Horizontal miss per mm of error in the target's height.
    """

    timing_mm_per_ms: float
    timing_sweep_ms: tuple[float, ...]
    timing_sweep_mm: tuple[float, ...]
    tracking_mm_per_mrad: float
    tracking_position_direction: np.ndarray
    tracking_mm_per_mrad_s: float
    tracking_rate_direction: np.ndarray
    height_mm_per_mm: float

    def as_dict(self) -> dict:
        return {"timing_mm_per_ms": self.timing_mm_per_ms,
                "timing_sweep_ms": list(self.timing_sweep_ms),
                "timing_sweep_mm": list(self.timing_sweep_mm),
                "tracking_mm_per_mrad": self.tracking_mm_per_mrad,
                "tracking_position_direction": self.tracking_position_direction.tolist(),
                "tracking_mm_per_mrad_s": self.tracking_mm_per_mrad_s,
                "tracking_rate_direction": self.tracking_rate_direction.tolist(),
                "height_mm_per_mm": self.height_mm_per_mm}


def _ball_states(robot, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pose, jacobian = ball_pose_and_jacobian(robot, q)
    return pose[:, :3, 3], np.einsum("nij,nj->ni", jacobian[:, :3, :], qd)


def robustness(plan) -> Robustness:
    """The sensitivities of ``plan``'s landing point (a found or partial ThrowPlan)."""
    robot, target = plan.robot, plan.target_m
    h_a = plan.release.t_s
    duration = float(plan.spline.duration_s[0])
    # Release timing: the ball in the hand's state at h_a + delta.
    offsets = _OFFSETS_S
    times = np.clip(h_a + offsets, 0.0, duration)
    q, qd, _, _ = (x[0] for x in plan.spline.sample(times))
    qd = np.where((h_a + offsets)[:, None] > duration, 0.0, qd)
    # Tracking errors: central differences over q and qd at the release state.
    q_r, qd_r = plan.release.q_rad, plan.release.qd_rad_s
    states = _STATE_STEPS
    # Every flight at once: the timing's, the differences', and the planned release's
    # (whose landing velocity gives the target height's slope).
    k = len(offsets)
    p0, v0 = _ball_states(robot, np.vstack([q, q_r + states[:, :6]]),
                          np.vstack([qd, qd_r + states[:, 6:]]))
    landed = checked_landing_states(np.vstack([p0, plan.release.ball_position_m]),
                                    np.vstack([v0, plan.release.ball_velocity_m_s]), target,
                                    plan.ball, plan.gravity_m_s2, plan.air)
    landing, moved, velocity = landed[:k, :3], landed[k:-1, :3], landed[-1, 3:]
    rate = (landing[1] - landing[0]) / (2.0 * _TIMING_STEP_S)
    sweep = np.linalg.norm(landing[2:] - target, axis=1)
    jacobian = ((moved[:12] - moved[12:]) / (2.0 * _STATE_STEP)).T  # (3, 12)
    _, (position_s, rate_s), (position_v, rate_v) = np.linalg.svd(
        np.stack((jacobian[:, :6], jacobian[:, 6:])))
    up = -plan.gravity_m_s2 / np.linalg.norm(plan.gravity_m_s2)
    vertical = abs(float(velocity @ up))
    horizontal = float(np.linalg.norm(velocity - (velocity @ up) * up))
    return Robustness(
        timing_mm_per_ms=float(np.linalg.norm(rate)),  # m/s = mm/ms
        timing_sweep_ms=TIMING_SWEEP_MS,
        timing_sweep_mm=tuple(float(v) for v in 1000.0 * sweep),
        tracking_mm_per_mrad=float(position_s[0]),  # m/rad = mm/mrad
        tracking_position_direction=_signed(position_v[0]),
        tracking_mm_per_mrad_s=float(rate_s[0]),
        tracking_rate_direction=_signed(rate_v[0]),
        height_mm_per_mm=horizontal / vertical if vertical > 0.0 else float("inf"))


def _signed(direction: np.ndarray) -> np.ndarray:
    """A singular vector with its largest component positive (a fixed sign)."""
    return direction if direction[np.argmax(np.abs(direction))] > 0 else -direction
