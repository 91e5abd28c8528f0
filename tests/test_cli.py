"""The command line: the README's main command, exit codes, files, and the check."""

import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from throwplan.cli import EXIT_BAD_INPUT, EXIT_INFEASIBLE, EXIT_OK, main

README = Path(__file__).parent.parent / "README.md"


def _readme_commands():
    blocks = re.findall(r"```bash\n(.*?)```", README.read_text(), flags=re.S)
    return [line.strip() for block in blocks for line in block.splitlines() if line.strip()]


def test_readme_has_exactly_two_setup_commands():
    setup = [c for c in _readme_commands() if c.startswith("python -m pip install")]
    assert len(setup) == 2
    assert any("pytest" in c for c in setup)
    ci = (README.parent / ".ci" / "run").read_text()
    test_command = next(c for c in setup if "pytest" in c)
    assert test_command in ci


def test_readme_main_command_runs(tmp_path):
    main_command = next(c for c in _readme_commands()
                        if c.startswith("python -m pip install") and "pytest" not in c)
    job = main_command.split("&&", 1)[1].strip()
    argv = shlex.split(job)
    assert argv[0] == "throwplan"
    result = subprocess.run([sys.executable, "-m", "throwplan.cli", *argv[1:]], cwd=tmp_path,
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == EXIT_OK, result.stderr
    assert "optimal" in result.stdout


def test_plan_writes_files_and_check_passes(tmp_path, capsys):
    out = tmp_path / "plan.json"
    code = main(["plan", "--target", "1.0", "0.5", "-0.5", "--out", str(out), "--csv",
                 str(tmp_path / "t.csv"), "--ros", str(tmp_path / "t.yaml"), "--rate", "500"])
    assert code == EXIT_OK
    data = json.loads(out.read_text())
    assert data["schema"] == "throwplan.plan/1" and data["status"] == "optimal"
    assert len(data["trajectory"]["t"]) == len((tmp_path / "t.csv").read_text().splitlines()) - 1
    assert "time_from_start" in (tmp_path / "t.yaml").read_text()
    capsys.readouterr()
    assert main(["check", str(out)]) == EXIT_OK
    assert "PASSED" in capsys.readouterr().out


def test_json_summary(capsys):
    assert main(["plan", "--json", "--seed", "1"]) == EXIT_OK
    summary = json.loads(capsys.readouterr().out)
    assert summary["status"] == "optimal" and summary["target"] == [1.0, 1.0, -1.0]
    assert set(summary["h"]) == {"theta_rad", "phi_rad", "radius_m", "gamma_rad",
                                 "omega_rad_s", "flight_time_s", "duration_s",
                                 "deceleration_ratio"}


def test_check_detects_a_tampered_plan(tmp_path, capsys):
    out = tmp_path / "plan.json"
    assert main(["plan", "--out", str(out)]) == EXIT_OK
    data = json.loads(out.read_text())
    for joint in data["robot"]["description"]["joints"]:
        joint["velocity_limit_deg_s"] = 10.0
    out.write_text(json.dumps(data))
    capsys.readouterr()
    assert main(["check", str(out)]) == EXIT_INFEASIBLE
    assert "VIOLATED" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [
    ["plan", "--target", "1", "nan", "0"],
    ["plan", "--target", "1", "x", "0"],
    ["plan", "--target", "1", "inf", "0"],
    ["plan", "--seed", "-1"],
    ["plan", "--rate", "0"],
    ["plan", "--robot", "nope"],
    ["plan", "--weights", "1", "2", "-3"],
])
def test_bad_input_exits_2_without_traceback(argv, capsys):
    try:
        code = main(argv)
    except SystemExit as exit_:
        code = exit_.code
    assert code == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "Traceback" not in err and "error" in err


def test_unreachable_target_exits_3_naming_partial_solution(capsys):
    assert main(["plan", "--target", "5", "0", "0"]) == EXIT_INFEASIBLE
    err = capsys.readouterr().err
    assert "no feasible throw" in err and "closest partial solution h =" in err and "fails" in err


def test_check_of_bad_files(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert main(["check", str(bad)]) == EXIT_BAD_INPUT
    bad.write_text(json.dumps({"schema": "other"}))
    assert main(["check", str(bad)]) == EXIT_BAD_INPUT
    assert main(["check", str(tmp_path / "missing.json")]) == EXIT_BAD_INPUT
    assert "Traceback" not in capsys.readouterr().err


def test_unwritable_output_is_bad_input(tmp_path, capsys):
    assert main(["plan", "--out", str(tmp_path / "no" / "such" / "dir.json")]) == EXIT_BAD_INPUT
    assert "does not exist" in capsys.readouterr().err


def test_info(capsys):
    assert main(["info"]) == EXIT_OK
    assert "distinct IK solutions within limits" in capsys.readouterr().out


def test_plot_is_written(tmp_path):
    out = tmp_path / "plan.png"
    assert main(["plan", "--plot", str(out)]) == EXIT_OK
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_kb_commands(tmp_path, capsys):
    kb = tmp_path / "kb.sqlite"
    region = ["0.95", "-0.1", "-0.6", "1.05", "0.1", "-0.6"]
    assert main(["kb", "build", str(kb), "--region", *region, "--spacing", "0.1"]) == EXIT_OK
    assert "planned 6 targets" in capsys.readouterr().out
    assert main(["kb", "info", str(kb), "--json"]) == EXIT_OK
    info = json.loads(capsys.readouterr().out)
    assert info["counts"]["rows"] == 6 and info["build"]["spacing"] == 0.1
    assert main(["kb", "plot", str(kb), "--out", str(tmp_path / "kb.png")]) == EXIT_OK
    assert (tmp_path / "kb.png").read_bytes()[:4] == b"\x89PNG"
    capsys.readouterr()
    assert main(["plan", "--kb", str(kb), "--target", "1.0", "0.02", "-0.6"]) == EXIT_OK
    out = capsys.readouterr().out
    assert ("repaired from the stored solution" in out or "solved by SQP from the stored"
            in out or "as warm starts" in out)
    assert main(["plan", "--kb", str(kb), "--weights", "1", "2", "3"]) == EXIT_BAD_INPUT
    assert "built for another weights" in capsys.readouterr().err
    assert main(["kb", "info", str(tmp_path / "none.sqlite")]) == EXIT_BAD_INPUT
    assert main(["kb", "build", str(tmp_path / "far.sqlite"), "--region", "20", "0", "0", "21",
                 "1", "0", "--spacing", "0.5"]) == EXIT_BAD_INPUT
    assert "outside the reach of 'powercube6'" in capsys.readouterr().err
    assert main(["kb", "build", str(kb), "--region", *region, "--spacing", "0.1",
                 "--address", "auto"]) == EXIT_BAD_INPUT
    assert "needs executor 'ray'" in capsys.readouterr().err


def test_table_commands(tmp_path, capsys):
    table = tmp_path / "table.json"
    assert main(["table", "build", str(table), "--spacing", "1.0", "--azimuth", "0"]) == EXIT_OK
    captured = capsys.readouterr()
    assert "planning 9 cells twice" in captured.err and "18 of 18 plans" in captured.err
    assert "layers at 0 deg" in captured.err
    assert f"wrote {table}" in captured.out and json.loads(table.read_text())["found"]
    polished = tmp_path / "polished.json"
    assert main(["table", "build", str(polished), "--spacing", "1.0", "--azimuth", "0",
                 "--polish"]) == EXIT_OK
    captured = capsys.readouterr()
    assert "polishing the" in captured.err and " polished, " in captured.out
    assert json.loads(polished.read_text())["provenance"]["polish"]["cells"] >= 1
    assert main(["plan", "--table", str(table), "--target", "1.0", "0.5", "-0.2"]) == EXIT_OK
    capsys.readouterr()
    # The built-in arm's own table, unasked: the summary counts its starts.
    assert main(["plan"]) == EXIT_OK
    assert "warm starts)" in capsys.readouterr().out
    # Another problem's table, a file that is none, and a table beside --kb: refused.
    assert main(["plan", "--table", str(table), "--weights", "1", "2", "3"]) == EXIT_BAD_INPUT
    assert "built for another problem" in capsys.readouterr().err
    noise = tmp_path / "noise.json"
    noise.write_bytes(bytes(range(256)))
    assert main(["plan", "--table", str(noise)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "azimuth table" in err and "Traceback" not in err
    assert main(["plan", "--table", str(table), "--kb", str(tmp_path / "kb.sqlite")]) == (
        EXIT_BAD_INPUT)
    assert "drop --table" in capsys.readouterr().err
    assert main(["plan", "--table", str(table), "--ball", "tennis"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "the ball's drag" in err and "Traceback" not in err
    for bad in (["--spacing", "0"], ["--azimuth", "200"], ["--azimuth", "nan"]):
        assert main(["table", "build", str(tmp_path / "t.json"), *bad]) == EXIT_BAD_INPUT
        assert "Traceback" not in capsys.readouterr().err
    assert not (tmp_path / "t.json").exists()


def test_track_command(tmp_path, capsys):
    out = tmp_path / "plan.json"
    assert main(["plan", "--out", str(out)]) == EXIT_OK
    capsys.readouterr()
    code = main(["track", str(out), "--friction", "0.2", "0.1", "--plot", str(tmp_path / "t.png"),
                 "--gains", str(tmp_path / "g.json"), "--json"])
    assert code == EXIT_OK
    summary = json.loads(capsys.readouterr().out)
    assert len(summary["joints"]) == 6 and summary["landing_error_m"] < 0.02
    assert all(j["worst_position_error_after_0_1_s_rad"] < 0.05 for j in summary["joints"])
    assert json.loads((tmp_path / "g.json").read_text())["design"] == "discrete"
    assert (tmp_path / "t.png").read_bytes()[:4] == b"\x89PNG"


def test_readme_scene_example_loads(tmp_path):
    import throwplan as tp

    block = re.search(r"```yaml\n(.*?)```", README.read_text(), flags=re.S).group(1)
    (tmp_path / "cell.yaml").write_text(block)
    scene = tp.load_scene(tmp_path / "cell.yaml")
    assert [o.name for o in scene.obstacles] == ["floor", "table"]
    (tmp_path / "twice.yaml").write_text(block.replace("name: table", "name: floor"))
    with pytest.raises(tp.InputError, match="repeated: \\['floor'\\]"):
        tp.load_scene(tmp_path / "twice.yaml")


def test_track_names_its_rate_and_units_and_says_what_it_wrote(tmp_path, capsys):
    plan = tmp_path / "plan.json"
    assert main(["plan", "--rate", "200", "--out", str(plan)]) == EXIT_OK
    for design, header, key in (("discrete", "rho/period", "contraction_per_period"),
                                ("continuous", "alpha [1/s]", "decay_rate_1_s")):
        capsys.readouterr()
        png = tmp_path / f"{design}.png"
        assert main(["track", str(plan), "--design", design, "--plot", str(png)]) == EXIT_OK
        out = capsys.readouterr().out
        assert header in out and f"wrote {png}" in out and png.exists()
        for unit in ("[rad]", "[rad/s]", "[rad/s^2]"):
            assert unit in out
        assert main(["track", str(plan), "--design", design, "--json"]) == EXIT_OK
        joint = json.loads(capsys.readouterr().out)["joints"][0]
        assert key in joint and "u_max_rad_s2" in joint


def test_info_solves_a_general_arm_and_plan_plans_it(tmp_path, capsys):
    import yaml

    from tests.helpers import default_description_mapping

    data = default_description_mapping()
    data["joints"][4]["mdh"]["d_m"] = 0.05  # the wrist 5 cm off its axis
    path = tmp_path / "offset_wrist.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["info", "--robot", str(path)]) == EXIT_OK
    out = capsys.readouterr().out
    assert "kinematics: general 6R (solved by elimination)" in out
    assert re.search(r" [1-9]\d* distinct IK solutions within limits", out)
    out_file = tmp_path / "plan.json"
    assert main(["plan", "--robot", str(path), "--out", str(out_file)]) == EXIT_OK
    assert ": optimal" in capsys.readouterr().out
    assert main(["check", str(out_file)]) == EXIT_OK


def test_the_installed_command_runs_main_and_leaves_its_files_whole(tmp_path):
    from importlib.metadata import entry_points

    (command,) = [e for e in entry_points(group="console_scripts") if e.name == "throwplan"]
    assert command.value == "throwplan.cli:console"
    # The console freezes the heap before exiting: the plan file it wrote is complete and
    # its exit status is main()'s, for a good command and a bad one.
    out = tmp_path / "plan.json"
    run = [sys.executable, "-c", "import sys; from throwplan.cli import console; "
           "sys.argv[0] = 'throwplan'; console()"]
    done = subprocess.run([*run, "plan", "--out", str(out)], capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == EXIT_OK, done.stderr
    assert json.loads(out.read_text())["status"] == "optimal"
    bad = subprocess.run([*run, "plan", "--target", "1", "x", "0"], capture_output=True,
                         text=True, timeout=600)
    assert bad.returncode == EXIT_BAD_INPUT and "Traceback" not in bad.stderr


def test_info_samples_a_pose_within_the_limits_of_an_arm_the_default_sample_leaves(
        tmp_path, capsys):
    # The 6R sample's joint 2 at -60 deg is outside [0, 170] deg (Unitree's Z1 has that
    # range): info samples the middle of the ranges instead of showing no IK solution.
    import yaml

    from tests.helpers import default_description_mapping

    data = default_description_mapping()
    data["joints"][1]["position_limits_deg"] = [0.0, 170.0]
    path = tmp_path / "narrow_shoulder.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["info", "--robot", str(path)]) == EXIT_OK
    out = capsys.readouterr().out
    sample = re.search(r"sample ball pose from q = \[(.*)\] deg", out).group(1)
    assert 0.0 <= float(sample.split(",")[1]) <= 170.0
    assert re.search(r" [1-9]\d* distinct IK solutions within limits", out)


def test_info_names_near_ideal_values_when_the_arm_has_no_closed_form(tmp_path, capsys):
    # The wrist 2 um off its axis, as a URDF's rounded numbers can leave it: a general 6R
    # arm, and info points at the overlay's round_mdh; 5 cm off, no such note.
    import yaml

    from tests.helpers import default_description_mapping

    for offset_m, noted in ((2e-6, True), (0.05, False)):
        data = default_description_mapping()
        data["joints"][4]["mdh"]["d_m"] = offset_m
        path = tmp_path / "offset_wrist.yaml"
        path.write_text(yaml.safe_dump(data))
        assert main(["info", "--robot", str(path)]) == EXIT_OK
        out = capsys.readouterr().out
        assert "kinematics: general 6R" in out
        assert ("row 5 d_m = 2e-06" in out and "'round_mdh: {}'" in out) is noted
        # The elimination degenerates 2 um from the spherical wrist; the planner's seeded
        # IK then solves the sample, each solution shown once.
        assert ("the elimination (GeneralIK) fails here" in out) is noted
        assert re.search(r" [1-9]\d* distinct IK solutions within limits", out)
