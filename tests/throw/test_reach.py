"""The reach proof: the ball-speed bound against the Jacobian, and what it refuses."""

import numpy as np

from tests.helpers import random_configurations
from throwplan.kinematics import ball_jacobian
from throwplan.throw import ReleaseBounds, ThrowProblem
from throwplan.throw.reach import ball_speed_bound_m_s, provably_unreachable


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
