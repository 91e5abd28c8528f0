"""A plan thrown in MuJoCo: it lands where planned, the weld lets go at the commanded step,
the gripper delay moves the release, and bad input is refused."""

import json

import numpy as np
import pytest

from throwplan.cli import main
from throwplan.errors import InputError
from throwplan.plan import plan_throw
from throwplan.plan.io import write_plan_json
from throwplan.robot import load_robot
from throwplan.sim import MujocoThrowOptions, simulate_in_mujoco

pytest.importorskip("mujoco")


@pytest.fixture(scope="module")
def plans():
    return {name: plan_throw(load_robot(name), target) for name, target in
            (("powercube6", [1.0, 1.0, -1.0]), ("ur5", [1.0, -0.3, -0.6]))}


@pytest.mark.parametrize("name", ["powercube6", "ur5"])
def test_the_ball_lands_where_planned_and_touches_no_link(plans, name):
    plan = plans[name]
    result = simulate_in_mujoco(plan)
    # The release can only happen at a whole step (1 ms), the ball's 57 g are not in the
    # feedforward: a few mm at most.
    assert result.landing_error_m < 5e-3
    assert result.contacts_after_release == ()
    assert abs(result.release_t_s - plan.release.t_s) <= 1e-3 / 2 + 1e-9
    assert np.all(result.peak_torque_nm <= result.torque_limit_nm)
    assert np.all(result.max_tracking_error_rad < 5e-3)


def test_the_gripper_delay_moves_the_release_by_itself(plans):
    plan = plans["powercube6"]
    late = simulate_in_mujoco(plan, MujocoThrowOptions(gripper_delay_ms=20.0))
    assert abs(late.release_t_s - (plan.release.t_s + 0.020)) <= 1e-3 / 2 + 1e-9
    assert late.landing_error_m > simulate_in_mujoco(plan).landing_error_m


def test_bad_input_is_refused(plans, tmp_path, capsys):
    with pytest.raises(InputError) as info:
        MujocoThrowOptions(gripper_delay_ms=-1.0)
    assert info.value.field == "gripper_delay_ms"
    with pytest.raises(InputError) as info:
        MujocoThrowOptions(timestep_s=0.01)
    assert info.value.field == "timestep_s"
    out_of_reach = plan_throw(load_robot("powercube6"), [20.0, 0.0, 0.0])
    assert not out_of_reach.found
    with pytest.raises(InputError, match="only a found plan"):
        simulate_in_mujoco(out_of_reach)
    path = tmp_path / "plan.json"
    write_plan_json(plans["ur5"], path)
    assert main(["simulate", str(path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["landing_error_m"] < 5e-3
    (tmp_path / "bad.json").write_bytes(b"\x00\xff garbage")
    assert main(["simulate", str(tmp_path / "bad.json")]) == 2
    assert "Traceback" not in capsys.readouterr().err
