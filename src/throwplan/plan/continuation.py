"""Continuation over the arm's symmetry about joint 1: one table of best-known throws per
(radius, height), turned to any target's azimuth as the plan's start.

When joint 1 is vertical through the release centre (gravity along -z, release point
azimuth theta measured about that axis) a target turned about the axis by beta has the
throws of the unturned one turned with it: the same h with theta + beta, the same joint
angles but q1 + beta, so the same J and every margin but joint 1's position and theta's
bound (a scene that is not round about the axis, such as a base's square boxes, breaks
it a little; the turned h is a start, which the plan re-evaluates). The basins of a
target are those of every target on its circle, and a search from random samples finds
different ones at different azimuths (docs/benchmarks.md, "Session 25"): a best-known h
per (r, z), found once on a few half-planes, starts each plan in the best basin.

A throw turned by beta has theta + beta, and theta's bounds stay where they are: the
throws of one half-plane that a target at azimuth beta can use are those whose theta
relative to the half-plane lies within the bounds less beta. A table therefore holds
layers, each the grid planned on the half-plane at one azimuth (by default -60, 0 and
+60 deg): a target takes the cells of every layer whose turned theta is within the
bounds (a throw reaching across the base, theta 100 deg from the target, is a cell of
the +-60 deg layers).

:class:`AzimuthTable` holds those grids (:func:`build_azimuth_table`, ``throwplan table
build``: each cell planned by a wider search than the default, warm-started from its
solved neighbours, continuation from neighbouring targets), written and read as JSON;
:meth:`AzimuthTable.candidates_for` turns the cells around a target to its azimuth (its
drops left out given the problem's floor), each with its IK slot, the starts of
``plan_throw(..., table=table)`` (``throwplan plan --table``).
The built-in 6R arms ship theirs (:data:`BUILTIN_TABLES`), which a plan of their problem
uses unasked (:func:`builtin_table`, ``PlannerOptions.azimuth_table``).
"""

from __future__ import annotations

import functools
import json
import math
import threading
from collections import OrderedDict
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from throwplan._atomic import write_text_atomic
from throwplan._files import read_text
from throwplan.errors import InputError, UnsupportedKinematicsError
from throwplan.robot import Robot
from throwplan.throw.release import ReleaseBounds
from throwplan.throw.target import target_point

TABLE_SCHEMA = "throwplan.azimuth_table/3"
OLD_SCHEMAS = ("throwplan.azimuth_table/1", "throwplan.azimuth_table/2")
"""Schemas read as well: /1 is a table of one layer, at azimuth 0; neither it nor /2
holds the cells' IK candidate slots (read as -1, unknown)."""
MAX_TABLE_CELLS = 100_000
"""Most cells a table may hold (its grid's size bound, over every layer: 100 000 cells of
8 values)."""
DEFAULT_AZIMUTHS_RAD = (-math.pi / 3, 0.0, math.pi / 3)
"""The layers a table is built on by default: with theta's bounds of +-90 deg they give
every target in front of the arm (azimuth within +-90 deg) cells whose turned theta
ranges over +-150 deg about the target's azimuth."""
BUILD_OPTIONS = {"local_starts": 10, "global_samples": 8000, "azimuth_table": False}
"""The planner options of a table's cells: a wider search than the default's 3 starts of
4000 samples (on the paper's target 10 starts find J = 28.570, the best known), and not
from a built-in table (a table is built from its grid alone)."""
THETA_SLACK_RAD = 0.25
"""How far beyond theta's bounds a turned cell's theta may fall and still be a start (put
on the bound): a target whose best throw has theta on its bound gets from the cells
around it thetas a few degrees past it (powercube6, a target at 10 deg: its best throw's
theta on the bound, the +60 deg layer's four cells 0.6-7.6 deg beyond)."""
RADIUS_PULL = 0.99
"""A turned cell's release radius is scaled by this: a cell's best throw often has the arm
stretched to its reach at release, and the target's own ball velocity, a few cm away,
turns the wrist out of it (the pose unreachable or singular, from where a local run
finds nothing); 1 % inside, the run starts within reach (ur5, a target 3 cm from its
cells: none of the four cells' throws reachable as they were, each one 1 % inside
reached the best-known throw)."""
DROP_GAP = 1e-3
"""A cell whose J is within this fraction of the floor (``ObjectiveWeights.floor``) holds a
drop (:mod:`throwplan.throw.drop`): the ball let go at rest above that cell's target,
which is no throw of another target (and the plan checks the target's own drop first):
turned to a target beside it, it is a slow toss the drop region's edge stops (powercube6,
a target at a drop cell's edge: those starts ended nowhere or 25 % above the throw its
other cells reached). In powercube6's table 1584 of the 3415 cells with a throw are
within it, two more within 1 %."""
POLISH_OPTIONS = {"local_starts": 60, "global_samples": 40_000}
"""The planner options of :func:`polish_azimuth_table`'s re-plans: bench_optimality.py's
exhaustive run (its starts after the polished table's own)."""
POLISH_GAP = 1e-3
"""How much cheaper (a fraction of the cell's J) a re-plan's throw must be to replace the
cell's: the 0.1 % within which bench_optimality.py counts a plan as the best known."""
POLISH_THETA_SHIFT_RAD = 0.2
"""How far a polished cell's theta may move from its throw's: a cell is a start for the
targets at the azimuths its throw turns to with theta within the bounds (and
THETA_SLACK_RAD), so a cheaper throw with another theta serves other azimuths (powercube6:
of 203 cells cheaper by the exhaustive run, taken all, one target's only table start was
lost and its plan became a "no"; docs/benchmarks.md, "Session 28")."""
SLOT_MATCH_TOL = 1e-9
"""Relative difference of J within which a slot's evaluation of a cell's h is its stored
throw (:func:`with_ik_candidates`): round-off of the stored h only."""
AXIS_TOL = 1e-9
"""How far from vertical joint 1's axis, and from the axis the release centre, may be."""


def symmetry_misfit(robot: Robot) -> str | None:
    """Why turning a throw about joint 1 does not give a throw of the turned target (None
    when it does): joint 1 must be the base's z axis (MDH row 1 without twist or offset
    from it) and the release centre on it."""
    if abs(math.sin(robot.mdh_alpha_rad[0])) > AXIS_TOL or abs(robot.mdh_a_m[0]) > AXIS_TOL:
        return (f"joint 1 is not the base's z axis (alpha_0 = {robot.mdh_alpha_rad[0]} rad, "
                f"a_0 = {robot.mdh_a_m[0]} m)")
    centre = robot.release_centre_m
    if math.hypot(centre[0], centre[1]) > AXIS_TOL:
        return f"the release centre {centre.tolist()} m is off joint 1's axis"
    return None


class TableStarts(NamedTuple):
    """A table's starts for one target (:meth:`AzimuthTable.candidates_for`).

    Attributes:
        h: The turned cells' release vectors, (M, 8).
        ik_candidate: Each cell's IK candidate slot (-1: unknown), (M,).
    """

    h: np.ndarray
    ik_candidate: np.ndarray


@dataclass(frozen=True)
class AzimuthTable:
    """Best-known release vectors on grids of (radius, height) about joint 1's axis, one
    grid (layer) per azimuth.

    Attributes:
        robot: The arm's name.
        fingerprint: What the cells are throws of (robot, scene, weights, bounds:
            :func:`throwplan.kb.fingerprint`); a table is used only for that problem.
        radius_m: The grid's horizontal distances from joint 1's axis, increasing (R,).
        height_m: The grid's heights of the target (base frame z), increasing (Z,).
        found: Whether the cell has a throw (L, R, Z).
        h: The cell's best-known h for the target at its layer's azimuth, (L, R, Z, 8)
            (zeros where none was found).
        objective: Its J (L, R, Z) (inf where none was found).
        theta_bounds_rad: The bounds of h's theta the cells were planned in (lower, upper):
            a turned h beyond them by more than :data:`THETA_SLACK_RAD` is no start.
        azimuth_rad: The layers' azimuths (L,), increasing, within [-pi, pi].
        provenance: How the table was built (options, counts).
        ik_candidate: The IK candidate slot of each cell's throw
            (``ReleaseState.ik_candidate``; -1 where none was found or it is unknown),
            (L, R, Z) int; None: all unknown. Turning a throw about joint 1 changes q1
            only, so the slot is the turned throw's too.
    """

    robot: str
    fingerprint: str
    radius_m: np.ndarray
    height_m: np.ndarray
    found: np.ndarray
    h: np.ndarray
    objective: np.ndarray
    theta_bounds_rad: tuple[float, float] = (-math.pi / 2, math.pi / 2)
    azimuth_rad: np.ndarray = field(default_factory=lambda: np.zeros(1))
    provenance: dict[str, Any] = field(default_factory=dict)
    ik_candidate: np.ndarray | None = None

    def __post_init__(self) -> None:
        r, z = np.asarray(self.radius_m, float), np.asarray(self.height_m, float)
        layers = np.asarray(self.azimuth_rad, float)
        for name, grid in (("radius_m", r), ("height_m", z), ("azimuth_rad", layers)):
            if grid.ndim != 1 or grid.size < 1 or not np.all(np.isfinite(grid)) or np.any(
                    np.diff(grid) <= 0.0):
                raise InputError(f"azimuth table {name} must be finite and increasing, got "
                                 f"shape {grid.shape}", field=name)
        if np.any(r < 0.0):
            raise InputError("azimuth table radius_m must be >= 0", field="radius_m",
                             value=float(r.min()), allowed=">= 0")
        if np.any(np.abs(layers) > math.pi):
            raise InputError("azimuth table azimuth_rad must be within [-pi, pi]",
                             field="azimuth_rad", value=float(np.abs(layers).max()),
                             allowed="[-pi, pi]")
        cells = layers.size * r.size * z.size
        if cells > MAX_TABLE_CELLS:
            raise InputError(f"azimuth table of {layers.size} x {r.size} x {z.size} cells; at "
                             f"most {MAX_TABLE_CELLS}", field="radius_m", value=cells,
                             allowed=f"<= {MAX_TABLE_CELLS} cells")
        grid = (layers.size, r.size, z.size)
        shapes = {"found": grid, "h": grid + (8,), "objective": grid}
        for name, shape in shapes.items():
            value = np.asarray(getattr(self, name))
            if value.shape != shape:
                raise InputError(f"azimuth table {name} has shape {value.shape}, the grid "
                                 f"needs {shape}", field=name, value=value.shape,
                                 allowed=str(shape))
        found = np.asarray(self.found, dtype=bool)
        h, objective = np.asarray(self.h, float), np.asarray(self.objective, float)
        if not np.all(np.isfinite(h[found])) or not np.all(np.isfinite(objective[found])):
            raise InputError("azimuth table: a found cell's h or objective is not finite",
                             field="h")
        lower, upper = (float(v) for v in self.theta_bounds_rad)
        if not (math.isfinite(lower) and math.isfinite(upper) and lower < upper):
            raise InputError(f"azimuth table theta_bounds_rad = {self.theta_bounds_rad}; it "
                             "must be finite and increasing", field="theta_bounds_rad",
                             value=self.theta_bounds_rad)
        object.__setattr__(self, "theta_bounds_rad", (lower, upper))
        slots = (np.full(grid, -1, dtype=np.int64) if self.ik_candidate is None
                 else np.asarray(self.ik_candidate))
        if slots.shape != grid or not (np.issubdtype(slots.dtype, np.integer)
                                       or np.all(np.mod(slots, 1) == 0)):
            raise InputError(f"azimuth table ik_candidate must be integers of the grid's "
                             f"shape {grid}, got shape {slots.shape}", field="ik_candidate",
                             value=slots.shape, allowed=str(grid))
        slots = np.where(found, slots, -1).astype(np.int64)
        if np.any(slots < -1):
            raise InputError("azimuth table ik_candidate must be >= -1", field="ik_candidate",
                             value=int(slots.min()), allowed=">= -1")
        for name, value in (("radius_m", r), ("height_m", z), ("azimuth_rad", layers),
                            ("found", found), ("h", h), ("objective", objective),
                            ("ik_candidate", slots)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def cells_found(self) -> int:
        """How many cells have a throw."""
        return int(self.found.sum())

    def cell_target_m(self, layer: int, radius_index: int, height_index: int) -> np.ndarray:
        """The target a cell was planned for: (r cos a, r sin a, z) of its layer's azimuth
        a, (3,)."""
        azimuth, radius = self.azimuth_rad[layer], self.radius_m[radius_index]
        return np.array([radius * math.cos(azimuth), radius * math.sin(azimuth),
                         self.height_m[height_index]])

    def starts_for(self, target_m, floor_objective: float | None = None) -> np.ndarray:
        """The release vectors of :meth:`candidates_for` (M, 8), without their slots (as
        ``plan_throw``'s ``warm_starts``; ``table=`` runs them on their slots)."""
        return self.candidates_for(target_m, floor_objective).h

    def candidates_for(self, target_m, floor_objective: float | None = None) -> TableStarts:
        """The found cells around a target (the up to four grid corners of its (r, z) in
        every layer), the nearest layer first and in it the nearest corner, each turned
        from its layer's azimuth to the target's (theta + the difference), kept where
        that is within ``theta_bounds_rad`` or up to :data:`THETA_SLACK_RAD` beyond them
        (then put on the bound), its release radius scaled by :data:`RADIUS_PULL`, with
        the cell's IK candidate slot; M = 0 outside the grid.

        Args:
            target_m: The target (3,), base frame.
            floor_objective: The least J of the problem (``ObjectiveWeights.floor``):
                cells within :data:`DROP_GAP` of it (drops) are left out; None keeps
                them.

        Raises:
            InputError: for a target that is not three finite numbers, or a floor
                that is not a finite number.
        """
        if floor_objective is not None and not (
                isinstance(floor_objective, (int, float, np.floating))
                and math.isfinite(floor_objective)):
            raise InputError(f"floor_objective = {floor_objective!r}; it must be a finite "
                             "number or None", field="floor_objective", value=floor_objective)
        target = target_point(target_m)
        r, z = math.hypot(target[0], target[1]), float(target[2])
        azimuth = math.atan2(target[1], target[0])
        radius, height = self.radius_m, self.height_m
        if not (radius[0] <= r <= radius[-1] and height[0] <= z <= height[-1]):
            return TableStarts(np.zeros((0, 8)), np.zeros(0, dtype=np.int64))
        i = int(np.clip(np.searchsorted(radius, r) - 1, 0, max(radius.size - 2, 0)))
        k = int(np.clip(np.searchsorted(height, z) - 1, 0, max(height.size - 2, 0)))
        corners = {(a, b) for a in (i, min(i + 1, radius.size - 1))
                   for b in (k, min(k + 1, height.size - 1))}
        ordered = sorted(corners, key=lambda c: (radius[c[0]] - r) ** 2 + (height[c[1]] - z) ** 2)
        turns = [math.remainder(azimuth - layer, math.tau) for layer in self.azimuth_rad]
        lower, upper = self.theta_bounds_rad
        starts, slots = [], []
        for layer in sorted(range(len(turns)), key=lambda k: abs(turns[k])):
            for a, b in ordered:
                if not self.found[layer, a, b] or (
                        floor_objective is not None and self.objective[layer, a, b]
                        - floor_objective <= DROP_GAP * abs(floor_objective)):
                    continue
                h = self.h[layer, a, b].copy()
                h[0] += turns[layer]
                if lower - THETA_SLACK_RAD <= h[0] <= upper + THETA_SLACK_RAD:
                    h[0] = min(max(h[0], lower), upper)
                    h[2] *= RADIUS_PULL
                    starts.append(h)
                    slots.append(self.ik_candidate[layer, a, b])
        return TableStarts(np.array(starts).reshape(-1, 8), np.array(slots, dtype=np.int64))

    def to_dict(self) -> dict[str, Any]:
        """The table as the JSON-ready mapping :meth:`write` writes."""
        return {"schema": TABLE_SCHEMA, "robot": self.robot, "fingerprint": self.fingerprint,
                "radius_m": self.radius_m.tolist(), "height_m": self.height_m.tolist(),
                "azimuth_rad": self.azimuth_rad.tolist(),
                "found": self.found.astype(int).tolist(),
                "h": np.where(self.found[..., None], self.h, 0.0).tolist(),
                "objective": np.where(self.found, self.objective, -1.0).tolist(),
                "ik_candidate": self.ik_candidate.tolist(),
                "theta_bounds_rad": list(self.theta_bounds_rad), "provenance": self.provenance}

    def write(self, path: str | Path) -> None:
        """Write the table as JSON, atomically."""
        write_text_atomic(path, json.dumps(self.to_dict()))

    @classmethod
    def read(cls, path: str | Path) -> AzimuthTable:
        """Read a table written by :meth:`write`.

        Raises:
            InputError: naming the file and what in it is missing or malformed.
        """
        source = f"azimuth table '{path}'"
        try:
            data = json.loads(read_text(path, "azimuth table"))
        except json.JSONDecodeError as error:
            raise InputError(f"{source} is not JSON: {error}", field="azimuth table") from None
        schema = data.get("schema") if isinstance(data, dict) else None
        if schema != TABLE_SCHEMA and schema not in OLD_SCHEMAS:
            raise InputError(f"{source} is not a {TABLE_SCHEMA} file", field="schema",
                             allowed=TABLE_SCHEMA)
        try:
            found = np.asarray(data["found"], dtype=bool)
            h, objective = (np.asarray(data[name], dtype=float) for name in ("h", "objective"))
            slots = None  # /1 and /2: unknown
            if schema == OLD_SCHEMAS[0]:  # one layer, at azimuth 0
                found, h, objective = found[None], h[None], objective[None]
                layers = np.zeros(1)
            else:
                layers = np.asarray(data["azimuth_rad"], dtype=float)
            if schema == TABLE_SCHEMA:
                slots = np.asarray(data["ik_candidate"], dtype=float)
            return cls(robot=str(data["robot"]), fingerprint=str(data["fingerprint"]),
                       radius_m=np.asarray(data["radius_m"], dtype=float),
                       height_m=np.asarray(data["height_m"], dtype=float), found=found,
                       h=h, objective=np.where(found, objective, np.inf),
                       theta_bounds_rad=tuple(data["theta_bounds_rad"]), azimuth_rad=layers,
                       provenance=dict(data.get("provenance", {})), ik_candidate=slots)
        except InputError as error:
            raise InputError(f"{source}: {error}", field=error.field, value=error.value,
                             allowed=error.allowed) from None
        except (KeyError, TypeError, ValueError) as error:
            raise InputError(f"{source} has a missing or malformed field: "
                             f"{type(error).__name__}: {error}") from None


def problem_fingerprint(robot: Robot, scene=None, weights=None, bounds=None) -> str:
    """The fingerprint a table of this problem carries: that of a knowledge base of it
    (:func:`throwplan.kb.fingerprint`), the defaults filled in as ``plan_throw`` does."""
    from throwplan.kb.store import _problem, fingerprint

    return fingerprint(_problem(robot, scene, weights, bounds))


def build_azimuth_table(robot: Robot, radius_m, height_m, scene=None, weights=None,
                        bounds: ReleaseBounds | None = None, options=None,
                        progress=None, azimuth_rad=DEFAULT_AZIMUTHS_RAD) -> AzimuthTable:
    """Plan every cell's target (r cos a, r sin a, z) of every layer's azimuth a and keep
    its best throw: each by ``options`` (default :data:`BUILD_OPTIONS`) in two sweeps over
    the layer's grid, warm-started from the neighbours already planned (forward: the cells
    before it in r and in z; backward: every found neighbour and itself), so that a basin
    found once carries over the grid.

    Args:
        robot: A 6R arm whose joint 1 is the base's z axis (:func:`symmetry_misfit`).
        radius_m, height_m: The grid, increasing.
        scene, weights, bounds: The problem (defaults as ``plan_throw``'s).
        options: Planner options of each cell (a mapping or PlannerOptions).
        progress: Called with (plans done, plans) after each cell's plan (two per cell
            and layer), or None.
        azimuth_rad: The layers' azimuths, increasing, within [-pi, pi].

    Raises:
        UnsupportedKinematicsError: for an arm without the symmetry, or a 7R arm.
        InputError: for a grid that is not finite and increasing or too large.
    """
    from throwplan.plan.optimize import plan_throw

    robot.require_six_joints("an azimuth table")
    misfit = symmetry_misfit(robot)
    if misfit is not None:
        raise UnsupportedKinematicsError(f"robot '{robot.name}': {misfit}; an azimuth table "
                                         "needs the arm's symmetry about joint 1",
                                         field="robot", value=robot.name)
    radius, height = np.asarray(radius_m, float), np.asarray(height_m, float)
    layers = np.atleast_1d(np.asarray(azimuth_rad, float))
    shape = (layers.size, radius.size, height.size)
    # The grid is checked (finite, increasing, bounded) before any cell is planned.
    AzimuthTable(robot.name, "", radius, height, np.zeros(shape, bool), np.zeros(shape + (8,)),
                 np.full(shape, np.inf), azimuth_rad=layers)
    options = options if options is not None else BUILD_OPTIONS
    bounds = bounds or ReleaseBounds.for_robot(robot)
    found, h, objective = np.zeros(shape, bool), np.zeros(shape + (8,)), np.full(shape, np.inf)
    slots = np.full(shape, -1, dtype=np.int64)
    cells = [(a, b) for a in range(radius.size) for b in range(height.size)]
    plans = 2 * len(cells) * layers.size
    for layer, azimuth in enumerate(layers):
        turn = np.array([math.cos(azimuth), math.sin(azimuth)])
        # Two sweeps: forward, each cell warm-started from those before it in r and in z,
        # then backward from every found neighbour and itself, so that a basin found
        # anywhere on the grid reaches the cells on both sides of it.
        for sweep, order in enumerate((cells, cells[::-1])):
            for done, (a, b) in enumerate(order):
                near = ((a - 1, b), (a, b - 1)) if sweep == 0 else (
                    (a, b), (a + 1, b), (a, b + 1), (a - 1, b), (a, b - 1))
                warm = [h[layer][c] for c in near
                        if 0 <= c[0] < shape[1] and 0 <= c[1] < shape[2] and found[layer][c]]
                target = [*(radius[a] * turn), height[b]]
                plan = plan_throw(robot, target, weights, options, bounds,
                                  np.array(warm) if warm else None, scene)
                if plan.found and plan.objective.total < objective[layer, a, b]:
                    found[layer, a, b], h[layer, a, b] = True, np.asarray(plan.h)
                    objective[layer, a, b] = plan.objective.total
                    slots[layer, a, b] = plan.release.ik_candidate
                if progress is not None:
                    progress((2 * layer + sweep) * len(cells) + done + 1, plans)
    return AzimuthTable(robot.name, problem_fingerprint(robot, scene, weights, bounds),
                        radius, height, found, h, objective,
                        theta_bounds_rad=(float(bounds.lower[0]), float(bounds.upper[0])),
                        azimuth_rad=layers,
                        provenance={"options": _options_record(options),
                                    "cells": int(found.size), "cells_found": int(found.sum())},
                        ik_candidate=slots)


def _options_record(options) -> dict:
    """A table's provenance record of the planner options its cells were planned by."""
    return (dict(options) if isinstance(options, dict)
            else {"local_starts": options.local_starts, "global_samples": options.global_samples})


def require_table_of(table: AzimuthTable, robot: Robot, scene, weights,
                     bounds: ReleaseBounds) -> None:
    """Refuse a table that is not of this problem (its fingerprint is not the problem's).

    Raises:
        InputError: naming ``table``, for a table of another problem.
    """
    from throwplan.throw.model import ObjectiveWeights

    if table.fingerprint != cached_fingerprint(robot, scene, ObjectiveWeights.coerce(weights),
                                               bounds):
        raise InputError(f"azimuth table of robot '{table.robot}' was built for another "
                         f"problem than this one (robot '{robot.name}': its robot, scene, "
                         "weights or bounds differ); build one with throwplan table build",
                         field="table", value=table.robot)


def with_ik_candidates(robot: Robot, table: AzimuthTable, scene=None, weights=None,
                       bounds: ReleaseBounds | None = None) -> AzimuthTable:
    """The table with each found cell's IK candidate slot: the slot on which the cell's h,
    evaluated at its own target, is feasible with the stored J (the evaluation's own
    choice first, else the lowest such slot; -1 where none is, counted in the
    provenance). For tables written before slots were stored (schemas /1 and /2); a
    build records them itself.

    Raises:
        InputError: for a table of another problem.
    """
    from throwplan.throw.model import ThrowProblem

    bounds = bounds or ReleaseBounds.for_robot(robot)
    require_table_of(table, robot, scene, weights, bounds)
    slots = np.full(table.found.shape, -1, dtype=np.int64)
    for layer, a, b in zip(*np.nonzero(table.found)):
        target = table.cell_target_m(layer, a, b)
        problem = ThrowProblem(robot, target, weights=weights, bounds=bounds)
        chosen = int(problem.evaluate(table.h[layer, a, b]).branch[0])
        every = np.arange(problem.ik.n_candidates)
        evaluation = problem.evaluate(np.repeat(table.h[layer, a, b][None], every.size, 0),
                                      every)
        stored = table.objective[layer, a, b]
        same = evaluation.feasible & (np.abs(evaluation.objective - stored)
                                      <= SLOT_MATCH_TOL * abs(stored))
        if same.any():
            slots[layer, a, b] = chosen if chosen >= 0 and same[chosen] else int(np.argmax(same))
    provenance = {**table.provenance, "ik_candidate": {
        "assigned_by": "with_ik_candidates", "cells": int((slots >= 0).sum()),
        "unmatched": int((table.found & (slots < 0)).sum())}}
    return replace(table, ik_candidate=slots, provenance=provenance)


def polish_azimuth_table(robot: Robot, table: AzimuthTable, scene=None, weights=None,
                         bounds: ReleaseBounds | None = None, options=None,
                         progress=None) -> AzimuthTable:
    """The table with each found cell re-planned at its own target from the table's starts
    (``plan_throw(..., table=table)``) and then by ``options`` (default
    :data:`POLISH_OPTIONS`, the exhaustive run of ``bench/bench_optimality.py``), the
    re-plan's throw (h, J, IK slot) kept where it is cheaper than the cell's
    by more than :data:`POLISH_GAP` and its theta within :data:`POLISH_THETA_SHIFT_RAD` of
    the cell's. A build's continuation carries a basin along the grid
    but not into one a neighbour's throw does not lead to (powercube6, r 1.05 m, z 0.15-0.2
    m: the cells' throws with omega on its bound, 1.6-2.8 % above the exhaustive run's with
    omega near 0); cells without a throw are left as they are.

    Args:
        robot, table: The arm and its table (of this problem).
        scene, weights, bounds: The problem (defaults as ``plan_throw``'s).
        options: Planner options of each re-plan (a mapping or PlannerOptions).
        progress: Called with (cells done, cells) after each re-plan, or None.

    Raises:
        InputError: for a table of another problem.
    """
    from throwplan.plan.optimize import PlannerOptions, plan_throw

    bounds = bounds or ReleaseBounds.for_robot(robot)
    require_table_of(table, robot, scene, weights, bounds)
    options = PlannerOptions(**POLISH_OPTIONS) if options is None else options
    h, objective = table.h.copy(), table.objective.copy()
    slots = table.ik_candidate.copy()
    cells = np.argwhere(table.found)
    improved = 0
    for done, (layer, a, b) in enumerate(cells):
        target = table.cell_target_m(layer, a, b)
        plan = plan_throw(robot, target, weights, options, bounds, scene=scene, table=table)
        if (plan.found and plan.objective.total < objective[layer, a, b] - POLISH_GAP * abs(
                objective[layer, a, b])
                and abs(plan.h.theta_rad - h[layer, a, b, 0]) <= POLISH_THETA_SHIFT_RAD):
            h[layer, a, b], objective[layer, a, b] = np.asarray(plan.h), plan.objective.total
            slots[layer, a, b] = plan.release.ik_candidate
            improved += 1
        if progress is not None:
            progress(done + 1, len(cells))
    provenance = {**table.provenance, "polish": {
        "options": _options_record(options), "cells": int(len(cells)), "improved": improved,
        "gap": POLISH_GAP, "theta_shift_rad": POLISH_THETA_SHIFT_RAD}}
    return replace(table, h=h, objective=objective, ik_candidate=slots, provenance=provenance)


BUILTIN_TABLES = Path(__file__).parent / "data" / "azimuth"
"""The built-in arms' tables, ``<robot name>.json``, each built for the arm in the built-in
scene with the default weights and bounds over :func:`default_grid`, by ``throwplan table
build src/throwplan/plan/data/azimuth/<name>.json --robot <name>``."""
GRID_RADIUS_PER_REACH = 2.6
"""The default grid's radii: 0 to this many times the arm's reach over the paper arm's
(2.75 m for powercube6)."""
GRID_HEIGHT_M = (-1.2, 1.5)
"""The default grid's target heights, base frame, m."""
GRID_SPACING_M = 0.05
"""The default grid's step, m."""


def default_grid(robot: Robot, spacing_m: float = GRID_SPACING_M) -> tuple[np.ndarray, np.ndarray]:
    """The radii and heights of an arm's default table (:data:`GRID_RADIUS_PER_REACH`,
    :data:`GRID_HEIGHT_M`), at ``spacing_m``."""
    from throwplan.throw.release import PAPER_REACH_M, arm_reach_m

    if not (isinstance(spacing_m, (int, float)) and math.isfinite(spacing_m)
            and 1e-3 <= spacing_m <= 1.0):
        raise InputError(f"spacing_m = {spacing_m!r}; it must be in [0.001, 1] m",
                         field="spacing_m", value=spacing_m, allowed="[0.001, 1] m")
    reach = GRID_RADIUS_PER_REACH * arm_reach_m(robot) / PAPER_REACH_M
    radius = np.round(np.arange(0.0, reach + 1e-9, spacing_m), 6)
    height = np.round(np.arange(GRID_HEIGHT_M[0], GRID_HEIGHT_M[1] + 1e-9, spacing_m), 6)
    return radius, height
_FINGERPRINTS_KEPT = 64
_fingerprints: OrderedDict = OrderedDict()
_tables: dict[str, AzimuthTable] = {}
_lock = threading.Lock()


@functools.cache
def _builtin_names() -> frozenset[str]:
    """The names of the shipped tables (the folder is read once)."""
    return frozenset(path.stem for path in BUILTIN_TABLES.glob("*.json"))


def cached_fingerprint(robot: Robot, scene, weights, bounds: ReleaseBounds) -> str:
    """:func:`problem_fingerprint` of a plan's problem (a plan asks once; a fingerprint
    hashes the whole problem): the fingerprints of the last problems asked are kept, each
    with the objects it was computed from, so that a new object never takes an old one's."""
    key = (id(robot), id(scene), tuple(np.asarray(weights, dtype=float).tolist()),
           bounds.lower.tobytes(), bounds.upper.tobytes())
    with _lock:
        kept = _fingerprints.get(key)
        if kept is not None and kept[0] is robot and kept[1] is scene:
            _fingerprints.move_to_end(key)
            fingerprint = kept[2]
        else:
            fingerprint = None
    if fingerprint is None:
        fingerprint = problem_fingerprint(robot, scene, weights, bounds)
        with _lock:
            _fingerprints[key] = (robot, scene, fingerprint)
            while len(_fingerprints) > _FINGERPRINTS_KEPT:
                _fingerprints.popitem(last=False)
    return fingerprint


def builtin_table(robot: Robot, scene, weights, bounds: ReleaseBounds) -> AzimuthTable | None:
    """The built-in table of this problem: the one named after the arm, when its
    fingerprint is the problem's (the same arm, scene, weights and bounds); None otherwise
    (another arm, scene, weights or bounds, or no table for the arm)."""
    if robot.name not in _builtin_names():
        return None  # no table of that name: nothing is kept for it
    with _lock:
        if robot.name not in _tables:
            _tables[robot.name] = AzimuthTable.read(BUILTIN_TABLES / f"{robot.name}.json")
        table = _tables[robot.name]
    fingerprint = cached_fingerprint(robot, scene, weights, bounds)
    return table if table.fingerprint == fingerprint else None
