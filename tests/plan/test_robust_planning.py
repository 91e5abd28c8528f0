"""Planning with a release window (issue 19, item 3): robust plans meet their window on a
dense check, an impossible window gives the best nominal plan and says so, and the window
travels through the plan file and the command line."""

import subprocess
import sys

import numpy as np
import pytest

import throwplan as tp

WINDOW = tp.ReleaseWindow(jitter_s=0.005, tolerance_m=0.002)


@pytest.fixture(scope="module")
def robot():
    return tp.load_robot("powercube6")


def test_robust_plans_meet_their_window_and_every_constraint_on_seeded_targets(robot):
    rng = np.random.default_rng(21)
    found = thrown = 0
    for seed in range(12):
        target = rng.uniform([0.6, -1.2, -1.0], [1.6, 1.2, 0.0])
        plan = tp.plan_throw(robot, target,
                             options=tp.PlannerOptions(seed=seed, release_window=WINDOW))
        if not plan.found:  # no throw at all: nothing to be robust
            assert plan.release_window is None
            continue
        thrown += 1
        if not plan.release_window.met:
            assert "no throw found that lands within 2 mm" in plan.reason
            continue
        found += 1
        assert plan.found and plan.failing == []
        assert np.all(plan.margins["release_window"] >= 0.0)
        assert plan.release_window.worst_error_m <= WINDOW.tolerance_m
        check = tp.check_plan(tp.plan_to_dict(plan))
        assert check.passed
    assert thrown >= 8 and found >= 0.8 * thrown


def test_an_impossible_window_returns_the_nominal_plan_with_its_tolerance(robot):
    window = tp.ReleaseWindow(jitter_s=0.01, tolerance_m=1e-5)
    plan = tp.plan_throw(robot, [1.0, 1.0, -1.0],
                         options=tp.PlannerOptions(release_window=window))
    nominal = tp.plan_throw(robot, [1.0, 1.0, -1.0])
    assert plan.found and not plan.release_window.met
    assert plan.release_window.worst_error_m > window.tolerance_m
    assert plan.objective.total == pytest.approx(nominal.objective.total)
    assert "no throw found that lands within 0.01 mm" in plan.reason
    assert plan.solver.evaluations > nominal.solver.evaluations


def test_the_window_survives_the_plan_file(robot, tmp_path):
    plan = tp.plan_throw(robot, [1.0, 1.0, -1.0],
                         options=tp.PlannerOptions(release_window=WINDOW))
    path = tmp_path / "plan.json"
    tp.write_plan(plan, path)
    again = tp.read_plan(path)
    assert again.release_window == plan.release_window
    np.testing.assert_allclose(again.margins["release_window"],
                               plan.margins["release_window"], rtol=0, atol=1e-12)


def test_cli_exit_codes_for_windows(tmp_path):
    run = [sys.executable, "-m", "throwplan.cli", "plan"]
    done = subprocess.run(run + ["--release-jitter-ms", "5", "--landing-tolerance-mm", "2",
                                 "--json"], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert '"release_window"' in done.stdout
    done = subprocess.run(run + ["--release-jitter-ms", "10", "--landing-tolerance-mm",
                                 "0.01"], capture_output=True, text=True, check=False)
    assert done.returncode == 3 and "best nominal throw" in done.stderr
    done = subprocess.run(run + ["--release-jitter-ms", "5"], capture_output=True, text=True,
                          check=False)
    assert done.returncode == 2 and "--landing-tolerance-mm" in done.stderr
    done = subprocess.run(run + ["--release-jitter-ms", "5", "--landing-tolerance-mm", "2",
                                 "--ball", "tennis"], capture_output=True, text=True,
                          check=False)
    assert done.returncode == 2 and "drag-free" in done.stderr
