"""Precompute throws over a small grid of targets into a knowledge base (SQLite), then
answer new targets from it by repairing the nearest stored throws (the paper's
Section IV.C), and compare with cold planning.

Run:  python examples/04_build_and_query_a_knowledge_base.py
"""

import tempfile
import time
from pathlib import Path

import numpy as np

import throwplan as tp


def main() -> None:
    path = Path(tempfile.mkdtemp()) / "kb.sqlite"
    robot, scene = tp.load_robot("powercube6"), tp.load_scene("floor")
    targets = tp.grid_targets([0.9, 0.3, -0.7], [1.1, 0.5, -0.5], 0.1)
    with tp.KnowledgeBase.create(path, robot, scene) as kb:  # the paper's weights and bounds
        stats = tp.build_knowledge_base(kb, kb.problem, targets, workers=1, progress=None)
    print(f"built {path.name}: {stats['planned']} targets, {stats['targets_per_s']:.1f}/s")
    with tp.KnowledgeBase.open(path) as kb:  # robot, scene, weights come from the file
        planner = tp.KnowledgePlanner(kb)
    rng = np.random.default_rng(1)
    for target in rng.uniform([0.92, 0.32, -0.68], [1.08, 0.48, -0.52], size=(3, 3)):
        start = time.perf_counter()
        fast = planner.plan(target)
        fast_ms = 1000 * (time.perf_counter() - start)
        cold = tp.plan_throw(robot, target, scene=scene)
        print(f"{np.round(target, 3).tolist()}: knowledge base {fast.status.value} "
              f"J = {fast.objective.total:.3f} in {fast_ms:.1f} ms; cold "
              f"J = {cold.objective.total:.3f} in {1000 * cold.solver.wall_time_s:.1f} ms")


if __name__ == "__main__":
    main()
