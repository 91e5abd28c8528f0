"""The ``throwplan`` command line.

Exit status: 0 success (plan found, check passed), 2 bad input, 3 no feasible throw (or a
plan that fails its check). User errors never print a traceback.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

import throwplan as tp
from throwplan._jit import report_compilation

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_INFEASIBLE = 3
EXIT_BROKEN_PIPE = 141
"""What a shell reports for a process ended by SIGPIPE: the reader stopped reading."""


class _DefaultsFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """argparse's "(default: ...)" after each option's help, unless the help already says
    what the default is (then it would read "(default: the URDF's root) (default: None)")."""

    def _get_help_string(self, action):
        text = action.help or ""
        if "default" in text.lower():
            return text
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", _DefaultsFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> None:  # argparse's own errors use our exit status
        self.print_usage(sys.stderr)
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"'{text}' is not finite")
    return value


def _ranged(kind, low, high, unit=""):
    """An argparse type accepting numbers of ``kind`` in [low, high] (the ranges each
    option documents in its help, checked before any work starts)."""

    def parse(text: str):
        value = _finite_float(text) if kind is float else _integer(text)
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"'{text}' is outside [{low:g}, {high:g}]{unit}")
        return value

    parse.__name__ = f"number in [{low:g}, {high:g}]"
    return parse


def _integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not an integer") from None


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not an integer") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"'{text}' must be >= 0")
    return value


_INFO_SAMPLE_Q_DEG = (30.0, -60.0, -80.0, 20.0, 45.0, 10.0)
_INFO_MAX_Q_DEG = 3600.0


def _info_sample_q_deg(robot: tp.Robot) -> np.ndarray:
    """The sample configuration of ``info``: the 6R sample where it is within the arm's
    limits, else the arm's ``home`` pose, else a pose off the middle of its ranges by 30 %
    of each half-range, signs alternating (a sample outside the limits would show no IK
    solution within them; the middle itself is often the straight arm, a singular pose)."""
    sample = np.asarray(_INFO_SAMPLE_Q_DEG)
    if not robot.redundant and np.all(
            (np.radians(sample) >= robot.position_lower_rad)
            & (np.radians(sample) <= robot.position_upper_rad)):
        return sample
    home = robot.description.named_poses_deg.get("home")
    if home is not None:
        return np.asarray(home, dtype=float)
    middle = (robot.position_lower_rad + robot.position_upper_rad) / 2.0
    half_range = (robot.position_upper_rad - robot.position_lower_rad) / 2.0
    signs = np.where(np.arange(robot.n_joints) % 2 == 0, 1.0, -1.0)
    return np.round(np.degrees(middle + 0.3 * signs * half_range), 3)


def _cmd_info(args: argparse.Namespace) -> int:
    robot = tp.load_robot(args.robot, args.overlay)
    print(robot.summary())
    family = tp.kinematic_family(robot)
    print(f" kinematics: {family.describe()}")
    if family in (tp.KinematicFamily.GENERAL, tp.KinematicFamily.PIEPER,
                  tp.KinematicFamily.GENERAL_7R):
        # Without a closed form: say so when a URDF's rounded numbers may be why.
        from throwplan.robot.mdh_fit import rounding_hint

        hint = rounding_hint(robot)
        if hint:
            print(f" note: {hint}")
    if args.q_deg is not None:
        q_deg = np.asarray(args.q_deg, dtype=float)
        if len(q_deg) != robot.n_joints:
            raise tp.InputError(f"--q-deg has {len(q_deg)} angles; robot '{robot.name}' has "
                                f"{robot.n_joints} joints", field="--q-deg", value=len(q_deg),
                                allowed=str(robot.n_joints))
        if np.max(np.abs(q_deg)) > _INFO_MAX_Q_DEG:
            raise tp.InputError(f"--q-deg {q_deg.tolist()}: angles are at most "
                                f"{_INFO_MAX_Q_DEG:g} deg (ten turns) in size", field="--q-deg",
                                value=q_deg.tolist(), allowed=f"|q| <= {_INFO_MAX_Q_DEG:g}")
    else:
        q_deg = _info_sample_q_deg(robot)
    q_sample = np.radians(q_deg)
    pose = tp.ball_pose(robot, q_sample)
    if robot.redundant:
        ik = tp.RedundantIK(robot)
        parameter = ik.parameter_of(q_sample)
        solutions = ik.solve(pose, parameter)
        low, high = np.degrees(ik.parameter_bounds_rad)
        print(f" redundancy parameter: {ik.parameter_name} in [{low:.1f}, {high:.1f}] deg")
        print(" planning: one joint held still over the throw, its angle optimised")
    elif isinstance(tp.planning_ik(robot), tp.SeededIK):
        try:
            solutions = tp.GeneralIK(robot).solve(pose)
            print(" IK: all solutions by elimination (GeneralIK); planning with Newton's "
                  "method from 8 seeds (SeededIK)")
        except tp.UnsupportedKinematicsError as error:
            # Nearly special geometry (axes a micrometre from meeting) can degenerate every
            # split of the elimination; the planner's own IK still solves the sample.
            solutions = tp.SeededIK(robot).solve(pose)
            print(f" IK: the elimination (GeneralIK) fails here ({error}); below, the "
                  "solutions of the planner's Newton's method from 8 seeds (SeededIK)")
    else:
        solutions = tp.AnalyticIK(robot).solve(pose)
    print(f"\nsample ball pose from q = {np.round(q_deg, 3).tolist()} deg:")
    print(f" position [m]: {np.round(pose[:3, 3], 4).tolist()}")
    if robot.redundant:
        print(f" at {ik.parameter_name} = {math.degrees(parameter):.3f} deg")
    valid = solutions.q_rad[0][solutions.valid[0]]
    # Slots that hold the same solution (a singular pose's merged branches, seeds that
    # converged alike) are shown once.
    _, first = np.unique(np.round(valid, 9), axis=0, return_index=True)
    valid = valid[np.sort(first)]
    print(f" {len(valid)} distinct IK solutions within limits [deg]:")
    for q in valid:
        print("  " + " ".join(f"{v:8.2f}" for v in np.degrees(q)))
    return EXIT_OK


def plan_summary(plan: tp.ThrowPlan) -> dict:
    """The human summary's content as data (what ``--json`` prints)."""
    robot = plan.robot
    return {
        "status": plan.status,
        "reason": plan.reason,
        "robot": robot.name,
        "target": plan.target_m.tolist(),
        "h": plan.h.as_dict(),
        "objective": plan.objective.as_dict(),
        "release": {
            "t": plan.release.t_s,
            "ball_position": plan.release.ball_position_m.tolist(),
            "ball_speed": float(np.linalg.norm(plan.release.ball_velocity_m_s)),
            "q": plan.release.q_rad.tolist(),
            "qd": plan.release.qd_rad_s.tolist(),
        },
        "flight_time": plan.h.flight_time_s,
        "duration": plan.h.duration_s,
        "active": plan.active,
        "failing": plan.failing,
        "drive": str(robot.drive),
        "peak_drive_load": plan.peak_drive_load.tolist(),
        "drive_limit": robot.drive_load.limit.tolist(),
        "drive_unit": robot.drive_load.unit,
        "peak_motor_current": plan.peak_motor_current_a.tolist(),
        "motor_current_limit": robot.motor_current_limit_a.tolist(),
        "peak_supply_current": plan.peak_supply_current_a.tolist(),
        "supply_current_limit": robot.supply_current_limit_a.tolist(),
        "collision": tp.collision_to_dict(plan.collision),
        "ball": plan.ball.as_dict() if plan.ball is not None else None,
        "landing": {"miss_m": plan.landing_miss_m, "drag_free_miss_m": plan.drag_free_miss_m},
        "robustness": plan.robustness.as_dict() if plan.found else None,
        "release_window": (plan.release_window.as_dict() if plan.release_window is not None
                           else None),
        "target_motion": tp.target_motion_to_dict(plan),
        "held_joint": ({k: v for k, v in plan.held_joint.as_dict().items() if k != "description"}
                       if plan.held_joint is not None else None),
        "solver": {"method": plan.solver.method, "seed": plan.solver.seed,
                   "starts": plan.solver.starts, "iterations": plan.solver.iterations,
                   "evaluations": plan.solver.evaluations,
                   "wall_time_s": plan.solver.wall_time_s},
    }


def _print_summary(plan: tp.ThrowPlan) -> None:
    s = plan_summary(plan)
    print(f"throw to {np.round(plan.target_m, 4).tolist()} m with {s['robot']}: {plan.status}")
    print(f"  {plan.reason}")
    print("  h: " + ", ".join(f"{n} {getattr(plan.h, n):.4f}" for n in tp.H_NAMES))
    o = plan.objective
    print(f"  objective J = {o.total:.4f} (time {o.time:.4f}, deceleration "
          f"{o.deceleration:.4f}, jerk {o.jerk:.4f})")
    print(f"  release at t = {plan.release.t_s:.4f} s from "
          f"{np.round(plan.release.ball_position_m, 4).tolist()} m at "
          f"{s['release']['ball_speed']:.3f} m/s; flight {plan.h.flight_time_s:.4f} s; "
          f"motion {plan.h.duration_s:.4f} s")
    if plan.target_motion is not None:
        m = plan.target_motion
        print(f"  moving target: at {np.round(plan.target_at_start_m, 4).tolist()} m at t = 0, "
              f"{np.round(m.velocity_m_s, 4).tolist()} m/s; caught at t = "
              f"{plan.catch_time_s:.4f} s (throw starts at {m.delay_s:.4f} s)")
    if plan.held_joint is not None:
        held = plan.held_joint
        tried = len(held.tried_rad)
        load = (f"; peak |torque| {held.peak_torque_nm:.1f}/"
                f"{held.robot.joint_torque_limit_nm[held.joint - 1]:.0f} N m"
                if math.isfinite(held.peak_torque_nm) else "")
        print(f"  held joint: {held.joint_name} (joint {held.joint} of {held.robot.name}) at "
              f"{math.degrees(held.position_rad):.2f} deg, the best of {tried} "
              f"value{'s' if tried != 1 else ''} tried in {held.search_wall_time_s:.2f} s{load}")
        redundancy = plan.release_redundancy
        print(f"  redundancy at release: {redundancy.name.removesuffix('_rad')} = "
              f"{math.degrees(redundancy.value_rad):.2f} deg")
    if plan.ball is not None:
        ball = plan.ball
        print(f"  ball '{ball.name}' ({1000 * ball.mass_kg:.1f} g, radius "
              f"{1000 * ball.radius_m:.1f} mm, C_d {ball.drag_coefficient:g}): lands "
              f"{1000 * plan.landing_miss_m:.3f} mm from the target through the air; "
              f"without drag the same release would miss by {1000 * plan.drag_free_miss_m:.1f} mm")
    if plan.found:
        r = plan.robustness
        joint = int(np.argmax(np.abs(r.tracking_position_direction))) + 1
        print(f"  robustness: {r.timing_mm_per_ms:.2f} mm per ms of late release (sweep "
              f"±10 ms: up to {max(r.timing_sweep_mm):.1f} mm); {r.tracking_mm_per_mrad:.2f} mm "
              f"per mrad of joint error (worst mostly joint {joint}), "
              f"{r.tracking_mm_per_mrad_s:.2f} mm per mrad/s; {r.height_mm_per_mm:.2f} mm per "
              "mm of target height")
    if plan.release_window is not None:
        w = plan.release_window
        verdict = "met" if w.met else "NOT MET"
        print(f"  release window ±{1000 * w.jitter_s:g} ms: worst landing error "
              f"{1000 * w.worst_error_m:.2f} mm (at {1000 * w.worst_offset_s:+.2f} ms) for a "
              f"tolerance of {1000 * w.tolerance_m:g} mm: {verdict}")
    print(f"  active constraints: {', '.join(plan.active) or 'none'}")
    if plan.failing:
        print(f"  failing constraints: {', '.join(plan.failing)}")
    loads = ", ".join(f"{i:.2f}/{c:.0f}" for i, c in zip(s["peak_drive_load"],
                                                         s["drive_limit"]))
    label = "motor currents" if s["drive"] == "motor_current" else "|joint torques|"
    print(f"  peak {label} [{s['drive_unit']}]: {loads}")
    if s["supply_current_limit"]:
        supplies = ", ".join(f"{i:.2f}/{c:.0f}" for i, c in zip(s["peak_supply_current"],
                                                                s["supply_current_limit"]))
        print(f"  peak supply currents [A]: {supplies}")
    if plan.collision is not None:
        _print_collision(plan.collision, plan.scene.name)
    st = plan.solver
    warm = f" ({st.warm_starts} warm starts)" if st.warm_starts else ""
    print(f"  solver: {st.method}, {st.starts} starts{warm}, {st.iterations} iterations, "
          f"{st.evaluations} evaluations, {st.wall_time_s:.3f} s")


def _print_collision(report, scene_name: str) -> None:
    state = "collision-free" if report.collision_free else "COLLIDES"
    closest = report.closest
    print(f"  collisions (scene '{scene_name}', {report.samples} samples, boxes padded "
          f"<= {1000 * report.pad_m:.1f} mm): {state}; min clearance "
          f"{1000 * report.min_clearance_m:.1f} mm, {closest.first} / {closest.second} at "
          f"t = {closest.t_s:.3f} s")
    for name, contact in report.by_category.items():
        print(f"    {name:15s} {1000 * contact.separation_m:8.1f} mm  {contact.first} / "
              f"{contact.second} at t = {contact.t_s:.3f} s")


def _say(text: str) -> None:
    """A progress line on stderr (a closed or broken stderr does not stop the command)."""
    try:
        print(text, file=sys.stderr, flush=True)
    except (OSError, ValueError):
        pass


def _cmd_plan(args: argparse.Namespace) -> int:
    if args.table and (args.kb or args.start_q is not None
                       or args.release_jitter_ms is not None):
        raise tp.InputError("--table starts a single throw's search; a plan from --kb, a "
                            "cycle (--start-q) or a release window has its own starts: drop "
                            "--table", field="--table", value=args.table)
    robot = tp.load_robot(args.robot, args.overlay)
    weights = tp.ObjectiveWeights(*args.weights)
    if (args.release_jitter_ms is None) != (args.landing_tolerance_mm is None):
        given = "--release-jitter-ms" if args.release_jitter_ms is not None else \
            "--landing-tolerance-mm"
        raise tp.InputError(f"{given} needs its partner: a release window is "
                            "--release-jitter-ms J with --landing-tolerance-mm E", field=given)
    window = (tp.ReleaseWindow(args.release_jitter_ms / 1000.0, args.landing_tolerance_mm / 1000.0)
              if args.release_jitter_ms is not None else None)
    if window is not None and (args.kb or args.ball):
        raise tp.InputError("a release window is planned drag-free and without a knowledge "
                            "base: drop --kb and --ball", field="--release-jitter-ms",
                            value=args.release_jitter_ms)
    options = tp.PlannerOptions(seed=args.seed, rate_hz=args.rate,
                                check_collisions=not args.no_collisions, release_window=window)
    scene = tp.load_scene(args.scene)
    ball = tp.load_ball(args.ball) if args.ball else None
    if ball is not None and args.kb:
        raise tp.InputError("--ball with --kb: knowledge bases hold drag-free throws; plan "
                            "with --ball without --kb", field="--ball", value=args.ball)
    urscript_options = None
    if args.urscript:
        from throwplan.plan.urscript import URScriptOptions

        # Checked before planning: a bad option costs no planning time.
        urscript_options = URScriptOptions(rate_hz=args.ur_rate,
                                           gripper_delay_ms=args.gripper_delay_ms,
                                           gripper_output=args.gripper_output)
    # Load (or, on a first run, compile) the kernels, so that the solver time printed is
    # the plan's alone.
    kernels_s = tp.load_kernels(robot, args.target, weights=weights, scene=scene, ball=ball,
                                window=window, check_collisions=options.check_collisions,
                                say=_say)
    if args.kb and args.target_velocity is not None:
        raise tp.InputError("--target-velocity with --kb: knowledge bases hold throws to "
                            "still targets; plan the moving target without --kb",
                            field="--target-velocity", value=args.target_velocity)
    # A base of cycles names its start and end (read once, here).
    base_cycle = _base_cycle(args.kb) if args.kb else (None, None)
    if args.start_q is not None or base_cycle[0] is not None:
        return _plan_cycle(args, robot, weights, options, scene, kernels_s, urscript_options,
                           base_cycle)
    _cycle_states(args, robot)  # --return-q or --start-qd alone: refused
    if args.kb:
        # The file must be for this robot, scene and weights; it names what differs.
        with tp.KnowledgeBase.open(args.kb, robot, scene, weights) as kb:
            planner = tp.KnowledgePlanner(kb, robot, scene, weights)
        plan = planner.plan(np.array(args.target), refine=args.refine, rate_hz=args.rate)
    else:
        # (plan_throw refuses a table of another problem, naming what differs.)
        table = tp.AzimuthTable.read(args.table) if args.table else None
        plan = tp.plan_throw(robot, args.target, weights=weights, options=options, scene=scene,
                             ball=ball, target_velocity_m_s=args.target_velocity, table=table)
    if args.gripper_delay_ms and plan.found:
        # The release command comes that much earlier: the ball leaves at h_a.
        plan = plan.with_gripper_delay(args.gripper_delay_ms / 1000.0)
    written = []
    for path, write in ((args.out, tp.write_plan_json), (args.csv, tp.write_trajectory_csv),
                        (args.ros, tp.write_joint_trajectory)):
        if path:
            write(plan, path)
            written.append(path)
    if args.plot:
        from throwplan.viz import plot_plan

        plot_plan(plan, args.plot)
        written.append(args.plot)
    if args.view and plan.found:
        from throwplan.viz import view

        _warn_missing_meshes(view(plan, args.view))
        written.append(args.view)
    elif args.view:
        print(f"throwplan: {args.view} not written: the plan is {plan.status}",
              file=sys.stderr)
    if args.urscript and plan.found:
        from throwplan.plan.urscript import write_urscript

        write_urscript(plan, args.urscript, urscript_options)
        written.append(args.urscript)
    elif args.urscript:
        print(f"throwplan: {args.urscript} not written: the plan is {plan.status}",
              file=sys.stderr)
    if args.json:
        print(json.dumps({**plan_summary(plan), "kernels_load_s": kernels_s,
                          "written": written}, indent=1))
    else:
        _print_summary(plan)
        print(f"  kernels loaded in {kernels_s:.3f} s (before the solver's clock)")
        for path in written:
            print(f"  wrote {path}")
    if plan.release_window is not None and not plan.release_window.met:
        print(f"throwplan: no throw lands within {args.landing_tolerance_mm:g} mm for every "
              f"release within ±{args.release_jitter_ms:g} ms; the plan is the best nominal "
              "throw", file=sys.stderr)
        return EXIT_INFEASIBLE
    if not plan.found:
        target = np.round(plan.target_m, 4).tolist()
        if plan.infeasibility_proof is not None:
            print(f"throwplan: no throw to {target} m: {plan.infeasibility_proof}",
                  file=sys.stderr)
        else:
            print(f"throwplan: no feasible throw to {target} m; closest partial solution "
                  f"h = {np.round(plan.h.as_array(), 4).tolist()} fails "
                  f"{', '.join(plan.failing) or 'the solver'}", file=sys.stderr)
        return EXIT_INFEASIBLE
    return EXIT_OK


def _cycle_motion(data: dict, source: str) -> tp.JointMotion | None:
    """The whole cycle's motion of a plan file with a cycle section (None without)."""
    if data.get("cycle") is None:
        return None
    try:
        return tp.JointMotion.from_plan_file(data["cycle"])
    except tp.InputError as error:
        raise tp.InputError(f"plan file '{source}': {error}", field="cycle") from None


def _joint_angles(robot, values: list[str], flag: str) -> np.ndarray:
    """Six angles in degrees, or a pose the robot file names, as radians (6,)."""
    if len(values) == 1:
        try:
            return robot.named_pose_rad(values[0])
        except tp.InputError as error:
            raise tp.InputError(f"{flag} {values[0]}: {error}", field=flag,
                                value=values[0]) from None
    if len(values) != 6:
        raise tp.InputError(f"{flag} takes six joint angles (deg) or one pose name, got "
                            f"{len(values)} values", field=flag, value=values)
    try:
        angles = np.array([float(v) for v in values])
    except ValueError:
        raise tp.InputError(f"{flag} {' '.join(values)}: not six numbers", field=flag,
                            value=values) from None
    if not np.all(np.isfinite(angles)):
        raise tp.InputError(f"{flag} {' '.join(values)}: angles must be finite", field=flag,
                            value=values)
    return np.radians(angles)


def _plan_cycle(args, robot, weights, options, scene, kernels_s: float,
                urscript_options, base_cycle) -> int:
    from throwplan._atomic import write_text_atomic
    from throwplan.plan.cycle import cycle_to_dict, plan_cycle
    from throwplan.plan.io import plan_file_text

    if args.ball or args.release_jitter_ms is not None:
        raise tp.InputError("a cycle is planned drag-free and without a release window: "
                            "drop --ball, --release-jitter-ms", field="--start-q")
    start, end = _cycle_states(args, robot)
    if args.kb:
        if args.objective != "cycle":
            raise tp.InputError("a knowledge base of cycles holds cycle-optimal throws: "
                                "drop --objective", field="--kb", value=args.kb)
        if start is None:
            start, end = base_cycle  # the base's own start and end
        # A --start-q given must be the base's: the fingerprint check names the cycle.
        with tp.KnowledgeBase.open(args.kb, robot, scene, weights, start=start, end=end) as kb:
            planner = tp.KnowledgePlanner(kb, robot, scene, weights)
        if planner.start is None:
            raise tp.InputError(f"knowledge base '{args.kb}' holds free-start throws; plan "
                                "the cycle without --kb, or build a base with --start-q",
                                field="--kb", value=args.kb)
        cycle = planner.plan_cycle(np.array(args.target), rate_hz=args.rate, options=options)
    else:
        cycle = plan_cycle(robot, args.target, start, end, objective=args.objective,
                           weights=weights, options=options, scene=scene,
                           target_velocity_m_s=args.target_velocity)
    plan = cycle.throw
    if args.out and plan.found:
        data = tp.plan_to_dict(plan)
        data["cycle"] = cycle_to_dict(cycle)
        write_text_atomic(args.out, plan_file_text(data))
    if plan.found and args.plot:
        from throwplan.viz import plot_cycle

        plot_cycle(cycle, args.plot)
    if plan.found and args.csv:
        from throwplan.plan.cycle import cycle_csv_text

        write_text_atomic(args.csv, cycle_csv_text(cycle))
    if plan.found and args.ros:
        from throwplan.plan.io import joint_trajectory_of, write_joint_trajectory_mapping

        s = cycle.samples
        write_joint_trajectory_mapping(joint_trajectory_of(robot.joint_names, s.t_s, s.q_rad,
                                                           s.qd_rad_s, s.qdd_rad_s2), args.ros)
    written = [path for path in (args.out, args.plot, args.csv, args.ros)
               if path and plan.found]
    if plan.found and args.view:
        from throwplan.viz import view

        _warn_missing_meshes(view(plan, args.view, cycle=tp.JointMotion.of_cycle(cycle)))
        written.append(args.view)
    if plan.found and args.urscript:
        from throwplan.plan.urscript import write_urscript

        write_urscript(plan, args.urscript, urscript_options, tp.JointMotion.of_cycle(cycle))
        written.append(args.urscript)
    if args.json:
        print(json.dumps({**plan_summary(plan), "kernels_load_s": kernels_s,
                          "cycle": {k: v for k, v in cycle_to_dict(cycle).items()
                                    if k != "samples"}, "written": written}, indent=1))
    else:
        _print_summary(plan)
        if plan.found:
            parts = ", ".join(f"{s.name} {s.t_end_s - s.t_start_s:.3f} s" for s in cycle.segments)
            print(f"  cycle from the start state ({cycle.objective} objective): {parts}; "
                  f"{cycle.cycle_time_s:.3f} s in all, cycle objective "
                  f"{cycle.cycle_objective:.4f}")
            print("  cycle margins: " + ", ".join(f"{k} {v:+.4f}" for k, v in
                                                  cycle.margins.items())
                  + f"; approach limits x{cycle.approach_limit_scale:.3f}")
            if cycle.collision is not None:
                _print_collision(cycle.collision, plan.scene.name)
        print(f"  planned in {cycle.wall_time_s:.3f} s; kernels loaded in {kernels_s:.3f} s")
        for path in written:
            print(f"  wrote {path}")
    if not cycle.found:
        why = ("no throw" if not plan.found else "the approach or return collides"
               if cycle.collision is not None and not cycle.collision.collision_free
               else "a limit is exceeded along the approach or return")
        print(f"throwplan: no cycle from the start state: {why}", file=sys.stderr)
        return EXIT_INFEASIBLE
    return EXIT_OK


def _cmd_check(args: argparse.Namespace) -> int:
    data = tp.read_plan_json(args.plan)
    result = tp.check_plan(data, rate_hz=args.rate, source=f"plan file '{args.plan}'")
    if args.json:
        print(json.dumps({
            "passed": result.passed,
            "rate_hz": result.rate_hz,
            "worst_margins": {k: {"margin": m, "index": i} for k, (m, i) in
                              result.worst_margins.items()},
            "landing_error_m": result.landing_error_m,
            "sample_mismatch": result.sample_mismatch,
            "inconsistencies": list(result.inconsistencies),
            "finite_difference_velocity_error_rad_s": result.finite_difference_velocity_error_rad_s,
            "collision": tp.collision_to_dict(result.collision),
            "cycle_collision": tp.collision_to_dict(result.cycle_collision),
        }, indent=1))
    else:
        print(f"check of {args.plan} at {result.rate_hz:.0f} Hz (margins >= 0 satisfied):")
        for name, (margin, index) in result.worst_margins.items():
            unit = "supply" if name == "supply_current" else "joint"
            flag = "ok" if margin >= 0.0 else "VIOLATED"
            print(f"  {name:15s} worst {margin:+.6f} at {unit} {index}  {flag}")
        print(f"  landing error: {1000 * result.landing_error_m:.6f} mm")
        print(f"  stored samples vs spline: {result.sample_mismatch:.2e}; finite-difference "
              f"velocity error {result.finite_difference_velocity_error_rad_s:.2e} rad/s")
        for problem in result.inconsistencies:
            print(f"  INCONSISTENT {problem}")
        if result.collision is not None:
            _print_collision(result.collision, data["scene"]["name"])
        if result.cycle_collision is not None:
            print("  the cycle's approach and return:")
            _print_collision(result.cycle_collision, data["scene"]["name"])
        print(f"  {'PASSED' if result.passed else 'FAILED'}")
    return EXIT_OK if result.passed else EXIT_INFEASIBLE


def _kb_problem(args: argparse.Namespace):
    from throwplan.kb import problem_of
    from throwplan.throw import ReleaseBounds

    robot = tp.load_robot(args.robot, args.overlay)
    scene = tp.load_scene(args.scene)
    weights = tp.ObjectiveWeights(*args.weights)
    start, end = _cycle_states(args, robot)
    return robot, scene, weights, problem_of(robot, scene, weights,
                                             ReleaseBounds.for_robot(robot), start, end)


def _base_cycle(path: str):
    """The start and end states a knowledge base file's cycles were built for ((None,
    None) for a base of free-start throws)."""
    from throwplan.kb.build import cycle_states
    from throwplan.kb.store import describe

    return cycle_states(describe(path)["problem"])


def _cycle_states(args, robot):
    """The start and end JointState of --start-q, --start-qd and --return-q (None, None
    without --start-q)."""
    if args.start_q is None:
        if args.return_q is not None or args.start_qd is not None:
            raise tp.InputError("--return-q and --start-qd need --start-q (the cycle's "
                                "start)", field="--start-q")
        return None, None
    robot.require_six_joints("--start-q (a pick-and-throw cycle)")
    start = tp.JointState(_joint_angles(robot, args.start_q, "--start-q"),
                          np.radians(args.start_qd) if args.start_qd else np.zeros(6))
    end = (tp.JointState(_joint_angles(robot, args.return_q, "--return-q"))
           if args.return_q is not None else None)
    return start, end


def _cmd_simulate(args: argparse.Namespace) -> int:
    options = tp.MujocoThrowOptions(gripper_delay_ms=args.gripper_delay_ms, drag=args.drag,
                                    ball=args.ball)  # a bad ball fails before the plan loads
    plan, motion = _plan_and_motion(args.plan)
    if args.robot is not None:
        robot = tp.load_robot(args.robot, args.overlay)
        if robot.description.model_dump() != plan.robot.description.model_dump():
            raise tp.InputError(f"plan file '{args.plan}' is for robot '{plan.robot.name}', "
                                f"not the --robot given ('{robot.name}' of {args.robot})",
                                field="--robot", value=args.robot)
    result = tp.simulate_in_mujoco(plan, options, motion)
    shift = motion.throw_start_s if motion is not None else 0.0
    summary = {
        "ball": result.ball.as_dict(),
        "drag": result.drag,
        "peak_drive_load": result.peak_drive_load.tolist(),
        "drive_limit": result.drive_limit.tolist(),
        "landing_point_m": result.landing_point_m.tolist(),
        "landing_error_m": result.landing_error_m,
        "release_t_s": result.release_t_s,
        "planned_release_t_s": shift + plan.release.t_s,
        "release_command_t_s": shift + plan.release_command_t_s,
        "cycle": motion is not None,
        "ball_release_velocity_m_s": result.ball_release_velocity_m_s.tolist(),
        "max_tracking_error_rad": result.max_tracking_error_rad.tolist(),
        "peak_torque_nm": result.peak_torque_nm.tolist(),
        "torque_limit_nm": result.torque_limit_nm.tolist(),
        "contacts_after_release": list(result.contacts_after_release),
        "obstacle_reached": result.obstacle_reached,
    }
    if args.plot:
        from throwplan.viz import plot_simulation

        plot_simulation(result, plan, args.plot)
    if args.json:
        print(json.dumps(summary, indent=1))
        return EXIT_OK
    ball = result.ball
    what = "cycle" if motion is not None else "throw"
    print(f"MuJoCo {what} of {args.plan} ({plan.robot.name}, ball '{ball.name}' "
          f"{1000 * ball.mass_kg:.1f} g, {'through the air' if result.drag else 'in a vacuum'}):")
    print(f"  released at t = {result.release_t_s:.4f} s (planned "
          f"{shift + plan.release.t_s:.4f} s, "
          f"command at {shift + plan.release_command_t_s:.4f} s, gripper delay "
          f"{args.gripper_delay_ms if args.gripper_delay_ms is not None else 1000 * plan.gripper_delay_s:g} ms) at "
          f"{np.linalg.norm(result.ball_release_velocity_m_s):.3f} m/s")
    print(f"  landing point {np.round(result.landing_point_m, 4).tolist()} m, error "
          f"{1000 * result.landing_error_m:.2f} mm")
    print("  largest tracking error [mrad]: "
          + ", ".join(f"{1000 * e:.2f}" for e in result.max_tracking_error_rad))
    print("  peak |tau| / limit [N m]: " + ", ".join(
        f"{p:.1f}/{lim:.0f}" for p, lim in zip(result.peak_torque_nm, result.torque_limit_nm)))
    if plan.robot.drive_load.unit == "A":
        print("  peak motor currents / limit [A]: " + ", ".join(
            f"{p:.2f}/{lim:.0f}" for p, lim in zip(result.peak_drive_load, result.drive_limit)))
    print(f"  ball touched after release: {', '.join(result.contacts_after_release) or 'nothing'}")
    return EXIT_OK


def _cmd_robot_import(args: argparse.Namespace) -> int:
    from throwplan._atomic import write_text_atomic
    from throwplan.robot.urdf import ROUNDING_CHECK_STATES, description_yaml, import_urdf_report

    report = import_urdf_report(args.urdf, args.overlay, base=args.base, tip=args.tip,
                                package_dirs=tuple(args.package_dir or ()))
    description = report.description
    robot = tp.Robot.from_description(description)
    family = tp.kinematic_family(robot)
    header = (f"{description.name}: generated by `throwplan robot import "
              f"{Path(args.urdf).name} --overlay {Path(args.overlay).name}`.\nFrames are MDH (Craig) frames fitted to the URDF's joint axes; "
              "inertias and boxes are in them.\nThe values' sources are listed under "
              "`sources`; edit the overlay and re-import rather than this file.")
    write_text_atomic(args.out, description_yaml(description, header))
    print(f"wrote {args.out}: {description.name}, {family.describe()}, drive "
          f"{robot.drive}, {len(description.collision_boxes)} collision boxes")
    for fit in report.box_fits:
        print(f"  {fit.link}: {len(fit.boxes)} box(es) fitted to its collision geometry, "
              f"volume {1e3 * fit.box_volume_m3:.3f} l for {1e3 * fit.geometry_volume_m3:.3f} l "
              f"(overshoot {100 * fit.overshoot:.0f} %)")
    if report.rounded:
        print(f"  {len(report.rounded)} MDH values made ideal (the overlay's round_mdh): "
              + ", ".join(f"row {v.joint} {v.field} {v.fitted:.6g} -> {v.value:g}"
                          for v in report.rounded))
        print(f"  the ball then lies at most {1e6 * report.rounding_error_m:.2f} um from where "
              f"the URDF puts it ({ROUNDING_CHECK_STATES} random configurations)")
    return EXIT_OK


def _cmd_robot_overlay(args: argparse.Namespace) -> int:
    from throwplan._atomic import write_text_atomic
    from throwplan.robot.urdf import overlay_template

    text = overlay_template(args.urdf, base=args.base, tip=args.tip)
    if args.out is None:
        sys.stdout.write(text)
        return EXIT_OK
    write_text_atomic(args.out, text)
    print(f"wrote {args.out}: a first overlay of {Path(args.urdf).name}; every value in it is "
          "an assumption [A] to replace with the arm's own before planning for the hardware "
          f"(then: throwplan plan --robot {args.urdf} --overlay {args.out})")
    return EXIT_OK


def _cmd_kb_build(args: argparse.Namespace) -> int:
    from throwplan.kb import KnowledgeBase, build, grid_targets
    from throwplan.kb.build import check_region

    robot, scene, weights, problem = _kb_problem(args)
    targets = grid_targets(args.region[:3], args.region[3:], args.spacing)
    check_region(problem, targets)  # before the file exists: a refused build leaves none
    with KnowledgeBase(args.file, problem) as kb:
        kb.set_meta("build", {"region": args.region, "spacing": args.spacing,
                              "seed": args.seed, "targets": len(targets)})
        stats = build(kb, problem, targets, seed=args.seed, workers=args.workers,
                      executor=args.executor, address=args.address)
        counts = kb.counts()
    print(f"planned {stats['planned']} targets in {stats['wall_time_s']:.1f} s "
          f"({stats['targets_per_s']:.2f} targets/s, {args.executor} executor); "
          f"{counts['rows']} rows, {counts['complete']} complete")
    return EXIT_OK


def _add_problem_options(parser) -> None:
    """--robot, --overlay, --scene and --weights: the problem a stored grid is of."""
    parser.add_argument("--robot", default=tp.DEFAULT_ROBOT)
    parser.add_argument("--overlay", help="with a URDF --robot: the overlay YAML")
    parser.add_argument("--scene", default=tp.DEFAULT_SCENE)
    parser.add_argument("--weights", nargs=3, type=_ranged(float, 0.0, 1e6),
                        default=np.asarray(tp.ObjectiveWeights()).tolist(),
                        metavar=("KT", "KB", "KJ"))


def _cmd_table_build(args: argparse.Namespace) -> int:
    from throwplan.plan.continuation import (
        build_azimuth_table,
        default_grid,
        polish_azimuth_table,
    )

    robot = tp.load_robot(args.robot, args.overlay)
    scene = tp.load_scene(args.scene)
    weights = tp.ObjectiveWeights(*args.weights)
    radius, height = default_grid(robot, args.spacing)
    azimuths = sorted(set(args.azimuth))
    cells = radius.size * height.size * len(azimuths)
    _say(f"throwplan: planning {cells} cells twice (r 0..{radius[-1]:g} m, z "
         f"{height[0]:g}..{height[-1]:g} m, step {args.spacing:g} m, layers at "
         f"{', '.join(f'{a:g}' for a in azimuths)} deg)")
    started = time.perf_counter()

    def progress(done: int, total: int) -> None:
        if done % 500 == 0 or done == total:
            _say(f"throwplan:   {done} of {total} plans, {time.perf_counter() - started:.0f} s")

    table = build_azimuth_table(robot, radius, height, scene=scene, weights=weights,
                                progress=progress, azimuth_rad=np.radians(azimuths))
    polished = ""
    if args.polish:
        _say(f"throwplan: polishing the {table.cells_found} cells with a throw (each "
             "re-planned by the exhaustive run)")
        table = polish_azimuth_table(robot, table, scene=scene, weights=weights,
                                     progress=progress)
        polished = f", {table.provenance['polish']['improved']} polished"
    table.write(args.file)
    print(f"wrote {args.file}: {table.cells_found} of {cells} cells with a throw{polished}, "
          f"{time.perf_counter() - started:.0f} s (plan with it: throwplan plan --robot "
          f"{args.robot} --table {args.file})")
    return EXIT_OK


def _cmd_kb_info(args: argparse.Namespace) -> int:
    from throwplan.kb.store import describe

    info = describe(args.file)
    if args.json:
        print(json.dumps({k: v for k, v in info.items() if k != "problem"}, indent=1))
        return EXIT_OK
    counts = info["counts"]
    print(f"knowledge base {args.file} (schema {info['schema_version']}, robot "
          f"{info['robot']}, scene {info['scene']}, weights {info['weights']})")
    print(f"  rows {counts['rows']}, complete {counts['complete']}; by status "
          f"{counts['by_status']}")
    print(f"  rows satisfying each group: {counts['by_group']}")
    print(f"  tasks done {counts['tasks_done']}, pending {counts['tasks_pending']}")
    print(f"  region covered: {info['region']}; build {info['build']}")
    if len(info["problem"].get("robot", {}).get("joints", ())) > 6:
        from throwplan.plan.redundant import held_joint_of
        from throwplan.robot import robot_from_mapping

        joint = held_joint_of(robot_from_mapping(info["problem"]["robot"]))
        print(f"  a 7R arm's base: each row's h has joint {joint}'s held angle (rad) as its "
              "ninth component")
    cycle = info["problem"].get("cycle")
    if cycle is not None:
        end = (np.round(np.degrees(cycle["end_q"]), 3).tolist()
               if cycle.get("end_q") is not None else "none")
        print(f"  cycles from q = {np.round(np.degrees(cycle['start_q']), 3).tolist()} deg "
              f"(qd {np.round(np.degrees(cycle['start_qd']), 3).tolist()} deg/s), return to "
              f"{end}")
    return EXIT_OK


def _cmd_kb_plot(args: argparse.Namespace) -> int:
    from throwplan.kb import KnowledgeBase
    from throwplan.kb.store import describe
    from throwplan.viz import plot_knowledge_base

    info = describe(args.file)
    with KnowledgeBase(args.file, info["problem"], create=False) as kb:
        rows = kb.solutions()
    plot_knowledge_base(rows, args.out, title=f"{args.file}: {info['robot']}, scene "
                                              f"{info['scene']}, {len(rows)} rows")
    print(f"wrote {args.out}")
    return EXIT_OK


def _cmd_reach(args: argparse.Namespace) -> int:
    robot = tp.load_robot(args.robot, args.overlay)
    scene = tp.load_scene(args.scene)
    targets = tp.grid_targets(args.region[:3], args.region[3:], args.spacing)
    options = tp.PlannerOptions(seed=args.seed, time_limit_s=args.time_limit)
    start = time.perf_counter()

    def progress(done: int, total: int) -> None:
        if done == total or done % max(1, total // 20) == 0:
            elapsed = time.perf_counter() - start
            print(f"throwplan: {done}/{total} targets, {elapsed:.0f} s", file=sys.stderr,
                  flush=True)

    result = tp.reach_map(robot, targets, scene=scene, options=options,
                          spacing_m=args.spacing, progress=progress)
    written = []
    if args.out:
        result.write(args.out)
        written.append(args.out)
    if args.plot:
        from throwplan.viz import plot_reach_map

        plot_reach_map(result, args.plot)
        written.append(args.plot)
    counts = result.counts()
    if args.json:
        print(json.dumps({"robot": robot.name, "scene": scene.name,
                          "targets": int(targets.shape[0]), "counts": counts,
                          "written": written}, indent=1))
    else:
        print(f"{robot.name} in '{scene.name}', {targets.shape[0]} targets at "
              f"{args.spacing:g} m: {counts['planned']} planned, "
              f"{counts['proven_out_of_reach']} proven out of reach, "
              f"{counts['not_found']} without a plan (no proof)")
        for path in written:
            print(f"  wrote {path}")
    return EXIT_OK


def _cmd_robustness(args: argparse.Namespace) -> int:
    from throwplan.plan.tradeoff import robustness_tradeoff

    robot = tp.load_robot(args.robot, args.overlay)
    tolerances = ([t / 1000.0 for t in args.tolerance_mm] if args.tolerance_mm else None)
    tradeoff = robustness_tradeoff(robot, args.target, [j / 1000.0 for j in args.jitter_ms],
                                   tolerances, scene=tp.load_scene(args.scene),
                                   options=tp.PlannerOptions(seed=args.seed))
    if not tradeoff.nominal_found:
        print(f"throwplan: no throw to {np.round(tradeoff.target_m, 4).tolist()} m at all "
              f"({tradeoff.reason}): nothing to trade off", file=sys.stderr)
        return EXIT_INFEASIBLE
    if args.plot:
        from throwplan.viz import plot_tradeoff

        plot_tradeoff(tradeoff, args.plot)
    if args.json:
        print(json.dumps({"target": tradeoff.target_m.tolist(),
                          "nominal_objective": tradeoff.nominal_objective,
                          "nominal_worst_m": {str(k): v for k, v in
                                              tradeoff.nominal_worst_m.items()},
                          "points": [p._asdict() for p in tradeoff.points]}, indent=1))
        return EXIT_OK
    print(f"the price of robustness for {np.round(tradeoff.target_m, 4).tolist()} m with "
          f"{robot.name}: nominal J = {tradeoff.nominal_objective:.4f}")
    for jitter, worst in tradeoff.nominal_worst_m.items():
        print(f"  release within ±{1000 * jitter:g} ms: the nominal throw lands within "
              f"{1000 * worst:.2f} mm")
        for p in (p for p in tradeoff.points if p.jitter_s == jitter):
            change = 100 * (p.objective / tradeoff.nominal_objective - 1)
            state = (f"J = {p.objective:.4f} ({change:+.1f} %), "
                     f"worst {1000 * p.worst_error_m:.2f} mm" if p.met else "no throw meets it")
            print(f"    E = {1000 * p.tolerance_m:7.3f} mm: {state}  [{1000 * p.wall_time_s:.0f} ms]")
    if args.plot:
        print(f"  wrote {args.plot}")
    return EXIT_OK


def _cmd_serve(args: argparse.Namespace) -> int:
    from throwplan.serve import ServeConfig, check_address, serve

    token = os.environ.get("THROWPLAN_API_TOKEN")
    if args.token_file:
        try:
            token = Path(args.token_file).read_text(encoding="utf-8").strip()
        except (OSError, UnicodeDecodeError) as error:
            raise tp.InputError(f"token file '{args.token_file}' cannot be read: {error}",
                                field="--token-file", value=args.token_file) from None
    # Checked here, not in every worker: a bad robot, scene or base fails before binding.
    robot, scene = tp.load_robot(args.robot, args.overlay), tp.load_scene(args.scene)

    def absolute(value: str | None) -> str | None:  # a file, wherever a worker starts
        return str(Path(value).resolve()) if value and Path(value).is_file() else value

    config = ServeConfig(robot=absolute(args.robot), overlay=absolute(args.overlay),
                         scene=absolute(args.scene), kb=args.kb, learn=args.learn,
                         token=token, max_time_limit_s=args.time_limit)
    if args.kb:
        tp.KnowledgeBase.open(args.kb, robot, scene).close()
    check_address(args.host, args.port)
    print(f"throwplan: serving {robot.name} in scene '{scene.name}' on "
          f"http://{args.host}:{args.port} with {args.workers} worker(s)"
          f"{', knowledge base ' + args.kb if args.kb else ''}"
          f"{', token required' if token else ''}; Ctrl-C stops", file=sys.stderr, flush=True)
    serve(config, host=args.host, port=args.port, workers=args.workers)
    return EXIT_OK


SQLITE_MAGIC = b"SQLite format 3\x00"


def _cmd_view(args: argparse.Namespace) -> int:
    from throwplan.viz import viewer

    source = Path(args.file)
    if not source.is_file():
        raise tp.InputError(f"'{source}' is not a file; view takes a plan JSON "
                            "('throwplan plan --out') or a knowledge base ('kb build')",
                            field="file", value=str(source))
    with open(source, "rb") as handle:
        is_kb = handle.read(len(SQLITE_MAGIC)) == SQLITE_MAGIC
    if not is_kb and _json_schema(source) == tp.REACH_MAP_SCHEMA:
        if args.serve:
            raise tp.InputError("--serve shows plans and knowledge bases; write a reach "
                                "map's view as a file", field="--serve")
        start = time.perf_counter()
        out = Path(args.html) if args.html else source.with_suffix(".html")
        _print_view(viewer.view_reach_map(tp.ReachMap.read(source), out),
                    time.perf_counter() - start)
        return EXIT_OK
    if not is_kb and args.color_by is not None:
        raise tp.InputError("--color-by colours a knowledge base's targets; "
                            f"'{source}' is not a knowledge base", field="--color-by",
                            value=args.color_by)
    plan = cycle = None
    if not is_kb:
        from throwplan.plan.io import plan_from_data

        data = tp.read_plan_json(source)
        plan = plan_from_data(data, source)
        cycle = _cycle_motion(data, source)
    color_by = args.color_by or "duration"
    geometry = "boxes" if args.boxes else "auto"
    package_dirs = tuple(args.package_dir or ())
    if args.serve:
        def ready(url: str) -> None:
            print(f"serving the 3D view of {source} at {url} (Ctrl-C stops)", flush=True)

        try:
            if is_kb:
                viewer.serve_knowledge_base(source, color_by, args.host, args.port,
                                            ready=ready)
            else:
                viewer.serve_plan(plan, args.host, args.port, args.rate, ready=ready,
                                  geometry=geometry, package_dirs=package_dirs)
        except KeyboardInterrupt:
            print("stopped")
        return EXIT_OK
    out = Path(args.html) if args.html else source.with_suffix(".html")
    start = time.perf_counter()
    if is_kb:
        written = viewer.view_knowledge_base(source, out, color_by)
    else:
        written = viewer.view(plan, out, args.rate, geometry=geometry,
                              package_dirs=package_dirs, cycle=cycle)
    _print_view(written, time.perf_counter() - start)
    return EXIT_OK


def _json_schema(path: Path) -> str | None:
    """The ``schema`` of a JSON file, or None for any file that is not a JSON object."""
    from throwplan._files import read_text

    try:
        data = json.loads(read_text(path, "view file"))
    except (tp.InputError, ValueError, RecursionError):
        return None
    return data.get("schema") if isinstance(data, dict) else None


def _print_view(written, seconds: float) -> None:
    frames = f", {written.frames} frames" if written.frames else ""
    print(f"wrote {written.path} ({written.size_bytes / 1e6:.2f} MB{frames}, in "
          f"{seconds:.2f} s); open it in a browser (no network needed)")
    if written.mesh_links:
        others = ("" if len(written.mesh_links) == 7 else
                  ", the others with their collision boxes")
        print(f"  links {list(written.mesh_links)} drawn with the URDF's visual meshes{others}")
    _warn_missing_meshes(written)


def _warn_missing_meshes(written) -> None:
    for reference in written.missing_meshes:
        print(f"  mesh not drawn (its link shows its collision boxes): {reference}; "
              "give --package-dir", file=sys.stderr)


def _plan_and_motion(path: str) -> tuple[tp.ThrowPlan, tp.JointMotion | None]:
    """A plan file's throw and, with a cycle section, the whole cycle's motion."""
    from throwplan.plan.io import plan_from_data

    data = tp.read_plan_json(path)
    return plan_from_data(data, path), _cycle_motion(data, path)


def _cmd_track(args: argparse.Namespace) -> int:
    plan, motion = _plan_and_motion(args.plan)
    design = tp.design_tracking(plan, kind=args.design, period_s=args.period,
                                initial_error=tuple(args.initial_error))
    options = tp.SimulationOptions(period_s=args.period,
                                   initial_error_rad=(args.initial_error[0],) * 6,
                                   initial_error_rad_s=(args.initial_error[1],) * 6,
                                   coulomb_rad_s2=args.friction[0],
                                   viscous_1_s=args.friction[1], noise_rad=args.noise,
                                   resonance_hz=args.resonance[0],
                                   resonance_damping=args.resonance[1],
                                   release_window_s=args.release_window, seed=args.seed)
    result = tp.simulate_tracking(plan, design, options, motion)
    # The two designs guarantee different things: a decay rate (1/s) in continuous time,
    # a contraction per sampling period in discrete time.
    rate_key = "decay_rate_1_s" if args.design == "continuous" else "contraction_per_period"
    written = []
    if args.gains:
        from throwplan._atomic import write_text_atomic

        write_text_atomic(args.gains, json.dumps({
            "design": args.design, "period_s": args.period,
            "gains": design.gains.tolist(), "u_max_rad_s2": [j.u_max for j in design.joints],
            rate_key: [j.rate for j in design.joints]}, indent=1) + "\n")
        written.append(args.gains)
    v_max = plan.robot.acceleration_command_limit_rad_s2
    summary = {
        "design": args.design,
        "joints": [{"gain": design.gains[j].tolist(), "u_max_rad_s2": design.joints[j].u_max,
                    rate_key: design.joints[j].rate,
                    "worst_position_error_after_0_1_s_rad": float(result.worst_after_rad[j]),
                    "worst_velocity_error_after_0_1_s_rad_s": float(result.worst_after_rad_s[j]),
                    "peak_command_rad_s2": float(result.peak_command_rad_s2[j]),
                    "command_limit_rad_s2": float(v_max[j])} for j in range(6)],
        "landing_error_m": result.landing_error_m,
        "release_t_s": result.release_t_s,
        # The gripper's known delay: the command comes that much before the release.
        "release_command_t_s": result.release_t_s - plan.gripper_delay_s,
    }
    # In a cycle the release comes after the approach.
    planned_release = plan.release.t_s + (motion.throw_start_s if motion is not None else 0.0)
    summary["planned_release_t_s"] = planned_release
    summary["cycle"] = motion is not None
    if args.plot:
        tp.plot_tracking(result, planned_release, args.plot)
        written.append(args.plot)
    if args.json:
        print(json.dumps({**summary, "written": written}, indent=1))
        return EXIT_OK
    rate_header = "alpha [1/s]" if args.design == "continuous" else "rho/period"
    print(f"tracking {args.plan} with the {args.design} design (period {args.period} s):")
    print(f" j  K = [k1 1/s^2, k2 1/s]   u_max [rad/s^2]  {rate_header:>11s}  "
          "|e1| after 0.1 s [rad]  |e2| after 0.1 s [rad/s]  peak |v| / limit [rad/s^2]")
    for j, joint in enumerate(summary["joints"]):
        print(f" {j + 1}  [{joint['gain'][0]:9.2f}, {joint['gain'][1]:7.2f}]  "
              f"{joint['u_max_rad_s2']:14.3f}  {joint[rate_key]:11.3f}  "
              f"{joint['worst_position_error_after_0_1_s_rad']:22.5f}  "
              f"{joint['worst_velocity_error_after_0_1_s_rad_s']:24.5f}  "
              f"{joint['peak_command_rad_s2']:10.2f} / {joint['command_limit_rad_s2']:.1f}")
    print(f"  landing error after tracking: {1000 * result.landing_error_m:.2f} mm "
          f"(release at t = {result.release_t_s:.4f} s, planned {planned_release:.4f} s; "
          f"command at {summary['release_command_t_s']:.4f} s)")
    for path in written:
        print(f"  wrote {path}")
    return EXIT_OK


def _add_cycle_states(parser: argparse.ArgumentParser, start_help: str) -> None:
    """--start-q, --start-qd and --return-q (read by :func:`_cycle_states`)."""
    parser.add_argument("--start-q", nargs="+", metavar="Q",
                        help=f"{start_help} (six angles, deg, or a pose the robot file "
                             "names, e.g. home)")
    parser.add_argument("--start-qd", nargs=6, type=_finite_float, metavar="QD",
                        help="with --start-q: the start's joint velocities, deg/s (default 0)")
    parser.add_argument("--return-q", nargs="+", metavar="Q",
                        help="with --start-q: return to this joint state after the throw "
                             "(six angles, deg, or a named pose)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``throwplan`` command."""
    parser = _Parser(prog="throwplan", description="Plan and verify optimal robot throws.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    plan = sub.add_parser("plan", help="plan an optimal throw (default: the paper's setting)")
    plan.add_argument("--target", nargs=3, type=_finite_float, metavar=("X", "Y", "Z"),
                      default=tp.PAPER_TARGET_M.tolist(), help="target in the base frame, m")
    plan.add_argument("--robot", default=tp.DEFAULT_ROBOT,
                      help="built-in robot name, YAML file or URDF (with --overlay)")
    plan.add_argument("--overlay", help="with a URDF --robot: the overlay YAML")
    plan.add_argument("--weights", nargs=3, type=_ranged(float, 0.0, 1e6),
                      metavar=("KT", "KB", "KJ"),
                      default=np.asarray(tp.ObjectiveWeights()).tolist(),
                      help="objective weights k_T k_B k_J, each in [0, 1e6]")
    plan.add_argument("--seed", type=_seed, default=0, help="seed of the global stage")
    plan.add_argument("--out", help="write the plan JSON here")
    plan.add_argument("--csv", help="write the sampled trajectory CSV here")
    plan.add_argument("--ros", help="write a trajectory_msgs/JointTrajectory (.yaml or .json)")
    plan.add_argument("--rate", type=_ranged(float, tp.RATE_HZ_MIN, tp.RATE_HZ_MAX, " Hz"),
                      default=1000.0, help=f"trajectory sampling rate, Hz, in "
                      f"[{tp.RATE_HZ_MIN:g}, {tp.RATE_HZ_MAX:g}]")
    plan.add_argument("--plot", help="write a Fig.-2-style PNG here")
    plan.add_argument("--view", help="write the plan's 3D view (HTML, the view extra) here")
    plan.add_argument("--urscript", help="write a URScript program that runs the throw "
                      "(Universal Robots arms)")
    plan.add_argument("--ur-rate", type=float, choices=[125.0, 500.0], default=125.0,
                      help="with --urscript: the controller's rate, Hz (125 CB3, 500 e-Series)")
    plan.add_argument("--gripper-delay-ms", type=_ranged(float, 0.0, 1000.0, " ms"), default=0.0,
                      help="the gripper's known delay from the release command to the ball "
                           "leaving it, ms, in [0, 1000]: the plan (file, URScript) issues "
                           "the command that much before the release instant")
    _add_cycle_states(plan, "plan the cycle from this joint state: approach (Ruckig), throw, "
                            "and with --return-q a return")
    plan.add_argument("--target-velocity", nargs=3, type=_finite_float,
                      metavar=("VX", "VY", "VZ"),
                      help="the target moves at this velocity, m/s (a conveyor; speed <= "
                           f"{tp.MAX_TARGET_SPEED_M_S:g}): --target is where it is when the "
                           "throw (or with --start-q the cycle) starts, and the ball is "
                           "caught where it is when the ball gets there")
    plan.add_argument("--objective", choices=["cycle", "throw"], default="cycle",
                      help="with --start-q: minimise the whole cycle (default) or the "
                           "paper's J with the approach fitted afterwards")
    plan.add_argument("--release-jitter-ms", type=_ranged(float, 0.01, 50.0, " ms"),
                      default=None, metavar="J",
                      help="plan a throw robust to the release instant: every release within "
                           "±J ms of h_a lands within --landing-tolerance-mm (J in [0.01, 50])")
    plan.add_argument("--landing-tolerance-mm", type=_ranged(float, 0.01, 1000.0, " mm"),
                      default=None, metavar="E",
                      help="with --release-jitter-ms: the landing tolerance E, mm, in "
                           "[0.01, 1000]")
    plan.add_argument("--gripper-output", type=_ranged(int, 0, 7), default=0,
                      help="with --urscript: the standard digital output that opens the gripper")
    plan.add_argument("--ball", help="the thrown ball, for drag-aware planning: "
                      f"{', '.join(sorted(tp.BUILTIN_BALLS))} or a ball YAML file "
                      "(mass_kg, radius_m, drag_coefficient); default: the paper's "
                      "drag-free point ball")
    plan.add_argument("--scene", default=tp.DEFAULT_SCENE,
                      help="obstacles: built-in scene name or YAML file")
    plan.add_argument("--no-collisions", action="store_true",
                      help="plan without the collision check (the paper's constraints only)")
    plan.add_argument("--json", action="store_true", help="print the summary as JSON")
    plan.set_defaults(run=_cmd_plan)

    plan.add_argument("--kb", help="plan from this knowledge base (built for the same "
                      "robot, scene and weights)")
    plan.add_argument("--refine", action="store_true",
                      help="with --kb: refine the repaired plan by SQP")
    plan.add_argument("--table", help="start the search from this azimuth table (throwplan "
                      "table build; built for the same robot, scene and weights); a "
                      "built-in arm's own table is used without it")

    kb = sub.add_parser("kb", help="knowledge bases of precomputed throws")
    kb_sub = kb.add_subparsers(dest="kb_command", required=True, parser_class=_Parser)
    kb_build = kb_sub.add_parser("build", help="precompute optimal plans over a grid")
    kb_build.add_argument("file", help="SQLite file (created or resumed)")
    kb_build.add_argument("--region", nargs=6, type=_finite_float, required=True,
                          metavar=("X0", "Y0", "Z0", "X1", "Y1", "Z1"), help="target box, m")
    kb_build.add_argument("--spacing", type=_ranged(float, 1e-3, 10.0, " m"), required=True,
                          help="grid step, m, in [0.001, 10] (at most "
                               f"{tp.MAX_GRID_TARGETS} targets)")
    kb_build.add_argument("--workers", type=_ranged(int, 1, 256), default=1,
                          help="local processes (with --executor ray and no --address: the "
                               "CPUs of the local Ray instance)")
    kb_build.add_argument("--executor", choices=["local", "ray"], default="local",
                          help="local process pool (default) or Ray")
    kb_build.add_argument("--address", default=None,
                          help="with --executor ray: an existing cluster ('auto', "
                               "'ray://host:10001'); omitted: start a local instance")
    kb_build.add_argument("--seed", type=_seed, default=0)
    _add_problem_options(kb_build)
    _add_cycle_states(kb_build, "a base of pick-and-throw cycles from this joint state: each "
                                "target's cycle-optimal throw is stored; the fingerprint "
                                "includes it")
    kb_build.set_defaults(run=_cmd_kb_build)
    kb_info = kb_sub.add_parser("info", help="counts, region and build parameters")
    kb_info.add_argument("file")
    kb_info.add_argument("--json", action="store_true")
    kb_info.set_defaults(run=_cmd_kb_info)
    kb_plot = kb_sub.add_parser("plot", help="map of feasible targets and optimal durations")
    kb_plot.add_argument("file")
    kb_plot.add_argument("--out", default="kb.png", help="PNG to write (default kb.png)")
    kb_plot.set_defaults(run=_cmd_kb_plot)

    table = sub.add_parser("table", help="azimuth tables: best-known throws per (radius, "
                           "height), turned to each target's azimuth as a plan's start")
    table_sub = table.add_subparsers(dest="table_command", required=True, parser_class=_Parser)
    table_build = table_sub.add_parser("build", help="plan the arm's default grid of (radius, "
                                       "height) cells and write the table")
    table_build.add_argument("file", help="the table's JSON file (written atomically)")
    _add_problem_options(table_build)
    table_build.add_argument("--spacing", type=_ranged(float, 0.01, 1.0, " m"), default=0.05,
                             help="grid step, m, in [0.01, 1]")
    from throwplan.plan.continuation import DEFAULT_AZIMUTHS_RAD

    table_build.add_argument("--azimuth", nargs="+", type=_ranged(float, -180.0, 180.0, " deg"),
                             default=[round(math.degrees(a), 9) for a in DEFAULT_AZIMUTHS_RAD],
                             metavar="DEG",
                             help="the layers' azimuths, deg, each in [-180, 180]")
    table_build.add_argument("--polish", action="store_true",
                             help="then re-plan each cell with a throw by the exhaustive run "
                             "(60 starts of 40 000 samples) and keep a cheaper throw near its "
                             "theta (polish_azimuth_table; the built-in tables are polished)")
    table_build.set_defaults(run=_cmd_table_build)

    check = sub.add_parser("check", help="re-verify a plan file densely")
    check.add_argument("plan", help="plan JSON written by 'throwplan plan --out'")
    check.add_argument("--rate", type=_ranged(float, tp.RATE_HZ_MIN, tp.RATE_HZ_MAX, " Hz"),
                       default=tp.DEFAULT_CHECK_RATE_HZ,
                       help=f"resampling rate, Hz, in [{tp.RATE_HZ_MIN:g}, {tp.RATE_HZ_MAX:g}]")
    check.add_argument("--json", action="store_true", help="print the result as JSON")
    check.set_defaults(run=_cmd_check)

    track = sub.add_parser("track", help="design the tracking feedback and simulate the throw")
    track.add_argument("plan", help="plan JSON written by 'throwplan plan --out'")
    track.add_argument("--design", choices=["continuous", "discrete"],
                       default=tp.DEFAULT_TRACKING_DESIGN)
    track.add_argument("--period", type=_ranged(float, 1e-4, 1.0, " s"),
                       default=tp.SimulationOptions().period_s,
                       help="CAN cycle of the six commands, s, in [0.0001, 1]")
    defaults = tp.SimulationOptions()
    track.add_argument("--initial-error", nargs=2, type=_ranged(float, 0.0, 10.0),
                       default=list(tp.DEFAULT_INITIAL_ERROR), metavar=("E1", "E2"),
                       help="initial error box, rad and rad/s, each in [0, 10]")
    track.add_argument("--friction", nargs=2, type=_ranged(float, 0.0, 1e3),
                       default=[defaults.coulomb_rad_s2, defaults.viscous_1_s],
                       metavar=("COULOMB", "VISCOUS"), help="rad/s^2 and 1/s, each in [0, 1000]")
    track.add_argument("--noise", type=_ranged(float, 0.0, 1.0, " rad"), default=0.0,
                       help="position noise, rad, in [0, 1]")
    track.add_argument("--resonance", nargs=2, type=_ranged(float, 0.0, 1e4),
                       default=[defaults.resonance_hz, defaults.resonance_damping],
                       metavar=("HZ", "DAMPING"),
                       help="unmodelled joint mode (0 Hz: none), each in [0, 10000]")
    track.add_argument("--release-window", type=_ranged(float, 0.0, 0.1, " s"), default=0.0,
                       metavar="S",
                       help="release within +-S of h_a where the predicted landing is best")
    track.add_argument("--seed", type=_seed, default=0)
    track.add_argument("--plot", help="write a Fig.-3-style PNG of the errors here")
    track.add_argument("--gains", help="write the gains JSON here")
    track.add_argument("--json", action="store_true")
    track.set_defaults(run=_cmd_track)

    simulate = sub.add_parser("simulate", help="throw a plan in MuJoCo (the sim extra)")
    simulate.add_argument("plan", help="plan JSON written by 'throwplan plan --out'")
    simulate.add_argument("--gripper-delay-ms", type=_ranged(float, 0.0, 1000.0, " ms"),
                          default=None, help="the gripper's actual delay from the release "
                          "command to the ball's release, ms, in [0, 1000] (default: the "
                          "plan's own)")
    simulate.add_argument("--drag", action="store_true",
                          help="the ball flies through air (MuJoCo's fluid model)")
    simulate.add_argument("--ball", help="the ball thrown: "
                          f"{', '.join(sorted(tp.BUILTIN_BALLS))} or a ball YAML file "
                          "(default: the plan's ball, else tennis)")
    simulate.add_argument("--robot", help="refuse the plan unless it is for this robot")
    simulate.add_argument("--overlay", help="with a URDF --robot: the overlay YAML")
    simulate.add_argument("--plot", help="write a PNG of the tracking errors and the flight")
    simulate.add_argument("--json", action="store_true", help="print the result as JSON")
    simulate.set_defaults(run=_cmd_simulate)

    reach = sub.add_parser("reach", help="which targets of a grid the robot can throw to")
    reach.add_argument("--region", nargs=6, type=_finite_float, required=True,
                       metavar=("X0", "Y0", "Z0", "X1", "Y1", "Z1"), help="box of targets [m]")
    reach.add_argument("--spacing", type=_ranged(float, 1e-3, 10.0, " m"), required=True,
                       help="grid spacing (at most 10^6 targets)")
    reach.add_argument("--robot", default=tp.DEFAULT_ROBOT)
    reach.add_argument("--overlay", help="with a URDF --robot: the overlay YAML")
    reach.add_argument("--scene", default=tp.DEFAULT_SCENE)
    reach.add_argument("--seed", type=_seed, default=0, help="seed of the first target")
    reach.add_argument("--time-limit", type=_ranged(float, 0.01, 600.0, " s"), default=None,
                       help="planning time per target (default: none)")
    reach.add_argument("--out", help="write the map (JSON) here")
    reach.add_argument("--plot", help="write a PNG of horizontal slices here")
    reach.add_argument("--json", action="store_true", help="print the counts as JSON")
    reach.set_defaults(run=_cmd_reach)

    robustness = sub.add_parser("robustness", help="the objective against the landing "
                                "tolerance guaranteed over release windows, for one target")
    robustness.add_argument("--target", nargs=3, type=_finite_float, metavar=("X", "Y", "Z"),
                            default=tp.PAPER_TARGET_M.tolist(), help="target, m")
    robustness.add_argument("--robot", default=tp.DEFAULT_ROBOT)
    robustness.add_argument("--overlay", help="with a URDF --robot: the overlay YAML")
    robustness.add_argument("--scene", default=tp.DEFAULT_SCENE)
    robustness.add_argument("--seed", type=_seed, default=0)
    robustness.add_argument("--jitter-ms", nargs="+", type=_ranged(float, 0.01, 50.0, " ms"),
                            default=[2.0, 5.0, 10.0], help="release jitters J, ms")
    robustness.add_argument("--tolerance-mm", nargs="+",
                            type=_ranged(float, 0.01, 1000.0, " mm"), default=None,
                            help="tolerances E, mm (default: fractions of the nominal "
                                 "throw's own worst error over each window)")
    robustness.add_argument("--plot", help="write the trade-off PNG here")
    robustness.add_argument("--json", action="store_true")
    robustness.set_defaults(run=_cmd_robustness)

    serve = sub.add_parser("serve", help="run the HTTP/JSON planning service (the serve extra)")
    serve.add_argument("--host", default="127.0.0.1",
                       help="address to bind (default: this machine only)")
    serve.add_argument("--port", type=_ranged(int, 0, 65535), default=8765)
    serve.add_argument("--workers", type=_ranged(int, 1, 64), default=1,
                       help="worker processes (one request at a time each)")
    serve.add_argument("--robot", default=tp.DEFAULT_ROBOT,
                       help="the served robot: a built-in name "
                       f"({', '.join(tp.builtin_robot_names())}), a description YAML or a "
                       "URDF with --overlay; requests name it by its name")
    serve.add_argument("--overlay", help="with a URDF --robot: the overlay YAML")
    serve.add_argument("--scene", default=tp.DEFAULT_SCENE,
                       help="the served scene: a built-in name or a scene file")
    serve.add_argument("--kb", help="knowledge base to plan from (built for --robot, --scene)")
    serve.add_argument("--learn", action="store_true",
                       help="store every plan not repaired from --kb into it")
    serve.add_argument("--time-limit", type=_ranged(float, 0.01, 600.0, " s"), default=5.0,
                       help="longest planning time a request may ask for (and its default)")
    serve.add_argument("--token-file", help="file holding the API token (or set "
                       "THROWPLAN_API_TOKEN); without one, no authentication")
    serve.set_defaults(run=_cmd_serve)

    view = sub.add_parser("view", help="3D view of a plan or a knowledge base in the "
                          "browser (the view extra)")
    view.add_argument("file", help="plan JSON ('throwplan plan --out'), knowledge base, or "
                      "reach map ('throwplan reach --out')")
    view.add_argument("--html", help="HTML file to write (default: FILE with .html)")
    view.add_argument("--serve", action="store_true",
                      help="serve the view live instead of writing a file")
    view.add_argument("--host", default="127.0.0.1",
                      help="with --serve: address to bind (default: this machine only)")
    view.add_argument("--port", type=_ranged(int, 0, 65535), default=8080,
                      help="with --serve: port (default 8080; the next free one is taken)")
    view.add_argument("--rate", type=_ranged(float, 1.0, 1000.0, " Hz"),
                      default=100.0, help="display frames per second of plan time, in "
                      "[1, 1000] (default 100)")
    view.add_argument("--boxes", action="store_true",
                      help="draw the arm as its collision boxes even where it has meshes")
    view.add_argument("--package-dir", action="append",
                      help="a folder holding the packages of package:// mesh references "
                           "(repeatable; ROS_PACKAGE_PATH and installed share/ are searched)")
    view.add_argument("--color-by", default=None,
                      choices=["duration", "objective", "peak_current_ratio"],
                      help="a knowledge base's targets coloured by this (default duration)")
    view.set_defaults(run=_cmd_view)

    robot = sub.add_parser("robot", help="robot descriptions")
    robot_sub = robot.add_subparsers(dest="robot_command", required=True, parser_class=_Parser)
    robot_import = robot_sub.add_parser(
        "import", help="a robot description from a URDF's 6R chain and an overlay YAML")
    robot_import.add_argument("urdf", help="the URDF file")
    robot_import.add_argument("--overlay", required=True,
                              help="YAML of what URDF lacks (see robot/data/overlays/ur5.yaml)")
    robot_import.add_argument("--out", required=True, help="robot description YAML to write")
    robot_import.add_argument("--base", help="base link (default: the URDF's root)")
    robot_import.add_argument("--tip", help="tip link (default: the URDF's single leaf)")
    robot_import.add_argument("--package-dir", action="append",
                              help="a folder holding the packages of package:// mesh paths "
                                   "(repeatable; the URDF's ancestors are searched too)")
    robot_import.set_defaults(run=_cmd_robot_import)
    robot_overlay = robot_sub.add_parser(
        "overlay", help="a first overlay YAML for a URDF's chain: each value an assumption "
        "to replace")
    robot_overlay.add_argument("urdf", help="the URDF file")
    robot_overlay.add_argument("--out", help="overlay YAML to write (default: standard output)")
    robot_overlay.add_argument("--base", help="base link (default: the URDF's root)")
    robot_overlay.add_argument("--tip", help="tip link (default: the URDF's single leaf)")
    robot_overlay.set_defaults(run=_cmd_robot_overlay)

    info = sub.add_parser("info", help="print the robot summary and solve IK for a sample pose")
    info.add_argument("--robot", default=tp.DEFAULT_ROBOT,
                      help="built-in robot name, YAML file or URDF (with --overlay)")
    info.add_argument("--overlay", help="with a URDF --robot: the overlay YAML")
    info.add_argument("--q-deg", nargs="+", type=_finite_float, metavar="Q", default=None,
                      help="joint positions of the sample pose, degrees, one per joint "
                           "(default 30 -60 -80 20 45 10 for a 6R arm, a 7R arm's home pose)")
    info.set_defaults(run=_cmd_info)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as stop:  # --help, or argparse's message for a bad argument
        return stop.code if isinstance(stop.code, int) else EXIT_BAD_INPUT
    try:
        with report_compilation(sys.stderr):
            status = args.run(args)
        sys.stdout.flush()  # here, so that a closed pipe is met inside this guard
        return status
    except tp.ThrowplanError as error:
        print(f"throwplan: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:
        # The reader closed the pipe (``throwplan info | head``): stop quietly, as Unix
        # tools do, and keep Python from complaining again when it flushes at exit.
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return EXIT_BROKEN_PIPE


def console() -> None:
    """The ``throwplan`` command: :func:`main` in a process that ends with it."""
    status = main()
    # The interpreter's last garbage collection walks every object that Numba's type
    # system and the loaded kernels made, 0.22-0.30 s of a 1.2 s warm `throwplan plan`
    # (docs/benchmarks.md, session 20); frozen, they are left to the process's exit. Files
    # are closed by then (written atomically) and the standard streams are still flushed.
    gc.freeze()
    sys.exit(status)


if __name__ == "__main__":
    console()
