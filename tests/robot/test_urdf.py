"""URDF import: the built-in UR arms against Pinocchio's model of the same URDF, and every
refused URDF or overlay named."""

import math
import re
from importlib import metadata, resources
from pathlib import Path

import numpy as np
import pytest
import yaml

from throwplan.cli import main
from throwplan.dynamics import inverse_dynamics
from throwplan.errors import RobotDescriptionError, UnsupportedKinematicsError
from throwplan.kinematics import AnalyticIK, KinematicFamily, RedundantIK, kinematic_family
from throwplan.kinematics import ball_jacobian, ball_pose
from throwplan.kinematics.mdh import link_frames
from throwplan.robot import load_robot
from throwplan.robot.robot import DriveModel, Robot
from throwplan.robot.urdf import (
    TEMPLATE_ACCELERATION_PER_S,
    TEMPLATE_JERK_PER_S,
    import_urdf,
    import_urdf_report,
    overlay_template,
)

pin = pytest.importorskip("pinocchio")

STATES = 1000
FK_TOL = 1e-12
JACOBIAN_TOL = 1e-12
RNEA_TOL = 1e-9
GRAVITY = np.array([0.0, 0.0, -9.81])


def _ur_urdf(name: str) -> Path:
    """The URDF of example-robot-data (a test dependency), which the built-ins come from."""
    return Path(str(metadata.distribution("example-robot-data").locate_file(
        f"cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/{name}_robot.urdf")))


def _overlay(name: str) -> Path:
    return Path(str(resources.files("throwplan.robot") / "data" / "overlays" / f"{name}.yaml"))


def _pinocchio(urdf: Path):
    model = pin.buildModelFromUrdf(str(urdf))
    model.gravity.linear = GRAVITY
    return model, model.createData()


@pytest.fixture(scope="module", params=["ur5", "ur10"])
def arm(request):
    name = request.param
    return name, load_robot(name), _pinocchio(_ur_urdf(name))


def test_builtin_equals_a_fresh_import_of_the_urdf(arm):
    name, robot, _ = arm
    fresh = Robot.from_description(import_urdf(_ur_urdf(name), _overlay(name), base="base_link",
                                               tip="tool0"))
    for field in ("mdh_alpha_rad", "mdh_a_m", "mdh_d_m", "mdh_theta_offset_rad",
                  "link_mass_kg", "link_com_m", "link_inertia_kg_m2", "transform_ball_to_flange",
                  "joint_torque_limit_nm", "velocity_limit_rad_s"):
        np.testing.assert_allclose(getattr(robot, field), getattr(fresh, field), rtol=0,
                                   atol=1e-12, err_msg=field)
    assert robot.drive is DriveModel.TORQUE
    assert robot.description.named_poses_deg == fresh.description.named_poses_deg


def _states(robot, n, seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(robot.position_lower_rad, robot.position_upper_rad, size=(n, 6))
    return q, rng.uniform(-3.0, 3.0, size=(n, 6)), rng.uniform(-10.0, 10.0, size=(n, 6))


def test_fk_and_jacobian_equal_pinocchio_on_1000_states(arm):
    name, robot, (model, data) = arm
    q, _, _ = _states(robot, STATES, seed=1)
    base, tip = model.getFrameId("base_link"), model.getFrameId("tool0")
    ball_in_tip = np.eye(4)
    ball_in_tip[2, 3] = 0.05  # the overlay's ball pose
    ours_pose = ball_pose(robot, q)
    ours_jacobian = ball_jacobian(robot, q)
    fk_error = jacobian_error = 0.0
    for k in range(STATES):
        pin.forwardKinematics(model, data, q[k])
        pin.updateFramePlacements(model, data)
        world_base = data.oMf[base].homogeneous
        expected = np.linalg.inv(world_base) @ data.oMf[tip].homogeneous @ ball_in_tip
        fk_error = max(fk_error, np.abs(ours_pose[k] - expected).max())
        # Pinocchio's world-aligned Jacobian of the tip frame, moved to the ball point.
        pin.computeJointJacobians(model, data, q[k])
        j_tip = pin.getFrameJacobian(model, data, tip, pin.LOCAL_WORLD_ALIGNED)
        lever = expected[:3, 3] - (np.linalg.inv(world_base) @ data.oMf[tip].homogeneous)[:3, 3]
        linear = j_tip[:3] + np.cross(j_tip[3:].T, lever).T
        rotation = world_base[:3, :3].T
        expected_j = np.vstack([rotation @ linear, rotation @ j_tip[3:]])
        jacobian_error = max(jacobian_error, np.abs(ours_jacobian[k] - expected_j).max())
    assert fk_error < FK_TOL
    assert jacobian_error < JACOBIAN_TOL


def test_inverse_dynamics_equals_pinocchio_rnea_on_1000_states(arm):
    name, robot, (model, data) = arm
    q, qd, qdd = _states(robot, STATES, seed=2)
    ours = inverse_dynamics(robot, q, qd, qdd, GRAVITY)
    expected = np.array([pin.rnea(model, data, q[k], qd[k], qdd[k]) for k in range(STATES)])
    assert np.abs(ours - expected).max() < RNEA_TOL


def test_limits_come_from_the_urdf_and_the_overlay(arm):
    name, robot, (model, _) = arm
    np.testing.assert_allclose(robot.joint_torque_limit_nm, model.effortLimit, atol=1e-12)
    np.testing.assert_allclose(robot.velocity_limit_rad_s, model.velocityLimit, atol=1e-12)
    overlay = yaml.safe_load(_overlay(name).read_text())
    for joint, description in zip(robot.joint_names, robot.description.joints):
        assert description.acceleration_limit_deg_s2 == (
            overlay["joints"][joint]["acceleration_limit_deg_s2"])


# --- refused inputs --------------------------------------------------------------------

def _write(tmp_path, text, name="arm.urdf"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _ur5_text():
    return _ur_urdf("ur5").read_text()


def _joint_block(text, name):
    start = text.index(f'<joint name="{name}"')
    return start, text.index("</joint>", start) + len("</joint>")


CASES = {
    "broken XML": (lambda t: t[: len(t) // 2], "not well-formed XML"),
    "prismatic": (lambda t: t.replace('name="elbow_joint" type="revolute"',
                                      'name="elbow_joint" type="prismatic"'),
                  "joint 'elbow_joint' is prismatic"),
    "continuous without range": (
        # The overlay gives no range for the elbow (it does for wrist 2: see below).
        lambda t: t.replace('name="elbow_joint" type="revolute"',
                            'name="elbow_joint" type="continuous"'),
        "joint 'elbow_joint' is continuous"),
    "mimic": (lambda t: t.replace('<child link="forearm_link"/>',
                                  '<child link="forearm_link"/><mimic joint="shoulder_lift_joint"/>'),
              "joint 'elbow_joint' is a mimic joint"),
    "five joints": (lambda t: t.replace('name="wrist_3_joint" type="revolute"',
                                        'name="wrist_3_joint" type="fixed"'),
                    "has 5 movable joints"),
    "missing inertial": (lambda t: re.sub(r'(<link name="forearm_link">.*?)<inertial>.*?</inertial>',
                                          r"\1", t, count=1, flags=re.S),
                         "link 'forearm_link' has no <inertial>"),
    "undefined link": (lambda t: t.replace('<child link="forearm_link"/>',
                                           '<child link="nowhere_link"/>'),
                       "names link 'nowhere_link'"),
    "not a number": (lambda t: t.replace('ixx="0.010267495893"', 'ixx="abc"'),
                     "link shoulder_link inertia ixx = 'abc' must be a finite number"),
    "NaN origin": (lambda t: t.replace('xyz="0.0 0.0 0.089159"', 'xyz="0.0 nan 0.089159"'),
                   "joint shoulder_pan_joint origin xyz = '0.0 nan 0.089159' must be 3 finite"),
    "short axis": (lambda t: t.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0"/>', 1),
                   "joint shoulder_pan_joint axis xyz = '0 0' must be 3 finite"),
    # Joint 1 off the base's z axis: tilted, or vertical beside it (PR2's and TIAGo's arms
    # hang from the torso so), each refused with what to do.
    "joint 1 tilted": (lambda t: t.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 1 1"/>', 1),
                       "joint 'shoulder_pan_joint' (joint 1) has axis [0.0, 0.707107, "
                       "0.707107] in the frame of base link 'base_link'"),
    "joint 1 beside the base's axis": (
        lambda t: t.replace('xyz="0.0 0.0 0.089159"', 'xyz="0.1 -0.2 0.089159"'),
        "its axis passes [0.1, -0.2] m (x, y) from the origin of base link 'base_link'"),
    # A 1e300 m offset overflowed the import before (a traceback of the box poses).
    "origin beyond a kilometre": (
        lambda t: t.replace('xyz="0.0 0.0 0.089159"', 'xyz="0.0 0.0 1e300"'),
        "field 'joints[1].mdh.d_m': got 1e+300: Input should be less than or equal to 1000"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_malformed_urdf_is_refused_naming_the_element(tmp_path, case, capsys):
    mutate, message = CASES[case]
    urdf = _write(tmp_path, mutate(_ur5_text()))
    with pytest.raises(RobotDescriptionError, match=re.escape(message)):
        import_urdf(urdf, _overlay("ur5"), base="base_link", tip="tool0")
    code = main(["robot", "import", str(urdf), "--overlay", str(_overlay("ur5")), "--out",
                 str(tmp_path / "out.yaml"), "--base", "base_link", "--tip", "tool0"])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err and message in err
    assert not (tmp_path / "out.yaml").exists()


def test_a_link_hung_by_a_fixed_joint_may_be_a_massless_frame(tmp_path):
    # xArm7's link_eef has no <inertial>: a frame, massless as URDF and Pinocchio read it.
    # (A link a joint turns still needs one: CASES' "missing inertial".)
    text = re.sub(r'(<link name="tool0">).*?(</link>)', r"\1\2", _ur5_text(), count=1,
                  flags=re.S)
    assert '<link name="tool0"></link>' in text
    robot = Robot.from_description(import_urdf(_write(tmp_path, text), _overlay("ur5"),
                                               base="base_link", tip="tool0"))
    reference = load_robot("ur5")
    np.testing.assert_array_equal(robot.link_mass_kg, reference.link_mass_kg)
    q = np.random.default_rng(6).uniform(-3.0, 3.0, size=(50, 6))
    np.testing.assert_allclose(ball_pose(robot, q), ball_pose(reference, q), atol=1e-15)


def test_a_continuous_joint_takes_the_overlay_range(tmp_path):
    text = _ur5_text().replace('name="wrist_2_joint" type="revolute"',
                               'name="wrist_2_joint" type="continuous"')
    robot = Robot.from_description(import_urdf(_write(tmp_path, text), _overlay("ur5"),
                                               base="base_link", tip="tool0"))
    np.testing.assert_allclose(robot.mdh_d_m, load_robot("ur5").mdh_d_m, atol=1e-15)
    assert math.isclose(robot.position_upper_rad[4], math.pi)


def test_a_seventh_joint_makes_a_7r_arm(tmp_path):
    # A seventh revolute joint between wrist_3_link and tool0: imported as a 7R arm, which
    # the 6R throw model refuses by name (tests/robot/test_seven_joint_arms.py).
    text = _ur5_text()
    text = text.replace('<joint name="wrist_3_link-tool0_fixed_joint" type="fixed">',
                        '<joint name="extra_joint" type="revolute"><parent link="wrist_3_link"/>'
                        '<child link="extra_link"/><axis xyz="0 0 1"/>'
                        '<limit effort="1" lower="-1" upper="1" velocity="1"/></joint>'
                        '<link name="extra_link"><inertial><mass value="0.1"/>'
                        '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/>'
                        '</inertial></link>'
                        '<joint name="wrist_3_link-tool0_fixed_joint" type="fixed">')
    text = text.replace('<parent link="wrist_3_link"/>\n    <child link="tool0"/>',
                        '<parent link="extra_link"/>\n    <child link="tool0"/>')
    overlay = yaml.safe_load(_overlay("ur5").read_text())
    overlay["joints"]["extra_joint"] = dict(overlay["joints"]["wrist_3_joint"])
    overlay["named_poses_deg"] = {"home": [0.0, -90.0, 0.0, -90.0, 0.0, 0.0, 0.0]}
    overlay_path = tmp_path / "overlay.yaml"
    overlay_path.write_text(yaml.safe_dump(overlay))
    robot = Robot.from_description(import_urdf(_write(tmp_path, text), overlay_path,
                                               base="base_link", tip="tool0"))
    assert robot.n_joints == 7
    assert robot.joint_names[-1] == "extra_joint"
    with pytest.raises(UnsupportedKinematicsError, match="has 7 joints"):
        AnalyticIK(robot)


def test_a_fixed_joint_named_as_its_child_link_imports(tmp_path):
    # Unitree's Z1 names a fixed joint and its child link alike ("gripperStator"), a
    # name Pinocchio's model then has for two frames; the link's frame is the one meant.
    text = _ur5_text().replace('joint name="wrist_3_link-tool0_fixed_joint"',
                               'joint name="tool0"')
    robot = Robot.from_description(import_urdf(_write(tmp_path, text), _overlay("ur5"),
                                               base="base_link", tip="tool0"))
    reference = load_robot("ur5")
    for name in ("mdh_a_m", "mdh_d_m", "mdh_alpha_rad", "mdh_theta_offset_rad"):
        np.testing.assert_allclose(getattr(robot, name), getattr(reference, name), atol=1e-12)


def test_a_movable_joint_off_the_chain_is_refused_unless_the_overlay_locks_it(tmp_path):
    finger = ('<joint name="finger_joint" type="revolute"><parent link="wrist_3_link"/>'
              '<child link="finger_link"/><axis xyz="0 0 1"/>'
              '<limit effort="1" lower="-1" upper="1" velocity="1"/></joint>'
              '<link name="finger_link"><inertial><mass value="0.01"/>'
              '<inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/>'
              '</inertial></link></robot>')
    urdf = _write(tmp_path, _ur5_text().replace("</robot>", finger))
    with pytest.raises(RobotDescriptionError, match=r"\['finger_joint'\] are off the chain"
                       r".*lock them in the overlay \(locked_joints") as info:
        import_urdf(urdf, _overlay("ur5"), base="base_link", tip="tool0")
    assert info.value.field == "joints" and info.value.value == ["finger_joint"]
    overlay = yaml.safe_load(_overlay("ur5").read_text())
    overlay["locked_joints"] = {"finger_joint": 0.5}
    overlay_path = tmp_path / "overlay.yaml"
    overlay_path.write_text(yaml.safe_dump(overlay))
    robot = Robot.from_description(import_urdf(urdf, overlay_path, base="base_link",
                                               tip="tool0"))
    assert robot.joint_names == load_robot("ur5").joint_names


def _with_rounding(tmp_path, overlay: Path) -> Path:
    data = yaml.safe_load(overlay.read_text())
    data["round_mdh"] = {"length_m": 1e-5, "angle_deg": 1e-3}
    path = tmp_path / "rounding.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _urdf_ball_error_m(urdf: Path, robot: Robot, base: str, tip: str, ball_in_tip,
                       states: int = 500) -> float:
    """The largest ball-position distance between the robot and Pinocchio's model of the
    URDF (an independent check of the import's own figure)."""
    model, data = _pinocchio(urdf)
    q = np.random.default_rng(5).uniform(robot.position_lower_rad, robot.position_upper_rad,
                                         size=(states, robot.n_joints))
    ours = ball_pose(robot, q)
    worst = 0.0
    for k in range(states):
        pin.framesForwardKinematics(model, data, q[k])
        world_base = data.oMf[model.getFrameId(base, pin.FrameType.BODY)].homogeneous
        expected = (np.linalg.inv(world_base)
                    @ data.oMf[model.getFrameId(tip, pin.FrameType.BODY)].homogeneous
                    @ ball_in_tip)
        worst = max(worst, float(np.linalg.norm(ours[k, :3, 3] - expected[:3, 3])))
    return worst


def test_a_urdfs_rounded_numbers_are_made_ideal_by_the_overlays_round_mdh(tmp_path, capsys):
    # pi/2 written 1.5708 (xArm7's URDF does so): UR5's MDH rows are then off the ideal by
    # up to a micrometre and 2e-4 deg; round_mdh makes them UR5's own, the ball within
    # micrometres of where the URDF puts it (checked here with Pinocchio as well).
    urdf = _write(tmp_path, _ur5_text().replace("1.57079632679", "1.5708"))
    exact = Robot.from_description(import_urdf(urdf, _overlay("ur5"), base="base_link",
                                               tip="tool0"))

    def off_ideal_deg(robot):  # the rows' twists and offsets from multiples of 90 deg
        angles = np.degrees(np.concatenate([robot.mdh_alpha_rad, robot.mdh_theta_offset_rad]))
        return np.abs(angles - 90.0 * np.round(angles / 90.0)).max()

    assert off_ideal_deg(exact) > 1e-4
    overlay = _with_rounding(tmp_path, _overlay("ur5"))
    report = import_urdf_report(urdf, overlay, base="base_link", tip="tool0")
    robot = Robot.from_description(report.description)
    assert kinematic_family(robot) is KinematicFamily.THREE_PARALLEL
    assert off_ideal_deg(robot) < 1e-12
    q = np.random.default_rng(2).uniform(-3.0, 3.0, size=(200, 6))
    assert np.abs(ball_pose(robot, q) - ball_pose(load_robot("ur5"), q)).max() < 2e-5
    assert report.rounded and all(v.field in ("alpha_deg", "theta_offset_deg", "a_m", "d_m")
                                  for v in report.rounded)
    ball_in_tip = np.eye(4)
    ball_in_tip[2, 3] = 0.05  # the overlay's ball pose
    independent = _urdf_ball_error_m(urdf, robot, "base_link", "tool0", ball_in_tip)
    # Both are maxima over random samples (1000 and 500 states): near each other.
    assert 0.0 < report.rounding_error_m < 2e-5
    assert abs(independent - report.rounding_error_m) <= 0.1 * report.rounding_error_m
    assert any("round_mdh" in source for source in report.description.sources)
    out = tmp_path / "ur5.yaml"
    assert main(["robot", "import", str(urdf), "--overlay", str(overlay), "--out", str(out),
                 "--base", "base_link", "--tip", "tool0"]) == 0
    printed = capsys.readouterr().out
    assert "MDH values made ideal" in printed and "um from where the URDF puts it" in printed
    assert kinematic_family(load_robot(out)) is KinematicFamily.THREE_PARALLEL


def test_a_7r_urdfs_rounded_numbers_keep_its_closed_form_with_round_mdh(tmp_path):
    from tests.helpers import SEVEN_JOINT_ARMS, overlay_path, seven_joint_urdf

    _, base, tip = SEVEN_JOINT_ARMS["panda"]
    text = seven_joint_urdf("panda").read_text().replace("1.5707963267948966", "1.5708")
    urdf = _write(tmp_path, text, "panda.urdf")
    share = (seven_joint_urdf("panda").parents[4],)  # where package://example-robot-data is
    exact = Robot.from_description(import_urdf(urdf, overlay_path("panda"), base=base, tip=tip,
                                               package_dirs=share))
    with pytest.raises(UnsupportedKinematicsError, match=r"general 7R arm.*'round_mdh: \{\}'"):
        RedundantIK(exact)
    report = import_urdf_report(urdf, _with_rounding(tmp_path, overlay_path("panda")),
                                base=base, tip=tip, package_dirs=share)
    robot = Robot.from_description(report.description)
    assert RedundantIK(robot).family is KinematicFamily.SPHERICAL_SHOULDER
    assert 0.0 < report.rounding_error_m < 2e-5


def _example_urdf(relative: str) -> Path:
    return Path(str(metadata.distribution("example-robot-data").locate_file(
        f"cmeel.prefix/share/example-robot-data/robots/{relative}")))


def test_a_first_overlay_imports_each_arm_as_its_assumptions_say(tmp_path, capsys):
    # UR5 (three leaves: the tip named), the Panda (fingers off the chain, locked) and
    # Unitree's Z1 (its gripper joint on the single leaf's chain: the template says so).
    ur5 = _ur_urdf("ur5")
    text = overlay_template(ur5, tip="tool0")
    path = tmp_path / "ur5.yaml"
    path.write_text(text)
    robot = load_robot(str(ur5), path)
    reference = load_robot("ur5")
    q = np.random.default_rng(4).uniform(-3.0, 3.0, size=(100, 6))
    np.testing.assert_allclose(ball_pose(robot, q)[:, :3, :3], ball_pose(reference, q)[:, :3, :3],
                               atol=1e-12)  # the ball's place differs: the template's is [A]
    np.testing.assert_allclose(robot.mdh_d_m, reference.mdh_d_m, atol=1e-12)
    np.testing.assert_allclose(robot.velocity_limit_rad_s, reference.velocity_limit_rad_s)
    # (to the 6 digits the template writes)
    np.testing.assert_allclose(robot.acceleration_limit_rad_s2,
                               TEMPLATE_ACCELERATION_PER_S * robot.velocity_limit_rad_s, rtol=1e-5)
    np.testing.assert_allclose(robot.jerk_limit_rad_s3,
                               TEMPLATE_JERK_PER_S * robot.acceleration_limit_rad_s2, rtol=1e-5)
    np.testing.assert_allclose(np.degrees(robot.position_upper_rad), 180.0)  # one turn
    assert text.count("[A]") >= 3 and "tip_link: \"tool0\"" in text

    panda_urdf = _example_urdf("panda_description/urdf/panda.urdf")
    path.write_text(overlay_template(panda_urdf, tip="panda_hand_tcp"))
    panda = load_robot(str(panda_urdf), path)
    assert panda.n_joints == 7
    assert RedundantIK(panda).family is KinematicFamily.SPHERICAL_SHOULDER
    assert "panda_finger_joint1" in path.read_text()  # locked

    z1_urdf = _example_urdf("z1_description/urdf/z1.urdf")
    assert "write this again with --tip gripperStator" in overlay_template(z1_urdf)
    assert main(["robot", "overlay", str(z1_urdf), "--tip", "link06", "--out", str(path)]) == 0
    assert "every value in it is an assumption" in capsys.readouterr().out
    z1 = load_robot(str(z1_urdf), path)
    assert kinematic_family(z1) is KinematicFamily.THREE_PARALLEL
    assert "jointGripper" in path.read_text() and z1.joint_names[-1] == "joint6"
    assert main(["robot", "overlay", str(z1_urdf), "--tip", "link06"]) == 0
    assert capsys.readouterr().out == path.read_text()
    with pytest.raises(RobotDescriptionError, match="`throwplan robot overlay .* writes a first"):
        load_robot(str(z1_urdf))


def test_a_tree_without_a_unique_chain_needs_the_tip(tmp_path):
    # ur5_robot.urdf has three leaves (base, ee_link, tool0).
    with pytest.raises(RobotDescriptionError, match=r"leaf links .*name the tip link \(the "
                       r"overlay's tip_link") as info:
        import_urdf(_ur_urdf("ur5"), _overlay("ur5"))
    assert info.value.field == "tip"
    # The overlay names the chain, so load_robot (plan --robot arm.urdf --overlay) takes it.
    overlay = yaml.safe_load(_overlay("ur5").read_text())
    overlay.update(base_link="base_link", tip_link="tool0")
    path = tmp_path / "overlay.yaml"
    path.write_text(yaml.safe_dump(overlay))
    robot = load_robot(str(_ur_urdf("ur5")), path)
    reference = load_robot("ur5")
    q = np.random.default_rng(3).uniform(-3.0, 3.0, size=(100, 6))
    np.testing.assert_array_equal(ball_pose(robot, q), ball_pose(reference, q))
    overlay["tip_link"] = "nowhere"
    path.write_text(yaml.safe_dump(overlay))
    with pytest.raises(RobotDescriptionError, match="tip link 'nowhere' is not defined"):
        load_robot(str(_ur_urdf("ur5")), path)


def test_bad_overlays_are_refused_naming_the_field(tmp_path):
    overlay = yaml.safe_load(_overlay("ur5").read_text())
    del overlay["joints"]["elbow_joint"]
    path = tmp_path / "o.yaml"
    path.write_text(yaml.safe_dump(overlay))
    with pytest.raises(RobotDescriptionError, match=r"missing \['elbow_joint'\]"):
        import_urdf(_ur_urdf("ur5"), path, base="base_link", tip="tool0")
    overlay = yaml.safe_load(_overlay("ur5").read_text())
    overlay["joints"]["elbow_joint"]["jerk_limit_deg_s3"] = -1.0
    path.write_text(yaml.safe_dump(overlay))
    with pytest.raises(RobotDescriptionError, match="jerk_limit_deg_s3"):
        import_urdf(_ur_urdf("ur5"), path, base="base_link", tip="tool0")
    path.write_text("joints: [unclosed")
    with pytest.raises(RobotDescriptionError, match="not valid YAML"):
        import_urdf(_ur_urdf("ur5"), path, base="base_link", tip="tool0")


def test_urdf_without_overlay_is_refused():
    with pytest.raises(RobotDescriptionError, match="needs an overlay") as info:
        load_robot(str(_ur_urdf("ur5")))
    assert info.value.field == "overlay"


def test_import_writes_a_description_that_loads(tmp_path, capsys):
    out = tmp_path / "ur5.yaml"
    assert main(["robot", "import", str(_ur_urdf("ur5")), "--overlay", str(_overlay("ur5")),
                 "--out", str(out), "--base", "base_link", "--tip", "tool0"]) == 0
    assert "three parallel axes" in capsys.readouterr().out
    robot = load_robot(out)
    np.testing.assert_allclose(robot.mdh_d_m, load_robot("ur5").mdh_d_m, atol=1e-15)
    assert math.isclose(robot.release_centre_m[2], 0.089159, abs_tol=1e-12)


def test_disabled_pairs_are_not_checked_and_must_name_boxes():
    from throwplan.collision import collision_model

    robot = load_robot("ur5")
    model = collision_model(robot)
    for first, second in robot.description.disabled_collision_pairs:
        note = model.pair_notes.get((first, second)) or model.pair_notes[(second, first)]
        assert note.startswith("disabled")
    # The column and the gripper, which no SRDF knows, stay checked.
    assert model.pair_notes[("pedestal_1", "upper_arm")] == "checked"
    data = robot.description.model_dump()
    data["disabled_collision_pairs"] = [["upper_arm", "no_such_box"]]
    with pytest.raises(RobotDescriptionError, match="no_such_box"):
        from throwplan.robot import robot_from_mapping

        robot_from_mapping(data)


def _numbers(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def _random_urdf(rng) -> str:
    """A random serial 6R URDF: joint 1 on the base's z axis, the other joints at random
    placements with random axes (now and then parallel or meeting ones), random inertias."""
    links = ['<link name="base"/>']
    joints = []
    for k in range(1, 7):
        if k == 1:
            xyz, rpy, axis = [0.0, 0.0, rng.uniform(0.05, 0.4)], [0.0, 0.0, rng.uniform(-3, 3)], [
                0.0, 0.0, rng.choice([-1.0, 1.0])]
        else:
            special = rng.random() < 0.4
            xyz = ([0.0, rng.uniform(-0.2, 0.2), rng.uniform(0.05, 0.5)] if special
                   else rng.uniform(-0.3, 0.3, 3).tolist())
            rpy = ([0.0, 0.0, 0.0] if special else rng.uniform(-3, 3, 3).tolist())
            axis = (np.eye(3)[rng.integers(3)] * rng.choice([-1.0, 1.0]) if special
                    else rng.normal(size=3))
            axis = (np.asarray(axis) / np.linalg.norm(axis)).tolist()
        parent = "base" if k == 1 else f"link{k - 1}"
        joints.append(
            f'<joint name="j{k}" type="revolute"><parent link="{parent}"/><child link="link{k}"/>'
            f'<origin xyz="{_numbers(xyz)}" rpy="{_numbers(rpy)}"/><axis xyz="{_numbers(axis)}"/>'
            f'<limit lower="-3.1" upper="3.1" effort="{float(rng.uniform(10, 200))!r}" '
            'velocity="3"/>'
            "</joint>")
        # A solid box's moments, which a real body's are (the triangle inequality holds).
        mass, (w, h, l) = float(rng.uniform(0.2, 5)), rng.uniform(0.05, 0.5, 3)
        moments = mass / 12.0 * np.array([h * h + l * l, w * w + l * l, w * w + h * h])
        links.append(
            f'<link name="link{k}"><inertial><origin xyz="{_numbers(rng.uniform(-0.1, 0.1, 3))}"'
            f' rpy="{_numbers(rng.uniform(-3, 3, 3))}"/>'
            f'<mass value="{mass!r}"/><inertia ixx="{float(moments[0])!r}"'
            f' ixy="0" ixz="0" iyy="{float(moments[1])!r}" iyz="0" izz="{float(moments[2])!r}"/>'
            "</inertial></link>")
    return f'<robot name="random">{"".join(links)}{"".join(joints)}</robot>'


def test_random_urdf_chains_import_exactly(tmp_path):
    # The MDH fitting on 30 random chains (general, parallel and meeting axes): FK of the
    # ball, its Jacobian and RNEA equal Pinocchio's model of the same URDF.
    rng = np.random.default_rng(20)
    overlay = {"name": "random", "transform_ball_to_tip": {"translation_m": [0.01, 0.02, 0.05],
                                                           "rpy_deg": [10.0, 20.0, 30.0]},
               "joints": {f"j{k}": {"acceleration_limit_deg_s2": 500.0,
                                    "jerk_limit_deg_s3": 10000.0,
                                    "acceleration_command_limit_rad_s2": 8.0}
                          for k in range(1, 7)}}
    overlay_path = tmp_path / "overlay.yaml"
    overlay_path.write_text(yaml.safe_dump(overlay))
    ball_in_tip = np.eye(4)
    from throwplan.robot.description import Pose

    ball_in_tip = Pose(**overlay["transform_ball_to_tip"]).matrix()
    for case in range(30):
        text = _random_urdf(rng)
        urdf = _write(tmp_path, text, f"random{case}.urdf")
        robot = Robot.from_description(import_urdf(urdf, overlay_path))
        model = pin.buildModelFromXML(text)
        model.gravity.linear = GRAVITY
        data = model.createData()
        tip = model.getFrameId("link6")
        q, qd, qdd = _states(robot, 50, seed=case)
        tau = inverse_dynamics(robot, q, qd, qdd, GRAVITY)
        poses, jacobians = ball_pose(robot, q), ball_jacobian(robot, q)
        for k in range(50):
            pin.forwardKinematics(model, data, q[k])
            pin.updateFramePlacements(model, data)
            expected = data.oMf[tip].homogeneous @ ball_in_tip
            assert np.abs(poses[k] - expected).max() < FK_TOL, case
            pin.computeJointJacobians(model, data, q[k])
            j_tip = pin.getFrameJacobian(model, data, tip, pin.LOCAL_WORLD_ALIGNED)
            lever = expected[:3, 3] - data.oMf[tip].translation
            linear = j_tip[:3] + np.cross(j_tip[3:].T, lever).T
            assert np.abs(jacobians[k] - np.vstack([linear, j_tip[3:]])).max() < JACOBIAN_TOL
            assert np.abs(tau[k] - pin.rnea(model, data, q[k], qd[k], qdd[k])).max() < RNEA_TOL


def test_visual_meshes_sit_where_pinocchios_visual_model_puts_them_on_100_states(arm):
    name, robot, (model, data) = arm
    share = Path(str(metadata.distribution("example-robot-data").locate_file(
        "cmeel.prefix/share")))
    geometry = pin.buildGeomFromUrdf(model, str(_ur_urdf(name)), pin.GeometryType.VISUAL,
                                     package_dirs=[str(share)])
    geometry_data = geometry.createData()
    visuals = robot.description.visual_meshes
    assert [Path(v.mesh).name for v in visuals] == [
        Path(g.meshPath).name for g in geometry.geometryObjects]
    q, _, _ = _states(robot, 100, seed=4)
    frames = np.concatenate([np.broadcast_to(np.eye(4), (100, 1, 4, 4)),
                             link_frames(robot, q)], axis=1)
    worst = 0.0
    for k in range(100):
        pin.forwardKinematics(model, data, q[k])
        pin.updateFramePlacements(model, data)
        pin.updateGeometryPlacements(model, data, geometry, geometry_data)
        to_base = np.linalg.inv(data.oMf[model.getFrameId("base_link")].homogeneous)
        for visual, placement in zip(visuals, geometry_data.oMg):
            ours = frames[k, visual.link] @ visual.pose.matrix()
            worst = max(worst, np.abs(ours - to_base @ placement.homogeneous).max())
    assert worst < FK_TOL
