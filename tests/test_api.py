"""The front door: ``import throwplan`` is all a user needs, results are array-friendly,
and natural input forms are accepted or refused with the field named."""

import json
import subprocess
import sys
from collections import OrderedDict

import numpy as np
import pytest

import throwplan as tp
from throwplan.collision import model as collision_module
from throwplan.plan.optimize import no_throw_proof, rank_candidates


@pytest.fixture(scope="module")
def plan():
    return tp.plan_throw("powercube6", [1.0, 0.5, -0.5], options={"global_samples": 1000})


def test_every_exported_name_resolves():
    for name in tp.__all__:
        assert getattr(tp, name) is not None, name


def test_dir_lists_every_exported_name_before_any_is_used():
    # A fresh interpreter: the lazy names (design_tracking, KnowledgeBase, ...) are not
    # imported yet, and dir() still lists them.
    script = "import throwplan as tp, json; print(json.dumps(dir(tp)))"
    listed = json.loads(subprocess.run([sys.executable, "-c", script], check=True,
                                       capture_output=True, text=True).stdout)
    assert set(tp.__all__) <= set(listed)
    assert {"design_tracking", "KnowledgeBase", "simulate_in_mujoco"} <= set(listed)


def test_package_docstring_names_every_subpackage():
    import pkgutil

    packages = [m.name for m in pkgutil.iter_modules(tp.__path__) if m.ispkg]
    assert len(packages) == 11
    for name in packages:
        assert f"``{name}``" in tp.__doc__, name


def test_cli_uses_only_the_public_api():
    source = (tp.__path__[0] + "/cli.py")
    text = open(source).read()
    imports = [line for line in text.splitlines()
               if line.startswith(("from throwplan", "import throwplan"))]
    assert imports == ["import throwplan as tp", "from throwplan._jit import report_compilation"]


def test_results_are_array_friendly_with_a_short_repr(plan):
    assert np.asarray(plan.h).shape == (8,)
    assert np.asarray(plan.weights).tolist() == [15.0, 20.0, 0.01]
    total, time_term, deceleration, jerk = np.asarray(plan.objective)
    assert total == pytest.approx(time_term + deceleration + jerk)
    assert plan.peak_motor_current_a.shape == (6,)
    row = np.asarray(plan.margins)
    problem = tp.ThrowProblem(plan.robot, plan.target_m)
    assert row.shape == (problem.layout.width,)
    np.testing.assert_array_equal(row, problem.evaluate(np.asarray(plan.h),
                                                        plan.release.ik_candidate).constraints[0])
    np.testing.assert_array_equal(plan.margins.velocity, plan.margins["velocity"])
    assert len(repr(plan)) < 300 and "optimal" in repr(plan)
    assert plan.status is tp.PlanStatus.OPTIMAL and plan.status == "optimal"


def test_read_plan_gives_back_the_plan(plan, tmp_path):
    path = tmp_path / "plan.json"
    tp.write_plan(plan, path)
    again = tp.read_plan(path)
    np.testing.assert_array_equal(np.asarray(again.h), np.asarray(plan.h))
    np.testing.assert_array_equal(again.release.q_rad, plan.release.q_rad)
    assert again.objective == plan.objective and again.status is plan.status
    assert again.release.ik_candidate == plan.release.ik_candidate


def test_natural_input_forms():
    robot = tp.load_robot("powercube6")
    options = tp.PlannerOptions(seed=np.int64(3), global_samples=np.int32(200))
    assert options.seed == 3 and isinstance(options.seed, int)
    a = tp.plan_throw(robot, (1.0, 0.5, -0.5), weights=(15, 20, 0.01), options=options)
    b = tp.plan_throw("powercube6", np.array([1.0, 0.5, -0.5]), scene="floor",
                      weights={"k_time": 15, "k_deceleration": 20, "k_jerk": 0.01},
                      options={"seed": 3, "global_samples": 200})
    np.testing.assert_array_equal(np.asarray(a.h), np.asarray(b.h))


@pytest.mark.parametrize("kwargs, field", [
    ({"target_m": [[1, 2, 3], [1, 2, 3]]}, "target_m"), ({"target_m": [1, 2]}, "target_m"),
    ({"target_m": [1, np.nan, 0]}, "target_m"), ({"options": {"sed": 1}}, "options"),
    ({"options": 3}, "options"), ({"weights": (1, 2)}, "weights"),
    ({"weights": {"k_t": 1}}, "weights"), ({"robot": 5}, "robot"),
    ({"robot": "no_such_robot"}, "robot"),
    ({"options": {"global_samples": 10**12}}, "global_samples"),
    ({"options": {"local_starts": True}}, "local_starts"),
])
def test_bad_forms_raise_input_error_naming_the_field(kwargs, field):
    arguments = {"robot": "powercube6", "target_m": [1.0, 0.5, -0.5], **kwargs}
    with pytest.raises(tp.InputError) as caught:
        tp.plan_throw(arguments.pop("robot"), **arguments)
    assert caught.value.field == field


def test_knowledge_base_open_takes_the_problem_from_the_file(tmp_path):
    path = tmp_path / "kb.sqlite"
    with tp.KnowledgeBase.create(path, tp.load_robot()) as kb:
        problem = kb.problem
        tp.build_knowledge_base(kb, problem, tp.grid_targets([0.9, 0.4, -0.6], [1.0, 0.5, -0.5],
                                                             0.1), workers=1, progress=None)
    with tp.KnowledgeBase.open(path) as kb:
        found = tp.KnowledgePlanner(kb).plan([0.95, 0.45, -0.55])
    assert found.found
    other = dict(problem, weights=[1.0, 2.0, 3.0])
    with pytest.raises(tp.KnowledgeBaseError, match="another weights") as caught:
        tp.KnowledgeBase(path, other, create=False)
    assert caught.value.field == "weights"


def test_missing_extra_is_named(monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import fails as if absent
    with pytest.raises(tp.MissingDependencyError, match=r'throwplan\[viz\]') as caught:
        tp.plot_plan(None, "x.png")
    assert caught.value.extra == "viz" and isinstance(caught.value, ImportError)


def test_pair_proofs_come_back_from_the_cache_unchanged(tmp_path, monkeypatch):
    monkeypatch.setenv("THROWPLAN_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(collision_module, "_PROOFS", OrderedDict())
    robot = tp.load_robot()
    fresh = collision_module.CollisionModel(robot)
    files = list((tmp_path / "pair_proofs").glob("*.json"))
    assert len(files) == 1 and json.loads(files[0].read_text())
    monkeypatch.setattr(collision_module, "_PROOFS", OrderedDict())
    cached = collision_module.CollisionModel(robot, pad_m=0.02)
    assert cached.pair_notes == fresh.pair_notes
    np.testing.assert_array_equal(cached.pairs_robot, fresh.pairs_robot)
    files[0].write_text("{not json")  # a corrupt entry is recomputed, never trusted
    monkeypatch.setattr(collision_module, "_PROOFS", OrderedDict())
    assert collision_module.CollisionModel(robot).pair_notes == fresh.pair_notes


def test_no_proof_for_a_target_with_a_plan_and_no_throw_where_proven():
    """Over 400 seeded targets, half in a box far wider than the arm's reach: a target with a
    proof has no feasible sample among 4000 (an independent search), and the planner
    finds plans only where no proof exists."""
    robot = tp.load_robot()
    rng = np.random.default_rng(20261215)
    targets = np.vstack([rng.uniform([-40, -40, -1.0], [40, 40, 40.0], size=(200, 3)),
                         rng.uniform([-2, -2, -1.0], [2, 2, 2.0], size=(200, 3))])
    proven = unproven = 0
    for k, target in enumerate(targets):
        problem = tp.ThrowProblem(robot, target,
                                  options=tp.ThrowModelOptions(current_check="quick"))
        proof = no_throw_proof(problem, None)
        if proof is not None:
            proven += 1
            if proven <= 40:
                samples = rng.uniform(problem.bounds.lower, problem.bounds.upper, (4000, 8))
                _, violation = rank_candidates(problem, samples)
                assert np.all(violation > 0.0), target
        elif unproven < 15:
            unproven += 1
            plan = tp.plan_throw(robot, target, options={"global_samples": 500,
                                                         "check_collisions": False})
            assert plan.infeasibility_proof is None
    assert proven > 100 and unproven == 15


def test_plan_margins_survive_pickling(plan):
    import pickle

    again = pickle.loads(pickle.dumps(plan.margins))
    np.testing.assert_array_equal(np.asarray(again), np.asarray(plan.margins))
    with pytest.raises(AttributeError, match="no margin group 'speed'"):
        _ = again.speed


def test_every_data_file_of_the_package_is_declared_package_data():
    # A wheel holds only the data files pyproject's package-data names (the built-in
    # scenes were missing from it: a non-editable install could not load 'floor').
    import tomllib
    from pathlib import Path

    root = Path(tp.__file__).parent
    pyproject = root.parent.parent / "pyproject.toml"
    patterns = tomllib.loads(pyproject.read_text())["tool"]["setuptools"]["package-data"][
        "throwplan"]
    declared = {path for pattern in patterns for path in root.glob(pattern)}
    data = {path for path in root.rglob("*") if path.is_file() and path.suffix not in (
        ".py", ".pyc") and "__pycache__" not in path.parts}
    assert data and data <= declared, sorted(str(p.relative_to(root)) for p in data - declared)
