"""The URScript program: parsed and replayed, its setpoints are the plan's samples and the
gripper output fires at the sample of the release instant less the gripper delay."""

import math
import re

import numpy as np
import pytest

from throwplan.cli import main
from throwplan.errors import InputError, UnsupportedKinematicsError
from throwplan.plan import plan_throw
from throwplan.plan.urscript import URScriptOptions, urscript_program
from throwplan.robot import load_robot

TARGET = [0.84, -0.19, -0.97]
_NUMBER = r"-?\d+(?:\.\d*)?(?:e-?\d+)?"
_SERVOJ = re.compile(rf"^  servoj\(\[([^\]]*)\], 0, 0, ({_NUMBER}), ({_NUMBER}), ({_NUMBER})\)$")
_OUTPUT = re.compile(r"^  set_standard_digital_out\((\d), (True|False)\)$")


@pytest.fixture(scope="module")
def plan():
    result = plan_throw(load_robot("ur5"), TARGET)
    assert result.found
    return result


def _replay(text):
    """What a controller would do with the program: the servoj setpoints and their times,
    and after which servoj each output is switched."""
    t, q, outputs = 0.0, [], []
    times = []
    for line in text.splitlines():
        servo = _SERVOJ.match(line)
        if servo:
            q.append([float(v) for v in servo.group(1).split(",")])
            # Sample k is commanded when the previous call returns: t_k = sum of steps before.
            times.append(t)
            t += float(servo.group(2))
            lookahead, gain = float(servo.group(3)), float(servo.group(4))
            assert 0.03 <= lookahead <= 0.2 and 100 <= gain <= 2000
            continue
        output = _OUTPUT.match(line)
        if output:
            outputs.append((len(q) - 1, int(output.group(1)), output.group(2) == "True"))
    return np.array(times), np.array(q), outputs


@pytest.mark.parametrize("rate_hz, delay_ms", [(125.0, 0.0), (500.0, 0.0), (125.0, 30.0),
                                               (500.0, 12.5)])
def test_setpoints_are_the_plans_samples_and_the_release_fires_on_time(plan, rate_hz, delay_ms):
    program = urscript_program(plan, URScriptOptions(rate_hz=rate_hz, gripper_delay_ms=delay_ms,
                                                     gripper_output=3))
    times, q, outputs = _replay(program.text)
    dt = 1.0 / rate_hz
    # Every cycle one setpoint, the last one the rest state at H_s.
    assert np.allclose(np.diff(times)[:-1], dt)
    expected = plan.spline.sample(times)[0][0]
    assert np.abs(q - expected).max() < 1e-12
    np.testing.assert_allclose(q[-1], plan.spline.sample(np.array(
        [float(plan.spline.duration_s[0])]))[0][0, 0], atol=1e-12)
    # The plan's own trajectory at the same instants (its 1 kHz samples, interpolated).
    tr = plan.trajectory
    for j in range(6):
        assert np.abs(np.interp(times, tr.t_s, tr.q_rad[:, j]) - q[:, j]).max() < 1e-5
    assert outputs == [(program.release_sample, 3, False)]
    fire_s = (program.release_sample + 1) * dt  # when the servoj before it returns
    assert abs(fire_s - dt - (plan.release.t_s - delay_ms / 1000.0)) <= dt / 2 + 1e-12


def test_movej_goes_to_the_first_sample_and_the_program_ends(plan):
    text = urscript_program(plan).text
    first = re.search(r"movej\(\[([^\]]*)\]", text).group(1)
    np.testing.assert_allclose([float(v) for v in first.split(",")], plan.trajectory.q_rad[0],
                               atol=1e-12)
    assert text.rstrip().endswith("end\nthrowplan_throw()")
    assert text.count("def ") == 1 and "stopj" in text


def test_bad_options_name_the_field(plan):
    for kwargs, field in (({"rate_hz": 250.0}, "rate_hz"), ({"lookahead_time_s": 0.01},
                          "lookahead_time_s"), ({"gain": 5000.0}, "gain"),
                          ({"gripper_output": 9}, "gripper_output"),
                          ({"gripper_delay_ms": math.nan}, "gripper_delay_ms")):
        with pytest.raises(InputError) as info:
            URScriptOptions(**kwargs)
        assert info.value.field == field
    with pytest.raises(InputError, match="exceeds the release time"):
        urscript_program(plan, URScriptOptions(gripper_delay_ms=999.0))


def test_only_ur_arms_get_urscript():
    plan = plan_throw(load_robot("powercube6"), [1.0, 1.0, -1.0])
    with pytest.raises(UnsupportedKinematicsError, match="Universal Robots"):
        urscript_program(plan)


def test_cli_writes_the_program(tmp_path, capsys):
    out = tmp_path / "throw.script"
    code = main(["plan", "--robot", "ur5", "--target", *map(str, TARGET), "--urscript", str(out),
                 "--ur-rate", "500", "--gripper-delay-ms", "10", "--gripper-output", "2"])
    assert code == 0 and out.exists()
    times, q, outputs = _replay(out.read_text())
    assert outputs and outputs[0][1] == 2
    assert main(["plan", "--robot", "ur5", "--urscript", str(out), "--ur-rate", "250"]) == 2
    assert "Traceback" not in capsys.readouterr().err


def test_a_cycle_streams_from_its_start_and_releases_after_the_approach():
    pytest.importorskip("ruckig")
    from throwplan import JointMotion
    from throwplan.plan.cycle import JointState, plan_cycle

    robot = load_robot("ur5")
    start = JointState(np.radians([20.0, -100.0, 60.0, -90.0, 0.0, 0.0]))
    cycle = plan_cycle(robot, TARGET, start, start)
    assert cycle.found
    motion = JointMotion.of_cycle(cycle)
    program = urscript_program(cycle.throw, URScriptOptions(gripper_delay_ms=16.0), motion)
    times, q, outputs = _replay(program.text)
    dt = 1.0 / 125.0
    assert abs(times[-1] - cycle.cycle_time_s) <= dt  # the last, shorter cycle: the rest
    np.testing.assert_allclose(q[0], start.q_rad, atol=1e-12)
    # The setpoints against the cycle's own 1 kHz samples, interpolated.
    s = cycle.samples
    exact = program.t_s  # the instants each setpoint is for
    for j in range(6):
        assert np.abs(np.interp(exact, s.t_s, s.q_rad[:, j]) - q[:, j]).max() < 1e-5
    release = cycle.segments[1].t_start_s + cycle.throw.release.t_s
    fire_s = (program.release_sample + 1) * dt
    assert outputs == [(program.release_sample, 0, False)]
    assert abs(fire_s - dt - (release - 0.016)) <= dt / 2 + 1e-12
    moving = JointMotion(motion.t_s, motion.q_rad, motion.qd_rad_s + 0.1, motion.qdd_rad_s2,
                         motion.throw_start_s)
    with pytest.raises(InputError, match="from rest"):
        urscript_program(cycle.throw, None, moving)
