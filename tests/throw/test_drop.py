"""Drop candidates: releases at rest above the target, within the release bounds."""

import numpy as np
import pytest

from throwplan.throw import ReleaseBounds, release_point, release_velocity
from throwplan.throw.drop import DROP_OFFSET_M, drop_release_vectors

CENTRE = np.array([0.0, 0.0, 0.27])
BOUNDS = ReleaseBounds()


def _exact_drop_exists(target, gravity, margin):
    """Oracle: some flight time on a fine grid puts the exact drop point (straight above the
    target by g F^2 / 2) inside the bounds with ``margin`` to spare in every coordinate."""
    lower, upper = BOUNDS.lower, BOUNDS.upper
    flights = np.linspace(lower[5], upper[5], 20001)
    relative = target - gravity * (flights ** 2 / 2.0)[:, None] - CENTRE
    radius = np.linalg.norm(relative, axis=1)
    theta = np.arctan2(relative[:, 1], relative[:, 0])
    phi = np.arcsin(relative[:, 2] / radius)
    coordinates = np.column_stack((theta, phi, radius))
    return bool(np.any(np.all((coordinates >= lower[:3] + margin)
                              & (coordinates <= upper[:3] - margin), axis=1)))


@pytest.mark.parametrize("gravity", [np.array([0.0, 0.0, -9.81]),
                                     np.array([0.8, -0.5, -9.7])])
def test_every_drop_candidate_lands_on_the_target_from_rest_within_the_bounds(gravity):
    rng = np.random.default_rng(41)
    with_candidates = 0
    for target in rng.uniform([-0.5, -1.2, -1.0], [1.3, 1.2, 1.0], size=(400, 3)):
        h = drop_release_vectors(CENTRE, target, gravity, BOUNDS)
        if not len(h):
            continue
        with_candidates += 1
        assert np.all((h >= BOUNDS.lower) & (h <= BOUNDS.upper))
        assert np.all(h[:, 4] == 0.0)  # no spin
        assert np.all(h[:, 6] == BOUNDS.lower[6]) and np.all(h[:, 7] == BOUNDS.lower[7])
        p0 = release_point(CENTRE, h)
        v0 = release_velocity(p0, target, h[:, 5], gravity)
        # At rest to the offset's speed, and the ball's parabola ends on the target.
        speed = np.linalg.norm(v0, axis=1)
        assert np.all(speed > 0.0) and np.all(speed <= 1.01 * DROP_OFFSET_M / h[:, 5])
        landing = p0 + v0 * h[:, 5:6] + gravity * h[:, 5:6] ** 2 / 2.0
        np.testing.assert_allclose(landing, np.broadcast_to(target, landing.shape),
                                   atol=1e-12)
        # The offset is horizontal (normal to gravity): v0 too.
        np.testing.assert_allclose(v0 @ gravity, 0.0, atol=1e-12)
    assert with_candidates >= 40


def test_a_target_has_drop_candidates_where_an_exact_drop_point_is_within_the_bounds():
    gravity = np.array([0.0, 0.0, -9.81])
    rng = np.random.default_rng(42)
    agreed = 0
    for target in rng.uniform([-0.5, -1.2, -1.0], [1.3, 1.2, 1.0], size=(600, 3)):
        found = len(drop_release_vectors(CENTRE, target, gravity, BOUNDS)) > 0
        if _exact_drop_exists(target, gravity, 1e-3):
            assert found, target
            agreed += 1
        elif not _exact_drop_exists(target, gravity, -1e-3):
            assert not found, target
    assert agreed >= 30


def test_no_drop_without_a_zero_spin_in_the_bounds():
    lower, upper = BOUNDS.lower.copy(), BOUNDS.upper.copy()
    lower[4] = 0.1
    target = np.array([0.6, 0.3, -0.2])
    assert len(drop_release_vectors(CENTRE, target, [0.0, 0.0, -9.81], BOUNDS)) > 0
    assert len(drop_release_vectors(CENTRE, target, [0.0, 0.0, -9.81],
                                    ReleaseBounds(lower, upper))) == 0


def test_the_fall_from_rest_with_drag_is_the_integrated_flights():
    from scipy.integrate import solve_ivp

    from throwplan.throw.drop import fall_m
    from throwplan.throw.flight import FlightDrag

    rng = np.random.default_rng(43)
    flights = np.array([0.3, 0.55, 1.0, 2.0, 3.0])
    for c_q, c_l in zip(rng.uniform(0.001, 0.3, 6), [0.0, 0.0, 0.01, 0.1, 0.5, 1.0]):
        drag = FlightDrag(float(c_q), float(c_l), 100, np.inf)
        # Oracle: the vertical fall a = g - (c_q |v| + c_l) v, integrated by SciPy.
        solution = solve_ivp(lambda _t, y: [y[1], 9.81 - (c_q * abs(y[1]) + c_l) * y[1]],
                             (0.0, 3.0), [0.0, 0.0], t_eval=flights, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(fall_m(flights, 9.81, drag), solution.y[0], rtol=1e-10)
        assert np.all(fall_m(flights, 9.81, drag) < 9.81 * flights ** 2 / 2.0)
