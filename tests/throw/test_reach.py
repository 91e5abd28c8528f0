"""The reach proof: the ball-speed bound against the Jacobian, and what it refuses."""

import numpy as np
import pytest

from tests.helpers import random_configurations
from throwplan.kinematics import ball_jacobian
from throwplan.throw import ReleaseBounds, ThrowProblem
from throwplan.throw.layout import JERK, VELOCITY, KernelStatus
from throwplan.throw.spline import spline_state
from throwplan.throw.reach import (
    ball_speed_bound_m_s,
    provably_unreachable,
    release_rate_bound_rad_s,
)

QUICK = 0.5  # an upper bound on H_s, s, under which the acceleration limits bind


def _quick_bounds():
    bounds = ReleaseBounds()
    return ReleaseBounds(bounds.lower, np.where(np.arange(8) == 6, QUICK, bounds.upper))


def test_speed_bound_holds_for_random_states_within_the_limits(robot):
    rng = np.random.default_rng(31)
    q = random_configurations(robot, 20_000, seed=31)
    # Joint rates at the limits with random signs: the bound's worst case per joint.
    qd = robot.velocity_limit_rad_s * rng.choice([-1.0, 1.0], size=(20_000, 6))
    speed = np.linalg.norm(np.einsum("nij,nj->ni", ball_jacobian(robot, q)[:, :3], qd), axis=1)
    bound = ball_speed_bound_m_s(robot)
    assert speed.max() <= bound
    assert speed.max() > 0.5 * bound  # not vacuous


def test_refused_targets_have_no_kinematically_admissible_throw(robot):
    bound = ball_speed_bound_m_s(robot)
    bounds = ReleaseBounds()
    far = np.array([[20.0, 0.0, 0.0], [0.0, 0.0, 30.0], [-15.0, 15.0, -5.0]])
    near = np.array([[1.0, 1.0, -1.0], [1.35, -1.02, -0.15], [0.3, 0.0, -1.0]])
    assert provably_unreachable(robot, far).all()
    assert not provably_unreachable(robot, near).any()
    # At the edge of the proof: targets just beyond it have no throw with |v0| <= V.
    rng = np.random.default_rng(32)
    h = rng.uniform(bounds.lower, bounds.upper, size=(50_000, 8))
    for direction in ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.6, 0.8, 0.0]):
        distance = np.linspace(1.0, 40.0, 400)
        targets = robot.release_centre_m + distance[:, None] * np.array(direction)
        first = targets[np.argmax(provably_unreachable(robot, targets))]
        e = ThrowProblem(robot, first).evaluate(h)
        assert np.linalg.norm(e.ball_velocity_m_s, axis=1).min() > bound


def test_coarse_first_proof_equals_the_whole_grid_on_6000_targets(robot):
    """The coarse pass only skips work: the answer is the whole 2001-point grid's."""
    from throwplan.throw.reach import _GRID, ball_speed_bound_m_s, provably_unreachable
    from throwplan.throw.release import ReleaseBounds

    rng = np.random.default_rng(20261215)
    targets = np.vstack([rng.uniform(-40, 40, (3000, 3)), rng.uniform(-3, 3, (3000, 3))])
    bounds, gravity = ReleaseBounds(), np.array([0.0, 0.0, -9.81])
    speed = ball_speed_bound_m_s(robot)
    flight = np.linspace(bounds.lower[5], bounds.upper[5], _GRID)
    tolerance = (9.81 * bounds.upper[5] + speed) * (flight[1] - flight[0]) / 2.0
    relative = (targets - robot.release_centre_m)[:, None, :] - (
        gravity[None, None, :] * flight[None, :, None] ** 2 / 2.0)
    whole = np.all(np.linalg.norm(relative, axis=2) - bounds.upper[2] - speed * flight
                   > tolerance, axis=1)
    fast = provably_unreachable(robot, targets, bounds, gravity)
    assert 1000 < whole.sum() < 5000
    np.testing.assert_array_equal(fast, whole)


def test_release_rates_within_the_spline_limits_are_within_the_rate_bound(robot):
    # The oracle is the kernel's margins (4)-(6): every release state they admit (on a
    # regular IK branch) has |qd_r| within the bound.
    rng = np.random.default_rng(33)
    for bounds in (ReleaseBounds(), _quick_bounds()):
        rate = release_rate_bound_rad_s(robot, bounds)
        admitted = 0
        for target in rng.uniform([0.3, -1.5, -1.0], [2.0, 1.5, 0.5], size=(8, 3)):
            # H_s and the ratio drawn where the splines are longest (the upper fifth of
            # H_s, the upper quarter of the ratio): the admitted rates come nearest the
            # bound there.
            low = np.where(np.arange(8) >= 6, bounds.upper - (bounds.upper - bounds.lower)
                           * np.array([0] * 6 + [0.2, 0.25]), bounds.lower)
            h = rng.uniform(low, bounds.upper, size=(5000, 8))
            e = ThrowProblem(robot, target, bounds=bounds).evaluate(h)
            spline_ok = (e.status == KernelStatus.OK) & np.all(
                e.constraints[:, VELOCITY:JERK + 6] >= 0.0, axis=1)
            assert np.all(np.abs(e.qd_release_rad_s[spline_ok]) <= rate * (1 + 1e-12))
            admitted += int(spline_ok.sum())
        assert admitted > 0  # (77 and 2 of the 40 000 here)


def test_the_rate_bound_is_reached_by_a_spline_within_the_bounds(robot):
    # Released at the bound on the longest-shortest segment the bounds allow, each
    # joint's spline (throw.spline's closed form, sampled at both ends where its
    # acceleration peaks) meets its limits, one of them with equality: the bound is the
    # limits' least upper bound.
    for bounds in (ReleaseBounds(), _quick_bounds()):
        rate = release_rate_bound_rad_s(robot, bounds)
        ratio = min(max(0.5, bounds.lower[7]), bounds.upper[7])
        h_b = ratio * bounds.upper[6]
        h_a = bounds.upper[6] - h_b
        for j in range(6):
            start = spline_state(0.0, 0.0, rate[j], h_a, h_b)
            end = spline_state(h_a + h_b - 1e-12, 0.0, rate[j], h_a, h_b)
            peak = spline_state(h_a, 0.0, rate[j], h_a, h_b)
            use = np.array([abs(peak[1]) / robot.velocity_limit_rad_s[j],
                            max(abs(start[2]), abs(end[2])) / robot.acceleration_limit_rad_s2[j],
                            max(abs(start[3]), abs(end[3])) / robot.jerk_limit_rad_s3[j]])
            assert use.max() == pytest.approx(1.0, rel=1e-9), (j, use)


def test_the_acceleration_limits_prove_what_the_velocity_limits_cannot(robot):
    # With H_s <= 0.5 s the acceleration step bounds every joint's release rate below its
    # velocity limit (powercube6: 10.4 rad/s^2 x 0.2 s / 2 = 1.04 < 2.6 rad/s), so the
    # ball is slower and nearer targets are out of reach.
    quick = _quick_bounds()
    rate = release_rate_bound_rad_s(robot, quick)
    assert np.all(rate < robot.velocity_limit_rad_s)
    assert ball_speed_bound_m_s(robot, quick) < ball_speed_bound_m_s(robot)
    distance = np.linspace(1.0, 20.0, 400)
    targets = robot.release_centre_m + distance[:, None] * np.array([0.6, 0.8, 0.0])
    tight = provably_unreachable(robot, targets, quick)
    # The same bounds but H_s's upper 2 s: the velocity limits bind, the rest is equal.
    loose = provably_unreachable(robot, targets, ReleaseBounds())
    assert np.all(tight >= loose) and tight.sum() > loose.sum()
    first = int(np.argmax(tight))
    assert not loose[first]
    # Every h within the quick bounds needs a faster ball than its splines can give.
    h = np.random.default_rng(34).uniform(quick.lower, quick.upper, size=(50_000, 8))
    e = ThrowProblem(robot, targets[first], bounds=quick).evaluate(h)
    assert np.linalg.norm(e.ball_velocity_m_s, axis=1).min() > ball_speed_bound_m_s(
        robot, quick)
    assert not e.feasible.any()
