"""A first run compiles on two processes: the helper's optimiser and this process's rest
are the specialisations a plan uses (each kernel compiled once), and a helper that fails
costs nothing but its own time."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from throwplan import _precompile
from throwplan.collision import load_scene
from throwplan.robot import load_robot
from throwplan.throw import ThrowProblem

SAME_SPECIALISATIONS = """
import json
from throwplan import _precompile, load_robot, load_scene, plan_throw
from throwplan.collision import collision_model
from throwplan.collision import model as collision
from throwplan.dynamics import rnea
from throwplan.kinematics import jacobian, mdh
from throwplan.plan import qp, sqp
from throwplan.throw import ThrowProblem, _kernel, spline

robot, scene = load_robot("powercube6"), load_scene()
problem = ThrowProblem(robot, [1.0, 1.0, -1.0])
_precompile.compile_early(problem)
_precompile.compile_optimiser(_precompile._helper_problem(_precompile._problem_spec(problem)))
_precompile.compile_rest(problem, collision_model(robot, scene))
problem.evaluate(problem.bounds.lower[None])
plan_throw(robot, [1.0, 1.0, -1.0], scene=scene)
kernels = {"sqp": sqp._sqp_run, "throw model": _kernel.run_kernel,
           "sweep": collision._sweep_kernel, "rnea": rnea._rnea_kernel,
           "spline": spline._sample_kernel, "ball": mdh._ball_kernel,
           "jacobian": jacobian._jacobian_kernel, "qp": qp.solve_qp_in,
           "cholesky": qp.cholesky}
kernels.update({item.kernel.__name__: item.kernel for item in _precompile.early_compiles(problem)})
print(json.dumps({name: len(kernel.signatures) for name, kernel in kernels.items()}))
"""


def test_warm_up_halves_compile_the_specialisations_a_plan_uses():
    # A warm-up call of another type than the plan's would leave a second signature.
    result = subprocess.run([sys.executable, "-c", SAME_SPECIALISATIONS], capture_output=True,
                            text=True, timeout=900, check=True)
    counts = json.loads(result.stdout.strip().splitlines()[-1])
    assert counts == {name: 1 for name in counts}, counts


def test_the_early_compiles_are_the_specialisations_the_helpers_chain_links_in():
    # The SQP run types its scratch, QP solver and the batched core's stages itself: the
    # first run's early compile of them (compile_early) must use exactly those types, so
    # that the helper finds them in the cache. A cached SQP run does not type its callees
    # again, so the cache indexes tell: each early compile's key is one the SQP's own
    # compile left there.
    from throwplan.plan import sqp

    problem = ThrowProblem(load_robot("powercube6"), [1.0, 1.0, -1.0])
    sqp.solve_sqp(problem, np.full(8, 0.5), np.zeros(problem.layout.width), branch=0,
                  finite_difference_step=1e-7, max_iterations=1, tolerance=1e9)
    items = _precompile.early_compiles(problem)
    assert [item.kernel.__name__ for item in items] == [
        "_gather_branches", "_release_rates_stage", "_lu_solve_with_condition",
        "_current_margins", "_kinematic_margins_and_samples", "_quick_currents_of_chosen",
        "_violation_lanes", "cholesky", "solve_qp_in"]
    for item in items:
        kernel = item.kernel
        key = kernel._cache._index_key(_precompile.signature_of(item), kernel.targetctx.codegen())
        assert key in kernel._cache._cache_file._load_index(), kernel.__name__


def test_first_run_is_seen_from_an_empty_cache_only(tmp_path):
    script = ("from throwplan import ThrowProblem, _precompile, load_robot; print("
              "_precompile.first_run(ThrowProblem(load_robot('powercube6'), [1, 1, -1])))")
    empty = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                           check=True, env=dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path)))
    assert empty.stdout.split() == ["True"]
    jit_off = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                             check=True, env=dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path),
                                                  NUMBA_DISABLE_JIT="1"))
    assert jit_off.stdout.split() == ["False"]


def test_a_helper_that_fails_leaves_the_compiles_to_this_process(monkeypatch):
    monkeypatch.setattr(_precompile, "first_run", lambda *_problem: True)
    monkeypatch.setattr(_precompile, "helper_command",
                        lambda: [sys.executable, "-c", "raise SystemExit(3)"])
    lines = []
    problem = ThrowProblem(load_robot("powercube6"), [1.0, 1.0, -1.0])
    assert _precompile.compile_in_parallel(problem, load_scene(), lines.append)
    assert "second process" in lines[0] and "stopped (exit 3)" in lines[-1]
    assert problem.evaluate(problem.bounds.upper[None]).status.shape == (1,)


def test_load_kernels_takes_a_robot_by_name_and_says_nothing_when_cached():
    import throwplan as tp

    lines = []
    seconds = tp.load_kernels("powercube6", [1.0, 1.0, -1.0], say=lines.append)
    assert seconds > 0.0 and lines == []


@pytest.mark.parametrize("enabled", [True, False])
def test_load_kernels_pauses_the_collector_and_restores_its_state(monkeypatch, enabled):
    import gc

    import throwplan as tp

    seen = []
    real_plan = tp.plan_throw

    def plan_throw(*args, **kwargs):  # the warm-up plan, where the cached kernels load
        seen.append(gc.isenabled())
        return real_plan(*args, **kwargs)

    monkeypatch.setattr("throwplan.plan.plan_throw", plan_throw)
    was = gc.isenabled()
    (gc.enable if enabled else gc.disable)()
    try:
        _precompile.load_kernels("powercube6", [1.0, 1.0, -1.0])
        assert gc.isenabled() is enabled
    finally:
        (gc.enable if was else gc.disable)()
    assert seen == [False]


def test_a_first_runs_compilation_keeps_the_collector(monkeypatch):
    import gc

    seen = []
    monkeypatch.setattr(_precompile, "first_run", lambda *_problem: True)
    monkeypatch.setattr(_precompile, "compile_in_parallel",
                        lambda *_args: seen.append(gc.isenabled()))
    was = gc.isenabled()
    gc.enable()
    try:
        _precompile.load_kernels("powercube6", [1.0, 1.0, -1.0])
    finally:
        (gc.enable if was else gc.disable)()
    assert seen == [True]


def test_first_run_is_per_specialisation_against_the_cache_index(monkeypatch):
    # Cached (the suite has planned this problem): not a first run. Arguments of types
    # never compiled (h in float32): a first run for them, though the index exists.
    problem = ThrowProblem(load_robot("powercube6"), [1.0, 1.0, -1.0])
    problem.evaluate(problem.bounds.lower[None])
    assert not _precompile.first_run(problem)
    arguments = _precompile._kernel_arguments(problem)
    monkeypatch.setattr(_precompile, "_kernel_arguments",
                        lambda _problem: (arguments[0].astype(np.float32),) + arguments[1:])
    assert _precompile.first_run(problem)


def test_byte_compile_writes_the_bytecode_a_module_lacks(tmp_path):
    import importlib.util

    package = tmp_path / "pkg"
    (package / "sub").mkdir(parents=True)
    sources = [package / "mod.py", package / "sub" / "deep.py"]
    for source in sources:
        source.write_text("VALUE = 1\n")
    assert _precompile.byte_compile_package(str(package))
    for source in sources:
        assert os.path.exists(importlib.util.cache_from_source(str(source)))
    (package / "broken.py").write_text("def (\n")
    assert not _precompile.byte_compile_package(str(package))  # said, not raised


def test_a_first_run_byte_compiles_the_package(monkeypatch):
    calls = []
    monkeypatch.setattr(_precompile, "first_run", lambda *_problem: True)
    monkeypatch.setattr(_precompile, "compile_in_parallel", lambda *_args: False)
    monkeypatch.setattr(_precompile, "byte_compile_package", lambda: calls.append(1) or True)
    _precompile.load_kernels("powercube6", [1.0, 1.0, -1.0])
    assert calls == [1]
