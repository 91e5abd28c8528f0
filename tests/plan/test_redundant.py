"""Throws of the 7R arms (iiwa: joint 3 held, Panda: joint 7 held) with the held joint
optimised: every found plan passes the dense independent re-check (the held joint's
torque by the 7R arm's own dynamics), lands within 1 mm, and its files carry all seven
joints; what the method cannot take is refused by name."""

import json
import math

import numpy as np
import pytest
import yaml

import throwplan as tp
from throwplan.cli import main
from throwplan.errors import InputError, UnsupportedKinematicsError
from throwplan.plan.io import plan_to_dict
from throwplan.plan.optimize import FLOOR_GAP
from throwplan.plan.redundant import HOLD_GRID, plan_held
from throwplan.robot import Robot, lock_joint
from throwplan.robot.description import RobotDescription
from throwplan.throw import ReleaseBounds

TARGETS = 200
"""Seeded targets planned per arm (issue 21: at least 200, each found plan re-checked)."""
REPLANNED = 8
"""Of those, the found plans re-planned from their h (a property of the search)."""
LANDING_TOL_M = 1e-3


def _targets(n, seed):
    # Around the arm within its throwing range (the iiwa's 85-135 deg/s joints throw about
    # 1.2 m at most: bench/bench_redundant.py), below and at shoulder height.
    rng = np.random.default_rng(seed)
    radius, azimuth = rng.uniform(0.6, 1.1, n), rng.uniform(-1.2, 1.2, n)
    return np.column_stack([radius * np.cos(azimuth), radius * np.sin(azimuth),
                            rng.uniform(-1.0, 0.2, n)])


HELD = {"iiwa14": 3, "panda": 7}
FAR_TARGET = [0.0, 0.0, 2.5]  # above the arm, out of its throwing range
NEAR_MISS = [1.264, -0.427, -0.558]  # no iiwa throw; its starts end near feasible


@pytest.fixture(scope="module", params=sorted(HELD))
def plans(request):
    robot = tp.load_robot(request.param)
    return robot, [tp.plan_throw(robot, t) for t in _targets(TARGETS, 50)]


def test_found_plans_pass_the_dense_recheck_and_land_within_1_mm(plans):
    robot, results = plans
    found = [p for p in results if p.found]
    assert len(found) >= 0.9 * TARGETS  # the targets lie within the arms' throwing range
    for plan in found:
        check = tp.check_plan(plan_to_dict(plan))
        assert check.passed, check.worst_margins
        assert check.landing_error_m < LANDING_TOL_M
        assert check.worst_margins["held_joint_torque"][0] >= 0.0
        held = plan.held_joint
        assert held.joint == HELD[robot.name] and held.robot.name == robot.name
        expected = lock_joint(robot, held.joint, held.position_rad)
        np.testing.assert_array_equal(plan.robot.mdh_d_m, expected.mdh_d_m)


def test_the_release_redundancy_is_the_parameter_the_analytic_ik_reproduces_it_from(plans):
    robot, results = plans
    ik = tp.RedundantIK(robot)
    for plan in [p for p in results if p.found][:20]:
        redundancy = plan.release_redundancy
        assert redundancy.name == ik.parameter_name
        # The 7R release configuration is the held arm's, its ball where the plan has it.
        pose = tp.ball_pose(robot, redundancy.q_rad)
        np.testing.assert_allclose(pose[:3, 3], plan.release.ball_position_m, atol=1e-9)
        # The IK given that parameter at that pose finds the configuration on a branch.
        solutions = ik.solve(pose, redundancy.value_rad)
        gaps = np.abs(np.angle(np.exp(1j * (solutions.q_rad[0] - redundancy.q_rad))))
        assert np.min(np.max(gaps, axis=1)) < 1e-7


def test_the_chosen_value_was_tried_and_its_plan_is_reproduced_from_its_h(plans):
    robot, results = plans
    for k, plan in enumerate(p for p in results if p.found):
        tried = plan.held_joint.tried_rad
        assert plan.held_joint.position_rad in tried
        # The whole grid, unless the search ended at a throw no held value can better
        # (the last one tried).
        floor = plan.weights.floor(ReleaseBounds.for_robot(robot))
        at_floor = plan.objective.total - floor <= FLOOR_GAP * plan.objective.total
        assert len(tried) >= HOLD_GRID or (at_floor and plan.held_joint.position_rad == tried[-1])
        if k >= REPLANNED:
            continue
        # Planning the chosen value's arm again from the plan's h, on its IK slot, reaches
        # its objective.
        again = tp.plan_throw(lock_joint(robot, plan.held_joint.joint,
                                         plan.held_joint.position_rad),
                              plan.target_m, warm_starts=np.asarray(plan.h)[None],
                              warm_branch=np.array([plan.release.ik_candidate]))
        # (Within 1e-9 relative: the SQP stops on an objective change of 1e-6; 200 targets
        # gave one plan 9e-11 above, re-planned.)
        assert again.found and again.objective.total <= plan.objective.total * (1.0 + 1e-9)


def test_the_plan_file_round_trips_and_exports_seven_joints(plans, tmp_path):
    robot, results = plans
    plan = next(p for p in results if p.found)
    path = tmp_path / "plan.json"
    tp.write_plan_json(plan, path)
    again = tp.read_plan(path)
    assert again.held_joint.position_rad == plan.held_joint.position_rad
    assert math.isclose(again.held_joint.peak_torque_nm, plan.held_joint.peak_torque_nm,
                        rel_tol=1e-12)
    trajectory = tp.plan.io.joint_trajectory_dict(plan)
    assert trajectory["joint_names"] == list(robot.joint_names)
    held = [point["positions"][plan.held_joint.joint - 1] for point in trajectory["points"]]
    assert np.all(np.array(held) == plan.held_joint.position_rad)
    # A held joint that does not match the embedded arm is refused.
    data = json.loads(path.read_text())
    data["held_joint"]["position_rad"] += 0.1
    path.write_text(json.dumps(data))
    with pytest.raises(InputError, match=f"is not '{robot.name}' with joint "
                                         f"{plan.held_joint.joint} held"):
        tp.read_plan(path)
    assert main(["check", str(path)]) == 2


def test_a_held_joint_over_its_torque_limit_discards_the_plan():
    mapping = tp.load_robot("iiwa14").description.model_dump(mode="json")
    mapping["joints"][2]["torque_limit_nm"] = 0.01
    weak = Robot.from_description(RobotDescription.model_validate(mapping))
    plan = tp.plan_throw(weak, tp.PAPER_TARGET_M)
    assert not plan.found
    assert "carries" in plan.reason and "over its 0.0" in plan.reason


def test_what_the_method_cannot_take_is_refused_by_name(capsys, tmp_path):
    mapping = tp.load_robot("panda").description.model_dump(mode="json")
    mapping["joints"][5]["mdh"]["a_m"] = 0.05  # axes 5 and 6 no longer meet: a general 7R
    general = Robot.from_description(RobotDescription.model_validate(mapping))
    with pytest.raises(UnsupportedKinematicsError, match="no joint of it leaves, held, a 6R"):
        tp.plan_throw(general, tp.PAPER_TARGET_M)
    path = tmp_path / "general.yaml"
    path.write_text(yaml.safe_dump(mapping))
    assert main(["plan", "--robot", str(path)]) == 2
    assert "Traceback" not in capsys.readouterr().err
    with pytest.raises(UnsupportedKinematicsError, match="planned from rest"):
        tp.plan_throw("iiwa14", tp.PAPER_TARGET_M,
                      start=tp.JointState(np.zeros(6)))
    robot = tp.load_robot("iiwa14")
    with pytest.raises(InputError, match="held_at_rad = 4.0"):
        plan_held(robot, tp.PAPER_TARGET_M, lambda arm, warm, caps: None, held_at_rad=4.0)


def test_a_7r_plan_file_runs_through_track_simulate_and_view(plans, tmp_path, capsys):
    pytest.importorskip("mujoco")
    robot, results = plans
    plan = next(p for p in results if p.found)
    path = tmp_path / "plan.json"
    tp.write_plan_json(plan, path)
    # MuJoCo throws the held arm (joint held rigid): the ball lands near the target.
    result = tp.simulate_in_mujoco(tp.read_plan(path))
    assert result.landing_error_m < 5e-3
    assert main(["track", str(path)]) == 0
    assert main(["simulate", str(path)]) == 0
    pytest.importorskip("viser")
    assert main(["view", str(path), "--html", str(tmp_path / "plan.html")]) == 0
    assert (tmp_path / "plan.html").stat().st_size > 1000
    assert "Traceback" not in capsys.readouterr().err


def test_only_a_plan_that_could_be_chosen_gets_the_held_torque_check(monkeypatch):
    from throwplan.plan import redundant

    robot = tp.load_robot("iiwa14")
    target = _targets(1, 50)[0]
    real = redundant.held_peak_torque_nm
    checked = []

    def counted(arm, joint, value, *states):
        checked.append(value)
        return real(arm, joint, value, *states)

    monkeypatch.setattr(redundant, "held_peak_torque_nm", counted)
    plan = tp.plan_throw(robot, target)
    assert plan.found and plan.held_joint.position_rad in checked
    assert len(checked) < len(plan.held_joint.tried_rad)
    # When the best value's joint turns out over its limit, the next best is chosen.
    banned = plan.held_joint.position_rad

    def over_at_banned(arm, joint, value, *states):
        return math.inf if value == banned else real(arm, joint, value, *states)

    monkeypatch.setattr(redundant, "held_peak_torque_nm", over_at_banned)
    second = tp.plan_throw(robot, target)
    assert second.found and second.held_joint.position_rad != banned
    assert second.objective.total >= plan.objective.total
    assert second.held_joint.torque_margin >= 0.0


def test_the_search_ends_at_a_throw_no_held_value_can_better():
    robot = tp.load_robot("iiwa14")
    # A near, low target that the cheapest throw of the bounds (H_s and d_r at their
    # lower bounds) reaches at any held value.
    plan = tp.plan_throw(robot, [0.6, -0.2, -0.3])
    floor = plan.weights.floor(ReleaseBounds.for_robot(robot))
    assert plan.found and plan.objective.total - floor <= FLOOR_GAP * plan.objective.total
    assert len(plan.held_joint.tried_rad) == 1
    # Without the floor, the whole search runs and finds nothing better than the gap.
    searched = plan_held(robot, plan.target_m, lambda arm, warm, caps: tp.plan_throw(
        arm, plan.target_m, warm_starts=warm, options=tp.PlannerOptions(**caps)))
    assert len(searched.held_joint.tried_rad) >= HOLD_GRID
    assert searched.objective.total >= floor
    assert plan.objective.total - searched.objective.total <= FLOOR_GAP * plan.objective.total


@pytest.mark.parametrize("stopped_by_cap", [False, True])
def test_the_middle_value_is_planned_again_uncapped_only_if_its_cap_stopped_it(
        stopped_by_cap, monkeypatch):
    from throwplan.plan import redundant

    # Every grid value searched, however far the middle value's plan ends (the rule that
    # stops there has its own test).
    monkeypatch.setattr(redundant, "SIDE_SEARCH_VIOLATION", math.inf)
    if stopped_by_cap:
        monkeypatch.setattr(redundant, "SEARCH_OPTIONS", {"time_limit_s": 1e-9})
    robot = tp.load_robot("iiwa14")
    target = FAR_TARGET
    # Loaded kernels first: the cap is a wall-clock limit, which loading them would use up.
    tp.plan_throw(lock_joint(robot, 3, 0.0), target)
    calls, plans = [], []

    def plan_6r(arm, warm, caps):
        calls.append(dict(caps))
        plans.append(tp.plan_throw(arm, target, warm_starts=warm,
                                   options=tp.PlannerOptions(**caps)))
        return plans[-1]

    plan = plan_held(robot, target, plan_6r)
    assert not plan.found
    assert len(calls) == HOLD_GRID + stopped_by_cap
    assert (calls[-1] == {}) == stopped_by_cap
    if not stopped_by_cap:
        # The values beside the middle end their runs that stall far from feasible; the
        # middle value's plan, the mid-range practice's own (the default options but for
        # the fallback starts' cap), has no stall rule.
        assert calls[0] == redundant.SEARCH_OPTIONS and plans[0].solver.stalled_runs == 0
        assert all(c == redundant.SIDE_SEARCH_OPTIONS for c in calls[1:])
        assert sum(p.solver.stalled_runs for p in plans[1:]) > 0


def test_a_target_far_from_any_throw_at_mid_range_is_answered_after_that_value(
        monkeypatch, capsys):
    from throwplan.plan import redundant

    robot = tp.load_robot("iiwa14")
    target = [0.699, -1.017, 0.246]  # bench_redundant.py's, seed 0: its middle ends ~6 away
    plan = tp.plan_throw(robot, target)
    assert not plan.found
    assert main(["plan", "--robot", "iiwa14", "--target", *map(str, target)]) == 3
    printed = capsys.readouterr().out
    assert "the best of 1 value tried" in printed and "|torque| inf" not in printed
    middle = (robot.position_lower_rad[2] + robot.position_upper_rad[2]) / 2.0
    assert plan.held_joint.tried_rad == (pytest.approx(middle),)
    assert plan.margins.summed_violation > redundant.SIDE_SEARCH_VIOLATION
    assert "no other held value was searched" in plan.reason
    # Searching every value finds no throw either.
    monkeypatch.setattr(redundant, "SIDE_SEARCH_VIOLATION", math.inf)
    searched = tp.plan_throw(robot, target)
    assert not searched.found and len(searched.held_joint.tried_rad) >= HOLD_GRID


def test_a_near_miss_at_mid_range_still_searches_the_other_values():
    robot = tp.load_robot("iiwa14")
    target = [0.783, 1.038, -0.627]  # bench_redundant.py's, seed 0: mid-range misses by 0.006
    middle = (robot.position_lower_rad[2] + robot.position_upper_rad[2]) / 2.0
    assert not tp.plan_throw(lock_joint(robot, 3, middle), target).found
    plan = tp.plan_throw(robot, target)
    assert plan.found and len(plan.held_joint.tried_rad) > 1
    assert plan.held_joint.position_rad != pytest.approx(middle)


@pytest.mark.parametrize("name", sorted(HELD))
def test_the_cli_plans_and_checks_a_7r_arm(name, tmp_path, capsys):
    # `throwplan plan --robot panda` loads the kernels of the arm with its joint held
    # (the 7R arm itself has no 6R throw model) and prints the held joint.
    out = tmp_path / "plan.json"
    assert main(["plan", "--robot", name, "--out", str(out)]) == 0
    printed = capsys.readouterr()
    assert "held joint:" in printed.out and "Traceback" not in printed.err
    plan = tp.read_plan(out)
    assert plan.found and plan.held_joint.joint == HELD[name]
    assert main(["check", str(out)]) == 0


def test_held_arms_are_built_once_and_the_proofs_kept_are_bounded(monkeypatch):
    from collections import OrderedDict

    from throwplan.collision import model as collision_module
    from throwplan.plan import redundant

    robot = tp.load_robot("iiwa14")
    monkeypatch.setattr(redundant, "_HELD_ARMS", OrderedDict())
    monkeypatch.setattr(collision_module, "_PROOFS", OrderedDict())
    monkeypatch.setattr(collision_module, "_PROOFS_KEPT", 4)
    arm = redundant.held_arm(robot, 3, 0.5)
    assert redundant.held_arm(robot, 3, 0.5) is arm  # the search's grid values repeat
    expected = lock_joint(robot, 3, 0.5)
    assert arm.description_json == expected.description_json
    for k in range(redundant._HELD_ARMS_KEPT + 2):
        redundant.held_arm(robot, 3, 0.01 * k)
    assert len(redundant._HELD_ARMS) == redundant._HELD_ARMS_KEPT
    assert len(collision_module._PROOFS) <= 4
    # An arm still kept whose proofs were dropped gets the 7R arm's proofs again.
    again = redundant.held_arm(robot, 3, 0.02)  # kept, its proofs long dropped
    notes = collision_module.pair_proofs(again)
    assert notes and all(note.endswith("wherever its held joint is") for note in notes.values())


def test_the_search_is_never_costlier_than_holding_the_joint_at_mid_range():
    # bench_redundant.py's Panda target 80 of 200 (seed 0): the middle value's capped plan
    # runs out of its fallback starts without a throw, another value throws at J = 30.05,
    # and the practice's own plan (every fallback start) finds J = 29.39 at mid-range.
    robot = tp.load_robot("panda")
    target = [1.1818840503696644, 0.01303781803719105, -0.5307371464231438]
    middle = (robot.position_lower_rad[6] + robot.position_upper_rad[6]) / 2.0
    practice = tp.plan_throw(lock_joint(robot, 7, middle), target)
    plan = tp.plan_throw(robot, target)
    assert practice.found and plan.found
    assert plan.objective.total <= practice.objective.total * (1.0 + 1e-9)


def test_a_near_miss_runs_out_of_its_fallback_starts_and_the_middle_is_planned_again():
    from throwplan.plan import redundant

    robot = tp.load_robot("iiwa14")
    arm = lock_joint(robot, 3, 0.0)
    options = tp.PlannerOptions(collision_fallback_starts=0)
    near = tp.plan_throw(arm, NEAR_MISS, options=options)
    assert not near.found and near.solver.starts_exhausted
    assert near.solver.starts == options.local_starts + options.restart_starts
    far = tp.plan_throw(arm, FAR_TARGET, options=options)
    assert not far.found and not far.solver.starts_exhausted
    calls = []

    def plan_6r(held, warm, caps):
        calls.append(dict(caps))
        # Every plan without fallback starts, to keep the test short: each runs out.
        return tp.plan_throw(held, NEAR_MISS, warm_starts=warm, options=tp.PlannerOptions(
            **{**caps, "collision_fallback_starts": 0}))

    assert "time_limit_s" not in redundant.SEARCH_OPTIONS  # no clock stops the middle's plan
    plan = plan_held(robot, NEAR_MISS, plan_6r)
    assert not plan.found and len(calls) == HOLD_GRID + 1 and calls[-1] == {}


def test_a_7r_plan_does_not_depend_on_the_clock(monkeypatch):
    # The search's caps count starts and samples: a machine a thousand times slower (a
    # clock that jumps 10 s per reading) plans the same throw.
    import time as time_module

    robot = tp.load_robot("iiwa14")
    target = [0.783, 1.038, -0.627]  # the middle value fails; another one throws
    plan = tp.plan_throw(robot, target)
    assert plan.found and len(plan.held_joint.tried_rad) > 1
    clock = iter(range(10, 10 ** 9, 10))
    monkeypatch.setattr(time_module, "perf_counter", lambda: float(next(clock)))
    slow = tp.plan_throw(robot, target)
    assert slow.held_joint.tried_rad == plan.held_joint.tried_rad
    np.testing.assert_array_equal(np.asarray(slow.h), np.asarray(plan.h))
