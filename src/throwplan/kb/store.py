"""The knowledge base store: SQLite (WAL), one file per robot + scene + weights + bounds.

Section IV.C of the paper stores every evaluated h whose IK exists, keyed by which of the
inequalities (2)-(8) it satisfies, and starts later optimisations near the most complete
one. A row here is one release vector for one target: its status, the bitmask of
satisfied constraint groups (``GROUPS``), the objective and the named margins.

The file carries a fingerprint of everything that decides what a row means (robot
description, scene, weights, bounds); opening it with another set is refused, so rows of
different problems never mix. The schema is versioned (``meta.schema_version``) and
``_MIGRATIONS`` upgrades older files in place, in one transaction.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
import sqlite3
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from throwplan.errors import InputError, KnowledgeBaseError
from throwplan.robot.description import NUM_JOINTS
from throwplan.throw.release import H_NAMES
from throwplan.throw.target import MAX_TARGET_DISTANCE_M, target_point, targets_within_bound

SCHEMA_VERSION = 2

GROUPS = ("position", "velocity", "acceleration", "jerk", "motor_current", "supply_current",
          "collision")
"""Constraint groups of the bitmask, bit k = GROUPS[k] satisfied."""
ALL_GROUPS = (1 << len(GROUPS)) - 1


def group_names(problem: dict[str, Any]) -> tuple[str, ...]:
    """``GROUPS`` as a base of ``problem`` names them: its effort bit (k = 4) is
    ``"torque"`` on an arm without motors (joint torques within the URDF efforts)."""
    robot = problem.get("robot") if isinstance(problem, Mapping) else None
    joints = robot.get("joints") if isinstance(robot, Mapping) else None
    if isinstance(joints, list) and joints and all(
            isinstance(j, Mapping) and j.get("motor") is None for j in joints):
        return tuple("torque" if name == "motor_current" else name for name in GROUPS)
    return GROUPS
STORED_STATUSES = ("optimal", "feasible", "infeasible")
"""The statuses a row may have: those of :class:`~throwplan.plan.result.PlanStatus`."""

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS solutions (
    id INTEGER PRIMARY KEY,
    target_x REAL NOT NULL, target_y REAL NOT NULL, target_z REAL NOT NULL,
    h TEXT NOT NULL,
    status TEXT NOT NULL,
    groups INTEGER NOT NULL,
    objective REAL NOT NULL,
    margins TEXT NOT NULL,
    source TEXT NOT NULL,
    created REAL NOT NULL,
    ik_candidate INTEGER NOT NULL DEFAULT -1
);
CREATE INDEX IF NOT EXISTS solutions_target ON solutions (target_x, target_y, target_z);
CREATE TABLE IF NOT EXISTS tasks (
    id INTEGER PRIMARY KEY,
    target_x REAL NOT NULL, target_y REAL NOT NULL, target_z REAL NOT NULL,
    seed INTEGER NOT NULL,
    done INTEGER NOT NULL DEFAULT 0,
    UNIQUE (target_x, target_y, target_z, seed)
);
"""

# version -> SQL that upgrades a file of that version to version + 1.
_MIGRATIONS: dict[int, str] = {
    # 2: the IK candidate slot each h was optimised on (-1, "choose", for older rows).
    1: "ALTER TABLE solutions ADD COLUMN ik_candidate INTEGER NOT NULL DEFAULT -1;",
}
_COLUMNS = ("id, target_x, target_y, target_z, h, status, groups, objective, margins, source, "
            "ik_candidate")
_INSERT = ("INSERT INTO solutions (target_x, target_y, target_z, h, status, groups, objective, "
           "margins, source, created, ik_candidate) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)")


@dataclass(frozen=True)
class StoredSolution:
    """One row: a release vector for a target, how complete it is, and its objective.

    ``ik_candidate`` is the IK candidate slot h was optimised on (``ThrowPlan.release``;
    -1: not recorded, choose).
    """

    id: int
    target_m: np.ndarray
    h: np.ndarray
    status: str
    groups: int
    objective: float
    margins: dict[str, Any]
    source: str
    ik_candidate: int = -1

    @property
    def complete(self) -> bool:
        """Every constraint group satisfied."""
        return self.groups == ALL_GROUPS


def fingerprint(problem: dict[str, Any]) -> str:
    """SHA-256 of the canonical JSON of what decides the meaning of a row."""
    text = json.dumps(problem, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def groups_of(margins: dict[str, Any], collision_free: bool | None) -> int:
    """Bitmask of satisfied groups from named margins (and the collision verdict)."""
    values = {
        "position": min(np.min(margins["position_upper"]), np.min(margins["position_lower"])),
        "velocity": np.min(margins["velocity"]),
        "acceleration": np.min(margins["acceleration"]),
        "jerk": np.min(margins["jerk"]),
        # The effort bit: motor currents, or joint torques on an arm without motors.
        "motor_current": np.min(margins["motor_current"] if "motor_current" in margins
                                else margins["torque"]),
        "supply_current": np.min(margins["supply_current"], initial=np.inf),
    }
    mask = 0
    for k, name in enumerate(GROUPS):
        if name == "collision":
            if collision_free:
                mask |= 1 << k
        elif values[name] >= 0.0:
            mask |= 1 << k
    return mask


class KnowledgeBase:
    """An open knowledge base file.

    Args:
        path: The SQLite file.
        problem: What the rows mean (robot description, scene, weights, bounds) as plain
            data; its fingerprint must match the file's.
        create: Create the file when it does not exist.

    Raises:
        KnowledgeBaseError: for a corrupt or foreign file, a fingerprint mismatch, a schema
            newer than this throwplan, or a location that cannot be written.
    """

    def __init__(self, path: str | Path, problem: dict[str, Any], create: bool = True):
        self.path = Path(path)
        self.problem = problem
        """What the rows mean: robot description, scene, weights and bounds (plain data)."""
        self.fingerprint = fingerprint(problem)
        self.h_size = _h_size(problem)
        """Components of each row's h: 8, and a 7R arm's held angle as a ninth."""
        self.group_names = group_names(problem)
        """The groups' names for this base's arm (:func:`group_names`)."""
        exists = self.path.exists()
        if not exists and not create:
            raise KnowledgeBaseError(f"knowledge base '{self.path}' does not exist")
        if not exists and not self.path.parent.is_dir():
            raise KnowledgeBaseError(f"cannot create '{self.path}': folder does not exist")
        try:
            self._db = sqlite3.connect(self.path, timeout=60.0, isolation_level=None)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=FULL")
            self._check_or_initialise(problem, exists)
        except sqlite3.DatabaseError as error:
            if "readonly" in str(error) or "unable to open" in str(error):
                raise KnowledgeBaseError(f"cannot write to '{self.path}' (a read-only file or "
                                         f"folder?): {error}") from None
            raise KnowledgeBaseError(
                f"'{self.path}' is not a usable throwplan knowledge base: {error}") from None

    @classmethod
    def create(cls, path: str | Path, robot, scene=None, weights=None,
               bounds=None, start=None, end=None) -> KnowledgeBase:
        """Create (or resume) the knowledge base of a robot, scene (default ``floor``),
        weights and bounds (defaults: the paper's); with ``start`` (and ``end``) of the
        pick-and-throw cycles from that state (:func:`~throwplan.kb.build.problem_of`).

        Raises:
            KnowledgeBaseError: when the file exists for another problem, or cannot be
                written.
        """
        return cls(path, _problem(robot, scene, weights, bounds, start, end))

    @classmethod
    def open(cls, path: str | Path, robot=None, scene=None, weights=None,
             bounds=None, start=None, end=None) -> KnowledgeBase:
        """Open an existing knowledge base: for the problem it was built for (the robot,
        scene, weights and bounds stored in the file), or, given a robot, for that robot
        with the scene (default ``floor``), weights and bounds (defaults: the paper's).

        Raises:
            KnowledgeBaseError: for a missing, corrupt or foreign file, or one built for
                another problem than the one given (naming what differs).
        """
        if robot is None:
            return cls(path, _read_meta(path)["problem"], create=False)
        _read_meta(path)  # a missing, folder or corrupt file is named as such first
        return cls(path, _problem(robot, scene, weights, bounds, start, end), create=False)

    def _check_or_initialise(self, problem: dict[str, Any], exists: bool) -> None:
        tables = {row[0] for row in self._db.execute(
            "SELECT name FROM sqlite_master WHERE type='table'")}
        if exists and tables and "meta" not in tables:
            raise KnowledgeBaseError(f"'{self.path}' is an SQLite file of something else "
                                     "(no throwplan meta table)")
        if "meta" not in tables:
            with self._transaction():
                for statement in _SCHEMA.strip().split(";"):
                    if statement.strip():
                        self._db.execute(statement)
                self._db.executemany("INSERT INTO meta (key, value) VALUES (?, ?)", [
                    ("schema_version", str(SCHEMA_VERSION)),
                    ("fingerprint", self.fingerprint),
                    ("problem", json.dumps(problem, sort_keys=True)),
                    ("created", repr(time.time())),
                ])
            return
        meta = dict(self._db.execute("SELECT key, value FROM meta"))
        version = int(meta.get("schema_version", "0"))
        if version > SCHEMA_VERSION:
            raise KnowledgeBaseError(f"'{self.path}' has schema {version}; this throwplan "
                                     f"reads up to {SCHEMA_VERSION}")
        if meta.get("fingerprint") != self.fingerprint:
            try:
                stored = json.loads(meta.get("problem", "{}"))
            except ValueError:
                stored = {}
            differ = [key for key in ("robot", "scene", "weights", "bounds", "cycle")
                      if not isinstance(stored, dict)
                      or json.dumps(stored.get(key), sort_keys=True)
                      != json.dumps(_plain(problem.get(key)), sort_keys=True)] or ["problem"]
            raise KnowledgeBaseError(
                f"'{self.path}' was built for another {', '.join(differ)} (fingerprint "
                f"{meta.get('fingerprint', '?')[:12]}…, this problem {self.fingerprint[:12]}…); "
                "open it with KnowledgeBase.open(path) to use its own, or use another file",
                field=",".join(differ))
        while version < SCHEMA_VERSION:
            # executescript would commit on its own: statements go one by one, so that an
            # upgrade is one transaction. The version is re-read inside it, because another
            # process may have upgraded the file meanwhile.
            with self._transaction() as db:
                version = int(db.execute(
                    "SELECT value FROM meta WHERE key = 'schema_version'").fetchone()[0])
                if version >= SCHEMA_VERSION:
                    break
                for statement in _MIGRATIONS[version].split(";"):
                    if statement.strip():
                        db.execute(statement)
                version += 1
                db.execute("UPDATE meta SET value = ? WHERE key = 'schema_version'",
                           (str(version),))

    class _Transaction:
        def __init__(self, db):
            self.db = db

        def __enter__(self):
            self.db.execute("BEGIN IMMEDIATE")
            return self.db

        def __exit__(self, kind, value, traceback):
            self.db.execute("COMMIT" if kind is None else "ROLLBACK")
            return False

    def _transaction(self):
        return KnowledgeBase._Transaction(self._db)

    def set_meta(self, key: str, value: Any) -> None:
        """Record a piece of metadata (e.g. build parameters) as JSON."""
        with self._transaction() as db:
            db.execute("INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)",
                       (key, json.dumps(value)))

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> KnowledgeBase:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def add(self, target_m, h, status: str, groups: int, objective: float,
            margins: dict[str, Any], source: str, ik_candidate: int = -1) -> int:
        """Store one row (its own transaction); returns its id."""
        target = np.asarray(target_m, dtype=float)
        h = np.asarray(h, dtype=float)
        if target.shape != (3,) or h.shape != (self.h_size,) or not (
                np.all(np.isfinite(target)) and np.all(np.isfinite(h)) and np.isfinite(objective)):
            raise InputError(f"a row needs a finite target (3,), h ({self.h_size},) and "
                             f"objective, got {target.tolist()}, {h.tolist()}, {objective}",
                             field="h", allowed=f"{self.h_size} finite components")
        if status not in STORED_STATUSES:
            raise InputError(f"a row's status is one of {', '.join(STORED_STATUSES)}, got "
                             f"{status!r}", field="status", value=status,
                             allowed=", ".join(STORED_STATUSES))
        try:
            with self._transaction() as db:
                cursor = db.execute(
                    _INSERT, (*target.tolist(), json.dumps(h.tolist()), status, int(groups),
                              float(objective), json.dumps(_plain(margins)), source, time.time(),
                              int(ik_candidate)))
                return int(cursor.lastrowid)
        except sqlite3.OperationalError as error:
            raise KnowledgeBaseError(f"cannot write to '{self.path}': {error}") from None

    def solutions(self, complete_only: bool = False) -> list[StoredSolution]:
        """Every stored row (complete ones only if asked), oldest first."""
        query = f"SELECT {_COLUMNS} FROM solutions" + (" WHERE groups = ?" if complete_only
                                                        else "")
        rows = self._db.execute(query + " ORDER BY id",
                                (ALL_GROUPS,) if complete_only else ()).fetchall()
        return [_solution(self.path, self.h_size, r) for r in rows]

    def nearest(self, target_m, count: int = 5) -> list[StoredSolution]:
        """The stored rows for the targets nearest target_m: most complete first, then by
        distance, then by objective (the paper's "most complete solution is preferred")."""
        # Rank on the key columns alone and read whole rows (their JSON) only for the
        # winners: a warm-started plan pays a fraction of a millisecond, not one JSON
        # decode per stored row.
        keys = self._db.execute(
            "SELECT id, target_x, target_y, target_z, groups, objective FROM solutions "
            "ORDER BY id").fetchall()
        if not keys:
            return []
        target = np.asarray(target_m, dtype=float)
        try:
            stored = np.array([k[1:4] for k in keys], dtype=float)
            valid = bool(np.all(targets_within_bound(stored)))
        except (TypeError, ValueError):
            valid = False
        if not valid:  # the rows one by one: the first damaged one is named
            for k in keys:
                _stored_target(self.path, k[0], k[1:4])
        distance = np.linalg.norm(stored - target, axis=1)
        order = sorted(range(len(keys)), key=lambda i: (-bin(keys[i][4]).count("1"),
                                                        round(float(distance[i]), 9), keys[i][5]))
        ids = [keys[i][0] for i in order[:count]]
        rows = self._db.execute(f"SELECT {_COLUMNS} FROM solutions WHERE id IN "
                                f"({', '.join('?' * len(ids))})", ids).fetchall()
        by_id = {r[0]: _solution(self.path, self.h_size, r) for r in rows}
        return [by_id[i] for i in ids]

    def add_tasks(self, targets: np.ndarray, seeds: list[int]) -> None:
        """Register build tasks (targets (N, 3) with their seeds); existing ones are kept."""
        with self._transaction() as db:
            db.executemany(
                "INSERT OR IGNORE INTO tasks (target_x, target_y, target_z, seed) VALUES (?, ?, ?, ?)",
                [(*map(float, t), int(s)) for t, s in zip(targets, seeds)])

    def pending_tasks(self) -> list[tuple[int, np.ndarray, int]]:
        rows = self._db.execute(
            "SELECT id, target_x, target_y, target_z, seed FROM tasks WHERE done = 0 ORDER BY id")
        return [(r[0], np.array(r[1:4]), r[4]) for r in rows]

    def complete_task(self, task_id: int, rows: list[dict[str, Any]]) -> None:
        """Store a task's rows and mark it done, atomically (a killed build loses nothing
        committed and repeats nothing half-done)."""
        for row in rows:
            if len(row["h"]) != self.h_size:
                raise InputError(f"task {task_id}: a row's h has {len(row['h'])} components; "
                                 f"this base's rows have {self.h_size}", field="h",
                                 value=len(row["h"]), allowed=f"{self.h_size} components")
        with self._transaction() as db:
            for row in rows:
                db.execute(
                    _INSERT, (*np.asarray(row["target"], dtype=float).tolist(),
                              json.dumps(list(row["h"])), row["status"], int(row["groups"]),
                              float(row["objective"]), json.dumps(_plain(row["margins"])),
                              row["source"], time.time(), int(row.get("ik_candidate", -1))))
            db.execute("UPDATE tasks SET done = 1 WHERE id = ?", (task_id,))

    def counts(self) -> dict[str, Any]:
        """Rows per status and per satisfied group, and task progress."""
        by_status = dict(self._db.execute("SELECT status, COUNT(*) FROM solutions GROUP BY status"))
        # Counted by SQLite per distinct mask (a handful), not row by row in Python: the
        # service's /health asks for these on every call.
        masks = dict(self._db.execute("SELECT groups, COUNT(*) FROM solutions GROUP BY groups"))
        by_group = {name: sum(n for m, n in masks.items() if m & (1 << k))
                    for k, name in enumerate(self.group_names)}
        tasks = dict(self._db.execute("SELECT done, COUNT(*) FROM tasks GROUP BY done"))
        return {"rows": sum(masks.values()), "by_status": by_status, "by_group": by_group,
                "complete": masks.get(ALL_GROUPS, 0),
                "tasks_done": tasks.get(1, 0), "tasks_pending": tasks.get(0, 0)}


def _h_size(problem: dict[str, Any]) -> int:
    """The components of a base's h: the 8 of the paper, and a ninth (the held joint's
    angle) for a 7R arm (:func:`throwplan.kb.build.plan_rows`)."""
    robot = problem.get("robot") if isinstance(problem, Mapping) else None
    joints = robot.get("joints", ()) if isinstance(robot, Mapping) else ()
    return len(H_NAMES) + (len(joints) > NUM_JOINTS)


def _problem(robot, scene, weights, bounds, start=None, end=None) -> dict[str, Any]:
    """:func:`throwplan.kb.build.problem_of` with the defaults filled in."""
    from throwplan.collision import load_scene
    from throwplan.kb.build import problem_of
    from throwplan.throw import ObjectiveWeights, ReleaseBounds

    return problem_of(robot, scene if scene is not None else load_scene(),
                      ObjectiveWeights.coerce(weights), bounds or ReleaseBounds.for_robot(robot),
                      start, end)


def _read_meta(path: str | Path) -> dict[str, Any]:
    """The meta table of a knowledge base file, read-only, with its problem parsed.

    Raises:
        KnowledgeBaseError: for a missing, unreadable, corrupt or foreign file.
    """
    file = Path(path)
    if not file.exists():
        raise KnowledgeBaseError(f"knowledge base '{file}' does not exist")
    if not file.is_file():
        raise KnowledgeBaseError(f"knowledge base '{file}' is not a file")
    db = None
    try:
        db = sqlite3.connect(f"file:{file}?mode=ro", uri=True)
        meta = dict(db.execute("SELECT key, value FROM meta"))
        meta["problem"] = json.loads(meta["problem"])
        if not isinstance(meta["problem"], dict):
            raise KeyError("problem")
    except (sqlite3.DatabaseError, KeyError, ValueError, TypeError) as error:
        raise KnowledgeBaseError(
            f"'{file}' is not a usable throwplan knowledge base: "
            f"{type(error).__name__}: {error}") from None
    finally:
        if db is not None:
            db.close()
    return meta


def describe(path: str | Path) -> dict[str, Any]:
    """Counts, region covered, build parameters and the problem (robot description, scene,
    weights, bounds) of a knowledge base file, read from the file itself (for
    ``throwplan kb info`` and ``kb plot``).

    Raises:
        KnowledgeBaseError: for a missing, corrupt or foreign file.
    """
    file = Path(path)
    meta = _read_meta(file)
    problem = meta["problem"]
    with KnowledgeBase(file, problem, create=False) as kb:
        counts = kb.counts()
        targets = np.array([row.target_m for row in kb.solutions()]).reshape(-1, 3)
    return {
        "schema_version": int(meta["schema_version"]), "fingerprint": meta["fingerprint"],
        "robot": problem["robot"]["name"], "scene": problem["scene"]["name"],
        "weights": problem["weights"], "counts": counts,
        "region": ([targets.min(axis=0).tolist(), targets.max(axis=0).tolist()]
                   if len(targets) else None),
        "build": json.loads(meta.get("build", "{}")),
        "problem": problem,
    }


def _damaged(path, row_id, what: str, **named) -> KnowledgeBaseError:
    """The error of a row an editor or a broken disk changed (``named``: its field, value,
    allowed; by default the row)."""
    return KnowledgeBaseError(f"knowledge base '{path}' is damaged: row {row_id} {what} "
                              "(was the file edited? rebuild it, or delete the row)",
                              **{"field": f"solutions.{row_id}", "value": row_id, **named})


def _stored_target(path, row_id, values) -> np.ndarray:
    """A row's target columns, checked as any target is (:func:`target_point`)."""
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        raise _damaged(path, row_id, f"has the target {list(values)!r}, not 3 numbers")
    try:
        return target_point(values)
    except InputError:
        raise _damaged(path, row_id, f"has the target {list(values)}, not finite within "
                                     f"{MAX_TARGET_DISTANCE_M:g} m") from None


def _solution(path, h_size: int, r: tuple) -> StoredSolution:
    """A row of ``_COLUMNS`` as a StoredSolution, every column checked (a row an editor or a
    broken disk changed gives a KnowledgeBaseError naming it, never a wrong throw)."""
    row_id = r[0]
    target = _stored_target(path, row_id, r[1:4])
    try:
        h = np.array(json.loads(r[4]), dtype=float)
        margins = json.loads(r[8])
    except (TypeError, ValueError) as error:
        raise _damaged(path, row_id, f"holds text that is not its JSON ({error})") from None
    if h.shape != (h_size,):
        raise _damaged(path, row_id, f"holds a release vector of {h.size} components; this "
                                     f"base holds {h_size}", field="h", value=int(h.size),
                       allowed=f"{h_size} components")
    if not np.all(np.isfinite(h)):
        raise _damaged(path, row_id, f"has the h {h.tolist()}, not finite")
    if r[5] not in STORED_STATUSES:
        raise _damaged(path, row_id, f"has the status {r[5]!r}; allowed: "
                                     f"{', '.join(STORED_STATUSES)}")
    if not (isinstance(r[6], int) and 0 <= r[6] <= ALL_GROUPS):
        raise _damaged(path, row_id, f"has the groups {r[6]!r}; allowed: an integer in "
                                     f"[0, {ALL_GROUPS}]")
    if not (isinstance(r[7], (int, float)) and np.isfinite(r[7])):
        raise _damaged(path, row_id, f"has the objective {r[7]!r}, not a finite number")
    if not isinstance(margins, dict) or not isinstance(r[9], str):
        raise _damaged(path, row_id, "has margins that are not a mapping or a source that is "
                                     "not text")
    if not (isinstance(r[10], int) and r[10] >= -1):
        raise _damaged(path, row_id, f"has the IK candidate slot {r[10]!r}; allowed: -1 or a "
                                     "slot >= 0")
    return StoredSolution(id=row_id, target_m=target, h=h, status=r[5], groups=r[6],
                          objective=float(r[7]), margins=margins, source=r[9],
                          ik_candidate=r[10])


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    return value
