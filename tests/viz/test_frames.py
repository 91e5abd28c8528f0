"""The viewer's display frames and closest-approach segments, against independent forms:
the parabola for the drag-free flight, the target for the flight's end, the collision
check's lower bounds for the segments."""

import numpy as np
import pytest

import throwplan as tp
from throwplan.kinematics.mdh import ball_pose, link_frames
from throwplan.viz.frames import (
    MAX_FRAMES,
    contact_segments,
    frame_times,
    plan_frames,
)


@pytest.fixture(scope="module")
def plan():
    return tp.plan_throw(tp.load_robot("powercube6"), [1.0, 1.0, -1.0])


@pytest.fixture(scope="module")
def tennis_plan():
    return tp.plan_throw(tp.load_robot("powercube6"), [1.4, 0.6, -0.6],
                         ball=tp.load_ball("tennis"))


def test_frames_cover_the_motion_and_flight_with_the_release_instant_on_a_frame(plan):
    t = frame_times(plan, 100.0, hold_s=0.5)
    end = max(float(plan.spline.duration_s[0]), plan.release.t_s + plan.h.flight_time_s)
    assert t[0] == 0.0 and np.all(np.diff(t) > 0.0)
    assert np.any(t == plan.release.t_s)
    assert t[-2] == pytest.approx(end) and t[-1] == pytest.approx(end + 0.5)
    assert np.diff(t[:-1]).max() <= 0.01 + 1e-12


def test_ball_rides_the_hand_then_follows_the_parabola_to_the_target(plan):
    frames = plan_frames(plan, 100.0)
    q = plan.spline.sample(np.minimum(frames.t_s, plan.spline.duration_s[0]))[0][0]
    hand = ball_pose(plan.robot, q)[:, :3, 3]
    before = ~frames.released
    np.testing.assert_allclose(frames.ball_m[before], hand[before], atol=1e-12)
    tau = np.minimum(frames.t_s, frames.arrival_t_s)[frames.released] - frames.release_t_s
    p0, v0, g = plan.release.ball_position_m, plan.release.ball_velocity_m_s, plan.gravity_m_s2
    parabola = p0 + v0 * tau[:, None] + 0.5 * g * tau[:, None] ** 2
    np.testing.assert_allclose(frames.ball_m[frames.released], parabola, atol=1e-12)
    assert np.linalg.norm(frames.ball_m[-1] - plan.target_m) < 1e-6


def test_link_poses_follow_the_spline_and_rest_after_the_motion(plan):
    frames = plan_frames(plan, 50.0)
    duration = float(plan.spline.duration_s[0])
    last = link_frames(plan.robot, plan.spline.end_position_rad()[0])
    for k in np.flatnonzero(frames.t_s >= duration):
        np.testing.assert_allclose(frames.link_poses[k, 1:], last, atol=1e-12)
    np.testing.assert_array_equal(frames.link_poses[:, 0], np.broadcast_to(np.eye(4),
                                                                          (frames.t_s.size, 4, 4)))


def test_drag_flight_ends_on_the_target(tennis_plan):
    assert tennis_plan.found
    frames = plan_frames(tennis_plan)
    assert np.linalg.norm(frames.ball_m[-1] - tennis_plan.target_m) < 1e-3


def test_segments_are_never_shorter_than_the_checks_lower_bound(plan, tennis_plan):
    for p in (plan, tennis_plan):
        segments = contact_segments(p)
        assert {s.category for s in segments} == set(p.collision.by_category)
        for segment in segments:
            assert segment.points.distance_m >= segment.clearance_m - 1e-9
            # The bound is tight up to the sampling pads and the SAT bound's slack.
            assert segment.points.distance_m <= segment.clearance_m + 0.02


def test_a_plan_without_a_throw_or_with_a_bad_rate_is_refused(plan):
    from throwplan.errors import InputError

    with pytest.raises(InputError, match="rate_hz"):
        frame_times(plan, float("nan"))
    with pytest.raises(InputError, match=f"at most {MAX_FRAMES}"):
        frame_times(plan, 1e9)
    none = tp.plan_throw(tp.load_robot("powercube6"), [9.0, 9.0, 5.0])
    assert not none.found
    with pytest.raises(InputError, match="no throw to show"):
        plan_frames(none)


def test_a_cycle_plays_from_its_start_state_and_releases_at_its_throws_instant():
    pytest.importorskip("ruckig")
    from throwplan.plan.cycle import JointState, cycle_to_dict, plan_cycle

    robot = tp.load_robot("powercube6")
    start = JointState(np.radians([30.0, -100.0, -70.0, 0.0, 40.0, 0.0]))
    cycle = plan_cycle(robot, [1.0, 1.0, -1.0], start, start)
    motion = tp.JointMotion.from_plan_file(cycle_to_dict(cycle))
    frames = plan_frames(cycle.throw, 100.0, cycle=motion)
    np.testing.assert_allclose(frames.link_poses[0, 1:], link_frames(robot, start.q_rad),
                               atol=1e-12)
    release = cycle.segments[1].t_start_s + cycle.throw.release.t_s
    assert frames.release_t_s == pytest.approx(release)
    assert np.any(frames.t_s == frames.release_t_s)
    assert frames.t_s[-2] == pytest.approx(max(cycle.cycle_time_s,
                                               release + cycle.throw.h.flight_time_s))
    # In the hand until the release, on the target when the flight ends.
    k = int(np.searchsorted(frames.t_s, release)) - 1
    q = np.array([np.interp(frames.t_s[k], motion.t_s, motion.q_rad[:, j]) for j in range(6)])
    np.testing.assert_allclose(frames.ball_m[k], ball_pose(robot, q)[:3, 3], atol=1e-12)
    assert np.linalg.norm(frames.ball_m[-1] - cycle.throw.target_m) < 1e-6


def test_a_moving_target_travels_in_the_view_and_meets_the_ball_at_the_catch():
    velocity = np.array([0.3, -0.2, 0.0])
    plan = tp.plan_throw(tp.load_robot("powercube6"), [1.0, 1.0, -1.0],
                         target_velocity_m_s=velocity)
    assert plan.found
    frames = plan_frames(plan, 200.0)
    np.testing.assert_allclose(frames.target_m[0], plan.target_at_start_m, atol=1e-12)
    k = int(np.argmin(np.abs(frames.t_s - frames.arrival_t_s)))
    # The frame nearest the catch: the target has moved v t there, and the flying ball
    # (integrated by the view) is where the target is.
    np.testing.assert_allclose(frames.target_m[k], plan.target_at_start_m
                               + velocity * min(frames.t_s[k], frames.arrival_t_s),
                               atol=1e-12)
    gap = abs(frames.t_s[k] - frames.arrival_t_s)
    speed = np.linalg.norm(plan.release.ball_velocity_m_s) + 10.0 * plan.h.flight_time_s
    assert np.linalg.norm(frames.ball_m[k] - frames.target_m[k]) <= speed * gap + 1e-6
    np.testing.assert_allclose(frames.target_m[-1], plan.target_m, atol=1e-12)
