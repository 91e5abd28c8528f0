"""The plan file's text: what json.dumps writes, one line per section."""

import json
import math

import numpy as np
import pytest

from throwplan.plan import plan_throw
from throwplan.plan.io import plan_file_text, plan_to_dict, read_plan, write_plan_json
from throwplan.robot import load_robot


@pytest.fixture(scope="module")
def plan():
    return plan_throw(load_robot("powercube6"))


def test_plan_file_text_reads_back_as_the_plans_mapping_number_for_number(plan):
    data = plan_to_dict(plan)
    text = plan_file_text(data)
    assert json.loads(text) == json.loads(json.dumps(data))
    # One line per section between the braces: a reader can still find its way.
    assert text.count("\n") == len(data) + 2 and text.endswith("}\n")


def test_plan_file_text_keeps_what_json_writes_for_non_finite_numbers():
    data = {"a": [1.0, math.inf, -math.inf], "b": {"c": math.nan}, "d": None}
    back = json.loads(plan_file_text(data))
    assert back["a"] == [1.0, math.inf, -math.inf] and math.isnan(back["b"]["c"])
    assert back["d"] is None


def test_a_written_plan_file_reads_back_as_the_same_throw(plan, tmp_path):
    path = tmp_path / "plan.json"
    write_plan_json(plan, path)
    again = read_plan(path)
    assert np.array_equal(np.asarray(again.h), np.asarray(plan.h))
    assert again.objective.total == plan.objective.total


def test_the_array_mapping_is_the_list_mapping_in_json_and_its_description_is_the_robots():
    orjson = pytest.importorskip("orjson")
    robot = load_robot("ur5")
    plans = [plan_throw(robot, target) for target in ([0.9, 0.5, -0.3], [1.0, -0.4, -0.5])]
    for plan in plans:
        listed, arrayed = plan_to_dict(plan), plan_to_dict(plan, arrays=True)
        assert orjson.loads(orjson.dumps(arrayed, option=orjson.OPT_SERIALIZE_NUMPY)) == \
            json.loads(json.dumps(listed))
        assert arrayed["robot"]["description"] is robot.description_mapping
        assert arrayed["robot"]["description"] == robot.description.model_dump()
    # Editing a list mapping leaves the robot's shared one as it was.
    plan_to_dict(plans[0])["robot"]["description"]["joints"][0]["mdh"]["a_m"] = 99.0
    assert robot.description_mapping == robot.description.model_dump()
