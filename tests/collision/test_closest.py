"""Closest points of boxes and of a sphere and a box, against coal (the oracle)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from throwplan.collision.closest import (
    box_box_closest_points,
    oriented_box,
    sphere_box_closest_points,
)
from throwplan.errors import InputError

coal = pytest.importorskip("coal")

DISTANCE_TOL_M = 1e-7
"""coal's GJK/EPA tolerance is ~1e-8 m on boxes of this size; ours is lsq_linear's."""


def _random_box(rng):
    pose = np.eye(4)
    pose[:3, :3] = Rotation.random(random_state=rng).as_matrix()
    pose[:3, 3] = rng.uniform(-0.6, 0.6, 3)
    return oriented_box(pose, rng.uniform(0.02, 0.3, 3)), pose


def _coal_distance(shape_a, pose_a, shape_b, pose_b):
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    ta = coal.Transform3s(pose_a[:3, :3], pose_a[:3, 3])
    tb = coal.Transform3s(pose_b[:3, :3], pose_b[:3, 3])
    return coal.distance(shape_a, ta, shape_b, tb, request, result), result


def test_box_box_distance_and_points_agree_with_coal_on_500_random_pairs():
    rng = np.random.default_rng(11)
    apart = 0
    for _ in range(500):
        (a, pose_a), (b, pose_b) = _random_box(rng), _random_box(rng)
        ours = box_box_closest_points(a, b)
        distance, _ = _coal_distance(coal.Box(*(2 * a.half_extents_m)), pose_a,
                                          coal.Box(*(2 * b.half_extents_m)), pose_b)
        if distance <= 0.0:
            assert ours.distance_m <= DISTANCE_TOL_M
            continue
        apart += 1
        assert ours.distance_m == pytest.approx(distance, abs=DISTANCE_TOL_M)
        # The points lie on their boxes and are as far apart as the distance.
        for point, box in ((ours.first_m, a), (ours.second_m, b)):
            local = box.rotation.T @ (point - box.centre_m)
            assert np.all(np.abs(local) <= box.half_extents_m + 1e-9)
        assert np.linalg.norm(ours.first_m - ours.second_m) == pytest.approx(ours.distance_m)
    assert apart > 200  # the draw exercises separated pairs, not only overlaps


def test_sphere_box_distance_agrees_with_coal_on_500_random_cases():
    rng = np.random.default_rng(12)
    for _ in range(500):
        box, pose = _random_box(rng)
        centre, radius = rng.uniform(-0.8, 0.8, 3), rng.uniform(0.01, 0.1)
        ours = sphere_box_closest_points(centre, radius, box)
        sphere_pose = np.eye(4)
        sphere_pose[:3, 3] = centre
        distance, _ = _coal_distance(coal.Sphere(radius), sphere_pose,
                                     coal.Box(*(2 * box.half_extents_m)), pose)
        assert ours.distance_m == pytest.approx(max(distance, 0.0), abs=DISTANCE_TOL_M)
        if ours.distance_m > 0.0:
            assert np.linalg.norm(ours.first_m - centre) == pytest.approx(radius)


def test_bad_boxes_and_radii_are_refused_naming_the_field():
    with pytest.raises(InputError, match="half extents"):
        oriented_box(np.eye(4), [0.1, -0.1, 0.1])
    box = oriented_box(np.eye(4), [0.1, 0.1, 0.1])
    with pytest.raises(InputError, match="radius_m"):
        sphere_box_closest_points([1.0, 0.0, 0.0], float("nan"), box)
