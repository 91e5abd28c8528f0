"""The separating-axis test against coal on random, near-touching and parallel box pairs."""

import coal
import numpy as np
import pytest

from throwplan.collision.sat import box_separation, sphere_box_separation

N_RANDOM = 100_000
# Pairs closer than this to touching may be called either way: edges within PARALLEL_TOL
# (1e-6 rad) of parallel are decided by the face axes, which err towards "overlap".
BOUNDARY_TOL = 1e-6


def _rotations(rng, n):
    quat = rng.normal(size=(n, 4))
    quat /= np.linalg.norm(quat, axis=1)[:, None]
    w, x, y, z = quat.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], 1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], 1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], 1),
    ], 1)


def _coal(ca, ra, ea, cb, rb, eb):
    """coal's (collide, signed distance) for each pair."""
    request = coal.CollisionRequest()
    distance_request = coal.DistanceRequest()
    hits, distances = [], []
    for k in range(len(ca)):
        a, b = coal.Box(*(2 * ea[k])), coal.Box(*(2 * eb[k]))
        ta, tb = coal.Transform3s(ra[k], ca[k]), coal.Transform3s(rb[k], cb[k])
        hits.append(coal.collide(a, ta, b, tb, request, coal.CollisionResult()) > 0)
        result = coal.DistanceResult()
        coal.distance(a, ta, b, tb, distance_request, result)
        distances.append(result.min_distance)
    return np.array(hits), np.array(distances)


def _random_pairs(seed, n):
    rng = np.random.default_rng(seed)
    return (rng.normal(0, 0.3, (n, 3)), _rotations(rng, n), rng.uniform(0.01, 0.3, (n, 3)),
            rng.normal(0, 0.3, (n, 3)), _rotations(rng, n), rng.uniform(0.01, 0.3, (n, 3)))


def _near_touching_pairs(seed, n):
    """B's face parallel to one of A's, at a gap in [-1e-3, 1e-3] m, with random slides."""
    rng = np.random.default_rng(seed)
    ra = _rotations(rng, n)
    ea = rng.uniform(0.02, 0.3, (n, 3))
    eb = rng.uniform(0.02, 0.3, (n, 3))
    # Align B's axis 0 with A's axis 0, then spin B about it: faces stay parallel.
    angle = rng.uniform(-np.pi, np.pi, n)
    c, s = np.cos(angle), np.sin(angle)
    spin = np.zeros((n, 3, 3))
    spin[:, 0, 0] = 1
    spin[:, 1, 1], spin[:, 1, 2], spin[:, 2, 1], spin[:, 2, 2] = c, -s, s, c
    rb = ra @ spin
    gap = rng.uniform(-1e-3, 1e-3, n)
    slide = rng.uniform(-0.5, 0.5, (n, 2)) * np.minimum(ea[:, 1:], eb[:, 1:])
    local = np.column_stack([ea[:, 0] + eb[:, 0] + gap, slide])
    ca = rng.normal(0, 0.3, (n, 3))
    cb = ca + np.einsum("nij,nj->ni", ra, local)
    return ca, ra, ea, cb, rb, eb, gap


def _parallel_axis_pairs(seed, n):
    """Boxes whose axes are equal or swapped by 90-degree turns: every cross axis degenerates."""
    rng = np.random.default_rng(seed)
    ra = _rotations(rng, n)
    perms = np.array([[[1, 0, 0], [0, 1, 0], [0, 0, 1]], [[0, -1, 0], [1, 0, 0], [0, 0, 1]],
                      [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], [[1, 0, 0], [0, 0, -1], [0, 1, 0]]],
                     dtype=float)
    rb = ra @ perms[rng.integers(0, 4, n)]
    ea = rng.uniform(0.02, 0.3, (n, 3))
    eb = rng.uniform(0.02, 0.3, (n, 3))
    ca = rng.normal(0, 0.3, (n, 3))
    cb = ca + rng.normal(0, 0.3, (n, 3))
    return ca, ra, ea, cb, rb, eb


def _assert_agrees_with_coal(ca, ra, ea, cb, rb, eb):
    separation = box_separation(ca, ra, ea, cb, rb, eb)
    hits, distance = _coal(ca, ra, ea, cb, rb, eb)
    decided = np.abs(distance) > BOUNDARY_TOL
    np.testing.assert_array_equal((separation <= 0)[decided], hits[decided])
    apart = ~hits
    # Separated: the SAT gap is a lower bound on the true distance.
    assert np.all(separation[apart] <= distance[apart] + 1e-9)
    # Overlapping: minus the penetration depth, which coal reports as a negative distance.
    np.testing.assert_allclose(separation[hits], distance[hits], atol=1e-6)
    return separation, distance


def test_random_pairs_agree_with_coal():
    separation, distance = _assert_agrees_with_coal(*_random_pairs(90, N_RANDOM))
    assert 0.1 < np.mean(separation <= 0) < 0.9


def test_near_touching_pairs_agree_with_coal():
    ca, ra, ea, cb, rb, eb, gap = _near_touching_pairs(91, 20_000)
    separation, distance = _assert_agrees_with_coal(ca, ra, ea, cb, rb, eb)
    # Face to face, the separation is the gap itself.
    np.testing.assert_allclose(separation, gap, atol=1e-12)


def test_parallel_axis_pairs_agree_with_coal():
    _assert_agrees_with_coal(*_parallel_axis_pairs(92, 20_000))


def test_symmetric_in_its_arguments():
    ca, ra, ea, cb, rb, eb = _random_pairs(93, 20_000)
    np.testing.assert_allclose(box_separation(ca, ra, ea, cb, rb, eb),
                               box_separation(cb, rb, eb, ca, ra, ea), atol=1e-12)


def test_sphere_box_against_coal():
    rng = np.random.default_rng(94)
    n = 5000
    centre = rng.normal(0, 0.3, (n, 3))
    radius = rng.uniform(0.01, 0.1, n)
    cb, rb, eb = rng.normal(0, 0.3, (n, 3)), _rotations(rng, n), rng.uniform(0.01, 0.3, (n, 3))
    ours = sphere_box_separation(centre, radius, cb, rb, eb)
    request = coal.DistanceRequest()
    for k in range(n):
        result = coal.DistanceResult()
        coal.distance(coal.Sphere(radius[k]), coal.Transform3s(np.eye(3), centre[k]),
                      coal.Box(*(2 * eb[k])), coal.Transform3s(rb[k], cb[k]), request, result)
        if result.min_distance > 0:
            assert ours[k] == pytest.approx(result.min_distance, abs=1e-9)
        else:
            assert ours[k] <= 1e-9
