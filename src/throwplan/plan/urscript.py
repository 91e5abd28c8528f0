"""Run a plan on a Universal Robots arm: a URScript program that streams the throw.

The program moves to the plan's start with ``movej``, waits until the arm is still, then
commands every sample of the spline at the controller's rate with ``servoj`` (one call
per control cycle, straight-line code that every URScript version runs), and opens the
gripper by a digital output when the ball must leave it:

* **Rate.** ``servoj`` with ``t`` = one control cycle: 125 Hz on CB3 controllers, 500 Hz
  on e-Series. Each call blocks for one cycle, so sample k is commanded at t_k.
* **Lookahead time 0.03 s, gain 2000.** The lookahead smooths the commanded path by
  predicting that far ahead; URScript allows 0.03-0.2 s. The plan is already smooth
  (bounded jerk), so the shortest lookahead costs nothing and lags the least; the
  highest gain (URScript allows 100-2000) tracks the samples most tightly. Both are
  stated in the program and can be changed (:class:`URScriptOptions`).
* **Release.** The output is switched after the servoj of the sample nearest
  t_release - gripper delay, where the gripper delay is the whole latency from the
  output to the ball leaving the fingers (the output's own, the gripper's opening time
  and the servo's lag behind its commands): measure it on the cell (a high-speed video
  of a few releases) and pass it in; 0 ms assumes an instantaneous release.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from throwplan._atomic import write_text_atomic
from throwplan.errors import InputError, UnsupportedKinematicsError
from throwplan.plan.motion import JointMotion
from throwplan.plan.result import ThrowPlan

CONTROLLER_RATES_HZ = (125.0, 500.0)
"""URScript's control rates: CB3 controllers, e-Series controllers."""


@dataclass(frozen=True)
class URScriptOptions:
    """How the program streams the plan.

    Attributes:
        rate_hz: The controller's rate, one of :data:`CONTROLLER_RATES_HZ`.
        gripper_delay_ms: Latency from the output to the ball leaving the gripper, ms, in
            [0, t_release].
        gripper_output: The standard digital output that opens the gripper, 0-7.
        open_level: The output's level that opens the gripper.
        lookahead_time_s: servoj's lookahead, s, in [0.03, 0.2].
        gain: servoj's proportional gain, in [100, 2000].
        approach_speed_rad_s: movej's joint speed to the start, rad/s, in (0, 1].
    """

    rate_hz: float = 125.0
    gripper_delay_ms: float = 0.0
    gripper_output: int = 0
    open_level: bool = False
    lookahead_time_s: float = 0.03
    gain: float = 2000.0
    approach_speed_rad_s: float = 0.5

    def __post_init__(self) -> None:
        if self.rate_hz not in CONTROLLER_RATES_HZ:
            raise InputError(f"URScript rate {self.rate_hz} Hz is not a UR controller's rate",
                             field="rate_hz", value=self.rate_hz,
                             allowed=f"one of {CONTROLLER_RATES_HZ} (CB3, e-Series)")
        for name, lo, hi in (("gripper_delay_ms", 0.0, 1000.0), ("lookahead_time_s", 0.03, 0.2),
                             ("gain", 100.0, 2000.0)):
            value = getattr(self, name)
            if not (math.isfinite(value) and lo <= value <= hi):
                raise InputError(f"{name} = {value} is outside [{lo}, {hi}]", field=name,
                                 value=value, allowed=f"[{lo}, {hi}]")
        if not (math.isfinite(self.approach_speed_rad_s) and 0.0 < self.approach_speed_rad_s <= 1.0):
            raise InputError(f"approach_speed_rad_s = {self.approach_speed_rad_s} is outside "
                             "(0, 1]", field="approach_speed_rad_s",
                             value=self.approach_speed_rad_s, allowed="(0, 1]")
        if not (isinstance(self.gripper_output, int) and 0 <= self.gripper_output <= 7):
            raise InputError(f"gripper_output = {self.gripper_output} is not a standard digital "
                             "output", field="gripper_output", value=self.gripper_output,
                             allowed="0-7")


@dataclass(frozen=True)
class URScriptProgram:
    """A generated program and what it streams.

    Attributes:
        text: The URScript source.
        t_s: The commanded samples' times, (K,).
        q_rad: The commanded joint positions, (K, 6).
        release_sample: Index of the sample after whose servoj the gripper opens.
    """

    text: str
    t_s: np.ndarray
    q_rad: np.ndarray
    release_sample: int


def _joints(q: np.ndarray) -> str:
    return "[" + ", ".join(repr(float(v)) for v in q) + "]"


def urscript_program(plan: ThrowPlan, options: URScriptOptions | None = None,
                     motion: JointMotion | None = None) -> URScriptProgram:
    """The URScript program that runs ``plan`` on a UR arm; with ``motion`` (a whole
    cycle's :class:`~throwplan.plan.motion.JointMotion`) it streams the whole cycle from
    its start state, the release at the throw's start + h_a.

    Raises:
        UnsupportedKinematicsError: when the plan's arm is not of the UR family.
        InputError: when the plan was not found, or the gripper delay exceeds the release
            time.
    """
    from throwplan.kinematics import KinematicFamily, kinematic_family

    options = options or URScriptOptions()
    robot = plan.robot
    if kinematic_family(robot) is not KinematicFamily.THREE_PARALLEL:
        raise UnsupportedKinematicsError(
            f"robot '{robot.name}' is a {kinematic_family(robot).describe()} arm; URScript "
            "runs on Universal Robots arms (three parallel axes)")
    if not plan.found:
        raise InputError(f"the plan is {plan.status}; only a found plan can be run",
                         field="plan", value=str(plan.status))
    if motion is not None and np.any(motion.qd_rad_s[0] != 0.0):
        raise InputError("the cycle starts moving; the program streams from rest (movej to "
                         "the start, then servoj): plan the cycle from a start at rest",
                         field="start.qd", value=motion.qd_rad_s[0].tolist())
    release_s = plan.release.t_s + (motion.throw_start_s if motion is not None else 0.0)
    delay_s = options.gripper_delay_ms / 1000.0
    if delay_s > release_s:
        raise InputError(f"gripper_delay_ms = {options.gripper_delay_ms} exceeds the release "
                         f"time {1000 * release_s:.1f} ms of the plan", field="gripper_delay_ms",
                         value=options.gripper_delay_ms,
                         allowed=f"[0, {1000 * release_s:.1f}]")
    dt = 1.0 / options.rate_hz
    duration = float(plan.spline.duration_s[0]) if motion is None else motion.duration_s
    count = int(math.floor(duration / dt + 1e-9)) + 1
    t = np.arange(count) * dt
    if duration - t[-1] > 1e-9:
        t = np.append(t, duration)  # the rest state, one last (shorter) cycle later
    q = plan.spline.sample(t)[0][0] if motion is None else motion.sample(t)[0]
    release_sample = int(round((release_s - delay_s) / dt))
    name = robot.name.replace('"', "'")
    lines = [
        "def throwplan_throw():",
        f"  # throwplan: a throw of {name} to {np.round(plan.target_m, 4).tolist()} m "
        f"({plan.status}, J = {plan.objective.total:.4f}).",
        f"  # {len(t)} servoj samples at {options.rate_hz:g} Hz; lookahead "
        f"{options.lookahead_time_s:g} s, gain {options.gain:g} (see throwplan.plan.urscript).",
        f"  # Release at t = {release_s:.6f} s; gripper delay {options.gripper_delay_ms:g} ms: "
        f"output {options.gripper_output} set to {options.open_level} after sample "
        f"{release_sample} (t = {release_sample * dt:.6f} s).",
        '  textmsg("throwplan: moving to the start of the motion")',
        f"  movej({_joints(q[0])}, a=1.0, v={options.approach_speed_rad_s!r})",
        "  sleep(0.5)",
        '  textmsg("throwplan: throwing")',
    ]
    for k in range(len(t)):
        step = dt if k == 0 else float(t[k] - t[k - 1])
        lines.append(f"  servoj({_joints(q[k])}, 0, 0, {step!r}, "
                     f"{options.lookahead_time_s!r}, {options.gain!r})")
        if k == release_sample:
            lines.append(f"  set_standard_digital_out({options.gripper_output}, "
                         f"{'True' if options.open_level else 'False'})")
    lines += ["  stopj(2.0)", '  textmsg("throwplan: done")', "end", "throwplan_throw()", ""]
    return URScriptProgram(text="\n".join(lines), t_s=t, q_rad=q, release_sample=release_sample)


def write_urscript(plan: ThrowPlan, path: str | Path, options: URScriptOptions | None = None,
                   motion: JointMotion | None = None) -> URScriptProgram:
    """Write :func:`urscript_program` to a file atomically."""
    program = urscript_program(plan, options, motion)
    write_text_atomic(path, program.text)
    return program
