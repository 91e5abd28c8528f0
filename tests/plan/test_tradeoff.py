"""The robustness trade-off (issue 19, item 4): points met meet their window densely, the
curve starts at the nominal plan's own worst error, and the command draws it."""

import json
import subprocess
import sys

import numpy as np
import pytest

import throwplan as tp
from throwplan.plan.tradeoff import robustness_tradeoff
from throwplan.throw.release_window import check_window


@pytest.fixture(scope="module")
def tradeoff():
    return robustness_tradeoff(tp.load_robot("powercube6"), [1.0, 1.0, -1.0], [0.005],
                               [2e-3, 5e-4, 1e-5])


def test_points_met_meet_their_tolerance_and_the_impossible_one_is_marked(tradeoff):
    assert tradeoff.nominal_found and len(tradeoff.points) == 3
    loose, tight, impossible = tradeoff.points
    assert loose.met and tight.met and not impossible.met
    for point in (loose, tight):
        assert point.worst_error_m <= point.tolerance_m
    # Tightening from the nominal plan's own worst error costs objective or nothing.
    assert tight.objective >= 0.99 * tradeoff.nominal_objective


def test_the_curve_starts_at_the_nominal_plans_own_worst_error(tradeoff):
    nominal = tp.plan_throw(tp.load_robot("powercube6"), [1.0, 1.0, -1.0])
    own = check_window(nominal.robot, nominal.spline, nominal.target_m, nominal.gravity_m_s2,
                       tp.ReleaseWindow(0.005, 1.0))
    assert tradeoff.nominal_worst_m[0.005] == pytest.approx(own.worst_error_m)
    assert tradeoff.nominal_objective == pytest.approx(nominal.objective.total)


def test_cli_robustness_prints_json_draws_and_says_no_for_an_unreachable_target(tmp_path):
    png = tmp_path / "tradeoff.png"
    run = [sys.executable, "-m", "throwplan.cli", "robustness"]
    done = subprocess.run(run + ["--jitter-ms", "5", "--tolerance-mm", "2", "0.5", "--json",
                                 "--plot", str(png)], capture_output=True, text=True,
                          check=False)
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert len(data["points"]) == 2 and png.stat().st_size > 0
    assert np.isfinite(data["nominal_objective"])
    done = subprocess.run(run + ["--target", "9", "9", "5"], capture_output=True, text=True,
                          check=False)
    assert done.returncode == 3 and "nothing to trade off" in done.stderr
