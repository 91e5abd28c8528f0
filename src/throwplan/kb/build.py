"""Building a knowledge base: optimal plans over a grid or a random set of targets.

Each target is a task with its own seed, registered in the file before any work starts.
Workers (local processes) plan; the parent process alone writes, storing each task's rows
and marking it done in one transaction. A build killed at any point (even SIGKILL)
restarts where it stopped: done tasks are skipped, a task whose transaction did not
commit is planned again with the same seed, so the rows equal those of an uninterrupted
build.
"""

from __future__ import annotations

import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from throwplan.collision import Scene
from throwplan.errors import InputError
from throwplan.kb.store import KnowledgeBase, groups_of
from throwplan.plan import PlannerOptions, ThrowPlan, plan_throw
from throwplan.robot import Robot, robot_from_mapping
from throwplan.throw import ObjectiveWeights, ReleaseBounds


def problem_of(robot: Robot, scene: Scene, weights: ObjectiveWeights,
               bounds: ReleaseBounds) -> dict[str, Any]:
    """What a knowledge base's rows mean, as plain data (its fingerprint's input)."""
    return {"robot": robot.description.model_dump(), "scene": scene.model_dump(),
            "weights": [weights.k_time, weights.k_deceleration, weights.k_jerk],
            "bounds": [bounds.lower.tolist(), bounds.upper.tolist()]}


def grid_targets(low_m, high_m, spacing_m: float) -> np.ndarray:
    """Targets on a regular grid covering the box [low, high], array (N, 3)."""
    low, high = np.asarray(low_m, dtype=float), np.asarray(high_m, dtype=float)
    if low.shape != (3,) or high.shape != (3,) or not np.all(low <= high):
        raise InputError(f"region low {low.tolist()} must be <= high {high.tolist()}, 3 each")
    if not (math.isfinite(spacing_m) and spacing_m > 0):
        raise InputError(f"spacing {spacing_m} must be a finite number > 0")
    axes = [np.linspace(lo, hi, max(1, int(round((hi - lo) / spacing_m)) + 1))
            for lo, hi in zip(low, high)]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


def plan_rows(plan: ThrowPlan, source: str) -> list[dict[str, Any]]:
    """The rows a plan contributes: its release vector, how complete, its objective."""
    collision_free = plan.collision.collision_free if plan.collision is not None else None
    return [{"target": plan.target_m, "h": plan.h.as_array().tolist(), "status": plan.status,
             "groups": groups_of(plan.margins, collision_free),
             "objective": plan.objective["total"], "margins": plan.margins, "source": source}]


def _plan_task(args: tuple) -> tuple[int, list[dict[str, Any]]]:
    task_id, target, seed, description, scene, weights, bounds = args
    robot = robot_from_mapping(description)
    plan = plan_throw(robot, target, weights=ObjectiveWeights(*weights),
                      options=PlannerOptions(seed=seed), scene=Scene.model_validate(scene),
                      bounds=ReleaseBounds(np.array(bounds[0]), np.array(bounds[1])))
    return task_id, plan_rows(plan, "build")


def build(kb: KnowledgeBase, problem: dict[str, Any], targets: np.ndarray, seed: int = 0,
          workers: int = 1, progress=sys.stderr) -> dict[str, float]:
    """Plan every target not yet done and store the results.

    Args:
        kb: The open knowledge base.
        problem: :func:`problem_of` of the robot, scene, weights and bounds.
        targets: Targets (N, 3); task k gets seed ``seed + k``.
        workers: Local processes (1 plans in this process).
        progress: Stream for the progress line (None for silence).

    Returns:
        Statistics: tasks planned now, wall time, targets per second.
    """
    if not isinstance(workers, int) or workers < 1:
        raise InputError(f"workers = {workers!r}; it must be an integer >= 1")
    kb.add_tasks(targets, [seed + k for k in range(len(targets))])
    pending = kb.pending_tasks()
    jobs = [(task_id, target, task_seed, problem["robot"], problem["scene"], problem["weights"],
             problem["bounds"]) for task_id, target, task_seed in pending]
    start = time.perf_counter()
    done = 0

    def report():
        if progress is None:
            return
        elapsed = time.perf_counter() - start
        rate = done / elapsed if elapsed > 0 else 0.0
        eta = (len(jobs) - done) / rate if rate > 0 else float("inf")
        width = 30
        filled = int(width * done / max(1, len(jobs)))
        print(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{len(jobs)} "
              f"{rate:.1f} targets/s, ETA {eta:.0f} s", end="", file=progress, flush=True)

    if workers == 1:
        for job in jobs:
            task_id, rows = _plan_task(job)
            kb.complete_task(task_id, rows)
            done += 1
            report()
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for task_id, rows in pool.map(_plan_task, jobs, chunksize=1):
                kb.complete_task(task_id, rows)
                done += 1
                report()
    if progress is not None and jobs:
        print(file=progress)
    elapsed = time.perf_counter() - start
    return {"planned": done, "wall_time_s": elapsed,
            "targets_per_s": done / elapsed if elapsed > 0 else 0.0}


def warm_plan(kb: KnowledgeBase, robot: Robot, target_m, scene: Scene | None = None,
              weights: ObjectiveWeights | None = None, neighbours: int = 5,
              seed: int = 0, write_back: bool = True) -> ThrowPlan:
    """Plan from the stored solutions nearest the target (most complete first): a small
    global stage plus the neighbours' release vectors as warm starts, then store the
    result so the base keeps learning."""
    near = kb.nearest(target_m, neighbours)
    warm = np.array([row.h for row in near]) if near else None
    options = PlannerOptions(seed=seed, global_samples=500 if near else 4000,
                             local_starts=2 if near else 3)
    plan = plan_throw(robot, target_m, weights=weights, options=options, scene=scene,
                      warm_starts=warm)
    if write_back:
        for row in plan_rows(plan, "warm"):
            kb.add(row["target"], row["h"], row["status"], row["groups"], row["objective"],
                   row["margins"], row["source"])
    return plan
