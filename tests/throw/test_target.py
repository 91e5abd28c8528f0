"""Moving targets (issue 20, item 3): each candidate aims at the target's point at its own
catch instant. Oracles: the ballistic closed form (and SciPy's drag flight) from the
kernel's release state, the catch instant recomputed from h, and still targets bitwise
unchanged."""

import json

import numpy as np
import pytest

import throwplan as tp
from throwplan.plan.io import plan_to_dict
from throwplan.plan.verify import _drag_flight, check_plan, landing_error
from throwplan.throw.target import TargetMotion

CASES = 400
TARGET = np.array([1.0, 0.4, -0.6])


@pytest.fixture(scope="module")
def robot():
    return tp.load_robot("powercube6")


def _random(robot, n, seed):
    rng = np.random.default_rng(seed)
    problem = tp.ThrowProblem(robot, TARGET)
    h = rng.uniform(problem.bounds.lower, problem.bounds.upper, size=(n, 8))
    v = rng.uniform(-1.0, 1.0, size=(n, 3))
    delay = rng.uniform(0.0, 3.0, size=n)
    return h, v, delay


def test_each_release_velocity_lands_on_the_catch_point_at_the_catch_instant(robot):
    h, v, delay = _random(robot, CASES, seed=1)
    g = np.array([0.0, 0.0, -9.81])
    for k in range(0, CASES, 20):  # one problem per motion; 20 h each
        problem = tp.ThrowProblem(robot, TARGET, target_motion=TargetMotion(v[k], delay[k]))
        batch = h[k:k + 20]
        evaluation = problem.evaluate(batch)
        # Independent: the catch instant from h's own fields, the flight in closed form.
        t_catch = delay[k] + batch[:, 6] * (1.0 - batch[:, 7]) + batch[:, 5]
        aim = TARGET + v[k] * t_catch[:, None]
        flight = batch[:, 5:6]
        landed = (evaluation.ball_position_m + evaluation.ball_velocity_m_s * flight
                  + 0.5 * g * flight ** 2)
        np.testing.assert_allclose(landed, aim, rtol=0, atol=1e-12)
        np.testing.assert_allclose(problem.catch_point_m(batch), aim, rtol=0, atol=1e-12)


def test_with_drag_the_flight_through_the_air_reaches_the_catch_point(robot):
    h, v, delay = _random(robot, 40, seed=2)
    ball, air = tp.load_ball("tennis"), tp.Air()
    for k in range(40):
        problem = tp.ThrowProblem(robot, TARGET, ball=ball,
                                  target_motion=TargetMotion(v[k], delay[k]))
        evaluation = problem.evaluate(h[k])
        if evaluation.status[0] == 4:  # no drag flight found: nothing to compare
            continue
        flight = _drag_flight(evaluation.ball_position_m[0], evaluation.ball_velocity_m_s[0],
                              np.array([0.0, 0.0, -9.81]), ball, air, float(h[k, 5]))
        arrival = flight.sol(float(h[k, 5]))[:3]
        assert np.linalg.norm(arrival - problem.catch_point_m(h[k])) < 1e-4


def test_a_still_target_plans_bitwise_as_before(robot):
    still = tp.plan_throw(robot)
    zero = tp.plan_throw(robot, target_velocity_m_s=[0.0, 0.0, 0.0])
    assert np.asarray(still.h).tobytes() == np.asarray(zero.h).tobytes()
    assert still.objective.total == zero.objective.total
    assert zero.target_motion is None


@pytest.mark.parametrize("seed", range(6))
def test_moving_target_plans_pass_the_check_and_land_on_the_target_where_it_then_is(robot, seed):
    rng = np.random.default_rng(100 + seed)
    start = rng.uniform([0.8, -0.8, -0.8], [1.3, 0.8, -0.2])
    velocity = np.r_[rng.uniform(-0.5, 0.5, 2), 0.0]
    plan = tp.plan_throw(robot, start, target_velocity_m_s=velocity)
    if not plan.found:
        pytest.skip("no throw for this target")
    data = json.loads(json.dumps(plan_to_dict(plan)))
    check = check_plan(data)
    assert check.passed, check.inconsistencies
    # Where the target is when the ball gets there, from the plan's own times.
    t_catch = plan.release.t_s + plan.h.flight_time_s
    where = start + velocity * t_catch
    miss = landing_error(robot, plan.release.q_rad, plan.release.qd_rad_s, where,
                         plan.gravity_m_s2)
    assert miss < 1e-6
    # An edited velocity is caught: the catch point no longer follows from the rest.
    data["target_motion"]["velocity_m_s"][0] += 0.01
    assert not check_plan(data).passed


def test_target_motion_validates_its_fields():
    with pytest.raises(tp.InputError, match="target_velocity_m_s"):
        TargetMotion([20.0, 0.0, 0.0])
    with pytest.raises(tp.InputError, match="target_velocity_m_s"):
        TargetMotion([np.nan, 0.0, 0.0])
    with pytest.raises(tp.InputError, match="delay_s"):
        TargetMotion([0.1, 0.0, 0.0], -1.0)
    assert not TargetMotion.coerce(None).moving


def test_a_release_window_for_a_moving_target_is_refused(robot):
    with pytest.raises(tp.InputError, match="still target"):
        tp.plan_throw(robot, TARGET, target_velocity_m_s=[0.2, 0.0, 0.0],
                      options=tp.PlannerOptions(release_window=tp.ReleaseWindow(0.002, 0.01)))
