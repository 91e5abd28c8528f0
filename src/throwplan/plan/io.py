"""Plan files: JSON (the documented schema), CSV samples, and a ROS JointTrajectory export.

All files are written atomically. Units in the plan file are SI and radians; the embedded
robot description keeps its own units (degrees where the paper's tables use them).
"""

from __future__ import annotations

import csv
import math
import io
import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from throwplan._atomic import write_text_atomic
from throwplan._files import read_text
from throwplan.collision import CollisionReport
from throwplan.errors import InputError
from throwplan.plan.result import ThrowPlan

PLAN_SCHEMA = "throwplan.plan/1"


def _list(array) -> Any:
    return np.asarray(array, dtype=float).tolist()


def _array(array) -> np.ndarray:
    return np.ascontiguousarray(array, dtype=float)


def plan_to_dict(plan: ThrowPlan, arrays: bool = False) -> dict[str, Any]:
    """The plan as plain JSON-ready data (schema ``throwplan.plan/1``, see the README).

    ``arrays=True`` leaves the numeric arrays as float64 numpy arrays instead of lists,
    for a serialiser that writes them itself (orjson's ``OPT_SERIALIZE_NUMPY``, as the
    planning service does): the same JSON without a Python float per number. That mapping
    is a serialiser's input, not to be edited: its arrays may be the plan's own and its
    robot description is shared by every such mapping of the robot's plans
    (:attr:`~throwplan.robot.Robot.description_mapping`).
    """
    out = _array if arrays else _list
    robot = plan.robot
    if arrays:  # shared with every other such mapping of the robot's plans: not to be edited
        described = robot.description_mapping
        mdh = [joint["mdh"] for joint in described["joints"]]
    else:
        described = robot.description.model_dump()
        mdh = [joint.mdh.model_dump() for joint in robot.description.joints]
    trajectory = plan.trajectory
    coefficients = {k: out(v[0]) for k, v in plan.spline.coefficients().items()}
    return {
        "schema": PLAN_SCHEMA,
        "status": plan.status,
        "reason": plan.reason,
        "target": out(plan.target_m),
        "gravity": out(plan.gravity_m_s2),
        "weights": plan.weights.as_dict(),
        "h": plan.h.as_dict(),
        "objective": plan.objective.as_dict(),
        "margins": {k: (float(v) if np.ndim(v) == 0 else out(v)) for k, v in plan.margins.items()},
        "active": plan.active,
        "failing": plan.failing,
        "release": {
            "t": plan.release.t_s,
            "q": out(plan.release.q_rad),
            "qd": out(plan.release.qd_rad_s),
            "ball_position": out(plan.release.ball_position_m),
            "ball_velocity": out(plan.release.ball_velocity_m_s),
            "ik_candidate": plan.release.ik_candidate,
            "gripper_delay_s": plan.gripper_delay_s,
            "command_t": plan.release_command_t_s,
        },
        "spline": {
            "accel_duration_s": float(plan.spline.accel_duration_s[0]),
            "decel_duration_s": float(plan.spline.decel_duration_s[0]),
            "coefficients": coefficients,
        },
        "trajectory": {
            "t": out(trajectory.t_s),
            "q": out(trajectory.q_rad),
            "qd": out(trajectory.qd_rad_s),
            "qdd": out(trajectory.qdd_rad_s2),
            "jerk": out(trajectory.jerk_rad_s3),
        },
        "currents": {
            "t": out(trajectory.t_s),
            "motor": out(trajectory.motor_current_a),
            "supply": out(trajectory.supply_current_a),
            "motor_limit": out(robot.motor_current_limit_a),
            "supply_limit": out(robot.supply_current_limit_a),
            "torque": out(trajectory.joint_torque_nm),
            "torque_limit": out(robot.joint_torque_limit_nm),
            "drive": str(robot.drive),
        },
        "robot": {
            "name": robot.name,
            "joint_names": list(robot.joint_names),
            "mdh": mdh,
            "transform_ball_to_flange": out(robot.transform_ball_to_flange),
            "limits": {
                "position_lower_rad": out(robot.position_lower_rad),
                "position_upper_rad": out(robot.position_upper_rad),
                "velocity_rad_s": out(robot.velocity_limit_rad_s),
                "acceleration_rad_s2": out(plan.acceleration_limit_rad_s2
                                             if plan.acceleration_limit_rad_s2 is not None
                                             else robot.acceleration_limit_rad_s2),
                "acceleration_command_rad_s2": out(robot.acceleration_command_limit_rad_s2),
                "jerk_rad_s3": out(robot.jerk_limit_rad_s3),
                "motor_current_a": out(robot.motor_current_limit_a),
                "supply_current_a": out(robot.supply_current_limit_a),
            },
            "description": described,
        },
        "collision": collision_to_dict(plan.collision),
        "scene": plan.scene.model_dump() if plan.scene is not None else None,
        "ball": plan.ball.as_dict() if plan.ball is not None else None,
        "air": {"density_kg_m3": plan.air.density_kg_m3,
                "viscosity_pa_s": plan.air.viscosity_pa_s},
        "landing": {"miss_m": plan.landing_miss_m, "drag_free_miss_m": plan.drag_free_miss_m},
        "robustness": plan.robustness.as_dict() if plan.found else None,
        "release_window": (plan.release_window.as_dict() if plan.release_window is not None
                           else None),
        "target_motion": target_motion_to_dict(plan),
        "held_joint": plan.held_joint.as_dict() if plan.held_joint is not None else None,
        "solver": {
            "method": plan.solver.method,
            "seed": plan.solver.seed,
            "starts": plan.solver.starts,
            "warm_starts": plan.solver.warm_starts,
            "iterations": plan.solver.iterations,
            "evaluations": plan.solver.evaluations,
            "wall_time_s": plan.solver.wall_time_s,
            "converged": plan.solver.converged,
            "time_limit_reached": plan.solver.time_limit_reached,
            "rounds": plan.solver.rounds,
        },
    }


def target_motion_to_dict(plan: ThrowPlan) -> dict[str, Any] | None:
    """A moving target's section of the plan file (None for a still target): where it is at
    t = 0, its velocity, the throw's delay and the catch instant (``target`` is the catch
    point)."""
    if plan.target_motion is None:
        return None
    return {"position_m": _list(plan.target_at_start_m), **plan.target_motion.as_dict(),
            "catch_time_s": plan.catch_time_s}


def collision_to_dict(report: CollisionReport | None) -> dict[str, Any] | None:
    """A collision report as plain data (None when collisions were not checked)."""
    if report is None:
        return None

    def contact(c):
        return {"category": c.category, "separation_m": c.separation_m, "first": c.first,
                "second": c.second, "t": c.t_s}

    return {
        "collision_free": report.collision_free,
        "min_clearance_m": report.min_clearance_m,
        "closest": contact(report.closest) if report.closest is not None else None,
        "by_category": {k: contact(c) for k, c in report.by_category.items()},
        "samples": report.samples,
        "pad_m": report.pad_m,
    }


def plan_file_text(data: dict[str, Any]) -> str:
    """A plan file's text: one line per top-level section, each section compact.

    ``json.dumps`` with ``indent`` runs the json module's Python encoder (its C encoder
    only writes unindented JSON) and puts every number of the samples on a line of its
    own: about twice the time and tens of thousands of lines for a plan sampled at
    1000 Hz (docs/benchmarks.md). The numbers are json's own (``Infinity`` and ``NaN``
    included), so the file reads back as before.
    """
    sections = (f" {json.dumps(key)}: {json.dumps(value)}" for key, value in data.items())
    return "{\n" + ",\n".join(sections) + "\n}\n"


def write_plan_json(plan: ThrowPlan, path: str | Path) -> None:
    """Write the plan file atomically."""
    write_text_atomic(path, plan_file_text(plan_to_dict(plan)))


def read_plan_json(path: str | Path) -> dict[str, Any]:
    """Read and minimally validate a plan file.

    Raises:
        InputError: naming the file and what is wrong with it.
    """
    file = Path(path)
    try:
        data = json.loads(read_text(file, "plan file"))
    except (json.JSONDecodeError, RecursionError) as error:
        raise InputError(f"plan file '{file}' is not valid JSON: {error}") from None
    if not isinstance(data, dict) or data.get("schema") != PLAN_SCHEMA:
        found = data.get("schema") if isinstance(data, dict) else type(data).__name__
        raise InputError(f"plan file '{file}' has schema {found!r}; expected '{PLAN_SCHEMA}'")
    for key in ("h", "release", "spline", "trajectory", "robot", "target", "gravity"):
        if key not in data:
            raise InputError(f"plan file '{file}' lacks the field '{key}'")
    return data


def read_plan(path: str | Path) -> ThrowPlan:
    """A plan file back as a :class:`ThrowPlan`: its h re-evaluated on the robot and scene
    embedded in the file, on the stored IK candidate slot.

    Raises:
        InputError: naming the file and the field that is missing or malformed.
    """
    return plan_from_data(read_plan_json(path), path)


def plan_from_data(data: dict[str, Any], path: str | Path) -> ThrowPlan:
    """:func:`read_plan` of a plan file's mapping already read (by :func:`read_plan_json`)
    from ``path`` (named in messages)."""
    from throwplan.collision import collision_model
    from throwplan.collision.scene import scene_from_mapping
    from throwplan.plan.optimize import build_plan
    from throwplan.plan.result import PlanStatus, SolverStats
    from throwplan.robot import robot_from_mapping
    from throwplan.throw import H_NAMES, ObjectiveWeights, ThrowProblem
    from throwplan.throw.ball import Air, ball_from_mapping
    from throwplan.throw.release_window import ReleaseWindow
    from throwplan.throw.target import TargetMotion

    try:
        robot = robot_from_mapping(data["robot"].get("description"),
                                   source=f"embedded in '{path}'")
        weights = ObjectiveWeights(**data["weights"])
        ball = (ball_from_mapping(data["ball"], f"the ball embedded in '{path}'")
                if data.get("ball") is not None else None)
        air = Air(**data["air"]) if data.get("air") is not None else Air()
        stored_window = data.get("release_window")
        window = (ReleaseWindow(float(stored_window["jitter_s"]),
                                float(stored_window["tolerance_m"]))
                  if stored_window is not None else None)
        motion = data.get("target_motion")
        problem = ThrowProblem(
            robot, data["target"] if motion is None else motion["position_m"],
            weights=weights, gravity_m_s2=data["gravity"], ball=ball, air=air, window=window,
            target_motion=(None if motion is None else
                           TargetMotion(motion["velocity_m_s"], float(motion["delay_s"]))))
        h = np.array([float(data["h"][name]) for name in H_NAMES])
        status = PlanStatus(data["status"])
        branch = int(data["release"].get("ik_candidate", -1))
        scene = (scene_from_mapping(data["scene"], f"embedded in '{path}'")
                 if data.get("scene") else None)
    except InputError as error:
        if str(path) in str(error):
            raise
        raise InputError(f"plan file '{path}': {error}", field=error.field, value=error.value,
                         allowed=error.allowed) from None
    except (KeyError, TypeError, ValueError, AttributeError) as error:
        raise InputError(f"plan file '{path}' has a missing or malformed field: "
                         f"{type(error).__name__}: {error}") from None
    if not -1 <= branch < problem.ik.n_candidates:
        raise InputError(f"plan file '{path}': release.ik_candidate = {branch}; allowed "
                         f"-1 .. {problem.ik.n_candidates - 1}")
    stats = SolverStats(method="from file", seed=0, starts=0, iterations=0, evaluations=1,
                        wall_time_s=0.0, converged=status is PlanStatus.OPTIMAL)
    plan = build_plan(problem, h, status, str(data.get("reason", "")), stats, 1000.0,
                      collision_model(robot, scene) if scene is not None else None,
                      branch=branch)
    if data.get("held_joint") is not None:
        plan = replace(plan, held_joint=held_joint_from_data(data["held_joint"], plan, path))
    delay = data["release"].get("gripper_delay_s", 0.0)
    try:
        return plan.with_gripper_delay(float(delay)) if delay else plan
    except (TypeError, ValueError):
        raise InputError(f"plan file '{path}': release.gripper_delay_s = {delay!r} is not a "
                         "number", field="release.gripper_delay_s", value=delay) from None


def held_joint_from_data(section: dict[str, Any], plan: ThrowPlan, path: str | Path):
    """A plan file's ``held_joint`` section as a HeldJoint, its load recomputed from the
    embedded 7R arm; the embedded (held) arm must be that arm with the joint held.

    Raises:
        InputError: naming the file for a malformed section or a held arm that is not the
            7R arm's.
    """
    from throwplan.plan.redundant import HeldJoint, held_arm_mismatch, held_peak_torque_nm
    from throwplan.robot import robot_from_mapping

    try:
        robot = robot_from_mapping(section["description"],
                                   source=f"held_joint embedded in '{path}'")
        joint, position = int(section["joint"]), float(section["position_rad"])
        tried = tuple(float(v) for v in section.get("tried_rad", ()))
        wall = float(section.get("search_wall_time_s", 0.0))
    except InputError:
        raise
    except (KeyError, TypeError, ValueError) as error:
        raise InputError(f"plan file '{path}': held_joint is malformed: "
                         f"{type(error).__name__}: {error}", field="held_joint") from None
    mismatch = held_arm_mismatch(robot, joint, position, plan.robot)
    if mismatch is not None:
        raise InputError(f"plan file '{path}': the embedded robot is not '{robot.name}' with "
                         f"joint {joint} held at {position} rad ({mismatch} differs)",
                         field="held_joint", value=mismatch)
    tr = plan.trajectory
    peak = held_peak_torque_nm(robot, joint, position, tr.q_rad, tr.qd_rad_s, tr.qdd_rad_s2,
                               plan.gravity_m_s2) if plan.found else math.inf
    return HeldJoint(robot, joint, position, peak, tried, wall)


def trajectory_csv_text(plan: ThrowPlan) -> str:
    """One row per sample: t, q, qd, qdd, jerk, torque per joint, motor and supply currents.

    A 7R arm's plan has a column per joint of the 7R arm: the held joint's position
    constant, its rates zero, its torque from the 7R arm's inverse dynamics.
    """
    tr = plan.trajectory
    n_sup = tr.supply_current_a.shape[1]
    q, qd, qdd, jerk = tr.q_rad, tr.qd_rad_s, tr.qdd_rad_s2, tr.jerk_rad_s3
    torque, current = tr.joint_torque_nm, tr.motor_current_a
    if plan.held_joint is not None:
        from throwplan.dynamics.rnea import inverse_dynamics
        from throwplan.plan.redundant import full_states

        held = plan.held_joint
        q, qd, qdd = full_states(held, q, qd, qdd)
        jerk = np.insert(jerk, held.joint - 1, 0.0, axis=1)
        torque = inverse_dynamics(held.robot, q, qd, qdd, plan.gravity_m_s2)
        current = np.zeros_like(torque)  # torque-limited arms: no motor model
    joints = range(1, q.shape[1] + 1)
    header = (["t_s"] + [f"q{j}_rad" for j in joints] + [f"qd{j}_rad_s" for j in joints]
              + [f"qdd{j}_rad_s2" for j in joints] + [f"jerk{j}_rad_s3" for j in joints]
              + [f"joint{j}_torque_nm" for j in joints]
              + [f"motor{j}_current_a" for j in joints]
              + [f"supply{k}_current_a" for k in range(1, n_sup + 1)])
    rows = np.column_stack([tr.t_s, q, qd, qdd, jerk, torque, current, tr.supply_current_a])
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows([[repr(float(v)) for v in row] for row in rows])
    return buffer.getvalue()


def write_trajectory_csv(plan: ThrowPlan, path: str | Path) -> None:
    write_text_atomic(path, trajectory_csv_text(plan))


def joint_trajectory_dict(plan: ThrowPlan) -> dict[str, Any]:
    """A ``trajectory_msgs/JointTrajectory``-shaped mapping of the sampled motion (a 7R
    arm's with its held joint in place: every joint the controller commands)."""
    tr = plan.trajectory
    if plan.held_joint is not None:
        from throwplan.plan.redundant import full_states

        q, qd, qdd = full_states(plan.held_joint, tr.q_rad, tr.qd_rad_s, tr.qdd_rad_s2)
        return joint_trajectory_of(plan.held_joint.robot.joint_names, tr.t_s, q, qd, qdd)
    return joint_trajectory_of(plan.robot.joint_names, tr.t_s, tr.q_rad, tr.qd_rad_s,
                               tr.qdd_rad_s2)


def joint_trajectory_of(joint_names, t_s, q_rad, qd_rad_s, qdd_rad_s2) -> dict[str, Any]:
    """A ``trajectory_msgs/JointTrajectory``-shaped mapping of samples (K,), (K, 6) x 3."""
    points = []
    for k, t in enumerate(t_s):
        seconds, nanoseconds = divmod(int(round(float(t) * 1e9)), 1_000_000_000)
        points.append({
            "positions": _list(q_rad[k]),
            "velocities": _list(qd_rad_s[k]),
            "accelerations": _list(qdd_rad_s2[k]),
            "effort": [],
            "time_from_start": {"sec": seconds, "nanosec": nanoseconds},
        })
    return {"header": {"frame_id": "base"}, "joint_names": list(joint_names),
            "points": points}


def write_joint_trajectory(plan: ThrowPlan, path: str | Path) -> None:
    """Write the ROS-shaped trajectory as YAML (.yaml/.yml) or JSON (anything else)."""
    write_joint_trajectory_mapping(joint_trajectory_dict(plan), path)


def write_joint_trajectory_mapping(data: dict[str, Any], path: str | Path) -> None:
    """Write a JointTrajectory mapping as YAML (.yaml/.yml) or JSON (anything else)."""
    if str(path).endswith((".yaml", ".yml")):
        text = yaml.safe_dump(data, sort_keys=False)
    else:
        text = json.dumps(data, indent=1) + "\n"
    write_text_atomic(path, text)
