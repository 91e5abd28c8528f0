"""Throws from a start state (issue 20): the cycle re-checked densely and independently
(finite differences of its samples against the limits, inverse dynamics of its own for the
drive load), continuity at the segments' joints, the path check against the throw's
sweep, and bad start states refused naming the joint."""

import subprocess
import sys

import numpy as np
import pytest

import throwplan as tp
from throwplan.collision import collision_model
from throwplan.dynamics.rnea import inverse_dynamics
from throwplan.errors import InputError
from throwplan.plan.cycle import JointState, plan_cycle

pytest.importorskip("ruckig")

PAIRS = 200
LIMIT_TOL = 1e-6
"""Relative: the limits Ruckig rides exactly, against samples and their differences."""


@pytest.fixture(scope="module")
def robot():
    return tp.load_robot("powercube6")


def _pairs(robot, n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = rng.uniform(0.5 * robot.position_lower_rad, 0.5 * robot.position_upper_rad)
        yield q, rng.uniform([0.6, -1.2, -1.0], [1.4, 1.2, 0.0])


def _state(cycle, t):
    k = int(np.argmin(np.abs(cycle.samples.t_s - t)))
    return cycle.samples.q_rad[k], cycle.samples.qd_rad_s[k], cycle.samples.qdd_rad_s2[k]


def test_200_cycles_respect_every_limit_when_resampled_and_join_continuously(robot):
    options = tp.PlannerOptions(check_collisions=False)
    checked = 0
    for q_pick, target in _pairs(robot, PAIRS, seed=3):
        cycle = plan_cycle(robot, target, JointState(q_pick), JointState(q_pick),
                           options=options)
        if not cycle.throw.found:
            continue
        checked += 1
        assert cycle.found, cycle.margins
        s = cycle.samples
        t, q, qd, qdd = s.t_s, s.q_rad, s.qd_rad_s, s.qdd_rad_s2
        assert np.all(np.diff(t) > 0.0)
        np.testing.assert_allclose(q[0], q_pick, atol=1e-9)
        np.testing.assert_allclose(q[-1], q_pick, atol=1e-9)
        low, high = robot.position_lower_rad, robot.position_upper_rad
        assert np.all(q >= low - 1e-9) and np.all(q <= high + 1e-9)
        assert np.all(np.abs(qd) <= robot.velocity_limit_rad_s * (1 + LIMIT_TOL))
        limit = cycle.throw.acceleration_limit_rad_s2
        assert np.all(np.abs(qdd) <= limit * (1 + LIMIT_TOL))
        # Independent: velocities from the positions' differences, and the drive load
        # from this test's own inverse dynamics call.
        dt = np.diff(t)[:, None]
        mid = (qd[1:] + qd[:-1]) / 2.0
        assert np.max(np.abs(np.diff(q, axis=0) / dt - mid)) < 5e-3
        tau = inverse_dynamics(robot, q, qd, qdd, cycle.throw.gravity_m_s2)
        load = robot.drive_load_of(qd, tau)
        assert np.all(load <= robot.drive_load.limit * (1 + LIMIT_TOL))
        # Position, velocity and acceleration are continuous where the segments meet.
        approach = cycle.segments[0]
        q0, qd0, qdd0 = _state(cycle, approach.t_end_s)
        spline = cycle.throw.spline
        start = spline.sample(np.array([1e-12]))
        np.testing.assert_allclose(q0, start[0][0, 0], atol=1e-9)
        np.testing.assert_allclose(qd0, 0.0, atol=1e-9)
        np.testing.assert_allclose(qdd0, start[2][0, 0], rtol=1e-6, atol=1e-6)
        assert cycle.throw.landing_miss_m < 1e-3
    assert checked >= 150


def test_the_integrated_cycle_is_never_longer_than_the_fitted_one(robot):
    shorter = []
    for q_pick, target in _pairs(robot, 20, seed=4):
        fitted = plan_cycle(robot, target, JointState(q_pick), JointState(q_pick),
                            objective="throw")
        if not fitted.found:
            continue
        integrated = plan_cycle(robot, target, JointState(q_pick), JointState(q_pick))
        assert integrated.found
        assert integrated.cycle_objective <= fitted.cycle_objective * (1 + 1e-9)
        shorter.append(integrated.cycle_time_s / fitted.cycle_time_s)
    assert len(shorter) >= 10 and np.median(shorter) < 0.95


def test_path_check_agrees_with_the_throws_sweep(robot):
    plan = tp.plan_throw(robot, [1.0, 1.0, -1.0])
    model = collision_model(robot, plan.scene)
    samples = plan.trajectory
    report = model.check_path(samples.t_s, samples.q_rad,
                              np.abs(samples.qd_rad_s).max(axis=0))
    for category in ("robot-robot", "robot-obstacle"):
        ours, sweep = report.by_category[category], plan.collision.by_category[category]
        assert (ours.first, ours.second) == (sweep.first, sweep.second)
        # Both are lower bounds padded for their own steps (<= 5 mm here).
        assert abs(ours.separation_m - sweep.separation_m) < 0.005


def test_a_colliding_path_is_flagged_where_coal_finds_the_overlap(robot):
    coal = pytest.importorskip("coal")
    model = collision_model(robot)
    ends = np.zeros((2, 6))
    ends[:, 1] = [-1.0, 0.9]
    ends[:, 2] = -2.0
    t = np.linspace(0.0, 1.0, 1001)
    q = ends[0] + (ends[1] - ends[0]) * t[:, None]
    report = model.check_path(t, q, np.abs(ends[1] - ends[0]))
    assert not report.collision_free and report.samples == 1001
    closest = report.closest
    k = int(np.argmin(np.abs(t - closest.t_s)))
    poses = model.box_poses(q[k])
    a, b = model.box_names.index(closest.first), model.box_names.index(closest.second)
    distance = coal.distance(
        coal.Box(*(2 * model.half[a])), coal.Transform3s(poses[a, :3, :3], poses[a, :3, 3]),
        coal.Box(*(2 * model.half[b])), coal.Transform3s(poses[b, :3, :3], poses[b, :3, 3]),
        coal.DistanceRequest(), coal.DistanceResult())
    assert distance <= report.pad_m


def test_start_states_outside_the_limits_or_colliding_are_refused_naming_the_joint(robot):
    q = np.zeros(6)
    q[2] = robot.position_upper_rad[2] + 0.1
    with pytest.raises(InputError, match="start joint 3") as error:
        plan_cycle(robot, [1.0, 1.0, -1.0], JointState(q))
    assert error.value.field == "start.q[3]"
    with pytest.raises(InputError, match="six finite"):
        JointState([0.0, 0.0, float("nan"), 0.0, 0.0, 0.0])
    run = [sys.executable, "-m", "throwplan.cli", "plan", "--start-q", "0", "0", "999", "0",
           "0", "0"]
    done = subprocess.run(run, capture_output=True, text=True, check=False)
    assert done.returncode == 2 and "joint 3" in done.stderr and "Traceback" not in done.stderr


def test_cli_writes_the_cycle_and_check_verifies_it_and_catches_an_edit(tmp_path):
    import json

    out, csv, ros = tmp_path / "cycle.json", tmp_path / "cycle.csv", tmp_path / "cycle.yaml"
    state = ["30", "-100", "-70", "0", "40", "0"]
    done = subprocess.run([sys.executable, "-m", "throwplan.cli", "plan", "--start-q", *state,
                           "--return-q", *state, "--out", str(out), "--csv", str(csv),
                           "--ros", str(ros)], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    data = json.loads(out.read_text())
    names = [s["name"] for s in data["cycle"]["segments"]]
    assert names == ["approach", "throw", "return"]
    check = tp.check_plan(data)
    assert check.passed and check.cycle_collision is not None
    assert {"cycle_velocity", "cycle_jerk", "cycle_motor_current"} <= set(check.worst_margins)
    rows = csv.read_text().splitlines()
    assert len(rows) == len(data["cycle"]["samples"]["t"]) + 1
    assert rows[1].split(",")[1] == "approach" and rows[-1].split(",")[1] == "return"
    assert ros.read_text().count("positions") == len(data["cycle"]["samples"]["t"])
    data["cycle"]["samples"]["q"][100][0] += 0.01
    edited = tp.check_plan(data)
    assert not edited.passed and any("cycle" in p for p in edited.inconsistencies)
    png = tmp_path / "p.png"
    done = subprocess.run([sys.executable, "-m", "throwplan.cli", "plan", "--start-q", *state,
                           "--plot", str(png)], capture_output=True, text=True, check=False)
    assert done.returncode == 0 and png.read_bytes()[:4] == b"\x89PNG"
    html = tmp_path / "p.html"
    done = subprocess.run([sys.executable, "-m", "throwplan.cli", "plan", "--start-q", *state,
                           "--view", str(html)], capture_output=True, text=True, check=False)
    if __import__("importlib").util.find_spec("viser") is not None:
        assert done.returncode == 0 and html.read_bytes().startswith(b"<!")
    # track and simulate run the whole cycle from the file.
    done = subprocess.run([sys.executable, "-m", "throwplan.cli", "track", str(out), "--json"],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    tracked = json.loads(done.stdout)
    throw = data["cycle"]["segments"][1]
    assert tracked["cycle"] and tracked["planned_release_t_s"] == pytest.approx(
        throw["t_start_s"] + data["release"]["t"])
    assert tracked["landing_error_m"] < 0.01


MOVING_PAIRS = 20


def test_moving_targets_are_caught_where_they_are_when_the_ball_arrives(robot):
    """The cycle to a conveyor's target: the throw starts when the approach ends, and the
    ball, flown from the FK of the release state, reaches the target's position at the
    catch instant computed from the cycle's own segment times; check passes it."""
    import json

    from throwplan.plan.cycle import cycle_to_dict
    from throwplan.plan.verify import landing_error

    rng = np.random.default_rng(11)
    caught = 0
    for q_pick, target in _pairs(robot, MOVING_PAIRS, seed=12):
        velocity = np.r_[rng.uniform(-0.4, 0.4, 2), 0.0]
        cycle = plan_cycle(robot, target, JointState(q_pick), target_velocity_m_s=velocity)
        if not cycle.found:
            continue
        caught += 1
        throw = cycle.throw
        approach = cycle.segments[0]
        assert approach.name == "approach"
        assert abs(approach.t_end_s - throw.target_motion.delay_s) <= 1e-9
        t_catch = approach.t_end_s + throw.release.t_s + throw.h.flight_time_s
        where = target + velocity * t_catch
        miss = landing_error(robot, throw.release.q_rad, throw.release.qd_rad_s, where,
                             throw.gravity_m_s2)
        assert miss < 1e-3
        data = tp.plan_to_dict(throw)
        data["cycle"] = cycle_to_dict(cycle)
        data = json.loads(json.dumps(data))
        check = tp.check_plan(data)
        assert check.passed, check.inconsistencies
        data["target_motion"]["delay_s"] += 0.05  # the throw no longer starts at the delay
        assert not tp.check_plan(data).passed
    assert caught >= MOVING_PAIRS // 4


def test_home_is_a_start_the_cli_names_and_unknown_names_are_refused(tmp_path):
    out = tmp_path / "home.json"
    done = subprocess.run([sys.executable, "-m", "throwplan.cli", "plan", "--start-q", "home",
                           "--return-q", "home", "--out", str(out)], capture_output=True,
                          text=True, check=False)
    assert done.returncode == 0, done.stderr
    import json

    data = json.loads(out.read_text())
    np.testing.assert_allclose(data["cycle"]["start"]["q"], np.zeros(6), atol=0)
    for bad, said in ((["nope"], "no named pose 'nope'; it names: home"),
                      (["1", "2", "3"], "six joint angles"), (["1", "2", "3", "4", "5", "x"],
                                                              "not six numbers")):
        done = subprocess.run([sys.executable, "-m", "throwplan.cli", "plan", "--start-q", *bad],
                              capture_output=True, text=True, check=False)
        assert done.returncode == 2 and said in done.stderr and "Traceback" not in done.stderr
    done = subprocess.run([sys.executable, "-m", "throwplan.cli", "plan", "--target-velocity",
                           "0.1", "0", "0", "--kb", str(out)], capture_output=True, text=True,
                          check=False)
    assert done.returncode == 2 and "--target-velocity" in done.stderr


def test_plan_throw_with_a_start_state_plans_the_same_cycle(robot):
    start = JointState(np.radians([30.0, -100.0, -70.0, 0.0, 40.0, 0.0]))
    via_throw = tp.plan_throw(robot, [1.0, 1.0, -1.0], start=start, end=start)
    direct = plan_cycle(robot, [1.0, 1.0, -1.0], start, start)
    assert via_throw.found and via_throw.cycle_time_s == direct.cycle_time_s
    assert np.asarray(via_throw.throw.h).tobytes() == np.asarray(direct.throw.h).tobytes()
    with pytest.raises(InputError, match="drop ball"):
        tp.plan_throw(robot, start=start, ball="tennis")
    with pytest.raises(InputError, match="needs start"):
        tp.plan_throw(robot, end=start)
