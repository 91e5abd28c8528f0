"""A plan thrown in MuJoCo: it lands where planned, the weld lets go at the commanded step,
the gripper delay moves the release, and bad input is refused."""

import json

import numpy as np
import pytest

from throwplan.cli import main
from throwplan.errors import InputError
from throwplan.plan import plan_throw
from throwplan.plan.io import read_plan, write_plan_json
from throwplan.robot import load_robot
from throwplan.sim import MujocoThrowOptions, simulate_in_mujoco

pytest.importorskip("mujoco")


@pytest.fixture(scope="module")
def plans():
    return {name: plan_throw(load_robot(name), target) for name, target in
            (("powercube6", [1.0, 1.0, -1.0]), ("ur5", [1.0, -0.3, -0.6]))}


@pytest.mark.parametrize("name", ["powercube6", "ur5"])
def test_the_ball_lands_where_planned_and_touches_no_link(plans, name):
    plan = plans[name]
    result = simulate_in_mujoco(plan)
    # The release can only happen at a whole step (1 ms), the ball's 57 g are not in the
    # feedforward: a few mm at most.
    assert result.landing_error_m < 5e-3
    assert result.contacts_after_release == ()
    assert abs(result.release_t_s - plan.release.t_s) <= 1e-3 / 2 + 1e-9
    assert np.all(result.peak_torque_nm <= result.torque_limit_nm)
    assert np.all(result.max_tracking_error_rad < 5e-3)


@pytest.mark.parametrize("name, target", [("iiwa14", [1.0, 1.0, -1.0]),
                                          ("panda", [1.0, 0.6, -0.5])])
def test_a_7r_plan_is_thrown_by_the_whole_arm_its_held_joint_carrying_the_planned_load(
        name, target, tmp_path, monkeypatch):
    plan = plan_throw(load_robot(name), target)
    assert plan.found and plan.solver.method == "SQP"  # a throw, not a drop
    result = simulate_in_mujoco(plan)
    held = plan.held_joint.joint - 1
    assert result.max_tracking_error_rad.shape == result.peak_torque_nm.shape == (7,)
    assert result.landing_error_m < 5e-3
    assert result.contacts_after_release == ()
    assert np.all(result.peak_torque_nm <= result.torque_limit_nm)
    assert np.all(result.max_tracking_error_rad < 5e-3)
    # The held joint carries what the plan's 7R inverse dynamics said, but for the ball's
    # 57 g (not in the feedforward, as the paper has it) and the feedback.
    planned = plan.held_joint.peak_torque_nm
    assert abs(result.peak_torque_nm[held] - planned) <= 0.05 * planned + 0.5
    # Its plot draws every joint's tracking error, the held one's too.
    import matplotlib.pyplot as plt

    from throwplan.viz.plot import plot_simulation

    figures = []
    monkeypatch.setattr(plt, "close", figures.append)
    plot_simulation(result, plan, tmp_path / "sim.png")
    labels = [text.get_text() for text in figures[0].axes[0].get_legend().get_texts()]
    assert [label for label in labels if label.startswith("joint")] == [
        f"joint {j}" for j in range(1, 8)]


def test_the_gripper_delay_moves_the_release_by_itself(plans):
    plan = plans["powercube6"]
    late = simulate_in_mujoco(plan, MujocoThrowOptions(gripper_delay_ms=20.0))
    assert abs(late.release_t_s - (plan.release.t_s + 0.020)) <= 1e-3 / 2 + 1e-9
    assert late.landing_error_m > simulate_in_mujoco(plan).landing_error_m


def test_bad_input_is_refused(plans, tmp_path, capsys):
    with pytest.raises(InputError) as info:
        MujocoThrowOptions(gripper_delay_ms=-1.0)
    assert info.value.field == "gripper_delay_ms"
    with pytest.raises(InputError) as info:
        MujocoThrowOptions(timestep_s=0.01)
    assert info.value.field == "timestep_s"
    out_of_reach = plan_throw(load_robot("powercube6"), [20.0, 0.0, 0.0])
    assert not out_of_reach.found
    with pytest.raises(InputError, match="only a found plan"):
        simulate_in_mujoco(out_of_reach)
    path = tmp_path / "plan.json"
    write_plan_json(plans["ur5"], path)
    assert main(["simulate", str(path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["landing_error_m"] < 5e-3
    (tmp_path / "bad.json").write_bytes(b"\x00\xff garbage")
    assert main(["simulate", str(tmp_path / "bad.json")]) == 2
    assert "Traceback" not in capsys.readouterr().err


def test_mujocos_drag_flight_equals_throwplans_with_the_ball_spinning():
    # The ball of mujoco_model's air model, let go far from the arm and spinning about a
    # horizontal axis, against throwplan's drag flight over 1 s.
    import mujoco

    from throwplan.sim import mujoco_model
    from throwplan.throw import BUILTIN_BALLS, Air, flight_states

    robot = load_robot("powercube6")
    for name, ball in BUILTIN_BALLS.items():
        arm = mujoco_model(robot, None, ball, air=Air())
        model, data = arm.model, mujoco.MjData(arm.model)
        data.eq_active[arm.ball_weld] = 0
        joint = model.body(arm.ball_body).jntadr[0]
        qpos, dof = model.jnt_qposadr[joint], model.jnt_dofadr[joint]
        p0, v0 = np.array([5.0, 5.0, 5.0]), np.array([3.0, 1.0, 4.0])
        data.qpos[qpos:qpos + 3] = p0
        data.qvel[dof:dof + 3], data.qvel[dof + 3:dof + 6] = v0, [0.0, 1.5, 0.0]
        for _ in range(1000):
            mujoco.mj_step(model, data)
        ours = flight_states(p0, v0, 1.0, ball)[0]
        assert np.linalg.norm(data.qpos[qpos:qpos + 3] - ours[:3]) < 1e-6, name


def test_a_drag_aware_plan_lands_through_mujocos_air():
    plan = plan_throw(load_robot("powercube6"), [1.0, 1.0, -1.0], ball="pingpong")
    through_air = simulate_in_mujoco(plan, MujocoThrowOptions(drag=True))
    vacuum = simulate_in_mujoco(plan)
    assert through_air.ball.name == "pingpong" and through_air.drag
    assert through_air.landing_error_m < 2e-3
    assert vacuum.landing_error_m > 20e-3  # the plan aims through the air


def test_a_ball_that_would_hit_the_forearm_is_flagged_by_the_simulation_too():
    # A throw the planner's check says hits the arm after release (ball-robot clearance
    # negative on a link box), executed anyway: MuJoCo's contacts name that box.
    from throwplan.collision import collision_model, load_scene
    from throwplan.plan.optimize import build_plan
    from throwplan.plan.result import PlanStatus, SolverStats
    from throwplan.throw import ThrowProblem

    robot = load_robot("powercube6")
    model = collision_model(robot, load_scene("floor"))
    rng = np.random.default_rng(7)
    # Targets behind and below the hand: the ball is thrown back through the arm.
    for _ in range(400):
        target = rng.uniform([-0.6, -0.6, -0.2], [0.2, 0.6, 0.6])
        problem = ThrowProblem(robot, target)
        h = rng.uniform(problem.bounds.lower, problem.bounds.upper)
        h[5] = rng.uniform(0.3, 0.6)
        evaluation = problem.evaluate(h)
        if evaluation.status[0] != 0:
            continue
        spline = evaluation.spline()
        report = model.check_throw(evaluation.q_release_rad[0], evaluation.qd_release_rad_s[0],
                                   float(spline.accel_duration_s[0]),
                                   float(spline.decel_duration_s[0]),
                                   evaluation.ball_position_m[0], evaluation.ball_velocity_m_s[0],
                                   float(h[5]), target)
        hit = report.by_category.get("ball-robot")
        others = [c for name, c in report.by_category.items() if name != "ball-robot"]
        if hit is not None and hit.separation_m < -0.01 and all(
                c.separation_m > 0.0 for c in others):
            break
    else:
        pytest.fail("no throw through the arm among the samples")
    stats = SolverStats(method="test", seed=0, starts=0, iterations=0, evaluations=1,
                        wall_time_s=0.0, converged=False)
    plan = build_plan(problem, h, PlanStatus.FEASIBLE, "thrown through the arm on purpose",
                      stats, 1000.0, model)
    assert "collision" in " ".join(plan.failing)
    result = simulate_in_mujoco(plan)
    assert f"robot_{hit.second}" in result.contacts_after_release or any(
        name.startswith("robot_") for name in result.contacts_after_release)


def test_the_weld_releases_at_the_commanded_step(plans):
    plan = plans["powercube6"]
    for delay in (0.0, 3.0, 7.5):
        result = simulate_in_mujoco(plan, MujocoThrowOptions(gripper_delay_ms=delay))
        assert abs(result.release_t_s - (plan.release.t_s + delay / 1000.0)) <= 1e-3 + 1e-9


def test_simulate_refuses_unknown_balls_and_plans_of_another_robot(plans, tmp_path, capsys):
    path = tmp_path / "plan.json"
    write_plan_json(plans["powercube6"], path)
    assert main(["simulate", str(path), "--ball", "squash"]) == 2
    assert main(["simulate", str(path), "--robot", "ur5"]) == 2
    bad = tmp_path / "ball.yaml"
    bad.write_text("mass_kg: -1\nradius_m: 0.03\ndrag_coefficient: 0.5\n")
    assert main(["simulate", str(path), "--ball", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "squash" in err
    png = tmp_path / "sim.png"
    assert main(["simulate", str(path), "--drag", "--ball", "tennis", "--plot", str(png),
                 "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["drag"] and summary["ball"]["name"] == "tennis"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_known_gripper_delay_is_compensated_by_an_earlier_command(plans, tmp_path):
    plan = plans["powercube6"].with_gripper_delay(0.020)
    assert plan.release_command_t_s == pytest.approx(plan.release.t_s - 0.020)
    path = tmp_path / "plan.json"
    write_plan_json(plan, path)
    data = json.loads(path.read_text())
    assert data["release"]["command_t"] == pytest.approx(data["release"]["t"] - 0.020)
    again = read_plan(path)
    assert again.gripper_delay_s == pytest.approx(0.020)
    compensated = simulate_in_mujoco(again)  # the gripper delays by the plan's 20 ms
    assert abs(compensated.release_t_s - plan.release.t_s) <= 1e-3 / 2 + 1e-9
    instant = simulate_in_mujoco(again, MujocoThrowOptions(gripper_delay_ms=0.0))
    assert compensated.landing_error_m < 2e-3 < instant.landing_error_m
    for bad in (-0.001, float("nan"), plan.release.t_s + 0.01):
        with pytest.raises(InputError) as info:
            plans["powercube6"].with_gripper_delay(bad)
        assert info.value.field == "gripper_delay_s"


@pytest.mark.parametrize("name, target, start_deg", [
    ("powercube6", [1.0, 1.0, -1.0], [30.0, -100.0, -70.0, 0.0, 40.0, 0.0]),
    ("ur5", [0.6, 0.2, -0.2], [20.0, -100.0, 60.0, -90.0, 0.0, 0.0]),
])
def test_a_whole_cycle_tracked_in_mujoco_releases_after_the_approach_and_lands(
        tmp_path, name, target, start_deg):
    """The cycle (approach from the start state, throw, return) in MuJoCo from the plan
    file, as `throwplan simulate` runs it: the weld lets go at the throw's start + h_a,
    the ball lands within a few mm, and a moving target is caught where it then is."""
    pytest.importorskip("ruckig")
    from throwplan import JointMotion
    from throwplan.plan.cycle import JointState, cycle_to_dict, plan_cycle

    robot = load_robot(name)
    start = JointState(np.radians(start_deg))
    for velocity in (None, [0.1, -0.1, 0.0]):
        cycle = plan_cycle(robot, target, start, start, target_velocity_m_s=velocity)
        assert cycle.found, cycle.throw.reason
        result = simulate_in_mujoco(cycle.throw, motion=JointMotion.of_cycle(cycle))
        release = cycle.segments[1].t_start_s + cycle.throw.release.t_s
        assert abs(result.release_t_s - release) <= 1e-3 / 2 + 1e-9
        assert result.landing_error_m < 5e-3
        assert result.contacts_after_release == ()
        assert np.all(result.peak_torque_nm <= result.torque_limit_nm)
    path = tmp_path / "cycle.json"
    data = __import__("throwplan").plan_to_dict(cycle.throw)
    data["cycle"] = cycle_to_dict(cycle)
    path.write_text(json.dumps(data))
    assert main(["simulate", str(path), "--json"]) == 0
