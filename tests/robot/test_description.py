"""Validation of robot description files: every malformed input gives a clear error."""

import math

import pytest
import yaml

from throwplan.errors import InputError, RobotDescriptionError
from throwplan.robot import builtin_robot_names, load_robot, robot_from_mapping, robot_from_yaml
from tests.helpers import default_description_mapping


def _error_for(mutate):
    data = default_description_mapping()
    mutate(data)
    with pytest.raises(RobotDescriptionError) as info:
        robot_from_mapping(data, source="'test.yaml'")
    return str(info.value)


def test_builtin_is_listed_and_loads():
    assert "powercube6" in builtin_robot_names()
    assert load_robot("powercube6").name == "powercube6"


def test_round_trip_through_yaml_text():
    data = default_description_mapping()
    robot = robot_from_yaml(yaml.safe_dump(data))
    assert robot.description == load_robot().description


def test_missing_field_is_named():
    message = _error_for(lambda d: d["joints"][2].pop("velocity_limit_deg_s"))
    assert "joints[3].velocity_limit_deg_s" in message
    assert "Field required" in message
    assert "'test.yaml'" in message


def test_wrong_type_is_named_with_value():
    message = _error_for(lambda d: d["joints"][0]["mdh"].__setitem__("d_m", "tall"))
    assert "joints[1].mdh.d_m" in message and "'tall'" in message
    assert "valid number" in message


def test_negative_limit_is_named_with_bound():
    message = _error_for(lambda d: d["joints"][4].__setitem__("acceleration_limit_deg_s2", -5.0))
    assert "joints[5].acceleration_limit_deg_s2" in message and "-5.0" in message
    assert "greater than 0" in message


def test_min_above_max_is_rejected():
    message = _error_for(lambda d: d["joints"][1].__setitem__("position_limits_deg", [60.0, -240.0]))
    assert "joints[2].position_limits_deg" in message
    assert "min 60.0 must be smaller than max -240.0" in message


def test_two_turns_of_range_take_a_urdfs_round_off_and_no_more():
    # UR3's URDF limits, +-6.28318530718 rad: 4.7e-11 deg over two turns, accepted, with
    # two 2 pi shifts per joint as for exactly two turns; 1e-3 deg over is refused.
    from throwplan.kinematics.ik_common import shift_counts

    data = default_description_mapping()
    limit = math.degrees(6.28318530718)
    data["joints"][0]["position_limits_deg"] = [-limit, limit]
    robot = robot_from_mapping(data)
    assert shift_counts(robot)[0] == 2
    message = _error_for(lambda d: d["joints"][0].__setitem__("position_limits_deg",
                                                              [-360.0005, 360.0005]))
    assert "joints[1].position_limits_deg" in message and "exceeds the supported 720 deg" in message
    assert "position_limits_deg)" in message


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_is_rejected(bad):
    message = _error_for(lambda d: d["joints"][3]["motor"].__setitem__("k_b_a_s_per_rad", bad))
    assert "joints[4].motor.k_b_a_s_per_rad" in message
    assert "finite" in message


@pytest.mark.parametrize("path, value", [
    (("joints", 2, "mdh", "a_m"), 1e300),  # overflowed the kinematics before
    (("joints", 0, "mdh", "d_m"), -1001.0),
    (("transform_ball_to_flange", "translation_m", 2), 1e300),
    (("release_centre_m", 0), 1e300),
    (("joints", 1, "link", "com_m", 0), 2000.0),
])
def test_lengths_beyond_a_kilometre_are_refused_naming_the_field(path, value):
    def set_to(number):
        def mutate(data):
            node = data
            for key in path[:-1]:
                node = node[key]
            node[path[-1]] = number
        return mutate

    message = _error_for(set_to(value))
    spelled = "".join(f"[{k + 1}]" if isinstance(k, int) else f".{k}" for k in path)[1:]
    assert spelled in message and "1000" in message, message
    data = default_description_mapping()  # a kilometre itself is a length
    set_to(math.copysign(1000.0, value))(data)
    robot_from_mapping(data, source="'test.yaml'")


def test_unknown_field_is_rejected():
    message = _error_for(lambda d: d["joints"][0].__setitem__("velocity_limit_rad_s", 2.0))
    assert "joints[1].velocity_limit_rad_s" in message and "Extra inputs" in message


def test_wrong_joint_count():
    message = _error_for(lambda d: d["joints"].pop())
    assert "joints" in message and "at least 6" in message


def test_unphysical_inertia():
    message = _error_for(
        lambda d: d["joints"][1]["link"].__setitem__("inertia_kg_m2", [1.0, 1.0, 5.0, 0, 0, 0])
    )
    assert "triangle inequality" in message


def test_motor_on_two_supplies():
    message = _error_for(lambda d: d["power_supplies"][1]["motors"].append(1))
    assert "motor 1 is fed by both" in message


def test_motor_on_no_supply():
    message = _error_for(lambda d: d["power_supplies"][1]["motors"].remove(6))
    assert "motors [6] are fed by no power supply" in message


def test_invalid_yaml_and_non_mapping():
    with pytest.raises(RobotDescriptionError, match="not valid YAML"):
        robot_from_yaml("joints: [1, 2", source="x")
    with pytest.raises(RobotDescriptionError, match="must be a mapping"):
        robot_from_yaml("- 1\n- 2\n")


def test_unknown_robot_name():
    with pytest.raises(InputError, match="neither a built-in robot"):
        load_robot("no-such-robot")


def test_file_path_loading(tmp_path):
    path = tmp_path / "arm.yaml"
    path.write_text(yaml.safe_dump(default_description_mapping()))
    assert load_robot(path).name == "powercube6"
    path.write_text("name: 3\n")
    with pytest.raises(RobotDescriptionError, match=str(path)):
        load_robot(path)
