"""Building a knowledge base: optimal plans over a grid or a random set of targets.

Each target is a task with its own seed, registered in the file before any work starts.
Workers (local processes, or the tasks of a Ray cluster) plan; the parent process alone
writes, storing each task's rows and marking it done in one transaction. A build killed at
any point (even SIGKILL) restarts where it stopped: done tasks are skipped, a task whose
transaction did not commit is planned again with the same seed, so the rows equal those of
an uninterrupted build.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from throwplan.collision import Scene
from throwplan.errors import (InputError, KnowledgeBaseError, UnsupportedKinematicsError,
                              require)
from throwplan.kb.store import KnowledgeBase, groups_of
from throwplan.plan import PlannerOptions, ThrowPlan, plan_throw
from throwplan.robot import Robot, robot_from_mapping
from throwplan.throw import ObjectiveWeights, ReleaseBounds
from throwplan.throw.release import H_NAMES
from throwplan.throw.reach import provably_unreachable, unreachable_reason
from throwplan.throw.target import target_point


def problem_of(robot: Robot, scene: Scene, weights: ObjectiveWeights,
               bounds: ReleaseBounds, start=None, end=None) -> dict[str, Any]:
    """What a knowledge base's rows mean, as plain data (its fingerprint's input). The
    robot's visual meshes and named poses mean nothing to a throw: they are left out.

    With a ``start`` (:class:`~throwplan.plan.cycle.JointState`) the base holds the
    throws of pick-and-throw cycles from it (returning to ``end`` if given), optimised for
    the cycle objective: the problem gains their ``cycle`` (bases without one keep their
    fingerprints).

    A 7R arm's base holds its throws with the held joint searched
    (:mod:`throwplan.plan.redundant`): each row's release vector has the held joint's angle
    as its ninth component (:func:`plan_rows`). Its throws start from rest (no cycles).
    """
    if robot.redundant and (start is not None or end is not None):
        raise UnsupportedKinematicsError(
            f"robot '{robot.name}' has 7 joints; its knowledge base holds throws from rest "
            "(cycles take 6R arms only): drop the start state", field="start",
            value=robot.n_joints, allowed="6R arms")
    problem = {"robot": robot.description.model_dump(
                   exclude={"visual_meshes", "named_poses_deg"}),
               "scene": scene.model_dump(),
               "weights": [weights.k_time, weights.k_deceleration, weights.k_jerk],
               "bounds": [bounds.lower.tolist(), bounds.upper.tolist()]}
    if start is not None:
        start.check(robot, "start")
        if end is not None:
            end.check(robot, "end")
        problem["cycle"] = {
            "start_q": start.q_rad.tolist(), "start_qd": start.qd_rad_s.tolist(),
            "end_q": end.q_rad.tolist() if end is not None else None,
            "end_qd": end.qd_rad_s.tolist() if end is not None else None}
    elif end is not None:
        raise InputError("a knowledge base's end state needs its start state", field="end")
    return problem


def cycle_states(problem: dict[str, Any]):
    """The start and end :class:`~throwplan.plan.cycle.JointState` of a cycle base's
    problem ((None, None) for a base of free-start throws)."""
    cycle = problem.get("cycle")
    if cycle is None:
        return None, None
    from throwplan.plan.cycle import JointState

    try:
        start = JointState(np.array(cycle["start_q"], dtype=float),
                           np.array(cycle["start_qd"], dtype=float))
        end = (JointState(np.array(cycle["end_q"], dtype=float),
                          np.array(cycle["end_qd"], dtype=float))
               if cycle.get("end_q") is not None else None)
    except (KeyError, TypeError, ValueError, AttributeError, InputError) as error:
        raise KnowledgeBaseError(f"the knowledge base's cycle states are malformed: "
                                 f"{type(error).__name__}: {error}", field="cycle") from None
    return start, end


def bounds_of(problem: dict[str, Any]) -> ReleaseBounds:
    """The h bounds of a :func:`problem_of` mapping."""
    return ReleaseBounds(np.array(problem["bounds"][0]), np.array(problem["bounds"][1]))


MAX_GRID_TARGETS = 1_000_000
"""Largest grid :func:`grid_targets` makes (about 100 MB of rows once planned)."""


def check_region(problem: dict[str, Any], targets: np.ndarray) -> None:
    """Refuse a set of targets none of which any throw can reach (the reach proof of
    :mod:`throwplan.throw.reach`), before anything is stored.

    Raises:
        InputError: naming the region, the robot and the bound that excludes it.
    """
    robot = robot_from_mapping(problem["robot"])
    bounds = bounds_of(problem)
    if np.all(provably_unreachable(robot, targets, bounds)):
        low, high = np.min(targets, axis=0), np.max(targets, axis=0)
        raise InputError(
            f"region {np.round(low, 3).tolist()}..{np.round(high, 3).tolist()} m is outside "
            f"the reach of '{robot.name}': {unreachable_reason(robot, bounds)} gets there",
            field="region")


def grid_targets(low_m, high_m, spacing_m: float) -> np.ndarray:
    """Targets on a regular grid covering the box [low, high], array (N, 3)."""
    low, high = target_point(low_m, "region low"), target_point(high_m, "region high")
    if not np.all(low <= high):
        raise InputError(f"region low {low.tolist()} must be <= high {high.tolist()}, 3 each")
    if not (math.isfinite(spacing_m) and spacing_m > 0):
        raise InputError(f"spacing {spacing_m} must be a finite number > 0", field="spacing",
                         value=spacing_m)
    counts = [max(1, int(round((hi - lo) / spacing_m)) + 1) for lo, hi in zip(low, high)]
    if math.prod(counts) > MAX_GRID_TARGETS:
        raise InputError(f"a grid of spacing {spacing_m} m over the region has "
                         f"{math.prod(counts)} targets; at most {MAX_GRID_TARGETS} are allowed "
                         "(a larger spacing or a smaller region)", field="spacing",
                         value=spacing_m, allowed=f"<= {MAX_GRID_TARGETS} targets")
    axes = [np.linspace(lo, hi, count) for lo, hi, count in zip(low, high, counts)]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


def plan_rows(plan: ThrowPlan, source: str, cycle=None) -> list[dict[str, Any]]:
    """The rows a plan contributes: its release vector, how complete, its objective. For a
    cycle base the plan is ``cycle``'s throw: the row's objective is the cycle's, and it is
    collision-free and feasible only when the whole cycle is. A 7R arm's plan stores the
    held joint's angle (rad) as h's ninth component."""
    collision_free = plan.collision.collision_free if plan.collision is not None else None
    status, objective = plan.status, plan.objective.total
    if cycle is not None:
        objective = cycle.cycle_objective
        if not cycle.found:
            status = "infeasible"
            collision_free = collision_free and (cycle.collision is None
                                                 or cycle.collision.collision_free)
    h = plan.h.as_array().tolist()
    if plan.held_joint is not None:
        h.append(plan.held_joint.position_rad)
    return [{"target": plan.target_m, "h": h, "status": status,
             "groups": groups_of(plan.margins, collision_free),
             "objective": objective, "margins": plan.margins, "source": source,
             "ik_candidate": plan.release.ik_candidate}]


def _plan_task(args: tuple) -> tuple[int, list[dict[str, Any]]]:
    task_id, target, seed, description, scene, weights, bounds, cycle = args
    robot = robot_from_mapping(description)
    if cycle is not None:
        from throwplan.plan.cycle import plan_cycle

        start, end = cycle_states({"cycle": cycle})
        planned = plan_cycle(robot, target, start, end, weights=ObjectiveWeights(*weights),
                             options=PlannerOptions(seed=seed),
                             scene=Scene.model_validate(scene))
        return task_id, plan_rows(planned.throw, "build", planned)
    plan = plan_throw(robot, target, weights=ObjectiveWeights(*weights),
                      options=PlannerOptions(seed=seed), scene=Scene.model_validate(scene),
                      bounds=ReleaseBounds(np.array(bounds[0]), np.array(bounds[1])))
    return task_id, plan_rows(plan, "build")


EXECUTORS = ("local", "ray")


def _run_local(jobs: list[tuple], workers: int) -> Iterator[tuple[int, list[dict[str, Any]]]]:
    if workers == 1:
        yield from map(_plan_task, jobs)
        return
    with ProcessPoolExecutor(max_workers=workers) as pool:
        yield from pool.map(_plan_task, jobs, chunksize=1)


def _run_ray(jobs: list[tuple], workers: int | None,
             address: str | None) -> Iterator[tuple[int, list[dict[str, Any]]]]:
    ray = require("ray", "distributed", "executor 'ray'")
    started_here = not ray.is_initialized()
    if started_here:
        try:
            # A local instance is started only when no address is given; with an address
            # the cluster must exist (and have throwplan installed on its nodes).
            ray.init(address=address, num_cpus=workers if address is None else None,
                     include_dashboard=False, log_to_driver=False)
        except (ConnectionError, ValueError, RuntimeError) as error:
            raise InputError(f"cannot connect to the Ray cluster at address {address!r}: "
                             f"{error}") from None
    try:
        plan_task = ray.remote(num_cpus=1)(_plan_task)
        # A bounded window of tasks in flight: the parent writes each result as it comes
        # (a kill costs at most the window's work), and the object store stays small.
        window = 2 * max(1, int(ray.cluster_resources().get("CPU", 1)))
        pending = []
        for job in jobs:
            if len(pending) == window:
                ready, pending = ray.wait(pending, num_returns=1)
                yield ray.get(ready[0])
            pending.append(plan_task.remote(job))
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            yield ray.get(ready[0])
    finally:
        if started_here:
            ray.shutdown()


class _Progress:
    """A progress bar with rate and ETA on a terminal; a line per tenth of the work
    (and none of the carriage returns) on a pipe or log file."""

    def __init__(self, stream, total: int):
        self.stream, self.total, self.done = stream, total, 0
        self.start = time.perf_counter()
        self.tty = stream is not None and hasattr(stream, "isatty") and stream.isatty()
        self.step = max(1, total // 10)

    def advance(self) -> None:
        self.done += 1
        if self.stream is None or not (self.tty or self.done % self.step == 0
                                       or self.done == self.total):
            return
        elapsed = time.perf_counter() - self.start
        rate = self.done / elapsed if elapsed > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("inf")
        text = f"{self.done}/{self.total} {rate:.1f} targets/s, ETA {eta:.0f} s"
        if self.tty:
            filled = int(30 * self.done / max(1, self.total))
            print(f"\r[{'#' * filled}{'.' * (30 - filled)}] {text}", end="", file=self.stream,
                  flush=True)
        else:
            print(text, file=self.stream, flush=True)

    def close(self) -> None:
        if self.tty and self.done:
            print(file=self.stream)


def build(kb: KnowledgeBase, problem: dict[str, Any], targets: np.ndarray, seed: int = 0,
          workers: int = 1, executor: str = "local", address: str | None = None,
          progress="stderr") -> dict[str, float]:
    """Plan every target not yet done and store the results.

    Args:
        kb: The open knowledge base.
        problem: :func:`problem_of` of the robot, scene, weights and bounds.
        targets: Targets (N, 3); task k gets seed ``seed + k``.
        workers: Local processes (1 plans in this process); with ``executor="ray"`` and no
            address, the CPUs of the local Ray instance started for the build.
        executor: ``"local"`` (process pool) or ``"ray"``.
        address: With ``"ray"``: an existing cluster's address (``"auto"``, ``"ray://…"``);
            None starts a local instance for the build.
        progress: Stream for the progress report (None for silence; default: the
            sys.stderr of the call).

    Returns:
        Statistics: tasks planned now, wall time, targets per second.

    Raises:
        InputError: for bad arguments, or a region no throw can reach (nothing is stored).
    """
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise InputError(f"workers = {workers!r}; it must be an integer >= 1")
    if executor not in EXECUTORS:
        raise InputError(f"executor = {executor!r}; allowed: {', '.join(EXECUTORS)}")
    if address is not None and executor != "ray":
        raise InputError(f"address = {address!r} needs executor 'ray', not {executor!r}")
    check_region(problem, targets)
    kb.add_tasks(targets, [seed + k for k in range(len(targets))])
    jobs = [(task_id, target, task_seed, problem["robot"], problem["scene"], problem["weights"],
             problem["bounds"], problem.get("cycle"))
            for task_id, target, task_seed in kb.pending_tasks()]
    start = time.perf_counter()
    # The default is looked up here, not bound at import: sys.stderr may be replaced.
    bar = _Progress(sys.stderr if progress == "stderr" else progress, len(jobs))
    results = (_run_ray(jobs, workers, address) if executor == "ray"
               else _run_local(jobs, workers))
    if jobs:
        for task_id, rows in results:
            kb.complete_task(task_id, rows)
            bar.advance()
    bar.close()
    elapsed = time.perf_counter() - start
    return {"planned": bar.done, "wall_time_s": elapsed,
            "targets_per_s": bar.done / elapsed if elapsed > 0 else 0.0}


def warm_plan(kb: KnowledgeBase, robot: Robot, target_m, scene: Scene | None = None,
              weights: ObjectiveWeights | None = None, neighbours: int = 5,
              seed: int = 0, write_back: bool = True) -> ThrowPlan:
    """Plan from the stored solutions nearest the target (most complete first): a small
    global stage plus the neighbours' release vectors as warm starts, then store the
    result so the base keeps learning."""
    near = kb.nearest(target_m, neighbours)
    # A 7R base's ninth component (the held angle) is the search's: the 8 are the starts.
    warm = np.array([row.h[:len(H_NAMES)] for row in near]) if near else None
    warm_branch = (np.array([row.ik_candidate for row in near])
                   if near and not robot.redundant else None)
    options = PlannerOptions(seed=seed, global_samples=500 if near else 4000,
                             local_starts=2 if near else 3)
    plan = plan_throw(robot, target_m, weights=weights, options=options, scene=scene,
                      warm_starts=warm, warm_branch=warm_branch)
    if write_back:
        for row in plan_rows(plan, "warm"):
            kb.add(row["target"], row["h"], row["status"], row["groups"], row["objective"],
                   row["margins"], row["source"], row["ik_candidate"])
    return plan
