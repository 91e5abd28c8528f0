"""JointMotion, the motion tracking, MuJoCo, URScript and the viewer play: a cycle's 1 kHz
samples interpolated against Ruckig's own trajectory (an independent call of the library
with the same limits and states) and the throw's closed-form spline."""

import numpy as np
import pytest

import throwplan as tp
from throwplan.errors import InputError
from throwplan.plan.cycle import JointState, cycle_to_dict, plan_cycle

ruckig = pytest.importorskip("ruckig")

CYCLES = 10


def _cycles(robot, n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = rng.uniform(0.5 * robot.position_lower_rad, 0.5 * robot.position_upper_rad)
        cycle = plan_cycle(robot, rng.uniform([0.6, -1.2, -1.0], [1.4, 1.2, 0.0]),
                           JointState(q), JointState(q),
                           options=tp.PlannerOptions(check_collisions=False))
        if cycle.found:
            yield cycle


def test_a_cycles_motion_follows_ruckigs_trajectory_and_the_throws_spline_between_samples():
    robot = tp.load_robot("powercube6")
    rng = np.random.default_rng(7)
    checked = 0
    for cycle in _cycles(robot, CYCLES, seed=5):
        motion = tp.JointMotion.of_cycle(cycle)
        approach, throw = cycle.segments[0], cycle.segments[1]
        spline = cycle.throw.spline
        # The throw segment against the closed form.
        t = rng.uniform(throw.t_start_s, throw.t_end_s, 200)
        q, qd, qdd = motion.sample(t)
        exact = spline.sample(t - throw.t_start_s)
        assert np.abs(q - exact[0][0]).max() < 1e-7
        assert np.abs(qd - exact[1][0]).max() < 1e-4
        assert np.abs(qdd - exact[2][0]).max() < 2e-2
        if cycle.approach_limit_scale != 1.0:
            continue
        # The approach against Ruckig's trajectory, computed here from the same states.
        otg, inp, trajectory = ruckig.Ruckig(6), ruckig.InputParameter(6), ruckig.Trajectory(6)
        inp.current_position = cycle.start.q_rad.tolist()
        inp.current_velocity = cycle.start.qd_rad_s.tolist()
        inp.current_acceleration = [0.0] * 6
        start = spline.sample(np.array([0.0]))
        inp.target_position = start[0][0, 0].tolist()
        inp.target_velocity = [0.0] * 6
        inp.target_acceleration = start[2][0, 0].tolist()
        inp.max_velocity = robot.velocity_limit_rad_s.tolist()
        inp.max_acceleration = cycle.throw.acceleration_limit_rad_s2.tolist()
        inp.max_jerk = robot.jerk_limit_rad_s3.tolist()
        otg.calculate(inp, trajectory)
        assert trajectory.duration == pytest.approx(approach.t_end_s, abs=1e-9)
        for time in rng.uniform(0.0, approach.t_end_s, 50):
            p, v, a = trajectory.at_time(float(time))
            q, qd, qdd = (x[0] for x in motion.sample([time]))
            assert np.abs(q - p).max() < 1e-7
            assert np.abs(qd - v).max() < 1e-4
            assert np.abs(qdd - a).max() <= robot.jerk_limit_rad_s3.max() * 1e-3 / 2 + 1e-9
        checked += 1
    assert checked >= 3


def test_the_file_form_equals_the_plans_and_malformed_sections_are_refused():
    robot = tp.load_robot("powercube6")
    cycle = next(_cycles(robot, 5, seed=9))
    data = cycle_to_dict(cycle)
    from_file = tp.JointMotion.from_plan_file(data)
    direct = tp.JointMotion.of_cycle(cycle)
    np.testing.assert_array_equal(from_file.q_rad, direct.q_rad)
    assert from_file.throw_start_s == direct.throw_start_s
    data["samples"]["t"][3] = data["samples"]["t"][2]
    with pytest.raises(InputError, match="increasing"):
        tp.JointMotion.from_plan_file(data)
    with pytest.raises(InputError, match="malformed"):
        tp.JointMotion.from_plan_file({"samples": {}})


def test_tracking_a_cycle_releases_after_the_approach_and_lands(tmp_path):
    """Tracking the whole cycle from its start state with the designed feedback: the
    release at the throw's start + h_a, the landing within a few mm (the throw alone's
    tracking lands within the same)."""
    robot = tp.load_robot("powercube6")
    cycle = next(_cycles(robot, 5, seed=13))
    motion = tp.JointMotion.of_cycle(cycle)
    design = tp.design_tracking(cycle.throw)
    result = tp.simulate_tracking(cycle.throw, design, motion=motion)
    release = cycle.segments[1].t_start_s + cycle.throw.release.t_s
    assert abs(result.release_t_s - release) <= 1e-3
    assert result.t_s[-1] == pytest.approx(cycle.cycle_time_s)
    alone = tp.simulate_tracking(cycle.throw, design)
    assert result.landing_error_m < max(5e-3, 3 * alone.landing_error_m)
