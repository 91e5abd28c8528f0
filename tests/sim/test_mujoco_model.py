"""The MuJoCo model of a robot description: MuJoCo's kinematics and inverse dynamics equal
throwplan's on 10^3 random states per built-in arm (the 7R arms' by the numpy recursion
of ``inverse_dynamics``); the weld holds the ball in the hand
and, switched off, lets it fly the analytic parabola."""

import numpy as np
import pytest

from throwplan.collision import load_scene
from throwplan.dynamics import inverse_dynamics
from throwplan.errors import InputError
from throwplan.kinematics import ball_pose, link_frames
from throwplan.robot import load_robot
from throwplan.sim import mujoco_model
from throwplan.throw import Ball

mujoco = pytest.importorskip("mujoco")

STATES = 1000
GRAVITY = np.array([0.0, 0.0, -9.81])
TENNIS = Ball(mass_kg=0.057, radius_m=0.033)


@pytest.mark.parametrize("name", ["powercube6", "ur5", "ur10", "panda", "iiwa14"])
def test_kinematics_and_inverse_dynamics_equal_throwplans(name):
    robot = load_robot(name)
    arm = mujoco_model(robot, load_scene())
    model = arm.model
    # Contacts off: the boxes of random configurations overlap, and their contact forces
    # are not part of the rigid-body equations compared here.
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    data = mujoco.MjData(model)
    rng = np.random.default_rng(21)
    n = robot.n_joints
    q = rng.uniform(robot.position_lower_rad, robot.position_upper_rad, size=(STATES, n))
    qd, qdd = rng.uniform(-3.0, 3.0, size=(2, STATES, n))
    tau = inverse_dynamics(robot, q, qd, qdd, GRAVITY)
    frames, balls = link_frames(robot, q), ball_pose(robot, q)
    site = model.site("ball_frame").id
    fk_error = id_error = 0.0
    for k in range(STATES):
        data.qpos[arm.joint_qpos], data.qvel[arm.joint_dof] = q[k], qd[k]
        data.qacc[arm.joint_dof] = qdd[k]
        mujoco.mj_inverse(model, data)
        id_error = max(id_error, np.abs(data.qfrc_inverse[arm.joint_dof] - tau[k]).max())
        for i, body in enumerate(arm.link_bodies):
            fk_error = max(fk_error, np.abs(data.xpos[body] - frames[k, i, :3, 3]).max(),
                           np.abs(data.xmat[body].reshape(3, 3) - frames[k, i, :3, :3]).max())
        fk_error = max(fk_error, np.abs(data.site_xpos[site] - balls[k, :3, 3]).max())
    assert fk_error < 1e-9
    assert id_error < 1e-9


def test_the_weld_holds_the_ball_and_released_it_flies_the_parabola():
    robot = load_robot("powercube6")
    arm = mujoco_model(robot, None, TENNIS)
    model, data = arm.model, mujoco.MjData(arm.model)
    q = np.array([0.3, -0.8, -1.2, 0.2, 0.5, 0.1])
    data.qpos[arm.joint_qpos] = q
    mujoco.mj_forward(model, data)
    # Hold the arm still (its joints are not driven here) and let the weld settle the
    # ball into the hand.
    for _ in range(200):
        data.qpos[arm.joint_qpos] = q
        data.qvel[arm.joint_dof] = 0.0
        mujoco.mj_step(model, data)
    held = data.xpos[arm.ball_body].copy()
    assert np.linalg.norm(held - ball_pose(robot, q)[:3, 3]) < 1e-3
    # Released with a velocity: the flight is the parabola (RK4 is exact for it).
    data.eq_active[arm.ball_weld] = 0
    v0 = np.array([1.5, -0.5, 3.0])
    free = model.body(arm.ball_body).jntadr[0]
    address = model.jnt_dofadr[free]
    data.qvel[address:address + 3] = v0
    data.qvel[address + 3:address + 6] = 0.0
    p0 = data.xpos[arm.ball_body].copy()
    start = data.time
    for _ in range(1000):
        data.qpos[arm.joint_qpos] = q  # the arm out of the way, still
        data.qvel[arm.joint_dof] = 0.0
        mujoco.mj_step(model, data)
    t = data.time - start
    expected = p0 + v0 * t + 0.5 * GRAVITY * t * t
    assert abs(t - 1.0) < 1e-9
    assert np.linalg.norm(data.xpos[arm.ball_body] - expected) < 1e-4


def test_bad_model_inputs_are_refused():
    robot = load_robot("powercube6")
    with pytest.raises(InputError) as info:
        mujoco_model(robot, timestep_s=0.5)
    assert info.value.field == "timestep_s"
    with pytest.raises(InputError) as info:
        mujoco_model(robot, ball=(0.057, 0.03))
    assert info.value.field == "ball"
    with pytest.raises(InputError) as info:
        Ball(mass_kg=-1.0, radius_m=0.03)
    assert info.value.field == "ball.mass_kg"
