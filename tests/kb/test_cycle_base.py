"""Knowledge bases of pick-and-throw cycles (issue 20, item 4): built for one start state,
which the fingerprint includes; queried, their stored cycle-optimal throws start the
cycle's search; its plans pass the independent check."""

import json
import subprocess
import sys

import numpy as np
import pytest

import throwplan as tp
from throwplan.errors import InputError, KnowledgeBaseError
from throwplan.kb import KnowledgeBase, KnowledgePlanner, build, grid_targets, problem_of
from throwplan.plan.cycle import JointState, cycle_to_dict, plan_cycle

pytest.importorskip("ruckig")

START = JointState(np.radians([30.0, -100.0, -70.0, 0.0, 40.0, 0.0]))
QUERIES = 10


@pytest.fixture(scope="module")
def robot():
    return tp.load_robot("powercube6")


@pytest.fixture(scope="module")
def base(robot, tmp_path_factory):
    path = tmp_path_factory.mktemp("kb") / "cycles.sqlite"
    problem = problem_of(robot, tp.load_scene(), tp.ObjectiveWeights(),
                         tp.ReleaseBounds.for_robot(robot), START, START)
    with KnowledgeBase(path, problem) as kb:
        build(kb, problem, grid_targets([0.8, -0.4, -1.0], [1.2, 0.4, -0.6], 0.2),
              progress=None)
    return path


def test_the_fingerprint_includes_the_start_and_another_start_is_named(robot, base):
    free = problem_of(robot, tp.load_scene(), tp.ObjectiveWeights(),
                      tp.ReleaseBounds.for_robot(robot))
    assert "cycle" not in free  # bases without a start keep their fingerprints
    other = JointState(START.q_rad + 0.1)
    with pytest.raises(KnowledgeBaseError, match="cycle") as error:
        KnowledgeBase.open(base, robot, start=other, end=other)
    assert error.value.field == "cycle"
    with KnowledgeBase.open(base, robot, start=START, end=START) as kb:
        assert kb.counts()["complete"] > 0


def test_queries_plan_cycles_that_pass_the_check_and_match_cold_planning(robot, base):
    with KnowledgeBase.open(base) as kb:
        planner = KnowledgePlanner(kb)
    np.testing.assert_allclose(planner.start.q_rad, START.q_rad, atol=0)
    rng = np.random.default_rng(3)
    ratios = []
    for _ in range(QUERIES):
        target = rng.uniform([0.85, -0.35, -0.95], [1.15, 0.35, -0.65])
        cycle = planner.plan_cycle(target)
        cold = plan_cycle(robot, target, START, START)
        assert cycle.found == cold.found or cycle.found
        if not cycle.found:
            continue
        data = tp.plan_to_dict(cycle.throw)
        data["cycle"] = cycle_to_dict(cycle)
        assert tp.check_plan(json.loads(json.dumps(data))).passed
        np.testing.assert_allclose(cycle.samples.q_rad[0], START.q_rad, atol=1e-9)
        if cold.found:
            ratios.append(cycle.cycle_objective / cold.cycle_objective)
    assert len(ratios) >= QUERIES // 2
    # The stored throws are extra starts of the same search: as good as cold, to 1 %.
    assert np.median(ratios) <= 1.01


def test_a_free_start_base_refuses_cycle_queries(robot, tmp_path):
    path = tmp_path / "free.sqlite"
    problem = problem_of(robot, tp.load_scene(), tp.ObjectiveWeights(),
                         tp.ReleaseBounds.for_robot(robot))
    with KnowledgeBase(path, problem) as kb:
        build(kb, problem, np.array([[1.0, 0.0, -0.8]]), progress=None)
        planner = KnowledgePlanner(kb)
    with pytest.raises(InputError, match="free-start"):
        planner.plan_cycle([1.0, 0.0, -0.8])


def test_the_cli_builds_and_plans_from_a_cycle_base(base, tmp_path):
    out = tmp_path / "c.json"
    done = subprocess.run([sys.executable, "-m", "throwplan.cli", "plan", "--kb", str(base),
                           "--target", "1.0", "0.1", "-0.8", "--out", str(out)],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    data = json.loads(out.read_text())
    np.testing.assert_allclose(data["cycle"]["start"]["q"], START.q_rad, atol=1e-12)
    assert tp.check_plan(data).passed
    done = subprocess.run([sys.executable, "-m", "throwplan.cli", "plan", "--kb", str(base),
                           "--start-q", "home"], capture_output=True, text=True, check=False)
    assert done.returncode == 2 and "cycle" in done.stderr and "Traceback" not in done.stderr
    done = subprocess.run([sys.executable, "-m", "throwplan.cli", "kb", "info", str(base)],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0 and "cycles from q = [30.0, -100.0, -70.0" in done.stdout
