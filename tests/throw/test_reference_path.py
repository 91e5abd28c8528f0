"""NUMBA_DISABLE_JIT=1 runs the whole throw model as plain Python and numpy: the
compiled kernels and the interpreted ones give the same J, U and statuses."""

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
print(json.dumps(out))
"""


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
