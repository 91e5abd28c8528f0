"""A plan's motion at display frames: every link's pose and the ball's position.

The viewer does not replay the plan's 1 kHz samples. It evaluates the spline itself at a
display rate (``DEFAULT_FRAME_RATE_HZ``), and adds the release instant exactly, so the
ball leaves the hand on a frame. The browser's player shows each frame until the next,
so 100 Hz still looks smooth at quarter speed (25 frames per second on screen), and the
file holds about a tenth of the samples a 1 kHz replay would need.

After release the ball follows the plan's own flight model (drag-free or with the plan's
ball and air). It stops at the target when the flight time ends, where it is caught.
The view then holds its last frame for ``DEFAULT_HOLD_S`` before looping.

The closest approach of each collision category is shown as the segment between the two
shapes' closest points at the instant the check found it (:func:`contact_segments`).
Its length is the exact distance of the unpadded shapes; the check's clearance, a lower
bound that includes the sampling pad, is never larger.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from throwplan.collision.closest import (
    ClosestPoints,
    box_box_closest_points,
    oriented_box,
    sphere_box_closest_points,
)
from throwplan.collision.model import collision_model
from throwplan.errors import InputError
from throwplan.kinematics.mdh import ball_pose, link_frames
from throwplan.plan.motion import JointMotion
from throwplan.plan.result import ThrowPlan
from throwplan.throw.flight import flight_states

DEFAULT_FRAME_RATE_HZ = 100.0
DEFAULT_HOLD_S = 0.5
MAX_FRAMES = 20_000
"""Bound on the frames of one view (200 s at 100 Hz): more is refused, not allocated."""


class PlanFrames(NamedTuple):
    """The plan at display frames (K of them).

    Attributes:
        t_s: Frame times, ascending, (K,).
        link_poses: Frames of links 0 (the base, identity) to 6 (the flange) in the
            base frame, (K, 7, 4, 4).
        ball_m: Ball centre, (K, 3).
        released: Whether the ball has left the hand, (K,).
        release_t_s: The release instant (one of ``t_s``).
        arrival_t_s: When the ball reaches the target (release + flight time).
        target_m: The target, (K, 3): a moving one where it is at each frame until the
            catch, then at the catch point (``plan.target_m``); a still one everywhere there.
    """

    t_s: np.ndarray
    link_poses: np.ndarray
    ball_m: np.ndarray
    released: np.ndarray
    release_t_s: float
    arrival_t_s: float
    target_m: np.ndarray


def frame_times(plan: ThrowPlan, rate_hz: float = DEFAULT_FRAME_RATE_HZ,
                hold_s: float = DEFAULT_HOLD_S, cycle: JointMotion | None = None) -> np.ndarray:
    """The display instants: a uniform grid at ``rate_hz`` over the motion and the flight,
    with the release instant inserted, then the hold.

    Raises:
        InputError: for a rate or hold that is not a finite positive number, or a view
            that would need more than ``MAX_FRAMES`` frames.
    """
    if not (math.isfinite(rate_hz) and rate_hz > 0.0):
        raise InputError(f"rate_hz = {rate_hz}; it must be a finite number > 0",
                         field="rate_hz", value=rate_hz, allowed="> 0")
    if not (math.isfinite(hold_s) and hold_s >= 0.0):
        raise InputError(f"hold_s = {hold_s}; it must be a finite number >= 0",
                         field="hold_s", value=hold_s, allowed=">= 0")
    shift = cycle.throw_start_s if cycle is not None else 0.0
    release = shift + plan.release.t_s
    motion_end = float(cycle.t_s[-1]) if cycle is not None else float(plan.spline.duration_s[0])
    end = max(motion_end, release + plan.h.flight_time_s)
    count = math.ceil(end * rate_hz) + 1
    if count > MAX_FRAMES:
        raise InputError(f"a view of {end:.2f} s at {rate_hz:g} Hz needs {count} frames; "
                         f"at most {MAX_FRAMES} are allowed: lower rate_hz",
                         field="rate_hz", value=rate_hz,
                         allowed=f"<= {MAX_FRAMES / end:.1f} Hz for this plan")
    grid = np.minimum(np.arange(count) / rate_hz, end)
    times = np.union1d(grid, [release])
    return np.append(times, end + hold_s) if hold_s > 0.0 else times


def plan_frames(plan: ThrowPlan, rate_hz: float = DEFAULT_FRAME_RATE_HZ,
                hold_s: float = DEFAULT_HOLD_S, cycle: JointMotion | None = None) -> PlanFrames:
    """The plan's links and ball at :func:`frame_times` (with ``cycle``: the whole cycle's
    :class:`~throwplan.plan.motion.JointMotion`, times from its start).

    Raises:
        InputError: for a plan without a throw (nothing moves), or a bad rate or hold.
    """
    if not plan.found:
        raise InputError(f"the plan has status '{plan.status}': there is no throw to show "
                         f"({plan.reason})", field="status", value=str(plan.status))
    t = frame_times(plan, rate_hz, hold_s, cycle)
    if cycle is None:
        duration = float(plan.spline.duration_s[0])
        # After H_s the arm rests at q(H_s): the spline's closed form would extrapolate.
        q = plan.spline.sample(np.minimum(t, duration))[0][0]
    else:
        q = cycle.sample(t)[0]
    poses = np.empty((t.size, 7, 4, 4))
    poses[:, 0] = np.eye(4)
    poses[:, 1:] = link_frames(plan.robot, q)
    release = plan.release.t_s + (cycle.throw_start_s if cycle is not None else 0.0)
    ball = _ball_centres(plan, t, q, release)
    arrival = float(release + plan.h.flight_time_s)
    if plan.target_motion is None:
        target = np.broadcast_to(plan.target_m, (t.size, 3))
    else:
        # The plan's clock is the view's: t = 0 where the target is at target_at_start_m.
        target = (plan.target_at_start_m
                  + plan.target_motion.velocity_m_s * np.minimum(t, arrival)[:, None])
    return PlanFrames(t, poses, ball, t >= release, float(release), arrival, target)


def _ball_centres(plan: ThrowPlan, t_s: np.ndarray, q_rad: np.ndarray,
                  release_t_s: float) -> np.ndarray:
    """The ball's centre (K, 3) at t (K,) with the arm at q (K, 6): in the hand before
    ``release_t_s``, then on the plan's flight, at the target once the flight time ends."""
    ball = ball_pose(plan.robot, q_rad)[:, :3, 3]
    after = np.flatnonzero(t_s >= release_t_s)
    if after.size:
        flight_t = np.minimum(t_s[after] - release_t_s, plan.h.flight_time_s)
        p0 = np.broadcast_to(plan.release.ball_position_m, (after.size, 3))
        v0 = np.broadcast_to(plan.release.ball_velocity_m_s, (after.size, 3))
        ball[after] = flight_states(p0, v0, flight_t, plan.ball, plan.gravity_m_s2,
                                    plan.air)[:, :3]
    return ball


class ContactSegment(NamedTuple):
    """One category's closest approach, as the view draws it.

    Attributes:
        category: ``robot-robot``, ``robot-obstacle``, ``ball-robot`` or ``ball-obstacle``.
        first, second: The two shapes' names (box, obstacle or ``ball``).
        t_s: The instant of the closest approach.
        clearance_m: The collision check's separation (a lower bound, pad included).
        points: The closest points of the unpadded shapes at ``t_s`` and their distance.
    """

    category: str
    first: str
    second: str
    t_s: float
    clearance_m: float
    points: ClosestPoints


def ball_radius_m(plan: ThrowPlan) -> float:
    """The thrown ball's radius: the plan's ball, else the robot description's."""
    return (plan.ball.radius_m if plan.ball is not None
            else plan.robot.description.ball_radius_m)


def contact_segments(plan: ThrowPlan) -> list[ContactSegment]:
    """The closest approach of every category the plan's collision check reports (none
    for a plan checked without a scene)."""
    if plan.collision is None or plan.scene is None:
        return []
    model = collision_model(plan.robot, plan.scene)
    duration = float(plan.spline.duration_s[0])
    segments = []
    for contact in plan.collision.by_category.values():
        t = float(contact.t_s)
        q = plan.spline.sample(np.array([min(t, duration)]))[0][0, 0]
        shapes = {}
        for name, pose, half in zip(model.box_names, model.box_poses(q), model.half):
            shapes[name] = oriented_box(pose, half)
        for name, pose, half in zip(model.obstacle_names, model.obstacle_poses(),
                                    model.obstacle_half):
            shapes[name] = oriented_box(pose, half)
        if "ball" in (contact.first, contact.second):
            other = contact.second if contact.first == "ball" else contact.first
            centre = _ball_centres(plan, np.array([t]), q[None], plan.release.t_s)[0]
            points = sphere_box_closest_points(centre, ball_radius_m(plan), shapes[other])
            first, second = "ball", other
        else:
            points = box_box_closest_points(shapes[contact.first], shapes[contact.second])
            first, second = contact.first, contact.second
        segments.append(ContactSegment(contact.category, first, second, t,
                                       float(contact.separation_m), points))
    return segments
