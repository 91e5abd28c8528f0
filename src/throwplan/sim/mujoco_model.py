"""A MuJoCo model (MJCF) of a robot description, its scene and the ball.

Each link is a body whose frame is the link's MDH frame: its pose in the parent body is
Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_offset_i) Tz(d_i), and a hinge about its z axis at its
origin carries q_i (Rz(q) commutes with Tz(d), so this is the MDH transform exactly). The
link's mass, centre of mass and inertia are the description's, its collision boxes its
geoms; the scene's obstacles are static boxes of the world body. The ball, when given, is
a free body (a sphere of its mass and radius) starting at the ball frame of q = 0 and held
to the flange by a weld equality constraint that a simulation switches off at release.
With ``air``, MuJoCo's ellipsoid fluid model acts on the ball: its blunt drag
C_blunt rho A |v| v with C_blunt = C_d / 2 is the ball's quadratic drag, its viscous
term MuJoCo's Stokes drag 6 pi mu r v, the same two terms as
:mod:`throwplan.throw.ball`. The spin's lift is outside the ball model, so it is nulled:
MuJoCo's model of a spinning sphere adds (C_M - 1/2) rho V omega x v (its Magnus term less
an added-mass term, measured with ``qfrc_fluid``), so C_M = 1/2; the slender and Kutta
terms are zero (a sphere has neither), the angular drag MuJoCo's default. The arm's bodies then feel MuJoCo's inertia-box drag, which the
tracking feedback absorbs like any unmodelled force.
There is no joint damping, armature, friction or actuator: inverse dynamics of the model
are the rigid-body equations the planner uses, which `tests/sim/test_mujoco_model.py`
checks against MuJoCo's ``mj_inverse`` and kinematics. The integrator is RK4: exact for
the ball's constant-acceleration flight, where semi-implicit Euler at 1 ms would drift by
5 mm in a second.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from throwplan.collision.scene import Scene
from throwplan.errors import InputError, require
from throwplan.kinematics import ball_pose
from throwplan.robot import Robot
from throwplan.throw.ball import Air, Ball

BALL_BODY = "ball"
# Contact bits: the robot's boxes meet the ball and the scene, not each other (the planner
# keeps them apart, and overlapping neighbours would push); the scene meets the robot and
# the ball.
_ROBOT_CONTACT = ' contype="1" conaffinity="0"'
_SCENE_CONTACT = ' contype="0" conaffinity="1"'
BALL_WELD = "ball_in_hand"
FLANGE_SITE = "flange"
_ANGULAR_DRAG = 1.5
"""MuJoCo's default angular-drag coefficient of the ellipsoid fluid model."""
_NO_LIFT_MAGNUS = 0.5
"""The ellipsoid model's Magnus coefficient at which a spinning sphere feels no lift."""


class MujocoArm(NamedTuple):
    """The compiled model and the names and indices a simulation needs.

    Attributes:
        model: The ``mujoco.MjModel``.
        mjcf: Its MJCF text.
        joint_qpos: Address of each arm joint in qpos, (n,).
        joint_dof: Address of each arm joint in qvel, (n,).
        link_bodies: Body id of links 1-n, (n,).
        ball_body: Body id of the ball, or -1 without one.
        ball_weld: Equality id of the weld holding it, or -1.
    """

    model: Any
    mjcf: str
    joint_qpos: np.ndarray
    joint_dof: np.ndarray
    link_bodies: np.ndarray
    ball_body: int
    ball_weld: int


def _quat(rotation: np.ndarray) -> str:
    """MuJoCo's w x y z quaternion of a rotation matrix, as MJCF text."""
    mujoco = require("mujoco", "sim", "MuJoCo models")
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rotation, dtype=float).reshape(-1))
    return " ".join(repr(float(v)) for v in quat)


def _vector(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def _box_geom(name: str, pose: np.ndarray, half: np.ndarray, extra: str = "") -> str:
    return (f'<geom name="{name}" type="box" pos="{_vector(pose[:3, 3])}" '
            f'quat="{_quat(pose[:3, :3])}" size="{_vector(half)}"{extra}/>')


def _link_transform(robot: Robot, i: int) -> np.ndarray:
    """Rx(alpha) Tx(a) Rz(offset) Tz(d) of MDH row i."""
    alpha, a = robot.mdh_alpha_rad[i], robot.mdh_a_m[i]
    d, theta = robot.mdh_d_m[i], robot.mdh_theta_offset_rad[i]
    ca, sa, ct, st = math.cos(alpha), math.sin(alpha), math.cos(theta), math.sin(theta)
    return np.array([[ct, -st, 0.0, a], [st * ca, ct * ca, -sa, -sa * d],
                     [st * sa, ct * sa, ca, ca * d], [0.0, 0.0, 0.0, 1.0]])


def mujoco_model(robot: Robot, scene: Scene | None = None, ball: Ball | None = None,
                 timestep_s: float = 1e-3, gravity_m_s2=(0.0, 0.0, -9.81),
                 air: Air | None = None) -> MujocoArm:
    """The MuJoCo model of ``robot`` (6 or 7 joints) in ``scene`` (none: no obstacles), with
    ``ball`` welded to the hand (none: no ball), in ``air`` (none: a vacuum).

    Raises:
        InputError: for a timestep outside (0, 0.01] s or a ball that is not a Ball.
        MissingDependencyError: without MuJoCo (the ``sim`` extra).
    """
    mujoco = require("mujoco", "sim", "MuJoCo models")
    if not (math.isfinite(timestep_s) and 0.0 < timestep_s <= 0.01):
        raise InputError(f"timestep_s = {timestep_s}; it must be in (0, 0.01] s",
                         field="timestep_s", value=timestep_s, allowed="(0, 0.01]")
    if ball is not None and not isinstance(ball, Ball):
        raise InputError(f"ball must be a throwplan Ball, got {type(ball).__name__}",
                         field="ball", value=repr(ball))
    boxes = robot.description.collision_boxes
    worldbody = []
    for box in boxes:
        if box.link == 0:
            worldbody.append(_box_geom(f"robot_{box.name}", box.pose.matrix(),
                                       np.array(box.half_extents_m), _ROBOT_CONTACT))
    for obstacle in (scene.obstacles if scene is not None else []):
        worldbody.append(_box_geom(f"scene_{obstacle.name}", obstacle.pose.matrix(),
                                   np.array(obstacle.half_extents_m), _SCENE_CONTACT))
    # The chain, innermost last.
    chain = ""
    n = robot.n_joints
    for i in reversed(range(n)):
        transform = _link_transform(robot, i)
        mass = float(robot.link_mass_kg[i])
        inertia = robot.link_inertia_kg_m2[i]
        inertial = ""
        if mass > 0.0:
            full = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2],
                    inertia[1, 2]]
            inertial = (f'<inertial pos="{_vector(robot.link_com_m[i])}" mass="{mass!r}" '
                        f'fullinertia="{_vector(full)}"/>')
        geoms = "".join(_box_geom(f"robot_{b.name}", b.pose.matrix(), np.array(b.half_extents_m),
                                  _ROBOT_CONTACT) for b in boxes if b.link == i + 1)
        site = ""
        if i == n - 1:
            t_ball = robot.transform_ball_to_flange
            site = (f'<site name="{FLANGE_SITE}" pos="0 0 0"/>'
                    f'<site name="ball_frame" pos="{_vector(t_ball[:3, 3])}" '
                    f'quat="{_quat(t_ball[:3, :3])}"/>')
        chain = (f'<body name="link{i + 1}" pos="{_vector(transform[:3, 3])}" '
                 f'quat="{_quat(transform[:3, :3])}">{inertial}'
                 f'<joint name="{robot.joint_names[i]}" type="hinge" axis="0 0 1" '
                 f'limited="false"/>{geoms}{site}{chain}</body>')
    ball_xml, equality = "", ""
    if ball is not None:
        # At q = 0 the ball frame; the weld keeps that relative pose.
        start = ball_pose(robot, np.zeros(n))
        fluid = ""
        if air is not None:
            fluid = (f' fluidshape="ellipsoid" fluidcoef="{ball.drag_coefficient / 2.0!r} 0 '
                     f'{_ANGULAR_DRAG} 0 {_NO_LIFT_MAGNUS}"')
        ball_xml = (f'<body name="{BALL_BODY}" pos="{_vector(start[:3, 3])}" '
                    f'quat="{_quat(start[:3, :3])}"><freejoint/>'
                    f'<geom name="ball" type="sphere" size="{ball.radius_m!r}" '
                    f'mass="{ball.mass_kg!r}" contype="1" conaffinity="1"{fluid}/></body>')
        equality = (f'<equality><weld name="{BALL_WELD}" body1="link{n}" body2="{BALL_BODY}" '
                    f'solref="0.002 1"/></equality>'
                    f'<contact><exclude body1="link{n}" body2="{BALL_BODY}"/></contact>')
    medium = ""
    if air is not None:
        medium = f' density="{air.density_kg_m3!r}" viscosity="{air.viscosity_pa_s!r}"'
    mjcf = (f'<mujoco model="{robot.name}"><compiler angle="radian" autolimits="true"/>'
            f'<option timestep="{timestep_s!r}" gravity="{_vector(gravity_m_s2)}" '
            f'integrator="RK4"{medium}/>'
            f'<worldbody>{"".join(worldbody)}{chain}{ball_xml}</worldbody>{equality}</mujoco>')
    model = mujoco.MjModel.from_xml_string(mjcf)
    joint_ids = [model.joint(name).id for name in robot.joint_names]
    return MujocoArm(
        model=model, mjcf=mjcf,
        joint_qpos=np.array([model.jnt_qposadr[j] for j in joint_ids], dtype=np.int64),
        joint_dof=np.array([model.jnt_dofadr[j] for j in joint_ids], dtype=np.int64),
        link_bodies=np.array([model.body(f"link{i + 1}").id for i in range(n)], dtype=np.int64),
        ball_body=model.body(BALL_BODY).id if ball is not None else -1,
        ball_weld=model.equality(BALL_WELD).id if ball is not None else -1)
