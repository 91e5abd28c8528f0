"""NUMBA_DISABLE_JIT=1 runs the whole throw model as plain Python and numpy: the
compiled kernels and the interpreted ones give the same J, U and statuses, on every
specialisation the kernels compile apart (the IK solver, the drag flight, the release
window: chosen by type, so the interpreter takes another path to them)."""

import functools
import json
import os
import subprocess
import sys

import numpy as np

SCRIPT = """
import json, sys
import numpy as np
from throwplan import ThrowProblem, load_robot
from throwplan.throw import PAPER_H_LOWER, PAPER_H_UPPER

robot = load_robot("powercube6")
rng = np.random.default_rng(20261215)
h = rng.uniform(PAPER_H_LOWER, PAPER_H_UPPER, size=(60, 8))
out = {}
for check in ("exact", "quick"):
    from throwplan import ThrowModelOptions
    problem = ThrowProblem(robot, [1.0, 0.6, -0.8],
                           options=ThrowModelOptions(current_check=check))
    with np.errstate(all="ignore"):  # the interpreter warns where compiled code does not
        evaluation = problem.evaluate(h)
    out[check] = {"J": evaluation.objective.tolist(), "U": evaluation.constraints.tolist(),
                  "status": evaluation.status.tolist(), "branch": evaluation.branch.tolist()}
from throwplan import ReleaseWindow
for name, robot_name, kwargs in (
        ("ur5", "ur5", {}),
        ("drag", "powercube6", {"ball": "tennis"}),
        ("window", "powercube6", {"window": ReleaseWindow(0.005, 0.02)})):
    arm = load_robot(robot_name)
    problem = ThrowProblem(arm, [0.8, 0.5, -0.6] if robot_name == "ur5" else [1.0, 0.6, -0.8],
                           **kwargs)
    lower, upper = problem.bounds.lower, problem.bounds.upper
    with np.errstate(all="ignore"):
        evaluation = problem.evaluate(rng.uniform(lower, upper, size=(20, 8)))
    out[name] = {"J": evaluation.objective.tolist(), "U": evaluation.constraints.tolist(),
                 "status": evaluation.status.tolist(), "branch": evaluation.branch.tolist()}
print(json.dumps(out))
"""


@functools.lru_cache(maxsize=2)  # both tests read the same two runs
def _run(disable_jit: bool) -> dict:
    env = dict(os.environ, NUMBA_DISABLE_JIT="1" if disable_jit else "0")
    result = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True,
                            text=True, timeout=600, check=True)
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_interpreted_model_equals_compiled_on_60_random_release_vectors():
    compiled, interpreted = _run(False), _run(True)
    for check in ("exact", "quick"):
        a, b = compiled[check], interpreted[check]
        assert a["status"] == b["status"]
        assert a["branch"] == b["branch"]
        assert len(set(a["status"])) > 1  # the sample covers more than one status
        np.testing.assert_allclose(b["J"], a["J"], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(b["U"], a["U"], rtol=1e-9, atol=1e-9)


def test_interpreted_model_equals_compiled_for_another_solver_drag_and_a_window():
    compiled, interpreted = _run(False), _run(True)
    for name in ("ur5", "drag", "window"):
        a, b = compiled[name], interpreted[name]
        assert a["status"] == b["status"], name
        assert a["branch"] == b["branch"], name
        np.testing.assert_allclose(b["J"], a["J"], rtol=1e-9, atol=1e-9, err_msg=name)
        np.testing.assert_allclose(b["U"], a["U"], rtol=1e-9, atol=1e-9, err_msg=name)
