"""Release point, ballistic velocity and the release frame convention."""

import math

import numpy as np
import pytest

from tests import fixtures
from throwplan.errors import InputError
from throwplan.throw import (
    H_NAMES,
    PAPER_H_LOWER,
    PAPER_H_UPPER,
    ReleaseBounds,
    ReleaseVector,
    ballistic_position,
    release_frame,
    release_point,
    release_velocity,
    translated_release,
)
from throwplan.throw.release import check_h

GRAVITY = np.array([0.0, 0.0, -9.81])


def _random_h(n, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(PAPER_H_LOWER, PAPER_H_UPPER, size=(n, 8))


def test_paper_bounds():
    np.testing.assert_allclose(PAPER_H_LOWER, fixtures.PAPER_H_MIN)
    np.testing.assert_allclose(PAPER_H_UPPER, fixtures.PAPER_H_MAX)


def test_release_point_spherical_coordinates():
    centre = np.array([0.1, -0.2, 0.27])
    h = _random_h(1000, 50)
    p0 = release_point(centre, h)
    offset = p0 - centre
    np.testing.assert_allclose(np.linalg.norm(offset, axis=1), h[:, 2], rtol=1e-14)
    np.testing.assert_allclose(np.arcsin(offset[:, 2] / h[:, 2]), h[:, 1], atol=1e-12)
    np.testing.assert_allclose(np.arctan2(offset[:, 1], offset[:, 0]), h[:, 0], atol=1e-12)


def test_ballistic_flight_reaches_target_at_flight_time():
    rng = np.random.default_rng(51)
    target = np.array([1.0, 1.0, -1.0])
    h = _random_h(1000, 52)
    p0 = release_point(np.array([0, 0, 0.27]), h) + rng.normal(0, 0.01, (1000, 3))
    v0 = release_velocity(p0, target, h[:, 5], GRAVITY)
    landing = ballistic_position(p0, v0, h[:, 5], GRAVITY)
    np.testing.assert_allclose(landing, np.broadcast_to(target, landing.shape), atol=1e-12)


def test_release_frame_convention():
    rng = np.random.default_rng(53)
    v0 = rng.normal(size=(2000, 3))
    gamma = rng.uniform(-math.pi, math.pi, 2000)
    rot = release_frame(v0, gamma)
    eye = np.broadcast_to(np.eye(3), rot.shape)
    np.testing.assert_allclose(np.transpose(rot, (0, 2, 1)) @ rot, eye, atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(rot), 1.0, atol=1e-12)
    x, z = rot[:, :, 0], rot[:, :, 2]
    v_hat = v0 / np.linalg.norm(v0, axis=1)[:, None]
    np.testing.assert_allclose(z[:, 2], 0.0, atol=1e-12)  # horizontal
    np.testing.assert_allclose(np.sum(z * v_hat, axis=1), 0.0, atol=1e-12)  # perpendicular
    expected_z = np.cross(v_hat, [0.0, 0.0, 1.0])
    expected_z /= np.linalg.norm(expected_z, axis=1)[:, None]
    np.testing.assert_allclose(z, expected_z, atol=1e-12)
    np.testing.assert_allclose(np.sum(x * v_hat, axis=1), np.cos(gamma), atol=1e-12)
    # gamma turns v_hat about z_RF, right-handed.
    np.testing.assert_allclose(np.sum(np.cross(v_hat, x) * z, axis=1), np.sin(gamma), atol=1e-12)


def test_release_frame_vertical_fallback():
    rot = release_frame(np.array([[0.0, 0.0, 2.0], [0.0, 0.0, -1.0]]), np.array([0.0, 0.3]))
    np.testing.assert_allclose(rot[:, :, 2], [[0, 1, 0], [0, 1, 0]], atol=1e-15)
    np.testing.assert_allclose(rot[0, :, 0], [0, 0, 1], atol=1e-15)


def test_release_vector_names_and_round_trip():
    h = np.array(fixtures.PAPER_H_OPTIMUM)
    vector = ReleaseVector.from_array(h)
    assert tuple(vector.as_dict()) == H_NAMES
    np.testing.assert_array_equal(vector.as_array(), h)
    assert vector.duration_s == pytest.approx(0.92)
    with pytest.raises(InputError, match="8 components"):
        ReleaseVector.from_array(h[:7])


@pytest.mark.parametrize(
    ("index", "value", "field"),
    [(6, 0.0, "duration_s"), (5, -0.1, "flight_time_s"), (7, 1.0, "deceleration_ratio"),
     (2, 0.0, "radius_m")],
)
def test_check_h_names_bad_field(index, value, field):
    h = np.array(fixtures.PAPER_H_OPTIMUM)
    h[index] = value
    with pytest.raises(InputError, match=f"h\\[0\\].{field} = {value}"):
        check_h(h)


def test_check_h_rejects_nan():
    h = np.array(fixtures.PAPER_H_OPTIMUM)
    h[3] = np.nan
    with pytest.raises(InputError, match="finite"):
        check_h(h)


def test_bounds_validation():
    lower = PAPER_H_LOWER.copy()
    lower[7] = 0.0
    with pytest.raises(InputError, match="deceleration_ratio"):
        ReleaseBounds(lower=lower)
    upper = PAPER_H_UPPER.copy()
    upper[0] = -2.0
    with pytest.raises(InputError, match="theta_rad"):
        ReleaseBounds(upper=upper)


def test_translated_release_moves_the_throw_and_keeps_its_velocity():
    rng = np.random.default_rng(12)
    centre = np.array([0.0, 0.0, 0.27])
    h = rng.uniform(PAPER_H_LOWER, PAPER_H_UPPER, size=(2000, 8))
    target = rng.uniform(-1.5, 1.5, size=(2000, 3))
    offset = rng.normal(0.0, 0.05, size=(2000, 3))
    moved = translated_release(centre, h, offset)
    np.testing.assert_array_equal(moved[:, 3:], h[:, 3:])
    p0, p1 = release_point(centre, h), release_point(centre, moved)
    np.testing.assert_allclose(p1, p0 + offset, atol=1e-12)
    gravity = np.array([0.0, 0.0, -9.81])
    v0 = release_velocity(p0, target[0], h[:, 5], gravity)
    v1 = np.array([release_velocity(p1[k:k + 1], target[0] + offset[k], h[k:k + 1, 5], gravity)[0]
                   for k in range(len(h))])
    np.testing.assert_allclose(v1, v0, atol=1e-9)
    np.testing.assert_allclose(release_frame(v1, moved[:, 3]), release_frame(v0, h[:, 3]),
                               atol=1e-9)
    with pytest.raises(InputError, match="falls on the release centre"):
        translated_release(centre, h[:1], centre - p0[0])
