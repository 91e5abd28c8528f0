"""J(h) and U(h) against an independent re-computation with Pinocchio on dense grids."""

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from tests import fixtures
from throwplan.errors import InputError
from throwplan.robot.pinocchio_model import BALL_FRAME
from throwplan.throw import PAPER_H_LOWER, PAPER_H_UPPER, ThrowModelOptions, ThrowProblem
from throwplan.throw.model import STATUS_NAMES, problem_for

TARGET = np.array(fixtures.PAPER_TARGET_M)
GRAVITY = np.array([0.0, 0.0, -9.81])
DENSE = 4001


@pytest.fixture(scope="module")
def problem(robot):
    return ThrowProblem(robot, TARGET)


@pytest.fixture(scope="module")
def random_evaluation(problem):
    rng = np.random.default_rng(70)
    h = rng.uniform(PAPER_H_LOWER, PAPER_H_UPPER, size=(20_000, 8))
    return problem.evaluate(h)


def _oracle(robot, pin_robot, h, q_r):
    """Release velocity, joint rates, dense spline and currents from Pinocchio and numpy."""
    model, data = pin_robot
    theta, phi, radius, gamma, omega, flight, duration, ratio = h
    p0 = robot.release_centre_m + radius * np.array(
        [np.cos(phi) * np.cos(theta), np.cos(phi) * np.sin(theta), np.sin(phi)])
    v0 = (TARGET - p0) / flight - GRAVITY * flight / 2
    z = np.cross(v0, [0, 0, 1.0])
    z /= np.linalg.norm(z)
    ball_id = model.getFrameId(BALL_FRAME)
    pin.framesForwardKinematics(model, data, q_r)
    ball = data.oMf[ball_id]
    jac = pin.computeFrameJacobian(model, data, q_r, ball_id, pin.LOCAL_WORLD_ALIGNED)
    qd_r = np.linalg.solve(jac, np.r_[v0, omega * z])
    h_b = ratio * duration
    h_a = duration - h_b
    t = np.union1d(np.linspace(0.0, duration, DENSE), [h_a])  # h_a: where |qd| peaks
    s = np.clip(t / h_a, 0, 1)
    u = np.clip((t - h_a) / h_b, 0, 1)
    on_a = t <= h_a
    # Independent of the package: integrate the velocity profiles qd_r s (2 - s) and qd_r (1 - u^2).
    q = np.where(on_a[:, None], q_r - qd_r * h_a * (2 / 3 - s**2 + s**3 / 3)[:, None],
                 q_r + qd_r * h_b * (u - u**3 / 3)[:, None])
    qd = np.where(on_a[:, None], (qd_r * (s * (2 - s))[:, None]), qd_r * (1 - u**2)[:, None])
    qdd = np.where(on_a[:, None], qd_r * (2 * (1 - s) / h_a)[:, None], -qd_r * (2 * u / h_b)[:, None])
    tau = np.array([pin.rnea(model, data, q[k], qd[k], qdd[k]) for k in range(len(t))])
    current = robot.k_b_a_s_per_rad * np.abs(qd) + robot.k_m_a_per_nm * np.abs(tau)
    supply = current @ robot.supply_feeds_motor.T.astype(float)
    tau_quick = pin.rnea(model, data, q_r, qd_r, np.zeros(6))
    quick = robot.k_b_a_s_per_rad * np.abs(qd_r) + robot.k_m_a_per_nm * np.abs(tau_quick)
    return {"ball": ball, "p0": p0, "v0": v0, "z": z, "qd_r": qd_r, "q": q, "qd": qd, "qdd": qdd,
            "current": current, "supply": supply, "quick": quick, "h_a": h_a, "h_b": h_b}


def test_statuses_and_no_nan_over_the_bounds(random_evaluation, problem):
    e = random_evaluation
    assert np.all(np.isfinite(e.objective)) and np.all(np.isfinite(e.constraints))
    assert np.all(np.isfinite(e.q_release_rad)) and np.all(np.isfinite(e.qd_release_rad_s))
    names = set(e.status_names)
    assert {"ok", "unreachable"} <= names <= set(STATUS_NAMES.values())
    assert e.constraints.shape == (20_000, 40)
    assert len(problem.constraint_names) == 40 and problem.constraint_names[-1] == "reach"


def test_failed_evaluations_are_penalised_and_point_back(random_evaluation, problem):
    e = random_evaluation
    unreachable = e.status == 1
    assert np.all(e.objective[unreachable] >= problem.options.failure_penalty)
    assert np.all(e.margins["reach"][unreachable] < 0)
    assert np.all(e.margins["reach"][~unreachable] >= -1e-12)
    assert np.all(e.margins["velocity"][unreachable] == -1.0)
    assert not np.any(e.feasible[unreachable])


def test_reach_margin_is_continuous_along_the_radius(problem):
    h = np.tile(np.array(fixtures.PAPER_H_OPTIMUM), (401, 1))
    h[:, 2] = np.linspace(0.5, 1.4, 401)
    e = problem.evaluate(h)
    reach = e.margins["reach"]
    assert (reach < 0).any() and (reach > 0).any()
    assert np.max(np.abs(np.diff(reach))) < 0.02
    assert np.array_equal(reach < -1e-12, e.status == 1)


def test_against_pinocchio_oracle_on_dense_grids(robot, pin_robot, problem, random_evaluation):
    e = random_evaluation
    ok = np.flatnonzero(e.status == 0)[:25]
    assert len(ok) == 25
    for k in ok:
        ref = _oracle(robot, pin_robot, e.h[k], e.q_release_rad[k])
        # The chosen branch really places the ball frame on the release frame at p0.
        np.testing.assert_allclose(ref["ball"].translation, e.ball_position_m[k], atol=1e-9)
        np.testing.assert_allclose(ref["ball"].rotation, e.release_rotation[k], atol=1e-9)
        np.testing.assert_allclose(e.qd_release_rad_s[k], ref["qd_r"], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(e.quick_motor_current_a[k], ref["quick"], rtol=1e-9)
        span = robot.position_upper_rad - robot.position_lower_rad
        np.testing.assert_allclose(e.margins["position_upper"][k],
                                   (robot.position_upper_rad - ref["q"].max(axis=0)) / span,
                                   atol=1e-9)
        np.testing.assert_allclose(e.margins["position_lower"][k],
                                   (ref["q"].min(axis=0) - robot.position_lower_rad) / span,
                                   atol=1e-9)
        np.testing.assert_allclose(e.margins["velocity"][k],
                                   1 - np.abs(ref["qd"]).max(axis=0) / robot.velocity_limit_rad_s,
                                   atol=1e-9)
        np.testing.assert_allclose(
            e.margins["acceleration"][k],
            1 - np.abs(ref["qdd"]).max(axis=0) / problem.acceleration_limit_rad_s2, atol=1e-9)
        jerk = 2 * np.abs(ref["qd_r"]) / min(ref["h_a"], ref["h_b"]) ** 2
        np.testing.assert_allclose(e.margins["jerk"][k], 1 - jerk / robot.jerk_limit_rad_s3,
                                   atol=1e-9)
        integral = 4 * np.sum(ref["qd_r"] ** 2) * (1 / ref["h_a"] ** 3 + 1 / ref["h_b"] ** 3)
        expected = 15.0 * e.h[k, 6] + 20.0 * e.h[k, 7] + 0.01 * integral
        assert e.objective[k] == pytest.approx(expected, rel=1e-9)


def test_whole_motion_current_maximum_within_one_percent(robot, pin_robot, problem):
    # Candidates within the velocity and acceleration limits are the ones whose feasibility
    # the current check can decide; they are rare at random, so draw many.
    rng = np.random.default_rng(72)
    e = problem.evaluate(rng.uniform(PAPER_H_LOWER, PAPER_H_UPPER, size=(300_000, 8)))
    moving = (e.status == 0) & np.all(e.margins["velocity"] >= 0, axis=1) & np.all(
        e.margins["acceleration"] >= 0, axis=1)
    chosen = np.flatnonzero(moving)[:25]
    assert len(chosen) >= 20
    worst = 0.0
    for k in chosen:
        ref = _oracle(robot, pin_robot, e.h[k], e.q_release_rad[k])
        peak = ref["current"].max(axis=0)
        supply = ref["supply"].max(axis=0)
        worst = max(worst, np.max(np.abs(e.peak_motor_current_a[k] - peak) / peak),
                    np.max(np.abs(e.peak_supply_current_a[k] - supply) / supply))
    assert worst < 0.01


def _branch_score(robot, pin_robot, h, q, v0, z, acceleration_limit):
    """The documented choice rule, recomputed with Pinocchio for one IK branch."""
    model, data = pin_robot
    ball_id = model.getFrameId(BALL_FRAME)
    jac = pin.computeFrameJacobian(model, data, q, ball_id, pin.LOCAL_WORLD_ALIGNED)
    qd = np.linalg.solve(jac, np.r_[v0, h[4] * z])
    h_b = h[7] * h[6]
    h_a = h[6] - h_b
    ends = np.stack([q - 2 * qd * h_a / 3, q + 2 * qd * h_b / 3])
    span = robot.position_upper_rad - robot.position_lower_rad
    kinematic = np.concatenate([
        (robot.position_upper_rad - ends.max(0)) / span, (ends.min(0) - robot.position_lower_rad) / span,
        1 - np.abs(qd) / robot.velocity_limit_rad_s,
        1 - 2 * np.abs(qd) / min(h_a, h_b) / acceleration_limit,
        1 - 2 * np.abs(qd) / min(h_a, h_b) ** 2 / robot.jerk_limit_rad_s3])
    tau = pin.rnea(model, data, q, qd, np.zeros(6))
    current = robot.k_b_a_s_per_rad * np.abs(qd) + robot.k_m_a_per_nm * np.abs(tau)
    supply = robot.supply_feeds_motor.astype(float) @ current
    ratio = max(np.max(current / robot.motor_current_limit_a),
                np.max(supply / robot.supply_current_limit_a))
    violation = -np.sum(np.minimum(kinematic, 0.0))
    return (1, violation, 0.0) if violation > 0 else (0, 0.0, ratio)


def test_branch_choice_prefers_admissible_then_lowest_current(robot, pin_robot, problem,
                                                              random_evaluation):
    e = random_evaluation
    several = np.flatnonzero((e.status == 0) & (e.n_valid_ik >= 4))[:40]
    assert len(several) == 40
    poses = np.zeros((len(several), 4, 4))
    poses[:, :3, :3] = e.release_rotation[several]
    poses[:, :3, 3] = e.ball_position_m[several]
    poses[:, 3, 3] = 1.0
    ik = problem.ik.solve(poses)
    for row, k in enumerate(several):
        z = e.release_rotation[k][:, 2]
        candidates = ik.q_rad[row][ik.valid[row]]
        scores = [_branch_score(robot, pin_robot, e.h[k], c, e.ball_velocity_m_s[k], z,
                                problem.acceleration_limit_rad_s2)
                  for c in candidates]
        picked = [i for i, c in enumerate(candidates) if np.allclose(c, e.q_release_rad[k])]
        assert len(picked) == 1
        # Wrist-flipped twins tie exactly, so compare scores rather than configurations.
        best = min(scores)
        got = scores[picked[0]]
        assert got[0] == best[0]
        assert got[1] == pytest.approx(best[1], rel=1e-9, abs=1e-12)
        assert got[2] == pytest.approx(best[2], rel=1e-9)


def test_quick_check_option_uses_release_state_only(robot, random_evaluation):
    quick = ThrowProblem(robot, TARGET, options=ThrowModelOptions(current_check="quick"))
    h = random_evaluation.h[random_evaluation.status == 0][:200]
    e = quick.evaluate(h)
    np.testing.assert_array_equal(e.peak_motor_current_a, e.quick_motor_current_a)
    # The whole motion can only draw more than its release instant.
    exact = ThrowProblem(robot, TARGET).evaluate(h)
    assert np.all(exact.peak_motor_current_a >= e.quick_motor_current_a * (1 - 1e-12))


def test_paper_optimum_violates_velocity_and_end_acceleration(problem):
    e = problem.evaluate(np.array(fixtures.PAPER_H_OPTIMUM))
    assert e.status_names == ["ok"] and e.n_valid_ik[0] == 8
    # Mass-independent facts: joint 3 exceeds 149 deg/s and the end acceleration
    # 2 |qd_r| / h_b exceeds 596 deg/s^2 by more than 30 %.
    assert e.margins["velocity"][0, 2] < 0
    assert e.margins["acceleration"][0, 2] < -0.3
    assert not e.feasible[0]


def test_bad_inputs(robot):
    with pytest.raises(InputError, match="target_m must be finite"):
        ThrowProblem(robot, [1.0, np.nan, 0.0])
    # Finite but beyond any throw (each overflowed a computation before being bounded).
    with pytest.raises(InputError, match="farther than 1e\\+06 m") as info:
        ThrowProblem(robot, [1e308, 1e308, 1e308])
    assert info.value.field == "target_m"
    with pytest.raises(InputError, match="farther than 1e\\+06 m"):
        ThrowProblem(robot, TARGET).with_target([8e5, 8e5, 0.0])
    with pytest.raises(InputError, match="components up to 1000") as info:
        ThrowProblem(robot, TARGET, gravity_m_s2=[0.0, 0.0, -1e308])
    assert info.value.field == "gravity_m_s2"
    ThrowProblem(robot, [1e5, 0.0, 0.0], gravity_m_s2=[0.0, 0.0, -1000.0])  # the bounds' own
    with pytest.raises(InputError, match="current_check"):
        ThrowModelOptions(current_check="dense")
    problem = ThrowProblem(robot, TARGET)
    with pytest.raises(InputError, match="deceleration_ratio"):
        problem.evaluate([0, 0, 0.8, 0, 0, 0.5, 1.0, 1.5])


def test_feedback_headroom_tightens_constraint_5(robot):
    plain = ThrowProblem(robot, TARGET, options=ThrowModelOptions(feedback_headroom=0.0))
    kept = ThrowProblem(robot, TARGET)
    np.testing.assert_array_equal(plain.acceleration_limit_rad_s2,
                                  np.minimum(robot.acceleration_limit_rad_s2,
                                             robot.acceleration_command_limit_rad_s2))
    np.testing.assert_allclose(kept.acceleration_limit_rad_s2,
                               np.minimum(robot.acceleration_limit_rad_s2,
                                          0.9 * robot.acceleration_command_limit_rad_s2))
    # Table II's 596 deg/s^2 exceeds eq. (11)'s 10.4 rad/s^2: headroom is not optional.
    assert np.all(robot.acceleration_limit_rad_s2[:4] > robot.acceleration_command_limit_rad_s2[:4])
    with pytest.raises(InputError, match="feedback_headroom"):
        ThrowModelOptions(feedback_headroom=1.0)


def test_a_pinned_candidate_slot_is_evaluated_and_keeps_J_continuous(problem, random_evaluation):
    e = random_evaluation
    several = np.flatnonzero((e.status == 0) & (e.n_valid_ik >= 4))[:200]
    # Pinning the slot the free choice made reproduces the free evaluation (to rounding: the
    # free choice takes a wrist twin's rates from its partner's solve).
    pinned = problem.evaluate(e.h[several], e.branch[several])
    np.testing.assert_array_equal(pinned.branch, e.branch[several])
    np.testing.assert_allclose(pinned.objective, e.objective[several], rtol=1e-12)
    reach = problem.constraint_names.index("reach")
    others = np.arange(pinned.constraint_matrix.shape[1]) != reach
    np.testing.assert_allclose(pinned.constraint_matrix[:, others],
                               e.constraint_matrix[several][:, others], rtol=1e-12, atol=1e-12)
    # The reach margin is the pinned branch's own, the free one the best over branches.
    assert np.all(pinned.margins["reach"] <= e.margins["reach"][several] + 1e-15)
    assert np.all(pinned.margins["reach"] >= 0.0)
    # Any other existing slot is evaluated on its own configuration.
    poses = np.zeros((len(several), 4, 4))
    poses[:, :3, :3] = e.release_rotation[several]
    poses[:, :3, 3] = e.ball_position_m[several]
    poses[:, 3, 3] = 1.0
    ik = problem.ik.solve(poses)
    other = np.array([np.flatnonzero(ik.valid[i] & (np.arange(ik.valid.shape[1]) != b))[0]
                      for i, b in enumerate(e.branch[several])])
    moved = problem.evaluate(e.h[several], other)
    np.testing.assert_array_equal(moved.branch, other)
    np.testing.assert_allclose(moved.q_release_rad, ik.q_rad[np.arange(len(several)), other])
    # Along paths through the paper's h on which the lowest-current choice switches slots,
    # J on the pinned slot is smooth (second differences far below first differences);
    # the free choice's J may jump where it switches.
    rng = np.random.default_rng(1)
    h0 = np.array(fixtures.PAPER_H_OPTIMUM)
    span = np.array(PAPER_H_UPPER) - np.array(PAPER_H_LOWER)
    switching = 0
    for _ in range(200):
        path = h0 + np.linspace(0.0, 1.0, 1001)[:, None] * rng.normal(size=8) * span * 0.05
        free = problem.evaluate(path)
        along = problem.evaluate(path, free.branch[0])
        if not ((free.status == 0).all() and (along.status == 0).all()):
            continue
        if len(np.unique(free.branch)) == 1:
            continue
        switching += 1
        first = np.abs(np.diff(along.objective)).max()
        assert np.abs(np.diff(along.objective, 2)).max() < 0.05 * first
        if switching == 5:
            break
    assert switching == 5


def test_bad_branch_is_refused(problem):
    h = np.array(fixtures.PAPER_H_OPTIMUM)
    with pytest.raises(InputError, match=r"branch \[99\] must be integers in \[-1, "):
        problem.evaluate(h, np.array([99]))
    with pytest.raises(InputError, match="branch 0.5 must be integers"):
        problem.evaluate(h, 0.5)


def fields_of(evaluation) -> list[str]:
    from dataclasses import fields

    return [f.name for f in fields(evaluation)]


def test_with_target_and_take_agree_with_a_fresh_problem(robot, problem, random_evaluation):
    other = np.array([0.8, -0.4, -0.7])
    h = random_evaluation.h[:500]
    fresh = ThrowProblem(robot, other).evaluate(h)
    shared = problem.with_target(other).evaluate(h)
    np.testing.assert_array_equal(shared.constraint_matrix, fresh.constraint_matrix)
    np.testing.assert_array_equal(shared.objective, fresh.objective)
    np.testing.assert_array_equal(problem.target_m, TARGET)
    one = fresh.take(7)
    again = ThrowProblem(robot, other).evaluate(h[7])
    np.testing.assert_array_equal(one.constraint_matrix, again.constraint_matrix)
    np.testing.assert_array_equal(one.margins["velocity"], again.margins["velocity"])
    np.testing.assert_array_equal(one.q_release_rad, again.q_release_rad)
    for name in fields_of(one):  # every field: a batch of one, copied out of the batch
        mine, theirs = getattr(one, name), getattr(again, name)
        for group in (mine if isinstance(mine, dict) else {None: mine}):
            a = mine[group] if group else mine
            b = theirs[group] if group else theirs
            np.testing.assert_array_equal(a, b)
            assert a.shape == b.shape and a.dtype == b.dtype
            batch = getattr(fresh, name)
            assert not np.shares_memory(a, batch[group] if group else batch)
    np.testing.assert_array_equal(fresh.take(-1).h, fresh.h[-1:])
    with pytest.raises(IndexError):
        fresh.take(len(h))
    with pytest.raises(InputError, match="target_m"):
        problem.with_target([1.0, np.nan, 0.0])


def test_problem_for_shares_one_robots_settings_and_evaluates_as_a_fresh_problem(
        robot, random_evaluation):
    h = random_evaluation.h[:300]
    quick = ThrowModelOptions(current_check="quick")
    first = problem_for(robot, TARGET, options=quick)
    for target in ([0.8, -0.4, -0.7], [1.2, 0.3, -0.2]):
        shared = problem_for(robot, target, options=quick)
        assert shared.robot is robot and shared.ik is first.ik  # the target-free part kept
        fresh = ThrowProblem(robot, target, options=quick).evaluate(h)
        got = shared.evaluate(h)
        np.testing.assert_array_equal(got.constraint_matrix, fresh.constraint_matrix)
        np.testing.assert_array_equal(got.objective, fresh.objective)
    np.testing.assert_array_equal(first.target_m, TARGET)  # the first one's target stays
    # Other settings, or another robot object with the same description, build their own.
    assert problem_for(robot, TARGET).ik is not first.ik
    assert problem_for(robot, TARGET, weights=(1.0, 2.0, 3.0), options=quick).ik is not first.ik
    twin = dataclasses.replace(robot)
    assert problem_for(twin, TARGET, options=quick).robot is twin
    with pytest.raises(InputError, match="target_m"):
        problem_for(robot, [1.0, np.nan, 0.0], options=quick)


def test_condition_number_is_the_frobenius_one_of_the_ball_jacobian(robot, random_evaluation):
    from throwplan.kinematics import ball_jacobian

    e = random_evaluation
    ok = np.flatnonzero(e.status == 0)[:500]
    jac = ball_jacobian(robot, e.q_release_rad[ok])
    expected = np.linalg.cond(jac, "fro")
    np.testing.assert_allclose(e.condition_number[ok], expected, rtol=1e-9)
    assert np.all(e.condition_number[ok] <= ThrowModelOptions().condition_number_max)


def test_wrist_twins_rates_equal_their_own_solve(robot, problem, random_evaluation):
    # The shortcut (twin rates = partner's with qd_5 negated) against solving J(q_twin).
    from throwplan.kinematics import ball_jacobian

    e = random_evaluation
    stride = problem.ik.twin_stride
    assert stride > 0
    ok = np.flatnonzero((e.status == 0) & ((e.branch // stride) % 2 == 1))[:300]
    assert len(ok) >= 100
    z = e.release_rotation[ok][:, :, 2]
    rhs = np.concatenate([e.ball_velocity_m_s[ok], e.h[ok, 4:5] * z], axis=1)
    solved = np.linalg.solve(ball_jacobian(robot, e.q_release_rad[ok]), rhs[:, :, None])[..., 0]
    np.testing.assert_allclose(e.qd_release_rad_s[ok], solved, rtol=1e-9, atol=1e-9)


def test_the_objective_floor_bounds_J_from_below_and_is_reached_at_its_corner(problem):
    from throwplan.throw import ObjectiveWeights, ReleaseBounds

    rng = np.random.default_rng(21)
    for weights in (ObjectiveWeights(), ObjectiveWeights(3.0, 0.5, 2.0)):
        bounds = ReleaseBounds()
        floor = weights.floor(bounds)
        weighted = ThrowProblem(problem.robot, problem.target_m, weights=weights)
        h = rng.uniform(bounds.lower, bounds.upper, (20_000, 8))
        evaluation = weighted.evaluate(h)
        evaluated = evaluation.status == 0
        assert evaluated.sum() > 1000
        assert np.all(evaluation.objective[evaluated] >= floor)
        # H_s and d_r at their lower bounds: J exceeds the floor by the jerk term alone.
        h[:, 6], h[:, 7] = bounds.lower[6], bounds.lower[7]
        corner = weighted.evaluate(h)
        np.testing.assert_allclose(corner.objective[corner.status == 0] - floor,
                                   corner.objective_jerk[corner.status == 0], rtol=1e-12,
                                   atol=1e-12)
