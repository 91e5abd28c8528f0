"""The knowledge base: fingerprints, bad files, concurrent writers, kill -9 and resume."""

import io
import json
import multiprocessing
import os
import re
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

from throwplan.collision import load_scene
from throwplan.kb import (
    ALL_GROUPS,
    KnowledgeBase,
    KnowledgeBaseError,
    KnowledgePlanner,
    build,
    grid_targets,
    problem_of,
    warm_plan,
)
from throwplan.errors import InputError
from throwplan.kb.store import GROUPS, SCHEMA_VERSION, describe, fingerprint, group_names
from throwplan.robot import load_robot
from throwplan.throw import ObjectiveWeights, ReleaseBounds

REGION = ([0.9, -0.2, -0.7], [1.1, 0.2, -0.5])


@pytest.fixture(scope="module")
def problem(robot):
    return problem_of(robot, load_scene(), ObjectiveWeights(), ReleaseBounds())


@pytest.fixture(scope="module")
def built(tmp_path_factory, problem):
    path = tmp_path_factory.mktemp("kb") / "kb.sqlite"
    with KnowledgeBase(path, problem) as kb:
        build(kb, problem, grid_targets(*REGION, 0.1), workers=2, progress=None)
    return path


def _rows(path, problem):
    with KnowledgeBase(path, problem, create=False) as kb:
        return sorted((tuple(np.round(r.target_m, 9)), tuple(np.round(r.h, 12)), r.groups)
                      for r in kb.solutions())


def test_build_stores_complete_rows(built, problem):
    with KnowledgeBase(built, problem, create=False) as kb:
        counts = kb.counts()
        assert counts["rows"] == counts["tasks_done"] == 45 and counts["tasks_pending"] == 0
        assert counts["complete"] >= 40
        assert all(r.groups == ALL_GROUPS for r in kb.solutions() if r.status != "infeasible")
    info = describe(built)
    assert info["robot"] == "powercube6" and info["region"][0] == pytest.approx(REGION[0])


def test_rebuild_is_a_no_op(built, problem):
    before = _rows(built, problem)
    with KnowledgeBase(built, problem) as kb:
        stats = build(kb, problem, grid_targets(*REGION, 0.1), progress=None)
    assert stats["planned"] == 0 and _rows(built, problem) == before


def test_fingerprint_mismatch_is_refused_and_nothing_damaged(built, problem, robot):
    before = _rows(built, problem)
    other = problem_of(robot, load_scene(), ObjectiveWeights(k_time=1.0), ReleaseBounds())
    with pytest.raises(KnowledgeBaseError, match="built for another weights"):
        KnowledgeBase(built, other)
    assert _rows(built, problem) == before


def test_corrupt_foreign_and_unwritable_files(tmp_path, problem):
    garbage = tmp_path / "garbage.sqlite"
    garbage.write_bytes(b"not a database at all" * 100)
    with pytest.raises(KnowledgeBaseError, match="not a usable throwplan knowledge base"):
        KnowledgeBase(garbage, problem)
    assert garbage.read_bytes() == b"not a database at all" * 100
    foreign = tmp_path / "foreign.sqlite"
    with sqlite3.connect(foreign) as db:
        db.execute("CREATE TABLE other (x)")
    with pytest.raises(KnowledgeBaseError, match="of something else"):
        KnowledgeBase(foreign, problem)
    with pytest.raises(KnowledgeBaseError, match="folder does not exist"):
        KnowledgeBase(tmp_path / "missing" / "kb.sqlite", problem)


# A row an editor (or a broken disk) changed, column by column: each made a traceback in
# kb info, kb plot or a knowledge-base plan before (a JSON or numpy error).
DAMAGE = {
    "h not JSON": ("h = 'xyz'", "holds text that is not its JSON"),
    "h too short": ("h = '[1, 2]'", "holds a release vector of 2 components; this base holds 8"),
    "h not finite": ("h = '[1e999, 0, 0, 0, 0, 0, 0, 0]'", "has the h [inf, 0.0"),
    "target text": ("target_x = 'nan'", "has the target ['nan'"),
    "target far away": ("target_y = 1e308", "not finite within 1e+06 m"),
    "margins not JSON": ("margins = '{{{'", "holds text that is not its JSON"),
    "unknown status": ("status = 'great'", "has the status 'great'"),
    "groups out of range": ("groups = -5", "has the groups -5"),
    "objective text": ("objective = 'abc'", "has the objective 'abc'"),
}


@pytest.mark.parametrize("damage", sorted(DAMAGE))
def test_a_damaged_row_is_named_by_every_reader(built, problem, tmp_path, capsys, damage):
    from throwplan.cli import EXIT_BAD_INPUT, main

    change, message = DAMAGE[damage]
    path = tmp_path / "damaged.sqlite"
    path.write_bytes(built.read_bytes())
    with sqlite3.connect(path) as db:
        db.execute(f"UPDATE solutions SET {change} WHERE id = 3")
    with KnowledgeBase(path, problem, create=False) as kb:
        with pytest.raises(KnowledgeBaseError, match=r"is damaged: row 3 ") as info:
            kb.solutions()
        assert message in str(info.value)
        if damage.startswith("target"):  # ranking reads the target columns of every row
            with pytest.raises(KnowledgeBaseError, match=re.escape(message)):
                kb.nearest(REGION[0])
    for argv in (["kb", "info", str(path)], ["kb", "plot", str(path), "--out",
                                              str(tmp_path / "kb.png")]):
        assert main(argv) == EXIT_BAD_INPUT
        err = capsys.readouterr().err
        assert "Traceback" not in err and "damaged.sqlite" in err and message in err, err
    with KnowledgeBase(built, problem, create=False) as kb:  # the original reads as before
        assert len(kb.solutions()) == 45 and kb.nearest(REGION[0])
    with KnowledgeBase(tmp_path / "new.sqlite", problem) as kb, pytest.raises(InputError):
        kb.add(REGION[0], np.zeros(8), "great", ALL_GROUPS, 1.0, {}, "test")  # never written


def test_newer_schema_is_refused(tmp_path, problem):
    path = tmp_path / "kb.sqlite"
    KnowledgeBase(path, problem).close()
    with sqlite3.connect(path) as db:
        db.execute("UPDATE meta SET value = '99' WHERE key = 'schema_version'")
    with pytest.raises(KnowledgeBaseError, match="schema 99"):
        KnowledgeBase(path, problem)


_SCHEMA_1 = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE solutions (
    id INTEGER PRIMARY KEY,
    target_x REAL NOT NULL, target_y REAL NOT NULL, target_z REAL NOT NULL,
    h TEXT NOT NULL, status TEXT NOT NULL, groups INTEGER NOT NULL, objective REAL NOT NULL,
    margins TEXT NOT NULL, source TEXT NOT NULL, created REAL NOT NULL);
CREATE TABLE tasks (
    id INTEGER PRIMARY KEY,
    target_x REAL NOT NULL, target_y REAL NOT NULL, target_z REAL NOT NULL,
    seed INTEGER NOT NULL, done INTEGER NOT NULL DEFAULT 0,
    UNIQUE (target_x, target_y, target_z, seed));
"""


def test_a_schema_1_file_is_migrated_in_place_keeping_its_rows(tmp_path, problem):
    path = tmp_path / "v1.sqlite"
    with sqlite3.connect(path) as db:
        db.executescript(_SCHEMA_1)
        db.executemany("INSERT INTO meta VALUES (?, ?)", [
            ("schema_version", "1"), ("fingerprint", fingerprint(problem)),
            ("problem", json.dumps(problem, sort_keys=True))])
        db.execute("INSERT INTO solutions VALUES (1, 1.0, 0.0, -0.6, ?, 'optimal', ?, 28.5, "
                   "'{}', 'build', 0.0)", (json.dumps([0.1] * 8), ALL_GROUPS))
    with KnowledgeBase(path, problem) as kb:
        kb.add([1.0, 0.1, -0.6], np.full(8, 0.2), "feasible", ALL_GROUPS, 29.0, {}, "test", 5)
        rows = kb.solutions()
    assert [(r.id, r.objective, r.ik_candidate) for r in rows] == [(1, 28.5, -1), (2, 29.0, 5)]
    assert describe(path)["schema_version"] == SCHEMA_VERSION == 2


def _writer(args):
    path, problem, worker = args
    with KnowledgeBase(path, problem) as kb:
        for k in range(50):
            kb.add([worker, k, 0.0], np.full(8, 0.5), "feasible", 3, float(k), {}, "test")


def test_concurrent_writers_lose_nothing(tmp_path, problem):
    path = tmp_path / "kb.sqlite"
    KnowledgeBase(path, problem).close()
    with multiprocessing.get_context("spawn").Pool(4) as pool:
        pool.map(_writer, [(path, problem, w) for w in range(4)])
    with KnowledgeBase(path, problem) as kb:
        rows = kb.solutions()
    assert len(rows) == 200
    assert {(int(r.target_m[0]), int(r.target_m[1])) for r in rows} == {
        (w, k) for w in range(4) for k in range(50)}


_BUILD_SCRIPT = """
import json, sys
from throwplan.collision import load_scene
from throwplan.kb import KnowledgeBase, build, grid_targets, problem_of
from throwplan.robot import load_robot
from throwplan.throw import ObjectiveWeights, ReleaseBounds
robot = load_robot()
problem = problem_of(robot, load_scene(), ObjectiveWeights(), ReleaseBounds())
with KnowledgeBase(sys.argv[1], problem) as kb:
    build(kb, problem, grid_targets({low}, {high}, 0.1), progress=None)
"""


def test_kill_minus_nine_then_resume_gives_the_same_rows(tmp_path, problem):
    # 35 targets: a plan takes tens of ms, so the build is still running when two are done.
    low, high = [0.8, -0.3, -0.6], [1.2, 0.3, -0.6]
    n_targets = len(grid_targets(low, high, 0.1))
    script = _BUILD_SCRIPT.format(low=low, high=high)
    killed = tmp_path / "killed.sqlite"
    process = subprocess.Popen([sys.executable, "-c", script, str(killed)])
    deadline = time.time() + 300
    while time.time() < deadline:
        time.sleep(0.02)
        if killed.exists():
            try:
                with sqlite3.connect(killed, timeout=1) as db:
                    done = db.execute("SELECT COUNT(*) FROM tasks WHERE done = 1").fetchone()[0]
            except sqlite3.DatabaseError:
                continue
            if done >= 2:
                break
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    with KnowledgeBase(killed, problem) as kb:
        assert 0 < kb.counts()["tasks_pending"] < n_targets
        build(kb, problem, grid_targets(low, high, 0.1), progress=None)
    clean = tmp_path / "clean.sqlite"
    with KnowledgeBase(clean, problem) as kb:
        build(kb, problem, grid_targets(low, high, 0.1), progress=None)
    assert _rows(killed, problem) == _rows(clean, problem)


def test_warm_start_never_worse_than_its_seed(built, problem, robot):
    with KnowledgeBase(built, problem) as kb:
        for seed_row in kb.solutions(complete_only=True)[:5]:
            plan = warm_plan(kb, robot, seed_row.target_m, neighbours=1, write_back=False)
            nearest = kb.nearest(seed_row.target_m, 1)[0]
            assert plan.found
            assert plan.objective.total <= nearest.objective + 1e-9


def test_real_time_query_inside_and_outside(built, problem, robot):
    with KnowledgeBase(built, problem, create=False) as kb:
        planner = KnowledgePlanner(kb)  # robot, scene, weights and bounds from the file
    assert planner.robot.name == robot.name and planner.scene.name == "floor"
    rng = np.random.default_rng(7)
    repaired = 0
    for target in rng.uniform(*REGION, size=(20, 3)):
        plan = planner.plan(target)
        assert plan.found and plan.collision.collision_free
        assert ("repaired" in plan.reason or "solved by SQP" in plan.reason
                or "warm starts" in plan.reason)
        repaired += plan.reason.startswith("repaired")
    assert repaired >= 17  # moved throws repair nearly every target of a 0.1 m grid
    outside = planner.plan([0.7, 0.9, -0.3])
    assert "outside the knowledge base's region" in outside.reason
    json.dumps(outside.h.as_dict())


def test_targets_no_stored_throw_repairs_are_solved_by_sqp_from_the_nearest_to_feasible(
        built, problem):
    # Queries up to 0.1 m beyond a 0.1 m grid's region: a third of them no stored throw
    # repairs as it is; one SQP run from the least violating one answers them.
    from throwplan import check_plan
    from throwplan.plan.io import plan_to_dict

    with KnowledgeBase(built, problem, create=False) as kb:
        planner = KnowledgePlanner(kb)
    rng = np.random.default_rng(11)
    solved = 0
    for target in rng.uniform(np.subtract(REGION[0], 0.1), np.add(REGION[1], 0.1), (30, 3)):
        plan = planner.plan(target)
        if plan.solver.method != "kb-solve":
            continue
        solved += 1
        assert plan.found and plan.collision.collision_free
        assert plan.reason.startswith("solved by SQP from the stored solution")
        query = planner.problem.with_target(target)
        distance, index = planner.tree.query(query.target_m, k=planner.neighbours)
        assert planner._repair(query, planner.repair_collisions, np.atleast_1d(index),
                               np.atleast_1d(distance)) is None  # nothing worked as stored
        check = check_plan(plan_to_dict(plan))
        assert check.passed, check.worst_margins
        assert check.landing_error_m < 1e-3
    assert solved >= 3


def test_ray_executor_stores_the_rows_of_the_local_one(tmp_path, problem):
    pytest.importorskip("ray")
    low, high = [1.0, -0.1, -0.6], [1.0, 0.1, -0.6]  # 3 targets
    paths = {}
    for executor in ("local", "ray"):
        paths[executor] = tmp_path / f"{executor}.sqlite"
        with KnowledgeBase(paths[executor], problem) as kb:
            stats = build(kb, problem, grid_targets(low, high, 0.1), executor=executor,
                          workers=2, progress=None)
        assert stats["planned"] == 3
    assert _rows(paths["ray"], problem) == _rows(paths["local"], problem)


def test_bad_build_arguments_are_refused(tmp_path, problem):
    with KnowledgeBase(tmp_path / "kb.sqlite", problem) as kb:
        targets = grid_targets([1.0, 0.0, -0.6], [1.0, 0.0, -0.6], 0.1)
        with pytest.raises(InputError, match="executor = 'dask'; allowed: local, ray"):
            build(kb, problem, targets, executor="dask")
        with pytest.raises(InputError, match="needs executor 'ray'"):
            build(kb, problem, targets, address="auto")
        with pytest.raises(InputError, match="workers = 0"):
            build(kb, problem, targets, workers=0)
        assert kb.counts()["rows"] == 0


def test_progress_is_a_bar_on_a_terminal_and_lines_on_a_pipe():
    from throwplan.kb.build import _Progress

    class Stream(io.StringIO):
        def __init__(self, tty):
            super().__init__()
            self.tty = tty

        def isatty(self):
            return self.tty

    for tty in (True, False):
        stream = Stream(tty)
        bar = _Progress(stream, 20)
        for _ in range(20):
            bar.advance()
        bar.close()
        text = stream.getvalue()
        assert "20/20" in text and "targets/s, ETA" in text
        assert ("\r" in text) == tty
        assert text.count("\n") == (1 if tty else 10)


def test_a_region_out_of_reach_is_refused_and_nothing_stored(tmp_path, problem):
    with KnowledgeBase(tmp_path / "kb.sqlite", problem) as kb:
        with pytest.raises(InputError, match=r"region \[20.0, 0.0, 0.0\]..\[21.0, 1.0, 0.0\] m "
                                             r"is outside the reach of 'powercube6'"):
            build(kb, problem, grid_targets([20.0, 0.0, 0.0], [21.0, 1.0, 0.0], 0.5))
        assert kb.counts()["rows"] == 0 and kb.counts()["tasks_pending"] == 0


def test_nearest_ranks_as_the_whole_table_does(built, problem):
    # Oracle: every row read whole and sorted by (completeness, distance, objective).
    with KnowledgeBase(built, problem) as kb:
        rows = kb.solutions()
        rng = np.random.default_rng(11)
        for target in rng.uniform(*REGION, size=(20, 3)):
            distance = [float(np.linalg.norm(r.target_m - target)) for r in rows]
            order = sorted(range(len(rows)), key=lambda i: (-bin(rows[i].groups).count("1"),
                                                            round(distance[i], 9),
                                                            rows[i].objective))
            for count in (1, 5, len(rows) + 3):
                got = kb.nearest(target, count)
                assert [r.id for r in got] == [rows[i].id for i in order[:count]]
                want = rows[order[0]]
                assert np.array_equal(got[0].h, want.h) and got[0].margins == want.margins


def test_counts_equal_a_row_by_row_count(tmp_path, problem):
    rng = np.random.default_rng(3)
    with KnowledgeBase(tmp_path / "kb.sqlite", problem) as kb:
        for n, mask in enumerate(rng.integers(0, ALL_GROUPS + 1, size=40)):
            kb.add([1.0, 0.01 * n, -0.5], np.full(8, 0.5), "feasible" if mask == ALL_GROUPS
                   else "infeasible", int(mask), 30.0, {}, "test")
        counts, rows = kb.counts(), kb.solutions()
    assert counts["rows"] == len(rows) == 40
    assert counts["complete"] == sum(r.groups == ALL_GROUPS for r in rows)
    assert counts["by_group"] == {name: sum(bool(r.groups & (1 << k)) for r in rows)
                                  for k, name in enumerate(GROUPS)}


def test_a_torque_limited_arms_base_names_its_effort_bit_torque(tmp_path):
    # UR5 has no motor model: its sixth per-joint group is the joint torques, and its
    # base says so (the bit is the same one, k = 4).
    ur5 = problem_of(load_robot("ur5"), load_scene(), ObjectiveWeights(), ReleaseBounds())
    assert group_names(ur5)[4] == "torque" and group_names(ur5)[:4] == GROUPS[:4]
    with KnowledgeBase(tmp_path / "kb.sqlite", ur5) as kb:
        kb.add([1.0, 0.0, -0.5], np.full(8, 0.5), "infeasible", 1 << 4, 30.0, {}, "test")
        counts = kb.counts()
    assert counts["by_group"]["torque"] == 1 and "motor_current" not in counts["by_group"]
    assert group_names(problem_of(load_robot("powercube6"), load_scene(), ObjectiveWeights(),
                                  ReleaseBounds())) == GROUPS
