"""Dense re-verification of a plan file, independent of the optimiser's own margins.

The check rebuilds the robot from the description embedded in the file and resamples the
spline from the stored release state at ``rate_hz`` (default 10 kHz), then reports the
worst normalised margin of every constraint over the whole motion: positions, velocities,
accelerations, jerks, motor and supply currents (inverse dynamics recomputed at every
sample), and the ball's landing error from the release state recomputed by forward
kinematics. It also checks that the stored samples agree with the resampled spline and
that finite differences of the stored positions agree with the stored velocities.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from throwplan.collision import CollisionReport, collision_model
from throwplan.collision.scene import scene_from_mapping
from throwplan.dynamics.rnea import inverse_dynamics
from throwplan.errors import InputError
from throwplan.kinematics import ball_pose_and_jacobian
from throwplan.robot import Robot, robot_from_mapping
from throwplan.plan.io import plan_to_dict
from throwplan.plan.result import ThrowPlan, check_rate
from throwplan.throw import H_NAMES, TwoSegmentSpline, release_point, release_velocity
from throwplan.throw.ball import Air, Ball, ball_from_mapping
from throwplan.throw.flight import DRAG_FREE, MAX_STEPS, FlightDrag, closest_approach
from throwplan.throw.target import target_point

DEFAULT_CHECK_RATE_HZ = 10_000.0
SAMPLE_AGREEMENT_TOL = 1e-9
"""Largest difference allowed between stored samples and the resampled spline (rad, rad/s)."""
CONSISTENCY_TOL = 1e-9
"""Largest relative difference allowed between a stored quantity and the same quantity
derived from the others (h, release state, spline, samples)."""
DRAG_ARRIVAL_TOL_M = 1e-4
"""Largest distance allowed between the target and where SciPy's drag flight from the
stored release state is after F_l: the planner's RK4 error (STEP_ACCURACY of
:mod:`throwplan.throw.flight`) is a tenth of it and less."""
MAX_CHECK_SAMPLES = 20_000_000
"""Most samples a dense check makes (about 3 GB of intermediate arrays at most)."""
MIN_SEGMENT_S = 1e-6
"""Shortest spline segment a plan file may have: the planner's shortest is d_r H_s >= 8 ms
with the paper's bounds; the spline's 1/h^3 of a 1e-300 s segment does not exist."""
MAX_PLAN_MAGNITUDE = 1e9
"""Largest magnitude a plan file's numbers may have (SI units and radians): a throw's
largest, its jerks and currents, are below 1e5; beyond 1e9 the dense check's squares and
the landing's polynomial would overflow (an edited file with 1e300 rad/s did)."""


@dataclass(frozen=True)
class PlanCheck:
    """Worst margins of a plan over a dense resampling (>= 0 satisfied).

    Attributes:
        worst_margins: Per constraint group, the smallest normalised margin and the joint
            or supply (1-based) where it occurs.
        landing_error_m: Closest approach of the ball's flight to the target (the
            parabola, or with drag SciPy's integration of the drag flight).
        sample_mismatch: Largest difference between stored and resampled q and qd.
        finite_difference_velocity_error_rad_s: max |central difference of stored q - qd|.
        rate_hz: The resampling rate.
        collision: The collision check re-run from the embedded robot and scene (None when
            the plan has no scene).
        inconsistencies: Stored quantities that disagree with the same quantity derived
            from the others (an edited file): h against the release state and the spline,
            the release state against forward kinematics, the coefficients and the
            sample span against the spline. Empty when the file is consistent.
    """

    worst_margins: dict[str, tuple[float, int]]
    landing_error_m: float
    sample_mismatch: float
    finite_difference_velocity_error_rad_s: float
    rate_hz: float
    collision: CollisionReport | None = None
    inconsistencies: tuple[str, ...] = ()
    cycle_collision: CollisionReport | None = None

    @property
    def passed(self) -> bool:
        return (all(margin >= 0.0 for margin, _ in self.worst_margins.values())
                and not self.inconsistencies
                and self.sample_mismatch <= SAMPLE_AGREEMENT_TOL
                and (self.collision is None or self.collision.collision_free)
                and (self.cycle_collision is None or self.cycle_collision.collision_free))


def _array(data: dict[str, Any], *keys: str, shape: tuple[int, ...] | None = None) -> np.ndarray:
    node: Any = data
    for key in keys:
        if not isinstance(node, dict) or key not in node:
            raise InputError(f"plan file lacks the field '{'.'.join(keys)}'")
        node = node[key]
    try:
        array = np.asarray(node, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"plan field '{'.'.join(keys)}' is not numeric") from None
    if shape is not None and array.shape != shape:
        raise InputError(f"plan field '{'.'.join(keys)}' has shape {array.shape}, expected {shape}")
    if not np.all(np.isfinite(array)):
        raise InputError(f"plan field '{'.'.join(keys)}' holds NaN or inf")
    if array.size and float(np.max(np.abs(array))) > MAX_PLAN_MAGNITUDE:
        raise InputError(f"plan field '{'.'.join(keys)}' holds {float(np.max(np.abs(array))):g}"
                         f"; allowed: magnitudes up to {MAX_PLAN_MAGNITUDE:g} (SI units)",
                         field=".".join(keys), allowed=f"|value| <= {MAX_PLAN_MAGNITUDE:g}")
    return array


def landing_error(robot: Robot, q_release: np.ndarray, qd_release: np.ndarray,
                  target_m: np.ndarray, gravity_m_s2: np.ndarray, ball: Ball | None = None,
                  air: Air = Air(), flight_time_s: float | None = None) -> float:
    """Closest approach to the target of the flight launched by FK from (q, qd): the
    parabola, or with a ball that has drag SciPy's DOP853 (rtol 1e-12) of the drag flight,
    minimised over its dense output (independent of the planner's fixed-step RK4)."""
    pose, jac = ball_pose_and_jacobian(robot, q_release)
    p0 = pose[:3, 3]
    v0 = (jac @ qd_release)[:3]
    g = np.asarray(gravity_m_s2)
    if ball is not None and ball.has_drag:
        return _drag_landing_error(p0, v0, np.asarray(target_m, dtype=float), g, ball, air,
                                   flight_time_s)
    return closest_approach(p0, v0, target_m, None, g)


def _check_drag(ball: Ball | None, air: Air, flight_time_s: float) -> FlightDrag:
    """The drag of the check's flight: the ball's centre in RK4 steps of at most 1 ms."""
    if ball is None or not ball.has_drag:
        return DRAG_FREE
    return FlightDrag(ball.quadratic_drag_per_m(air), ball.linear_drag_per_s(air),
                      max(MAX_STEPS, math.ceil(flight_time_s / 1e-3)), math.inf)


def _ball_of(data) -> tuple[Ball | None, Air]:
    """The ball and air a plan file was planned for (none: drag-free)."""
    try:
        ball = (ball_from_mapping(data["ball"], "the plan's ball")
                if data.get("ball") is not None else None)
        air = Air(**data["air"]) if data.get("air") is not None else Air()
    except TypeError as error:
        raise InputError(f"the plan's air is malformed: {error}", field="air") from None
    return ball, air


def _drag_flight(p0, v0, g, ball: Ball, air: Air, horizon_s: float):
    """SciPy's DOP853 solution (dense output) of the drag flight over [0, horizon_s]."""
    from scipy.integrate import solve_ivp

    c_q, c_l = ball.quadratic_drag_per_m(air), ball.linear_drag_per_s(air)

    def slope(_, y):
        v = y[3:]
        return np.concatenate((v, g - (c_q * np.linalg.norm(v) + c_l) * v))

    return solve_ivp(slope, (0.0, horizon_s), np.concatenate((p0, v0)), method="DOP853",
                     rtol=1e-12, atol=1e-12, dense_output=True)


def _drag_landing_error(p0, v0, target, g, ball: Ball, air: Air,
                        flight_time_s: float | None) -> float:
    from scipy.optimize import minimize_scalar

    horizon = 2.0 * (flight_time_s if flight_time_s else 3.0)
    flight = _drag_flight(p0, v0, g, ball, air, horizon)
    grid = np.linspace(0.0, horizon, 4001)
    distance = np.linalg.norm(flight.sol(grid)[:3].T - target, axis=1)
    k = int(np.argmin(distance))
    low, high = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    if high <= low:
        return float(distance[k])
    best = minimize_scalar(lambda s: float(np.linalg.norm(flight.sol(s)[:3] - target)),
                           bounds=(low, high), method="bounded",
                           options={"xatol": 1e-12, "maxiter": 500})
    return float(min(best.fun, distance[k]))


def _inconsistencies(data, robot, q_r, qd_r, h_a, h_b, target, gravity, spline,
                     stored_t) -> tuple[str, ...]:
    """What in the file disagrees with the rest (see ``PlanCheck.inconsistencies``)."""
    h = np.array([float(_array(data, "h", name)) for name in H_NAMES])
    p0 = _array(data, "release", "ball_position", shape=(3,))
    v0 = _array(data, "release", "ball_velocity", shape=(3,))
    pose, jac = ball_pose_and_jacobian(robot, q_r)
    found = []

    def differs(name: str, stored, derived) -> None:
        stored, derived = np.asarray(stored, dtype=float), np.asarray(derived, dtype=float)
        scale = max(1.0, float(np.abs(derived).max()))
        if (stored.shape != derived.shape
                or np.abs(stored - derived).max() > CONSISTENCY_TOL * scale):
            found.append(f"{name}: stored {np.round(stored, 9).tolist()}, derived "
                         f"{np.round(derived, 9).tolist()}")

    h_s, d_r = h[6], h[7]
    differs("spline durations vs h (H_s (1 - d_r), H_s d_r)", [h_a, h_b],
            [h_s * (1.0 - d_r), h_s * d_r])
    differs("release.t vs h_a", float(_array(data, "release", "t")), h_a)
    if "command_t" in data["release"]:
        differs("release.command_t vs release.t - release.gripper_delay_s",
                float(_array(data, "release", "command_t")),
                h_a - float(_array(data, "release", "gripper_delay_s")))
    differs("release.ball_position vs h", p0, release_point(robot.release_centre_m, h[None])[0])
    motion = data.get("target_motion")
    if motion is not None:
        # A moving target is caught where it is when the ball gets there.
        delay = float(_array(data, "target_motion", "delay_s"))
        catch_time = delay + h_a + float(h[5])
        differs("target_motion.catch_time_s vs delay_s + h_a + F_l",
                float(_array(data, "target_motion", "catch_time_s")), catch_time)
        differs("target vs target_motion (position_m + velocity_m_s catch_time_s)", target,
                _array(data, "target_motion", "position_m", shape=(3,))
                + _array(data, "target_motion", "velocity_m_s", shape=(3,)) * catch_time)
        cycle = data.get("cycle")
        if cycle is not None:
            throw = [s for s in cycle.get("segments", ()) if s.get("name") == "throw"]
            if throw:
                differs("target_motion.delay_s vs the cycle's throw start", delay,
                        float(throw[0]["t_start_s"]))
    ball, air = _ball_of(data)
    if ball is not None and ball.has_drag:
        # The planner's fixed-step flight against SciPy's: they agree to its step's error.
        arrival = _drag_flight(p0, v0, gravity, ball, air, float(h[5])).sol(float(h[5]))[:3]
        if np.linalg.norm(arrival - target) > DRAG_ARRIVAL_TOL_M:
            found.append(f"release.ball_velocity vs h: the drag flight from it is at "
                         f"{np.round(arrival, 6).tolist()} m after F_l, "
                         f"{1000 * np.linalg.norm(arrival - target):.4f} mm from the target "
                         f"(allowed {1000 * DRAG_ARRIVAL_TOL_M:g} mm)")
    else:
        differs("release.ball_velocity vs h", v0,
                release_velocity(p0[None], target, h[5:6], gravity)[0])
    differs("release.ball_position vs forward kinematics of release.q", p0, pose[:3, 3])
    differs("release.ball_velocity vs the Jacobian at release.q times release.qd", v0,
            (jac @ qd_r)[:3])
    for name, value in spline.coefficients().items():
        differs(f"spline.coefficients.{name}", _array(data, "spline", "coefficients", name),
                value[0])
    if stored_t.shape[0] >= 2:
        differs("trajectory.t span vs H_s", [stored_t[0], stored_t[-1]], [0.0, h_a + h_b])
    return tuple(found)


CYCLE_LIMIT_TOL = 1e-6
"""Relative slack on the limits for a cycle's samples: its approach and return ride their
velocity, acceleration and jerk limits exactly (Ruckig's time-optimal profiles)."""
CYCLE_CONTINUITY_TOL = 5e-3
"""Largest |finite difference of the stored q - the mean of the stored qd| over a step,
rad/s (the trapezoid rule's error at 1 kHz is far below it; a jump is not)."""


def _check_cycle(cycle: dict[str, Any], robot, spline, acceleration_limit, gravity, model):
    """The cycle section (approach, throw, return) re-checked from its stored samples
    alone: the limits on them and on their finite differences (jerk), the drive load by
    inverse dynamics, the start and end states, the throw part against the spline, the
    derivatives' consistency, and the approach's and return's paths for collisions."""
    samples = cycle["samples"]
    t = np.asarray(samples["t"], dtype=float)
    q = np.asarray(samples["q"], dtype=float).reshape(t.size, 6)
    qd = np.asarray(samples["qd"], dtype=float).reshape(t.size, 6)
    qdd = np.asarray(samples["qdd"], dtype=float).reshape(t.size, 6)
    problems = []
    if not np.all(np.diff(t) > 0.0):
        problems.append("cycle: sample times are not increasing")
    tol = 1.0 + CYCLE_LIMIT_TOL
    span = robot.position_upper_rad - robot.position_lower_rad
    dt = np.diff(t)[:, None]
    jerk = np.diff(qdd, axis=0) / dt
    tau = inverse_dynamics(robot, q, qd, qdd, gravity)
    groups = {
        "cycle_position_upper": (robot.position_upper_rad * tol - q.max(axis=0)) / span,
        "cycle_position_lower": (q.min(axis=0) - robot.position_lower_rad * tol) / span,
        "cycle_velocity": tol - np.abs(qd).max(axis=0) / robot.velocity_limit_rad_s,
        "cycle_acceleration": tol - np.abs(qdd).max(axis=0) / acceleration_limit,
        "cycle_jerk": tol - np.abs(jerk).max(axis=0) / robot.jerk_limit_rad_s3,
        f"cycle_{robot.drive}": tol - robot.drive_load_of(qd, tau).max(axis=0)
        / robot.drive_load.limit,
    }
    worst = {name: (float(v.min()), int(np.argmin(v)) + 1) for name, v in groups.items()}
    # The trapezoid rule is exact for a derivative linear over the step; a jerk that
    # switches inside a step (by at most twice its limit) leaves at most j dt / 4 between
    # the difference of qd and the mean of qdd, and far less between q and qd.
    jerk_slack = float(np.max(robot.jerk_limit_rad_s3)) * float(dt.max()) / 2.0
    for name, derivative, value, slack in (("q", qd, q, CYCLE_CONTINUITY_TOL),
                                           ("qd", qdd, qd, jerk_slack)):
        mid = (derivative[1:] + derivative[:-1]) / 2.0
        error = float(np.max(np.abs(np.diff(value, axis=0) / dt - mid)))
        if error > slack:
            problems.append(f"cycle: the stored {name} and its derivative disagree by {error:.3g}"
                            " (a jump at a segment's joint, or an edited file)")
    start = np.asarray(cycle["start"]["q"], dtype=float)
    if np.abs(q[0] - start).max() > 1e-9:
        problems.append("cycle: the samples do not begin at the start state")
    if cycle.get("end") is not None and np.abs(q[-1] - np.asarray(cycle["end"]["q"])).max() > 1e-9:
        problems.append("cycle: the samples do not end at the end state")
    segments = {segment["name"]: segment for segment in cycle["segments"]}
    throw = segments.get("throw")
    report = None
    if throw is None:
        problems.append("cycle: no throw segment")
    else:
        inside = (t >= throw["t_start_s"] - 1e-12) & (t <= throw["t_end_s"] + 1e-12)
        local = np.clip(t[inside] - throw["t_start_s"], 0.0, float(spline.duration_s[0]))
        resampled = spline.sample(local)[0][0]
        if inside.any() and np.abs(resampled - q[inside]).max() > SAMPLE_AGREEMENT_TOL:
            problems.append("cycle: the throw segment's samples differ from the spline")
        if model is not None:
            bound = np.abs(qd).max(axis=0)
            reports = []
            for name in ("approach", "return"):
                if name in segments:
                    part = ((t >= segments[name]["t_start_s"] - 1e-12)
                            & (t <= segments[name]["t_end_s"] + 1e-12))
                    if part.sum() >= 2:
                        reports.append(model.check_path(t[part], q[part], bound))
            if reports:
                report = min(reports, key=lambda r: r.min_clearance_m)
    return worst, tuple(problems), report


def check_plan(data: dict[str, Any] | ThrowPlan, rate_hz: float = DEFAULT_CHECK_RATE_HZ,
               source: str = "plan") -> PlanCheck:
    """Re-verify a plan given as the mapping of a plan file (see :mod:`throwplan.plan.io`).

    Args:
        data: The plan file's mapping (:func:`throwplan.plan.io.read_plan_json`), or a
            :class:`~throwplan.plan.result.ThrowPlan`, checked from the mapping its file
            would hold (:func:`~throwplan.plan.io.plan_to_dict`).
        rate_hz: Resampling rate, in [RATE_HZ_MIN, RATE_HZ_MAX].
        source: Where the mapping came from, for messages (e.g. "plan file 'p.json'").

    Raises:
        InputError: naming the source and the field that is missing or malformed, or
            for data that is neither a mapping nor a ThrowPlan.
    """
    if isinstance(data, ThrowPlan):
        data = plan_to_dict(data)
    elif not isinstance(data, dict):
        raise InputError(f"{source} is of type {type(data).__name__}; check_plan takes a plan "
                         "file's mapping (read_plan_json) or a ThrowPlan", field="data",
                         value=type(data).__name__, allowed="dict or ThrowPlan")
    try:
        return _check_plan(data, rate_hz)
    except InputError as error:
        raise InputError(f"{source}: {error}", field=error.field, value=error.value,
                         allowed=error.allowed) from None
    except (KeyError, TypeError, AttributeError, ValueError, IndexError) as error:
        raise InputError(f"{source} has a missing or malformed field: "
                         f"{type(error).__name__}: {error}") from None


def _held_joint_margin(section: dict[str, Any], robot, q, qd, qdd, gravity):
    """A 7R arm's held joint: 1 - max |tau| / limit over the dense samples, by the 7R arm's
    own inverse dynamics, and the joint (1-based, of the 7R arm)."""
    from throwplan.plan.redundant import held_arm_mismatch, held_peak_torque_nm

    arm = robot_from_mapping(section["description"], source="held_joint embedded in the plan")
    joint, position = int(section["joint"]), float(section["position_rad"])
    mismatch = held_arm_mismatch(arm, joint, position, robot)
    if mismatch is not None:
        raise InputError(f"the embedded robot is not '{arm.name}' with joint {joint} held at "
                         f"{position} rad ({mismatch} differs)", field="held_joint",
                         value=mismatch)
    peak = held_peak_torque_nm(arm, joint, position, q, qd, qdd, gravity)
    return (float(1.0 - peak / arm.joint_torque_limit_nm[joint - 1]), joint)


def _check_plan(data: dict[str, Any], rate_hz: float) -> PlanCheck:
    robot = robot_from_mapping(data["robot"].get("description"), source="embedded in the plan")
    ball, air = _ball_of(data)
    q_r = _array(data, "release", "q", shape=(6,))
    qd_r = _array(data, "release", "qd", shape=(6,))
    h_a = float(_array(data, "spline", "accel_duration_s"))
    h_b = float(_array(data, "spline", "decel_duration_s"))
    if not (h_a >= MIN_SEGMENT_S and h_b >= MIN_SEGMENT_S):
        raise InputError(f"plan spline durations must be at least {MIN_SEGMENT_S:g} s, got "
                         f"{h_a:g}, {h_b:g}", field="spline",
                         allowed=f">= {MIN_SEGMENT_S:g} s")
    target = target_point(_array(data, "target", shape=(3,)), "target")
    gravity = _array(data, "gravity", shape=(3,))
    check_rate(rate_hz)
    spline = TwoSegmentSpline(q_r[None], qd_r[None], np.array([h_a]), np.array([h_b]))
    count = int(np.ceil((h_a + h_b) * rate_hz)) + 1
    if count > MAX_CHECK_SAMPLES:
        raise InputError(f"checking a {h_a + h_b:g} s motion at {rate_hz:g} Hz needs {count:.3g} "
                         f"samples; at most {MAX_CHECK_SAMPLES} are made (a lower --rate)",
                         field="rate_hz", value=rate_hz)
    t = np.union1d(np.linspace(0.0, h_a + h_b, count), [h_a])
    q, qd, qdd, jerk = (x[0] for x in spline.sample(t))
    tau = inverse_dynamics(robot, q, qd, qdd, gravity)
    current = robot.k_b_a_s_per_rad * np.abs(qd) + robot.k_m_a_per_nm * np.abs(tau)
    supply = current @ robot.supply_feeds_motor.T.astype(float)
    span = robot.position_upper_rad - robot.position_lower_rad
    # The limit the plan was made to respect (Table II's, less the feedback headroom).
    acceleration_limit = _array(data, "robot", "limits", "acceleration_rad_s2", shape=(6,))
    groups = {
        "position_upper": (robot.position_upper_rad - q.max(axis=0)) / span,
        "position_lower": (q.min(axis=0) - robot.position_lower_rad) / span,
        "velocity": 1.0 - np.abs(qd).max(axis=0) / robot.velocity_limit_rad_s,
        "acceleration": 1.0 - np.abs(qdd).max(axis=0) / acceleration_limit,
        "jerk": 1.0 - np.abs(jerk).max(axis=0) / robot.jerk_limit_rad_s3,
        # The effort bound: motor currents (eq. (7)), or |tau| without motors.
        str(robot.drive): 1.0 - robot.drive_load_of(qd, tau).max(axis=0) / robot.drive_load.limit,
        "supply_current": 1.0 - supply.max(axis=0) / robot.supply_current_limit_a,
    }
    worst = {name: (float(v.min()), int(np.argmin(v)) + 1) for name, v in groups.items()
             if v.size}
    if data.get("held_joint") is not None:
        worst["held_joint_torque"] = _held_joint_margin(data["held_joint"], robot, q, qd, qdd,
                                                        gravity)
    stored_t = _array(data, "trajectory", "t")
    stored_q = _array(data, "trajectory", "q", shape=(stored_t.shape[0], 6))
    stored_qd = _array(data, "trajectory", "qd", shape=(stored_t.shape[0], 6))
    resampled = spline.sample(stored_t)
    mismatch = max(np.abs(resampled[0][0] - stored_q).max(), np.abs(resampled[1][0] - stored_qd).max())
    dt = np.diff(stored_t)
    fd = (stored_q[2:] - stored_q[:-2]) / (dt[1:] + dt[:-1])[:, None]
    fd_error = float(np.abs(fd - stored_qd[1:-1]).max()) if len(stored_t) > 2 else 0.0
    report = None
    if data.get("scene") is not None:
        model = collision_model(robot, scene_from_mapping(data["scene"], "embedded in the plan"))
        flight_time = float(_array(data, "h", "flight_time_s"))
        report = model.check_throw(q_r, qd_r, h_a, h_b,
                                   _array(data, "release", "ball_position", shape=(3,)),
                                   _array(data, "release", "ball_velocity", shape=(3,)),
                                   flight_time, target, gravity, _check_drag(ball, air,
                                                                             flight_time),
                                   ball.radius_m if ball is not None else None)
    inconsistencies = _inconsistencies(data, robot, q_r, qd_r, h_a, h_b, target, gravity,
                                       spline, stored_t)
    cycle_report = None
    if data.get("cycle") is not None:
        cycle_worst, cycle_problems, cycle_report = _check_cycle(
            data["cycle"], robot, spline, acceleration_limit, gravity,
            model if data.get("scene") is not None else None)
        worst.update(cycle_worst)
        inconsistencies = (*inconsistencies, *cycle_problems)
    return PlanCheck(worst_margins=worst, collision=report, inconsistencies=inconsistencies,
                     cycle_collision=cycle_report,
                     landing_error_m=landing_error(robot, q_r, qd_r, target, gravity, ball,
                                                   air, float(_array(data, "h",
                                                                     "flight_time_s"))),
                     sample_mismatch=float(mismatch), finite_difference_velocity_error_rad_s=fd_error,
                     rate_hz=rate_hz)
