"""Whatever a user hands the CLI — arbitrary bytes, empty or truncated files, folders,
absurd numbers — the answer is exit 2 and a message naming the file or the option,
never a traceback, and no work or allocation starts before the check."""

import json
import os
import re
import stat
import subprocess
import sys

import pytest

from throwplan.cli import EXIT_BAD_INPUT, EXIT_BROKEN_PIPE, EXIT_INFEASIBLE, EXIT_OK, main


def _bad_files(tmp_path):
    rng = __import__("random").Random(20261215)
    random_bytes = tmp_path / "random.bin"
    random_bytes.write_bytes(bytes(rng.randrange(256) for _ in range(4096)))
    empty = tmp_path / "empty"
    empty.write_bytes(b"")
    nul = tmp_path / "nul.yaml"
    nul.write_bytes(b"name: x\x00\x00")
    latin1 = tmp_path / "latin1.yaml"
    latin1.write_bytes("name: caf\xe9".encode("latin-1"))
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000)
    scalar = tmp_path / "scalar.yaml"
    scalar.write_text("42\n")
    folder = tmp_path / "folder"
    folder.mkdir()
    return {"random bytes": random_bytes, "empty": empty, "NUL bytes": nul, "latin-1": latin1,
            "deeply nested": deep, "a scalar": scalar, "a folder": folder,
            "missing": tmp_path / "missing.yaml"}


@pytest.mark.parametrize("option", ["--robot", "--scene"])
def test_bad_robot_and_scene_files_exit_2_naming_the_file(tmp_path, capsys, option):
    for what, path in _bad_files(tmp_path).items():
        assert main(["plan", option, str(path)]) == EXIT_BAD_INPUT, what
        err = capsys.readouterr().err
        assert str(path.name) in err and "Traceback" not in err, (what, err)


def test_bad_plan_files_exit_2_for_check_and_track(tmp_path, capsys):
    files = _bad_files(tmp_path)
    truncated = tmp_path / "truncated.json"
    assert main(["plan", "--out", str(tmp_path / "plan.json"), "--rate", "100"]) == EXIT_OK
    text = (tmp_path / "plan.json").read_text()
    truncated.write_text(text[: len(text) // 2])
    files["truncated"] = truncated
    wrong_types = json.loads(text)
    wrong_types["h"] = [1, 2, 3]
    (tmp_path / "types.json").write_text(json.dumps(wrong_types))
    files["wrong types"] = tmp_path / "types.json"
    capsys.readouterr()
    for command in ("check", "track"):
        for what, path in files.items():
            assert main([command, str(path)]) == EXIT_BAD_INPUT, (command, what)
            err = capsys.readouterr().err
            assert path.name in err and "Traceback" not in err, (command, what, err)


# An edited plan file's absurd numbers: each made an overflow, a division by zero or an
# unbounded collision sweep inside the check (and the landing computation of track).
ABSURD_EDITS = {
    "target far away": (("target",), [1e308, 1e308, 1e308]),
    "ball velocity 1e308": (("release", "ball_velocity"), [1e308, 0.0, 0.0]),
    "ball velocity 1e9, a sweep of 1e11 samples": (("release", "ball_velocity"), [1e9, 0, 0]),
    "joint rates 1e300": (("release", "qd"), [1e300] * 6),
    "gravity 1e308": (("gravity",), [0.0, 0.0, 1e308]),
    "flight time 1e300": (("h", "flight_time_s"), 1e300),
    "a 1e-300 s segment": (("spline", "decel_duration_s"), 1e-300),
}


@pytest.mark.filterwarnings("error::RuntimeWarning")  # an overflow fails the test
@pytest.mark.parametrize("edit", sorted(ABSURD_EDITS))
def test_absurd_numbers_in_a_plan_file_exit_2_naming_the_field(tmp_path, capsys, edit):
    keys, value = ABSURD_EDITS[edit]
    assert main(["plan", "--out", str(tmp_path / "plan.json"), "--rate", "100"]) == EXIT_OK
    data = json.loads((tmp_path / "plan.json").read_text())
    node = data
    for key in keys[:-1]:
        node = node[key]
    node[keys[-1]] = value
    edited = tmp_path / "edited.json"
    edited.write_text(json.dumps(data))
    capsys.readouterr()
    assert main(["check", str(edited)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "edited.json" in err and "Traceback" not in err, err
    # track takes h and re-derives the rest: it plans or refuses, quietly either way.
    code = main(["track", str(edited)])
    err = capsys.readouterr().err
    assert code in (EXIT_OK, EXIT_BAD_INPUT) and "Traceback" not in err, (code, err)
    assert code == EXIT_OK or "edited.json" in err, err


def test_a_target_beyond_a_million_metres_is_refused_naming_it(capsys):
    for target in (["1e308", "1e308", "1e308"], ["9e5", "9e5", "0"]):
        assert main(["plan", "--target", *target]) == EXIT_BAD_INPUT
        err = capsys.readouterr().err
        assert "target_m" in err and "1e+06 m" in err and "Traceback" not in err
    assert main(["plan", "--target", "1e5", "0", "0"]) == EXIT_INFEASIBLE  # by the proof
    assert "out of reach" in capsys.readouterr().err


@pytest.mark.parametrize("option", ["--out", "--csv", "--ros", "--plot", "--view"])
def test_an_output_path_that_is_a_folder_exits_2_naming_it(tmp_path, capsys, option):
    assert main(["plan", option, str(tmp_path)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert f"cannot write '{tmp_path}': it is a folder" in err and "Traceback" not in err
    assert os.listdir(tmp_path) == []


def test_bad_knowledge_base_files_exit_2(tmp_path, capsys):
    for what, path in _bad_files(tmp_path).items():
        for argv in (["kb", "info", str(path)], ["plan", "--kb", str(path)]):
            assert main(argv) == EXIT_BAD_INPUT, (argv, what)
            err = capsys.readouterr().err
            assert path.name in err and "Traceback" not in err, (argv, what, err)


@pytest.mark.parametrize("argv", [
    ["plan", "--rate", "1e12"], ["plan", "--rate", "0"], ["plan", "--rate", "nan"],
    ["check", "plan.json", "--rate", "1e9"], ["plan", "--weights", "1", "2", "-3"],
    ["kb", "build", "kb.sqlite", "--region", "0", "0", "0", "1", "1", "1", "--spacing", "1e-9"],
    ["kb", "build", "kb.sqlite", "--region", "0", "0", "0", "1", "1", "1", "--spacing", "0.05",
     "--workers", "100000"],
    ["kb", "build", "kb.sqlite", "--region", "-5", "-5", "-5", "5", "5", "5", "--spacing",
     "0.005"],
    ["track", "plan.json", "--period", "1e-9"], ["track", "plan.json", "--noise", "-1"],
    ["track", "plan.json", "--release-window", "1e6"], ["plan", "--seed", "-1"],
    # Finite but absurd: each overflowed (a traceback, or a warning and inf) before.
    ["reach", "--region", "0", "0", "0", "1e308", "1", "1", "--spacing", "0.5"],
    ["plan", "--target-velocity", "1e308", "0", "0"],
    ["info", "--q-deg", "1e308", "0", "0", "0", "0", "0"],
])
@pytest.mark.filterwarnings("error::RuntimeWarning")  # an overflow fails the test
def test_numeric_arguments_out_of_range_exit_2_before_any_work(tmp_path, capsys, monkeypatch,
                                                                argv):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.strip()
    assert not (tmp_path / "kb.sqlite").exists()


def test_help_shows_defaults(capsys):
    assert main(["plan", "--help"]) == EXIT_OK
    out = capsys.readouterr().out
    out = " ".join(out.split())
    assert "(default: 1000.0)" in out and "(default: floor)" in out
    # An option whose help already says its default gets no second one appended.
    for argv in (["robot", "overlay"], ["robot", "import"], ["view"], ["simulate"], ["serve"]):
        assert main([*argv, "--help"]) == EXIT_OK
        out = " ".join(capsys.readouterr().out.split())
        assert not re.search(r"\(default: [^)]*\) \(default:", out), (argv, out)


def test_closed_pipe_ends_quietly():
    for argv in (["info"], ["plan"]):
        reader = subprocess.Popen([sys.executable, "-m", "throwplan.cli", *argv],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        reader.stdout.close()  # what `| head -1` does, before the command has written
        err = reader.stderr.read().decode()
        assert reader.wait(timeout=600) == EXIT_BROKEN_PIPE, err
        assert "Traceback" not in err and "BrokenPipeError" not in err


def test_written_files_get_the_umask_permissions(tmp_path):
    previous = os.umask(0o022)
    try:
        paths = {name: tmp_path / name for name in ("p.json", "t.csv", "t.yaml", "p.png")}
        assert main(["plan", "--rate", "100", "--out", str(paths["p.json"]), "--csv",
                     str(paths["t.csv"]), "--ros", str(paths["t.yaml"]), "--plot",
                     str(paths["p.png"])]) == EXIT_OK
        for path in paths.values():
            assert stat.S_IMODE(path.stat().st_mode) == 0o644, path
    finally:
        os.umask(previous)


def test_edited_plan_fails_its_check(tmp_path, capsys):
    path = tmp_path / "plan.json"
    assert main(["plan", "--rate", "200", "--out", str(path)]) == EXIT_OK
    data = json.loads(path.read_text())
    for field, edit in (("duration_s", 0.7), ("flight_time_s", 1.01), ("theta_rad", 1.001)):
        edited = json.loads(json.dumps(data))
        edited["h"][field] *= edit
        (tmp_path / "edited.json").write_text(json.dumps(edited))
        capsys.readouterr()
        assert main(["check", str(tmp_path / "edited.json")]) == EXIT_INFEASIBLE, field
        assert "INCONSISTENT" in capsys.readouterr().out
    capsys.readouterr()
    assert main(["check", str(path)]) == EXIT_OK


def test_out_of_reach_target_is_answered_at_once_by_the_proof(capsys):
    assert main(["plan", "--target", "30", "0", "0", "--json"]) == EXIT_INFEASIBLE
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    assert summary["solver"]["method"] == "proof" and summary["solver"]["starts"] == 0
    assert "out of reach" in captured.err


def test_target_inside_or_below_an_obstacle_names_it(tmp_path, capsys):
    scene = tmp_path / "crate.yaml"
    scene.write_text("name: crate\nobstacles:\n  - {name: crate, pose: {translation_m: "
                     "[1.0, 1.0, -0.5]}, half_extents_m: [0.3, 0.3, 0.3]}\n")
    for target, argv, name in ((["1", "1", "-1.6"], [], "floor"),
                               (["1", "1", "-0.5"], ["--scene", str(scene)], "crate")):
        assert main(["plan", "--target", *target, *argv]) == EXIT_INFEASIBLE
        err = capsys.readouterr().err
        assert f"obstacle '{name}'" in err and f"scene '{name}'" in err, err


def test_unreachable_region_leaves_no_knowledge_base_file(tmp_path, capsys):
    path = tmp_path / "kb.sqlite"
    assert main(["kb", "build", str(path), "--region", "20", "20", "0", "21", "21", "1",
                 "--spacing", "0.5"]) == EXIT_BAD_INPUT
    assert "outside the reach" in capsys.readouterr().err
    assert not path.exists()
