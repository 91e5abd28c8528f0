"""Azimuth tables: the symmetry they rest on (a throw turned about joint 1 keeps J and
every margin but joint 1's position), the turned starts, the file, and bad input."""

import dataclasses
import json
import math

import numpy as np
import pytest

from throwplan.errors import InputError, UnsupportedKinematicsError
from throwplan.plan import plan_throw
from throwplan.collision import load_scene
from throwplan.plan.continuation import (
    BUILTIN_TABLES,
    DROP_GAP,
    MAX_TABLE_CELLS,
    POLISH_GAP,
    POLISH_THETA_SHIFT_RAD,
    RADIUS_PULL,
    THETA_SLACK_RAD,
    AzimuthTable,
    build_azimuth_table,
    builtin_table,
    polish_azimuth_table,
    problem_fingerprint,
    symmetry_misfit,
    with_ik_candidates,
)
from throwplan.robot import load_robot, robot_from_mapping
from throwplan.throw import ObjectiveWeights, ThrowProblem
from throwplan.throw.layout import KernelStatus
from throwplan.throw.release import ReleaseBounds

SYMMETRY_TOL = 1e-9  # J and margins of a turned throw: round-off of the turned pose only


def _turn(vector, angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * vector[0] - s * vector[1], s * vector[0] + c * vector[1], vector[2]])


@pytest.mark.parametrize("name", ["powercube6", "ur5"])
def test_a_throw_turned_about_joint_1_keeps_j_and_every_margin_but_joint_1s(name):
    # 300 seeded (h, target, turn) triples; the turned h aims at the turned target. The
    # model's kinematics, IK, currents and spline see only the turn of q1.
    robot = load_robot(name)
    bounds = ReleaseBounds.for_robot(robot)
    rng = np.random.default_rng(31)
    compared = 0
    for _ in range(300):
        target = rng.uniform([0.4, -1.2, -0.8], [1.8, 1.2, 0.4])
        h = rng.uniform(bounds.lower, bounds.upper)
        turn = rng.uniform(-0.8, 0.8)
        turned_h = h.copy()
        turned_h[0] += turn
        problem = ThrowProblem(robot, target)
        first = problem.evaluate(h)
        if first.status[0] != KernelStatus.OK:
            continue
        first = problem.evaluate(h, int(first.branch[0]))  # its slot's own reach margin
        # The turned throw on the IK slot of the same arm configuration (joints 2-6): the
        # planner's own choice may differ where joint 1's position margin decides it.
        turned = ThrowProblem(robot, _turn(target, turn))
        slots = turned.evaluate(np.repeat(turned_h[None], turned.ik.n_candidates, axis=0),
                                np.arange(turned.ik.n_candidates))
        same = [k for k in range(turned.ik.n_candidates) if slots.status[k] == KernelStatus.OK
                and np.allclose(slots.q_release_rad[k, 1:], first.q_release_rad[0, 1:],
                                atol=1e-9)]
        if not same:
            continue  # joint 1's turned angle is outside its range
        second = turned.evaluate(turned_h, same[0])
        compared += 1
        assert second.objective[0] == pytest.approx(first.objective[0], rel=SYMMETRY_TOL)
        for group, values in first.margins.items():
            a, b = np.atleast_2d(values.T).T[0], np.atleast_2d(second.margins[group].T).T[0]
            if group.startswith("position"):
                a, b = a[1:], b[1:]
            np.testing.assert_allclose(b, a, rtol=SYMMETRY_TOL, atol=SYMMETRY_TOL,
                                       err_msg=group)
        shift = np.mod(second.q_release_rad[0] - first.q_release_rad[0] + math.pi,
                       2 * math.pi) - math.pi
        np.testing.assert_allclose(shift, [turn, 0, 0, 0, 0, 0], atol=1e-9)
    assert compared >= 100


LAYERS_RAD = (0.0, 1.0)


@pytest.fixture(scope="module")
def table():
    robot = load_robot("powercube6")
    return build_azimuth_table(robot, np.array([1.0, 1.1, 1.2]), np.array([-0.6, -0.5]),
                               azimuth_rad=LAYERS_RAD)


def test_a_table_holds_each_cells_plan_and_turns_it_to_the_targets_azimuth(table):
    robot = load_robot("powercube6")
    bounds = ReleaseBounds.for_robot(robot)
    assert table.theta_bounds_rad == (bounds.lower[0], bounds.upper[0])
    assert table.cells_found == 12 and table.fingerprint == problem_fingerprint(robot)
    np.testing.assert_array_equal(table.azimuth_rad, LAYERS_RAD)
    for layer, azimuth in enumerate(LAYERS_RAD):
        # Each layer's cell is its own azimuth's plan: no better one from the cell's h.
        cell = plan_throw(robot, _turn([1.1, 0.0, -0.5], azimuth),
                          options={"local_starts": 10, "global_samples": 8000},
                          warm_starts=table.h[layer, 1, 1][None])
        assert table.objective[layer, 1, 1] <= cell.objective.total * (1 + 1e-9)
    azimuth = 0.6
    target = _turn([1.13, 0.0, -0.53], azimuth)
    starts = table.starts_for(target)
    # The four corners around (1.13, -0.53) of each layer, the nearer layer (1.0 rad)
    # first, in it the nearest corner: (1.1, -0.5) leads.
    assert starts.shape == (8, 8)
    for row, layer in ((0, 1), (4, 0)):
        # The cell's h turned from its layer to the target, its release radius pulled in.
        expected = table.h[layer, 1, 1].copy()
        expected[0] += azimuth - LAYERS_RAD[layer]
        expected[2] *= RADIUS_PULL
        np.testing.assert_allclose(starts[row], expected)
    warm = plan_throw(robot, target, warm_starts=starts)
    assert warm.found and warm.objective.total <= table.objective[:, 1, 1].min() * 1.05
    assert table.starts_for([3.0, 0.0, -0.5]).shape == (0, 8)  # beyond the grid
    # A cell's start is kept exactly when its theta turned from its layer's azimuth to
    # the target's is within the bounds, or within THETA_SLACK_RAD beyond them (then on
    # the bound).
    kept_counts, clipped = set(), 0
    for azimuth in np.linspace(-math.pi, math.pi, 73):
        starts = table.starts_for(_turn([1.13, 0.0, -0.53], azimuth))
        turned = [table.h[k, a, b, 0] + math.remainder(azimuth - LAYERS_RAD[k], math.tau)
                  for k in range(2) for a in (1, 2) for b in (0, 1)]
        expected = sorted(min(max(theta, -math.pi / 2), math.pi / 2) for theta in turned
                          if abs(theta) <= math.pi / 2 + THETA_SLACK_RAD)
        np.testing.assert_allclose(sorted(starts[:, 0]), expected)
        kept_counts.add(len(expected))
        clipped += sum(math.pi / 2 < abs(theta) <= math.pi / 2 + THETA_SLACK_RAD
                       for theta in turned)
    assert {0, 8} <= kept_counts and clipped > 0  # none, all, and some put on the bound
    for bad in ([1.0, 0.0], [1.0, float("nan"), 0.0], "here"):
        with pytest.raises(InputError):
            table.starts_for(bad)


def _cell_evaluation(robot, table, layer, a, b, slot):
    target = _turn([table.radius_m[a], 0.0, table.height_m[b]], table.azimuth_rad[layer])
    np.testing.assert_allclose(table.cell_target_m(layer, a, b), target, rtol=0, atol=1e-12)
    return ThrowProblem(robot, target).evaluate(table.h[layer, a, b], slot)


def test_each_cell_holds_the_ik_slot_of_its_throw_and_its_starts_carry_it(table):
    robot = load_robot("powercube6")
    for layer, a, b in zip(*np.nonzero(table.found)):
        slot = int(table.ik_candidate[layer, a, b])
        evaluation = _cell_evaluation(robot, table, layer, a, b, slot)
        assert slot >= 0 and evaluation.feasible[0]
        assert abs(evaluation.objective[0] - table.objective[layer, a, b]) <= 1e-9 * abs(
            table.objective[layer, a, b])
    assert np.all(table.ik_candidate[~table.found] == -1)
    target = _turn([1.13, 0.0, -0.53], 0.6)
    starts = table.candidates_for(target)
    np.testing.assert_array_equal(starts.h, table.starts_for(target))
    # The nearer layer's (1.1, -0.5) cell leads, then its other corners; then layer 0's.
    assert starts.ik_candidate[0] == table.ik_candidate[1, 1, 1]
    assert starts.ik_candidate[4] == table.ik_candidate[0, 1, 1]
    # Slots found again from the cells alone reproduce every stored J.
    erased = dataclasses.replace(table, ik_candidate=None)
    assert np.all(erased.ik_candidate == -1)
    again = with_ik_candidates(robot, erased)
    assert again.provenance["ik_candidate"]["unmatched"] == 0
    for layer, a, b in zip(*np.nonzero(table.found)):
        evaluation = _cell_evaluation(robot, again, layer, a, b,
                                      int(again.ik_candidate[layer, a, b]))
        assert evaluation.feasible[0] and abs(
            evaluation.objective[0] - table.objective[layer, a, b]) <= 1e-9 * abs(
            table.objective[layer, a, b])
    with pytest.raises(InputError, match="another problem"):
        with_ik_candidates(robot, table, weights=(1.0, 2.0, 3.0))


def test_a_polish_keeps_a_cheaper_replan_of_a_cell_only_near_its_theta(table):
    # Two cells' stored J raised by 5 %: each re-plan is then cheaper than the stored J;
    # the first cell's throw is taken (h, J and slot of the re-plan, which reproduce at
    # the cell's target), the second's is not, its stored theta moved beyond the shift.
    robot = load_robot("powercube6")
    cells = [tuple(c) for c in np.argwhere(table.found)]
    first, second = cells[0], cells[-1]
    objective, h = table.objective.copy(), table.h.copy()
    objective[first] *= 1.05
    objective[second] *= 1.05
    h[second][0] += 2 * POLISH_THETA_SHIFT_RAD
    worse = dataclasses.replace(table, objective=objective, h=h)
    done = []
    polished = polish_azimuth_table(robot, worse, options={"local_starts": 3,
                                                           "global_samples": 2000},
                                    progress=lambda k, n: done.append((k, n)))
    assert done[-1] == (len(cells), len(cells))
    assert polished.objective[first] < objective[first] * (1 - POLISH_GAP)
    assert polished.objective[first] == pytest.approx(table.objective[first], rel=0.01)
    evaluation = _cell_evaluation(robot, polished, *first, int(polished.ik_candidate[first]))
    assert evaluation.feasible[0] and evaluation.objective[0] == pytest.approx(
        polished.objective[first], rel=1e-9)
    np.testing.assert_array_equal(polished.h[second], h[second])
    assert polished.objective[second] == objective[second]
    # No cell got costlier, and a cell left alone is bitwise as it was.
    assert np.all(polished.objective[table.found] <= objective[table.found])
    unchanged = polished.objective == objective
    np.testing.assert_array_equal(polished.h[unchanged], h[unchanged])
    assert polished.provenance["polish"]["improved"] == int((~unchanged & table.found).sum())
    with pytest.raises(InputError, match="another problem"):
        polish_azimuth_table(robot, table, weights=(1.0, 2.0, 3.0))


def test_a_builtin_tables_cells_are_throws_of_their_targets_on_their_slots():
    # 60 seeded cells of each shipped table, re-evaluated at their own targets.
    rng = np.random.default_rng(27)
    for name in sorted(path.stem for path in BUILTIN_TABLES.glob("*.json")):
        robot = load_robot(name)
        table = AzimuthTable.read(BUILTIN_TABLES / f"{name}.json")
        cells = np.argwhere(table.found)
        for layer, a, b in cells[rng.choice(len(cells), 60, replace=False)]:
            evaluation = _cell_evaluation(robot, table, layer, a, b,
                                          int(table.ik_candidate[layer, a, b]))
            assert evaluation.feasible[0], (name, layer, a, b)
            assert abs(evaluation.objective[0] - table.objective[layer, a, b]) <= 1e-9 * abs(
                table.objective[layer, a, b]), (name, layer, a, b)


def test_a_table_file_of_one_layer_reads_as_the_azimuth_0_layer(table, tmp_path):
    data = table.to_dict()
    data.update(schema="throwplan.azimuth_table/1", found=data["found"][0], h=data["h"][0],
                objective=data["objective"][0])
    del data["azimuth_rad"]
    path = tmp_path / "old.json"
    path.write_text(json.dumps(data))
    old = AzimuthTable.read(path)
    np.testing.assert_array_equal(old.azimuth_rad, [0.0])
    np.testing.assert_array_equal(old.h[0], table.h[0])
    np.testing.assert_array_equal(old.objective[0], table.objective[0])
    assert np.all(old.ik_candidate == -1)  # not stored before /3: unknown
    data = table.to_dict()
    data.update(schema="throwplan.azimuth_table/2")
    del data["ik_candidate"]
    path.write_text(json.dumps(data))
    np.testing.assert_array_equal(AzimuthTable.read(path).h, table.h)
    assert np.all(AzimuthTable.read(path).ik_candidate == -1)


def test_a_table_survives_its_file(table, tmp_path):
    path = tmp_path / "table.json"
    table.write(path)
    again = AzimuthTable.read(path)
    for name in ("radius_m", "height_m", "azimuth_rad", "found", "h", "objective",
                 "ik_candidate"):
        np.testing.assert_array_equal(getattr(again, name), getattr(table, name), name)
    assert again.fingerprint == table.fingerprint and again.robot == "powercube6"
    assert again.theta_bounds_rad == table.theta_bounds_rad


@pytest.mark.parametrize("edit, field", [
    (lambda d: d.update(schema="other/1"), "schema"),
    (lambda d: d.update(radius_m=[1.0, 1.0, 1.2]), "radius_m"),
    (lambda d: d.update(height_m=[-0.6]), "found"),
    (lambda d: d["h"][0][0][0].__setitem__(0, float("nan")), "h"),
    (lambda d: d.update(azimuth_rad=[0.0, 4.0]), "azimuth_rad"),
    (lambda d: d.update(azimuth_rad=[0.0]), "found"),
    (lambda d: d.pop("fingerprint"), None),
    (lambda d: d["ik_candidate"][0][0].__setitem__(0, 1.5), "ik_candidate"),
    (lambda d: d["ik_candidate"][0][1].__setitem__(0, -2), "ik_candidate"),
    (lambda d: d.update(ik_candidate=[[1, 2]]), "ik_candidate"),
    (lambda d: d.pop("ik_candidate"), None),
])
def test_a_damaged_table_file_is_refused_naming_the_field(table, tmp_path, edit, field):
    data = table.to_dict()
    edit(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(InputError, match="azimuth table") as info:
        AzimuthTable.read(path)
    assert info.value.field == field


def test_bytes_that_are_no_table_are_refused(tmp_path):
    path = tmp_path / "noise.json"
    path.write_bytes(bytes(range(256)))
    with pytest.raises(InputError, match="azimuth table"):
        AzimuthTable.read(path)


def test_a_grid_beyond_the_cell_bound_is_refused_before_any_plan():
    side = int(math.isqrt(MAX_TABLE_CELLS)) + 1
    with pytest.raises(InputError, match="at most"):
        build_azimuth_table(load_robot("powercube6"), np.linspace(0.1, 2.0, side),
                            np.linspace(-1.0, 0.5, side))


def test_an_arm_without_the_symmetry_is_refused():
    data = load_robot("ur5").description.model_dump()
    data["joints"][0]["mdh"]["a_m"] = 0.05  # joint 1 beside the base's z axis
    robot = robot_from_mapping(data)
    assert "not the base's z axis" in symmetry_misfit(robot)
    with pytest.raises(UnsupportedKinematicsError, match="symmetry about joint 1"):
        build_azimuth_table(robot, np.array([1.0]), np.array([-0.5]))


def test_the_builtin_tables_are_the_builtin_arms_as_they_are():
    # A table is of its problem: the built-in arm's description, the built-in scene, the
    # default weights and bounds. Editing an arm's file without rebuilding its table fails
    # here (the planner would silently stop using it).
    names = sorted(path.stem for path in BUILTIN_TABLES.glob("*.json"))
    assert names, "no built-in tables"
    for name in names:
        robot = load_robot(name)
        table = AzimuthTable.read(BUILTIN_TABLES / f"{name}.json")
        assert table.robot == name and table.fingerprint == problem_fingerprint(robot), name
        assert builtin_table(robot, None, ObjectiveWeights(),
                             ReleaseBounds.for_robot(robot)) is not None


def test_a_builtin_table_serves_only_its_own_problem():
    robot = load_robot("powercube6")
    bounds = ReleaseBounds.for_robot(robot)
    assert builtin_table(robot, load_scene(), ObjectiveWeights(), bounds) is not None
    assert builtin_table(robot, load_scene("table_bin"), ObjectiveWeights(), bounds) is None
    assert builtin_table(robot, None, ObjectiveWeights(k_time=20.0), bounds) is None
    narrow = ReleaseBounds(bounds.lower, np.where(np.arange(8) == 2, 0.9, bounds.upper))
    assert builtin_table(robot, None, ObjectiveWeights(), narrow) is None


def test_a_default_plan_starts_from_the_table_and_can_be_told_not_to():
    robot = load_robot("powercube6")
    target = _turn([1.3, 0.0, -0.4], 0.7)
    with_table = plan_throw(robot, target)
    without = plan_throw(robot, target, options={"azimuth_table": False})
    assert with_table.found and without.found
    assert with_table.solver.warm_starts > 0 and without.solver.warm_starts == 0
    # The caller's own warm starts take the table's place.
    given = plan_throw(robot, target, warm_starts=np.asarray(without.h)[None])
    assert given.solver.warm_starts == 1


def test_a_callers_table_starts_the_search_as_the_builtin_one_does():
    # The built-in table read from its file and given: its starts on their slots, first,
    # as the built-in path runs them; the same plans, bitwise, whatever azimuth_table says.
    robot = load_robot("powercube6")
    given = AzimuthTable.read(BUILTIN_TABLES / "powercube6.json")
    rng = np.random.default_rng(28)
    for target in rng.uniform([0.7, -1.0, -0.8], [1.3, 1.0, -0.1], size=(4, 3)):
        builtin = plan_throw(robot, target)
        for options in (None, {"azimuth_table": False}):
            plan = plan_throw(robot, target, options=options, table=given)
            assert plan.solver.warm_starts == builtin.solver.warm_starts
            assert plan.found == builtin.found
            np.testing.assert_array_equal(np.asarray(plan.h), np.asarray(builtin.h))
            assert plan.release.ik_candidate == builtin.release.ik_candidate


def test_a_callers_table_of_another_problem_or_use_is_refused(table):
    robot = load_robot("powercube6")
    target = np.array([1.1, 0.2, -0.5])
    cases = [({"weights": ObjectiveWeights(k_time=20.0)}, "another problem"),
             ({"scene": "table_bin"}, "another problem"),
             ({"warm_starts": np.zeros((1, 8))}, "warm starts"),
             ({"ball": "tennis"}, "drag"),
             ({"target_velocity_m_s": [0.1, 0.0, 0.0]}, "target's velocity")]
    for kwargs, named in cases:
        with pytest.raises(InputError, match=named) as caught:
            plan_throw(robot, target, table=table, **kwargs)
        assert caught.value.field == "table"
    with pytest.raises(InputError, match="AzimuthTable") as caught:
        plan_throw(robot, target, table="powercube6.json")
    assert caught.value.field == "table"
    with pytest.raises(UnsupportedKinematicsError, match="6R"):
        plan_throw(load_robot("panda"), target, table=table)


def test_a_cell_stretched_to_its_reach_starts_inside_it():
    # ur5, a target 3 cm from its cells (bench_optimality.py's region, seed 1717): each
    # cell's best throw has the arm at its reach, and turned to this target the release
    # pose is out of it; pulled in by RADIUS_PULL every start is within reach, and a run
    # from any one reaches the best-known throw (24.0271, an exhaustive run's).
    robot = load_robot("ur5")
    target = np.array([0.83425204, 0.59310301, -0.52271707])
    table = AzimuthTable.read(BUILTIN_TABLES / "ur5.json")
    problem = ThrowProblem(robot, target)
    starts = table.starts_for(target)
    assert len(starts) >= 4
    as_cells = starts.copy()
    as_cells[:, 2] /= RADIUS_PULL
    assert np.all(problem.evaluate(as_cells).status != KernelStatus.OK)
    assert np.all(problem.evaluate(starts).status == KernelStatus.OK)
    one = {"azimuth_table": False, "local_starts": 1, "global_samples": 1,
           "restart_samples": 0, "collision_fallback_starts": 0}
    plan = plan_throw(robot, target, warm_starts=starts[:1], options=one)
    assert plan.found and plan.objective.total <= 24.0271 * (1 + 1e-3)
    unpulled = plan_throw(robot, target, warm_starts=as_cells[:1], options=one)
    assert not unpulled.found


def test_a_cell_holding_a_drop_is_no_start_given_the_floor():
    # powercube6's table: the cells below the release centre hold drops (J on the floor,
    # the ball let go at rest above the cell's target), which are no throw of a target
    # beside them; given the problem's floor they are left out, the throws kept.
    robot = load_robot("powercube6")
    table = AzimuthTable.read(BUILTIN_TABLES / "powercube6.json")
    floor = ObjectiveWeights().floor(ReleaseBounds.for_robot(robot))
    drops = table.found & (table.objective - floor <= DROP_GAP * floor)
    throws = table.found & ~drops
    assert drops.sum() > 100 and throws.sum() > 100
    mixed = 0
    for layer, a, b in zip(*np.nonzero(drops[:, :-1, :-1] & throws[:, 1:, :-1])):
        target = _turn([table.radius_m[a] + 0.025, 0.0, table.height_m[b] + 0.025],
                       float(table.azimuth_rad[layer]))
        every = table.starts_for(target)
        kept = table.starts_for(target, floor_objective=floor)
        assert 0 < len(kept) < len(every)
        mixed += 1
        if mixed == 20:
            break
    assert mixed == 20
    with pytest.raises(InputError, match="floor_objective"):
        table.starts_for([1.0, 0.0, -0.5], floor_objective=float("nan"))
