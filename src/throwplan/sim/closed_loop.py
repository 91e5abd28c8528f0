"""A plan thrown in MuJoCo: the arm driven by torques, the ball released by switching its
weld off, its flight integrated until it comes down through the target's height.

The torque of joint j at time t is the plan's inverse-dynamics feedforward (throwplan's
RNEA of the reference, which neglects the ball as the paper does) plus a stiff
computed-torque feedback shaped by MuJoCo's own mass matrix,
M(q) (Kp e + Kd de/dt) with e = q_ref - q, Kp = w^2, Kd = 2 zeta w (w = 2 pi 15 Hz,
zeta = 1): it corrects what the feedforward leaves out (the welded ball's mass) the same
way on every joint. After the motion the arm holds its final configuration. Contacts:
the ball meets the robot's boxes (but not the hand it is welded to) and the scene; the
robot's boxes do not meet each other (the planner's swept-volume checks keep them apart).
A 7R plan (one joint held still, :mod:`throwplan.plan.redundant`) is thrown by the whole
7R model: the held joint tracks its constant reference under the same feedback, and the
feedforward is the 7R arm's inverse dynamics (:func:`~throwplan.dynamics.inverse_dynamics`),
so that MuJoCo also shows what holding that joint takes.

Why computed torque and not the ``track`` controller: the PowerCube's own interface takes
velocity and acceleration commands, below which its drive closes a current loop that
MuJoCo cannot model without the unpublished drive parameters; a stiff, mass-matrix-shaped
joint loop is the joint-level stand-in that makes the arm follow its reference as the
real drive does (the tracking errors it leaves: ``bench/bench_sim.py``), so that what
the simulation tests is the release and the flight. The LMI controller is exercised by
``throwplan track`` on the model it was designed for.

With ``drag`` the ball flies through the air by MuJoCo's fluid model
(:mod:`throwplan.sim.mujoco_model`); the ball is the options' ball, else the plan's, else
a tennis ball (a drag-free plan's ball is only a point).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from throwplan.dynamics import inverse_dynamics
from throwplan.errors import InputError, require
from throwplan.kinematics import ball_pose
from throwplan.plan.motion import JointMotion
from throwplan.plan.redundant import full_states
from throwplan.plan.result import ThrowPlan
from throwplan.sim.mujoco_model import mujoco_model
from throwplan.throw.ball import BUILTIN_BALLS, Air, Ball, coerce_ball
from throwplan.throw.flight import landing_points

TENNIS = BUILTIN_BALLS["tennis"]
"""The ball of a drag-free plan's simulation unless the options name one."""
_FEEDBACK_HZ = 15.0
_MAX_FLIGHT_S = 10.0


@dataclass(frozen=True)
class MujocoThrowOptions:
    """How the throw is simulated.

    Attributes:
        gripper_delay_ms: The gripper's actual delay from the release command (the plan's
            ``release_command_t_s``) to the weld's switching off, ms, in [0, 1000]; None:
            the plan's own (so the ball leaves at the planned instant).
        timestep_s: MuJoCo's step, s, in (0, 0.001].
        ball: The ball (a Ball, a built-in name or a ball file); None: the plan's, or a
            tennis ball for a drag-free plan.
        drag: Whether the ball flies through ``air`` (MuJoCo's fluid model) or a vacuum.
        air: The air.
    """

    gripper_delay_ms: float | None = None
    timestep_s: float = 1e-3
    ball: Ball | str | None = None
    drag: bool = False
    air: Air = Air()

    def __post_init__(self) -> None:
        object.__setattr__(self, "ball", coerce_ball(self.ball))
        if not isinstance(self.drag, bool):
            raise InputError(f"drag = {self.drag!r}; it must be True or False", field="drag",
                             value=self.drag)
        if self.gripper_delay_ms is not None and not (
                isinstance(self.gripper_delay_ms, (int, float))
                and math.isfinite(self.gripper_delay_ms)
                and 0.0 <= self.gripper_delay_ms <= 1000.0):
            raise InputError(f"gripper_delay_ms = {self.gripper_delay_ms} is outside [0, 1000]",
                             field="gripper_delay_ms", value=self.gripper_delay_ms,
                             allowed="[0, 1000]")
        if not (math.isfinite(self.timestep_s) and 0.0 < self.timestep_s <= 1e-3):
            raise InputError(f"timestep_s = {self.timestep_s} is outside (0, 0.001]",
                             field="timestep_s", value=self.timestep_s, allowed="(0, 0.001]")


@dataclass(frozen=True)
class MujocoThrowResult:
    """What MuJoCo made of the plan.

    Attributes:
        landing_point_m: Where the ball came down through the target's height, (3,).
        landing_error_m: Its distance from the target.
        release_t_s: When the weld was switched off (a whole step).
        ball_release_velocity_m_s: The ball's velocity then, (3,).
        max_tracking_error_rad: Largest |q_ref - q| per joint over the motion, (n,): every
            joint of the arm, a 7R plan's held one included.
        peak_torque_nm: Largest |tau| applied per joint over the motion, (n,).
        torque_limit_nm: The joints' torque limits, (n,).
        peak_drive_load: Largest effort bound per joint over the motion, (n,): the motor
            current K_B |qd| + K_M |tau| (A), or |tau| on an arm without motors.
        drive_limit: Its limits, (n,).
        contacts_after_release: Names of the robot boxes the ball touched after release
            (empty: a clean flight).
        obstacle_reached: The obstacle the ball's surface met before its centre came down
            to the target's height (a target on the floor), or None; the landing point is
            then the flight continued from the last free state.
        ball: The ball that was thrown.
        drag: Whether it flew through the air.
        t_s: Instants of the motion's steps, (T,).
        tracking_error_rad: q_ref - q at those instants, (T, n).
        ball_path_m: The ball's centre at every step until the landing, (M, 3).
    """

    landing_point_m: np.ndarray
    landing_error_m: float
    release_t_s: float
    ball_release_velocity_m_s: np.ndarray
    max_tracking_error_rad: np.ndarray
    peak_torque_nm: np.ndarray
    torque_limit_nm: np.ndarray
    peak_drive_load: np.ndarray
    drive_limit: np.ndarray
    contacts_after_release: tuple[str, ...]
    obstacle_reached: str | None = None
    ball: Ball = TENNIS
    drag: bool = False
    t_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tracking_error_rad: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    ball_path_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))


def simulate_in_mujoco(plan: ThrowPlan, options: MujocoThrowOptions | None = None,
                       motion: JointMotion | None = None) -> MujocoThrowResult:
    """Throw ``plan`` in MuJoCo (:mod:`throwplan.sim.closed_loop`); with ``motion`` (a
    whole cycle's :class:`~throwplan.plan.motion.JointMotion`) the arm tracks the whole
    cycle from its start state and lets the ball go at its throw's start + the release
    command instant + the gripper's delay.

    Raises:
        InputError: for a plan that was not found.
        MissingDependencyError: without MuJoCo (the ``sim`` extra).
    """
    mujoco = require("mujoco", "sim", "MuJoCo simulation")
    options = options or MujocoThrowOptions()
    if not plan.found:
        raise InputError(f"the plan is {plan.status}; only a found plan can be simulated",
                         field="plan", value=str(plan.status))
    # A 7R plan is thrown by the whole 7R arm, its held joint tracking its still reference
    # under the same feedback (its load is the 7R arm's own inverse dynamics).
    held = plan.held_joint
    robot = held.robot if held is not None else plan.robot
    n = robot.n_joints
    ball = options.ball or plan.ball or TENNIS
    air = options.air if options.drag else None
    arm = mujoco_model(robot, plan.scene, ball, timestep_s=options.timestep_s,
                       gravity_m_s2=plan.gravity_m_s2, air=air)
    model, data = arm.model, mujoco.MjData(arm.model)
    dt = options.timestep_s
    duration = float(plan.spline.duration_s[0]) if motion is None else motion.duration_s
    steps = int(math.ceil(duration / dt)) + 1
    t = np.minimum(np.arange(steps) * dt, duration)
    if motion is None:
        q_ref, qd_ref, qdd_ref, _ = (x[0] for x in plan.spline.sample(t))
    else:
        q_ref, qd_ref, qdd_ref = motion.sample(t)
    if held is not None:
        q_ref, qd_ref, qdd_ref = full_states(held, q_ref, qd_ref, qdd_ref)
    tau_ff = inverse_dynamics(robot, q_ref, qd_ref, qdd_ref, plan.gravity_m_s2)
    omega = 2.0 * math.pi * _FEEDBACK_HZ
    kp, kd = omega * omega, 2.0 * omega
    # Start on the reference (at rest for a throw alone), the ball in the hand.
    data.qpos[arm.joint_qpos] = q_ref[0]
    data.qvel[arm.joint_dof] = qd_ref[0]
    start_ball = ball_pose(robot, q_ref[0])
    ball_qpos = model.jnt_qposadr[model.body(arm.ball_body).jntadr[0]]
    ball_dof = model.jnt_dofadr[model.body(arm.ball_body).jntadr[0]]
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, start_ball[:3, :3].reshape(-1).copy())
    data.qpos[ball_qpos:ball_qpos + 3] = start_ball[:3, 3]
    data.qpos[ball_qpos + 3:ball_qpos + 7] = quat
    mujoco.mj_forward(model, data)
    delay_s = (plan.gripper_delay_s if options.gripper_delay_ms is None
               else options.gripper_delay_ms / 1000.0)
    throw_start = motion.throw_start_s if motion is not None else 0.0
    release_step = int(round((throw_start + plan.release_command_t_s + delay_s) / dt))
    shaped, demand = np.zeros(model.nv), np.zeros(model.nv)
    dof = arm.joint_dof
    tracking = np.zeros(n)
    errors = np.zeros((steps, n))
    rates, torques = np.zeros((steps, n)), np.zeros((steps, n))
    path = [data.xpos[arm.ball_body].copy()]
    peak = np.zeros(n)
    target = plan.target_m
    released_at, release_velocity = math.nan, np.zeros(3)
    touched: set[str] = set()
    ball_geom = model.geom("ball").id
    previous = data.xpos[arm.ball_body].copy()
    previous_velocity = np.zeros(3)
    landing, obstacle_reached = None, None
    step = 0
    max_steps = steps + int(_MAX_FLIGHT_S / dt)
    while step < max_steps:
        k = min(step, steps - 1)
        q, qd = data.qpos[arm.joint_qpos], data.qvel[dof]
        error, rate_error = q_ref[k] - q, (qd_ref[k] if step < steps else 0.0) - qd
        if step < steps:
            tracking = np.maximum(tracking, np.abs(error))
            errors[step] = error
            rates[step] = qd
        # M(q) times the demanded acceleration, the ball's coordinates left at zero: the
        # arm's block of the mass matrix applied to it (mj_mulM uses the last step's M).
        demand[dof] = kp * error + kd * rate_error
        mujoco.mj_mulM(model, data, shaped, demand)
        feedback = shaped[dof]
        # The feedforward of the reference; after the motion, gravity at the final pose.
        tau = (tau_ff[k] if step < steps else tau_ff[-1]) + feedback
        data.qfrc_applied[:] = 0.0
        data.qfrc_applied[dof] = tau
        if step < steps:
            peak = np.maximum(peak, np.abs(tau))
            torques[step] = tau
        if step == release_step:
            data.eq_active[arm.ball_weld] = 0
            released_at = data.time
            release_velocity = data.qvel[ball_dof:ball_dof + 3].copy()
        mujoco.mj_step(model, data)
        step += 1
        position = data.xpos[arm.ball_body].copy()
        velocity = data.qvel[ball_dof:ball_dof + 3].copy()
        path.append(position)
        if not math.isnan(released_at):
            obstacle = None
            for contact in data.contact[:data.ncon]:
                if ball_geom in (contact.geom1, contact.geom2):
                    other = model.geom(contact.geom2 if contact.geom1 == ball_geom
                                       else contact.geom1).name
                    if other.startswith("robot_"):
                        touched.add(other)
                    else:
                        obstacle = other
            if obstacle is not None:
                # The ball's surface reached an obstacle (a target on the floor is one
                # radius below where the ball can go): on from the last free state, by the
                # flight it was flying.
                landing = landing_points(previous, previous_velocity, target,
                                         ball if options.drag else None, plan.gravity_m_s2,
                                         options.air, _MAX_FLIGHT_S)[0]
                obstacle_reached = obstacle
                if np.isnan(landing[0]):
                    landing = None
                break
            if previous[2] >= target[2] > position[2] and velocity[2] < 0.0:
                s = (previous[2] - target[2]) / (previous[2] - position[2])
                landing = previous + s * (position - previous)
                break
        previous_velocity = velocity
        previous = position
    if landing is None:
        raise InputError("the ball did not come down through the target's height within "
                         f"{_MAX_FLIGHT_S:g} s of simulated flight", field="plan")
    return MujocoThrowResult(
        landing_point_m=landing, landing_error_m=float(np.linalg.norm(landing - target)),
        release_t_s=float(released_at), ball_release_velocity_m_s=release_velocity,
        max_tracking_error_rad=tracking, peak_torque_nm=peak,
        torque_limit_nm=robot.joint_torque_limit_nm,
        peak_drive_load=robot.drive_load_of(rates, torques).max(axis=0),
        drive_limit=robot.drive_load.limit,
        contacts_after_release=tuple(sorted(touched)), obstacle_reached=obstacle_reached,
        ball=ball, drag=options.drag, t_s=t, tracking_error_rad=errors,
        ball_path_m=np.array(path))
