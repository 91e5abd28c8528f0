"""A joint held at a position (lock_joint) against Pinocchio's reduced model
(buildReducedModel) of the same URDF: ball pose, Jacobian and inverse dynamics on random
states, for every joint of both 7R arms held at random positions."""

import numpy as np
import pytest
import yaml

import throwplan as tp
from throwplan.dynamics import inverse_dynamics
from throwplan.errors import InputError
from throwplan.kinematics import ball_jacobian, ball_pose
from throwplan.robot import lock_joint
from throwplan.robot.description import Pose

from tests.helpers import SEVEN_JOINT_ARMS, overlay_path, seven_joint_urdf

pin = pytest.importorskip("pinocchio")

STATES = 200
FK_TOL = 1e-12
JACOBIAN_TOL = 1e-12
RNEA_TOL = 1e-9
GRAVITY = np.array([0.0, 0.0, -9.81])
def _reduced(name, robot, joint, value):
    """Pinocchio's model with the overlay's locked joints and ``joint`` (1-based) held."""
    overlay = yaml.safe_load(overlay_path(name).read_text())
    model = pin.buildModelFromUrdf(str(seven_joint_urdf(name)))
    model.gravity.linear = GRAVITY
    held = dict(overlay.get("locked_joints", {}))
    held[robot.joint_names[joint - 1]] = value
    q = pin.neutral(model)
    for name_, v in held.items():
        q[model.idx_qs[model.getJointId(name_)]] = v
    reduced = pin.buildReducedModel(model, [model.getJointId(j) for j in held], q)
    reduced.gravity.linear = GRAVITY
    return reduced, Pose(**overlay["transform_ball_to_tip"]).matrix()


@pytest.mark.parametrize("name", sorted(SEVEN_JOINT_ARMS))
@pytest.mark.parametrize("joint", range(2, 8))
def test_holding_any_joint_equals_pinocchios_reduced_model(name, joint):
    robot = tp.load_robot(name)
    rng = np.random.default_rng(40 + joint)
    value = float(rng.uniform(robot.position_lower_rad[joint - 1],
                              robot.position_upper_rad[joint - 1]))
    held = lock_joint(robot, joint, value)
    assert held.n_joints == 6
    assert held.joint_names == tuple(n for k, n in enumerate(robot.joint_names) if k != joint - 1)
    model, ball_in_tip = _reduced(name, robot, joint, value)
    data = model.createData()
    _, base, tip = SEVEN_JOINT_ARMS[name]
    base_id, tip_id = model.getFrameId(base), model.getFrameId(tip)
    q = rng.uniform(held.position_lower_rad, held.position_upper_rad, size=(STATES, 6))
    qd, qdd = rng.uniform(-2.0, 2.0, size=(STATES, 6)), rng.uniform(-8.0, 8.0, size=(STATES, 6))
    poses, jacobians = ball_pose(held, q), ball_jacobian(held, q)
    tau = inverse_dynamics(held, q, qd, qdd, GRAVITY)
    for k in range(STATES):
        pin.forwardKinematics(model, data, q[k])
        pin.updateFramePlacements(model, data)
        to_base = np.linalg.inv(data.oMf[base_id].homogeneous)
        tip_pose = to_base @ data.oMf[tip_id].homogeneous
        expected = tip_pose @ ball_in_tip
        assert np.abs(poses[k] - expected).max() < FK_TOL
        pin.computeJointJacobians(model, data, q[k])
        j_tip = pin.getFrameJacobian(model, data, tip_id, pin.LOCAL_WORLD_ALIGNED)
        lever = expected[:3, 3] - tip_pose[:3, 3]
        rotation = to_base[:3, :3]
        linear = rotation @ (j_tip[:3] + np.cross(j_tip[3:].T, rotation.T @ lever).T)
        assert np.abs(jacobians[k] - np.vstack([linear, rotation @ j_tip[3:]])).max() < JACOBIAN_TOL
        assert np.abs(tau[k] - pin.rnea(model, data, q[k], qd[k], qdd[k])).max() < RNEA_TOL


def test_the_held_arm_keeps_boxes_limits_and_the_poses_that_hold_it():
    robot = tp.load_robot("iiwa14")
    held = lock_joint(robot, 3, 0.0)
    assert held.name == "iiwa14[iiwa_joint_3=0deg]"
    assert len(held.description.collision_boxes) == len(robot.description.collision_boxes)
    # The home pose holds joint 3 at 0: kept, less that joint; held elsewhere it is not.
    assert held.description.named_poses_deg["home"] == [0.0, 30.0, -60.0, 0.0, 30.0, 0.0]
    assert lock_joint(robot, 3, 0.4).description.named_poses_deg == {}
    np.testing.assert_array_equal(held.velocity_limit_rad_s,
                                  np.delete(robot.velocity_limit_rad_s, 2))
    np.testing.assert_allclose(held.release_centre_m, robot.release_centre_m, atol=0)
    # Held at 0, the boxes sit where the 7R arm's do at joint 3 = 0.
    q7 = np.radians([10.0, 20.0, 0.0, -30.0, 40.0, 50.0, 60.0])
    from throwplan.kinematics.mdh import link_frames

    old = np.concatenate([np.eye(4)[None], link_frames(robot, q7)])
    new = np.concatenate([np.eye(4)[None], link_frames(held, np.delete(q7, 2))])
    for before, after in zip(robot.description.collision_boxes, held.description.collision_boxes):
        assert np.abs(old[before.link] @ before.pose.matrix()
                      - new[after.link] @ after.pose.matrix()).max() < 1e-12


def test_bad_holds_are_refused_by_name():
    robot = tp.load_robot("iiwa14")
    with pytest.raises(InputError, match="joint = 8; allowed: 1..7"):
        lock_joint(robot, 8, 0.0)
    with pytest.raises(InputError, match="joint 3 \\('iiwa_joint_3'\\) held at 4.0 rad"):
        lock_joint(robot, 3, 4.0)
    with pytest.raises(InputError, match="leaves joint 2 first, whose axis is not the base's z"):
        lock_joint(robot, 1, 0.3)
    with pytest.raises(InputError, match="motor-driven"):
        lock_joint(tp.load_robot("powercube6"), 6, 0.0)


@pytest.mark.parametrize("name, joint", [("iiwa14", 3), ("panda", 7)])
def test_the_7r_arms_pair_proofs_hold_wherever_the_joint_is_held(name, joint):
    # hold_pair_proofs gives a held arm the 7R arm's proofs: each proven pair stays apart
    # on 3 held values x 300 random configurations (SAT separations of the box poses).
    from throwplan.collision.model import hold_pair_proofs, pair_proofs
    from throwplan.collision.sat import obb_separation

    robot = tp.load_robot(name)
    proven = [tuple(int(v) for v in key.split(",")) for key in pair_proofs(robot)]
    assert proven
    rng = np.random.default_rng(70)
    for value in rng.uniform(robot.position_lower_rad[joint - 1],
                             robot.position_upper_rad[joint - 1], 3):
        held = lock_joint(robot, joint, float(value))
        hold_pair_proofs(held, robot)
        model = tp.collision.collision_model(held)
        for i, j in proven:
            assert model.pair_notes[(model.box_names[i], model.box_names[j])].startswith(
                ("proven apart", "adjacent", "disabled"))
        q = rng.uniform(held.position_lower_rad, held.position_upper_rad, size=(300, 6))
        poses = model.box_poses(q)
        half = model.half
        for i, j in proven:
            separation = min(obb_separation(p[i, :3, 3], p[i, :3, :3], half[i], p[j, :3, 3],
                                            p[j, :3, :3], half[j]) for p in poses)
            assert separation > 0.0, (i, j)
