"""Whole-throw collision checks: pair proofs, the sampling argument, rejects and accepts."""

import coal
import numpy as np
import pytest

from tests.helpers import default_description_mapping, random_configurations
from throwplan.collision import CollisionModel, box_separation, load_scene
from throwplan.collision.model import _box_world, _pair_separation
from throwplan.collision.scene import scene_from_mapping
from throwplan.errors import InputError
from throwplan.kinematics import link_frames
from throwplan.plan import plan_throw
from throwplan.robot import robot_from_mapping
from throwplan.throw import TwoSegmentSpline


@pytest.fixture(scope="module")
def model(robot):
    return CollisionModel(robot)


def _world_boxes(model, q):
    frames = link_frames(model.robot, q)
    centres = np.empty((len(model.link), 3))
    rotations = np.empty((len(model.link), 3, 3))
    _box_world(frames, model.link, model.local, centres, rotations)
    return centres, rotations


def test_pairs_proven_apart_never_meet(robot, model):
    proven = [pair for pair, note in model.pair_notes.items() if note.startswith("proven")]
    assert len(proven) >= 5
    index = {name: i for i, name in enumerate(model.box_names)}
    q = random_configurations(robot, 20_000, seed=100)
    worst = np.inf
    for k in range(len(q)):
        c, r = _world_boxes(model, q[k])
        i = np.array([index[a] for a, _ in proven])
        j = np.array([index[b] for _, b in proven])
        worst = min(worst, box_separation(c[i], r[i], model.half[i], c[j], r[j],
                                          model.half[j]).min())
    assert worst > 0.0


def test_adjacent_links_are_skipped_and_the_rest_checked(model):
    for (a, b), note in model.pair_notes.items():
        la = model.link[model.box_names.index(a)]
        lb = model.link[model.box_names.index(b)]
        if abs(la - lb) <= 1:
            assert note.startswith("adjacent")
        else:
            assert note == "checked" or note.startswith("proven")
    assert len(model.pairs_robot) == sum(note == "checked" for note in model.pair_notes.values())


def _spline_through(q_start, q_end, duration=1.0, ratio=0.4):
    """The rest-to-rest spline whose endpoints are q_start and q_end."""
    h_b = ratio * duration
    h_a = duration - h_b
    qd_r = (q_end - q_start) / (2 * (h_a + h_b) / 3)
    q_r = q_start + 2 * qd_r * h_a / 3
    return q_r, qd_r, h_a, h_b


def _dense_min_separation(model, q_r, qd_r, h_a, h_b, rate=20_000):
    """Brute force: unpadded boxes at a 20 kHz sampling."""
    spline = TwoSegmentSpline(q_r[None], qd_r[None], np.array([h_a]), np.array([h_b]))
    t = np.linspace(0, h_a + h_b, int((h_a + h_b) * rate) + 1)
    q = spline.sample(t)[0][0]
    i, j = model.pairs_robot.T
    worst = np.inf
    for k in range(0, len(t)):
        c, r = _world_boxes(model, q[k])
        worst = min(worst, box_separation(c[i], r[i], model.half[i], c[j], r[j],
                                          model.half[j]).min())
    return worst


def _coal_min_distance(model, q_r, qd_r, h_a, h_b, rate=2_000):
    """The true smallest distance of the checked pairs (coal) at a 2 kHz sampling."""
    spline = TwoSegmentSpline(q_r[None], qd_r[None], np.array([h_a]), np.array([h_b]))
    t = np.linspace(0, h_a + h_b, int((h_a + h_b) * rate) + 1)
    q = spline.sample(t)[0][0]
    boxes = [coal.Box(*(2 * half)) for half in model.half]
    request = coal.DistanceRequest()
    worst = np.inf
    for k in range(len(t)):
        c, r = _world_boxes(model, q[k])
        for i, j in model.pairs_robot:
            result = coal.DistanceResult()
            coal.distance(boxes[i], coal.Transform3s(r[i], c[i]), boxes[j],
                          coal.Transform3s(r[j], c[j]), request, result)
            worst = min(worst, result.min_distance)
    return worst


def test_sampling_argument_is_sound_and_tight(robot, model):
    rng = np.random.default_rng(101)
    for trial in range(5):
        q0 = random_configurations(robot, 1, seed=int(rng.integers(1 << 30)))[0]
        q1 = random_configurations(robot, 1, seed=int(rng.integers(1 << 30)))[0]
        q_r, qd_r, h_a, h_b = _spline_through(q0, q1)
        report = model.check_throw(q_r, qd_r, h_a, h_b)
        padded = report.by_category["robot-robot"].separation_m
        dense = _dense_min_separation(model, q_r, qd_r, h_a, h_b)
        assert dense - padded <= 2 * report.pad_m + 2 * model.pad_m
        if trial < 2:  # sound: below the true distance (coal) at every instant sampled
            assert padded <= _coal_min_distance(model, q_r, qd_r, h_a, h_b) + 1e-12


def test_pair_separation_is_a_lower_bound_at_least_sat_and_skips_exactly():
    from tests.collision.test_sat import _coal, _random_pairs

    ca, ra, ea, cb, rb, eb = _random_pairs(7, 5000)
    hits, distance = _coal(ca, ra, ea, cb, rb, eb)
    sat = box_separation(ca, ra, ea, cb, rb, eb)
    ra_, rb_ = np.linalg.norm(ea, axis=1), np.linalg.norm(eb, axis=1)
    value = np.array([_pair_separation(ca[k], ra[k], ea[k], ra_[k], cb[k], rb[k], eb[k],
                                       rb_[k], np.inf) for k in range(len(ca))])
    swapped = np.array([_pair_separation(cb[k], rb[k], eb[k], rb_[k], ca[k], ra[k], ea[k],
                                         ra_[k], np.inf) for k in range(len(ca))])
    np.testing.assert_allclose(value, swapped, rtol=0, atol=1e-12)
    assert np.all(value >= sat)
    assert np.all((value > 0) == ~hits)
    apart = ~hits
    assert np.all(value[apart] <= distance[apart] + 1e-9)
    assert np.mean(value[apart] > sat[apart] + 1e-9) > 0.01  # the sphere gap does tighten
    # Below the bound the value is exact; at or above it, what comes back is at least the
    # bound and at most the value (a skip, or SAT stopped at its first axis past the bound).
    for k in range(1000):
        for bound in (value[k] + 0.01, value[k] - 0.01, value[k] - 1.0):
            cut = _pair_separation(ca[k], ra[k], ea[k], ra_[k], cb[k], rb[k], eb[k], rb_[k],
                                   bound)
            if value[k] < bound:
                assert cut == value[k]
            else:
                assert bound <= cut and (cut <= value[k] or cut == np.inf)


def test_colliding_trajectory_is_rejected_and_clear_one_accepted(robot, model):
    # Swing the forearm down through the support tube: q2 from -90 (up) to +45 deg (down
    # and forward) with the elbow folded back at q3 = -200 deg brings it past the base.
    q_start = np.radians([0.0, -90.0, -90.0, 0.0, 0.0, 0.0])
    q_end = np.radians([0.0, 40.0, -200.0, 0.0, 0.0, 0.0])
    report = model.check_throw(*_spline_through(q_start, q_end))
    assert not report.collision_free
    assert {report.closest.first, report.closest.second} & {"support_tube", "support_plate",
                                                            "joint1_module", "floor"}
    clear = model.check_throw(*_spline_through(np.radians([0, -90, -90, 0, 30, 0.0]),
                                               np.radians([40, -70, -100, 20, 60, 10.0])))
    assert clear.collision_free and clear.min_clearance_m > 0


def test_ball_thrown_through_the_arm_is_caught(robot, model):
    q_rest = np.radians([0.0, -90.0, -90.0, 0.0, 0.0, 0.0])
    q_r, qd_r, h_a, h_b = _spline_through(q_rest, q_rest + 1e-6)
    c, _ = _world_boxes(model, q_rest)
    tube = c[model.box_names.index("upper_arm_tube")]
    start = tube + np.array([0.5, 0.0, 0.0])
    # Straight through the upper-arm tube, arriving at a target beyond it.
    target = tube - np.array([0.5, 0.0, 0.0])
    flight = 0.3
    v0 = (target - start) / flight - np.array([0, 0, -9.81]) * flight / 2
    report = model.check_throw(q_r, qd_r, h_a, h_b, start, v0, flight, target)
    contact = report.by_category["ball-robot"]
    assert contact.separation_m < 0 and contact.second in ("upper_arm_tube", "joint3_module")
    assert not report.collision_free


def test_planned_throws_are_collision_free(robot, model):
    plan = plan_throw(robot)
    assert plan.collision.collision_free
    again = model.check_throw(plan.release.q_rad, plan.release.qd_rad_s, plan.release.t_s,
                              plan.h.duration_s - plan.release.t_s, plan.release.ball_position_m,
                              plan.release.ball_velocity_m_s, plan.h.flight_time_s, plan.target_m)
    assert again.min_clearance_m == pytest.approx(plan.collision.min_clearance_m)


def test_scene_with_a_bin(robot):
    plan = plan_throw(robot, scene=load_scene("table_bin"))
    assert plan.found and plan.collision.collision_free
    assert "bin_wall_xm" in CollisionModel(robot, load_scene("table_bin")).obstacle_names


def test_bad_scene_and_missing_boxes(robot):
    with pytest.raises(InputError, match=r"obstacles\[1\].half_extents_m"):
        scene_from_mapping({"name": "x", "obstacles": [
            {"name": "a", "pose": {"translation_m": [0, 0, 0]}, "half_extents_m": [1, -1, 1]}]})
    with pytest.raises(InputError, match="neither a built-in scene"):
        load_scene("nope")
    data = default_description_mapping()
    data["collision_boxes"] = []
    with pytest.raises(InputError, match="no collision_boxes"):
        CollisionModel(robot_from_mapping(data))
