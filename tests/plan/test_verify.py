"""check_plan's inputs: a plan file's mapping, or the ThrowPlan itself, checked alike."""

import numpy as np
import pytest

from throwplan.errors import InputError
from throwplan.plan import plan_throw
from throwplan.plan.io import read_plan_json, write_plan_json
from throwplan.plan.verify import check_plan
from throwplan.robot import load_robot


@pytest.mark.parametrize("name, target", [("powercube6", [1.0, 1.0, -1.0]),
                                          ("ur5", [1.2, -0.4, -0.3])])
def test_a_throwplan_checks_as_its_plan_file_does(tmp_path, name, target):
    # The file's mapping is what the check reads either way (the plan's own objects are not
    # trusted): the two reports agree to the bit.
    plan = plan_throw(load_robot(name), target)
    assert plan.found
    write_plan_json(plan, tmp_path / "plan.json")
    from_file = check_plan(read_plan_json(tmp_path / "plan.json"))
    direct = check_plan(plan)
    assert direct.passed and from_file.passed
    assert direct.worst_margins == from_file.worst_margins
    assert direct.landing_error_m == from_file.landing_error_m
    assert direct.inconsistencies == from_file.inconsistencies == ()
    np.testing.assert_equal(direct.sample_mismatch, from_file.sample_mismatch)


@pytest.mark.parametrize("data", [42, "plan.json", [1, 2], None])
def test_anything_else_is_refused_naming_what_is_allowed(data):
    with pytest.raises(InputError, match="takes a plan file's mapping") as info:
        check_plan(data)
    assert info.value.field == "data" and info.value.allowed == "dict or ThrowPlan"
