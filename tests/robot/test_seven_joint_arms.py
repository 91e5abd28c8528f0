"""The built-in 7R arms (panda, iiwa14) against Pinocchio's models of their URDFs, the
locked gripper joints, and every 6R-only path refusing a 7R arm by name."""

import math
import numpy as np
import pytest
import yaml

import throwplan as tp
from throwplan.cli import main
from throwplan.errors import RobotDescriptionError, UnsupportedKinematicsError
from throwplan.kinematics.mdh import link_frames
from throwplan.robot.robot import DriveModel, Robot
from throwplan.robot.urdf import import_urdf

from tests.helpers import SEVEN_JOINT_ARMS, overlay_path, seven_joint_urdf

pin = pytest.importorskip("pinocchio")

STATES = 1000
FRAME_TOL = 1e-12
def _locked_model(name):
    """Pinocchio's model of the URDF with the overlay's locked joints locked by Pinocchio
    (buildReducedModel): the oracle of the importer's locking."""
    model = pin.buildModelFromUrdf(str(seven_joint_urdf(name)))
    locked = yaml.safe_load(overlay_path(name).read_text()).get("locked_joints", {})
    if not locked:
        return model
    q = pin.neutral(model)
    for joint, value in locked.items():
        q[model.idx_qs[model.getJointId(joint)]] = value
    return pin.buildReducedModel(model, [model.getJointId(j) for j in locked], q)


@pytest.fixture(scope="module", params=sorted(SEVEN_JOINT_ARMS))
def arm(request):
    name = request.param
    return name, tp.load_robot(name), _locked_model(name)


def test_builtin_equals_a_fresh_import_of_the_urdf(arm):
    name, robot, _ = arm
    _, base, tip = SEVEN_JOINT_ARMS[name]
    fresh = Robot.from_description(import_urdf(seven_joint_urdf(name), overlay_path(name),
                                               base=base,
                                               tip=tip))
    for field in ("mdh_alpha_rad", "mdh_a_m", "mdh_d_m", "mdh_theta_offset_rad",
                  "link_mass_kg", "link_com_m", "link_inertia_kg_m2", "transform_ball_to_flange",
                  "joint_torque_limit_nm", "velocity_limit_rad_s", "position_lower_rad",
                  "position_upper_rad", "acceleration_limit_rad_s2"):
        np.testing.assert_allclose(getattr(robot, field), getattr(fresh, field), rtol=0,
                                   atol=1e-12, err_msg=field)
    assert robot.n_joints == 7 and robot.redundant
    assert robot.drive is DriveModel.TORQUE
    # The boxes are fitted to the meshes by floating-point code whose last bits move with
    # numpy's and trimesh's versions (1e-17 m between two installs): equal to 1e-12.
    boxes, fresh_boxes = robot.description.collision_boxes, fresh.description.collision_boxes
    assert [(b.name, b.link) for b in boxes] == [(b.name, b.link) for b in fresh_boxes]
    for box, again in zip(boxes, fresh_boxes):
        np.testing.assert_allclose(box.pose.matrix(), again.pose.matrix(), rtol=0, atol=1e-12,
                                   err_msg=box.name)
        np.testing.assert_allclose(box.half_extents_m, again.half_extents_m, rtol=0,
                                   atol=1e-12, err_msg=box.name)


def test_joint_frames_equal_pinocchios_joint_placements_on_1000_states(arm):
    # Frame i's z axis is joint i's axis and its origin lies on it: the MDH fit to the
    # URDF, checked where every joint sits on random states.
    name, robot, model = arm
    data = model.createData()
    ids = [model.getJointId(j) for j in robot.joint_names]
    assert model.nq == 7
    q = np.random.default_rng(30).uniform(robot.position_lower_rad, robot.position_upper_rad,
                                          size=(STATES, 7))
    frames = link_frames(robot, q)
    worst_axis = worst_line = 0.0
    for k in range(STATES):
        pin.forwardKinematics(model, data, q[k])
        for j, jid in enumerate(ids):
            placement = data.oMi[jid]
            axis = placement.rotation[:, 2]  # the URDF axes are all z (their <axis>)
            worst_axis = max(worst_axis, np.abs(frames[k, j, :3, 2] - axis).max())
            gap = frames[k, j, :3, 3] - placement.translation
            worst_line = max(worst_line, np.linalg.norm(gap - (gap @ axis) * axis))
    assert worst_axis < FRAME_TOL
    assert worst_line < FRAME_TOL


def test_link_masses_are_pinocchios_with_fixed_links_merged(arm):
    name, robot, model = arm
    ids = [model.getJointId(j) for j in robot.joint_names]
    np.testing.assert_allclose(robot.link_mass_kg, [model.inertias[i].mass for i in ids],
                               rtol=0, atol=1e-12)


def test_limits_come_from_the_urdf_and_the_overlay(arm):
    name, robot, model = arm
    ids = [model.idx_qs[model.getJointId(j)] for j in robot.joint_names]
    np.testing.assert_allclose(robot.joint_torque_limit_nm, model.effortLimit[ids], atol=1e-12)
    np.testing.assert_allclose(robot.velocity_limit_rad_s, model.velocityLimit[ids], atol=1e-12)
    np.testing.assert_allclose(robot.position_lower_rad, model.lowerPositionLimit[ids],
                               atol=1e-12)
    overlay = yaml.safe_load(overlay_path(name).read_text())
    for joint, description in zip(robot.joint_names, robot.description.joints):
        assert description.acceleration_limit_deg_s2 == (
            overlay["joints"][joint]["acceleration_limit_deg_s2"])


def test_the_pandas_locked_fingers_ride_on_link_7():
    robot = tp.load_robot("panda")
    model = _locked_model("panda")
    # link 7 + hand + two fingers (panda.urdf's masses); panda_link8 is massless.
    assert math.isclose(robot.link_mass_kg[6], 0.735522 + 0.73 + 2 * 0.015, abs_tol=1e-12)
    inertia = model.inertias[model.getJointId("panda_joint7")]
    frame7 = link_frames(robot, np.zeros(7))[6]
    data = model.createData()
    pin.forwardKinematics(model, data, np.zeros(7))
    joint7 = data.oMi[model.getJointId("panda_joint7")].homogeneous
    # The centre of mass and the inertia, carried from Pinocchio's joint frame into ours.
    to_ours = np.linalg.inv(frame7) @ joint7
    com = to_ours[:3, :3] @ inertia.lever + to_ours[:3, 3]
    assert np.abs(com - robot.link_com_m[6]).max() < 1e-12
    rotated = to_ours[:3, :3] @ inertia.inertia @ to_ours[:3, :3].T
    assert np.abs(rotated - robot.link_inertia_kg_m2[6]).max() < 1e-12
    names = [b.name for b in robot.description.collision_boxes]
    assert any(n.startswith("panda_leftfinger") for n in names)
    assert all(b.link == 7 for b in robot.description.collision_boxes
               if b.name.startswith(("panda_hand", "panda_leftfinger", "panda_rightfinger")))


def test_home_poses_are_within_limits(arm):
    name, robot, _ = arm
    home = robot.named_pose_rad("home")
    assert home.shape == (7,)
    assert np.all(home >= robot.position_lower_rad) and np.all(home <= robot.position_upper_rad)


# --- 6R-only paths -----------------------------------------------------------------------

SIX_R_ONLY = {
    "the throw model": lambda r: tp.ThrowProblem(r, tp.PAPER_TARGET_M),
    "the 6R analytic IK": lambda r: tp.AnalyticIK(r),
    "the 6x6 ball Jacobian": lambda r: tp.kinematics.ball_jacobian(r, np.zeros(7)),
    "the collision model": lambda r: tp.collision.collision_model(r),
}


@pytest.mark.parametrize("path", sorted(SIX_R_ONLY))
def test_6r_only_paths_refuse_a_7r_arm_by_name(path):
    robot = tp.load_robot("iiwa14")
    with pytest.raises(UnsupportedKinematicsError, match=f"has 7 joints; {path}") as error:
        SIX_R_ONLY[path](robot)
    assert error.value.field == "joints" and error.value.value == 7


@pytest.mark.parametrize("argv", [
    ["plan", "--robot", "iiwa14", "--start-q", "home"],
    ["kb", "build", "kb.sqlite", "--robot", "iiwa14", "--region", "0.5", "-0.5", "0", "1",
     "0.5", "0.5", "--spacing", "0.25", "--start-q", "home"],  # a 7R base holds no cycles
])
def test_cli_refuses_a_7r_arm_with_exit_2_and_no_traceback(argv, capsys, tmp_path,
                                                           monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "has 7 joints" in err and "Traceback" not in err


def test_inverse_dynamics_of_the_7r_arms_equals_pinocchio_rnea_on_1000_states(arm):
    name, robot, model = arm
    model.gravity.linear = np.array([0.0, 0.0, -9.81])
    data = model.createData()
    rng = np.random.default_rng(31)
    q = rng.uniform(robot.position_lower_rad, robot.position_upper_rad, size=(STATES, 7))
    qd, qdd = rng.uniform(-3, 3, size=(STATES, 7)), rng.uniform(-10, 10, size=(STATES, 7))
    ours = tp.dynamics.inverse_dynamics(robot, q, qd, qdd, model.gravity.linear)
    expected = np.array([pin.rnea(model, data, q[k], qd[k], qdd[k]) for k in range(STATES)])
    assert np.abs(ours - expected).max() < 1e-9


def test_info_solves_a_7r_arm_at_its_home_parameter(capsys):
    assert main(["info", "--robot", "iiwa14"]) == 0
    out = capsys.readouterr().out
    assert "S-R-S" in out and "arm_angle_rad" in out
    assert "distinct IK solutions within limits" in out
    assert main(["info", "--robot", "panda", "--q-deg", "1", "2", "3"]) == 2
    assert "has 3 angles; robot 'panda' has 7 joints" in capsys.readouterr().err


# --- URDF import of 7R chains -------------------------------------------------------------

def _panda_text():
    return seven_joint_urdf("panda").read_text()


def test_eight_movable_joints_are_refused(tmp_path):
    # A finger made a revolute joint and left movable: 8 on the chain to the left finger.
    path = tmp_path / "panda.urdf"
    path.write_text(_panda_text().replace('<joint name="panda_finger_joint1" type="prismatic">',
                                          '<joint name="panda_finger_joint1" type="revolute">'))
    overlay = yaml.safe_load(overlay_path("panda").read_text())
    del overlay["locked_joints"]["panda_finger_joint1"]
    overlay_file = tmp_path / "overlay.yaml"
    overlay_file.write_text(yaml.safe_dump(overlay))
    with pytest.raises(RobotDescriptionError, match="has 8 movable joints"):
        import_urdf(path, overlay_file, base="panda_link0", tip="panda_leftfinger")


@pytest.mark.parametrize("locked, message", [
    ({"no_such_joint": 0.0}, "locked joint 'no_such_joint' is not a joint of the URDF"),
    ({"panda_finger_joint1": 0.05, "panda_finger_joint2": 0.03},
     r"locked joint 'panda_finger_joint1' at 0.05 is outside its limits \[0.0, 0.04\]"),
    ({"panda_joint8": 0.0, "panda_finger_joint1": 0.03, "panda_finger_joint2": 0.03},
     "locked joint 'panda_joint8' is fixed"),
])
def test_bad_locked_joints_are_refused_by_name(tmp_path, locked, message):
    path = tmp_path / "panda.urdf"
    path.write_text(_panda_text())
    overlay = yaml.safe_load(overlay_path("panda").read_text())
    overlay["locked_joints"] = locked
    overlay_file = tmp_path / "overlay.yaml"
    overlay_file.write_text(yaml.safe_dump(overlay))
    with pytest.raises(RobotDescriptionError, match=message):
        import_urdf(path, overlay_file, base="panda_link0", tip="panda_hand_tcp")


def test_a_locked_joint_places_its_child_where_pinocchio_does(tmp_path):
    # The left finger's frame with finger 1 locked at 0.03 m is Pinocchio's at q_finger =
    # 0.03 m: the importer's origin @ motion.
    robot = tp.load_robot("panda")
    model = pin.buildModelFromUrdf(str(seven_joint_urdf("panda")))
    data = model.createData()
    q = np.zeros(model.nq)
    q[model.idx_qs[model.getJointId("panda_finger_joint1")]] = 0.03
    q[model.idx_qs[model.getJointId("panda_finger_joint2")]] = 0.03
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    finger = data.oMf[model.getFrameId("panda_leftfinger")].homogeneous
    flange = link_frames(robot, np.zeros(7))[6]
    box = next(b for b in robot.description.collision_boxes if b.name == "panda_leftfinger_1")
    # The first finger box sits 18.5 mm along y, 11 mm along z of the finger's frame.
    expected = finger @ np.array([0.0, 0.0185, 0.011, 1.0])
    assert np.abs((flange @ box.pose.matrix())[:3, 3] - expected[:3]).max() < 1e-12
