"""Benchmark: whole-trajectory collision check of a planned throw, against coal pair by pair.

Ours: ``CollisionModel.check_throw`` (arm vs arm, arm vs scene, ball vs arm and scene,
at the sampling the zero-tolerance argument needs). Baseline, in the same run: the same
robot-robot and robot-obstacle pairs at the same samples, each tested by ``coal.collide``
called from Python (box poses from throwplan's FK, which both share).

Run:  python bench/bench_collision.py [--repeats 21]
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import coal  # noqa: E402
import numpy as np  # noqa: E402
from _timing import median_seconds  # noqa: E402

from throwplan.collision import CollisionModel  # noqa: E402
from throwplan.collision.model import _box_world  # noqa: E402
from throwplan.kinematics import link_frames  # noqa: E402
from throwplan.plan import PlannerOptions, plan_throw  # noqa: E402
from throwplan.robot import load_robot  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=21)
    args = parser.parse_args()
    robot = load_robot()
    model = CollisionModel(robot)
    plan = plan_throw(robot, options=PlannerOptions())
    release = plan.release
    h_a, h_b = release.t_s, plan.h.duration_s - release.t_s

    def ours():
        return model.check_throw(release.q_rad, release.qd_rad_s, h_a, h_b,
                                 release.ball_position_m, release.ball_velocity_m_s,
                                 plan.h.flight_time_s, plan.target_m)

    report = ours()
    t_ours = median_seconds(ours, args.repeats)

    t = np.linspace(0.0, plan.h.duration_s, report.samples)
    q = plan.spline.sample(t)[0][0]
    frames = link_frames(robot, q)
    shapes = [coal.Box(*(2 * h)) for h in model.half]
    obstacles = [coal.Box(*(2 * h)) for h in model.obstacle_half]
    obstacle_tf = [coal.Transform3s(r, c) for r, c in zip(model.obstacle_rotation,
                                                          model.obstacle_centre)]
    request = coal.CollisionRequest()
    centres = np.empty((len(model.link), 3))
    rotations = np.empty((len(model.link), 3, 3))

    def baseline():
        hits = 0
        for k in range(len(t)):
            _box_world(frames[k], model.link, model.local, centres, rotations)
            tf = [coal.Transform3s(rotations[b], centres[b]) for b in range(len(shapes))]
            for i, j in model.pairs_robot:
                hits += coal.collide(shapes[i], tf[i], shapes[j], tf[j], request,
                                     coal.CollisionResult()) > 0
            for i, o in model.pairs_obstacle:
                hits += coal.collide(shapes[i], tf[i], obstacles[o], obstacle_tf[o], request,
                                     coal.CollisionResult()) > 0
        return hits

    t_base = median_seconds(baseline, max(3, args.repeats // 5))
    n_pairs = len(model.pairs_robot) + len(model.pairs_obstacle)
    print(f"paper-setting throw, {report.samples} samples (boxes padded <= "
          f"{1000 * report.pad_m:.1f} mm), {n_pairs} box pairs + ball, one core")
    print(f"ours (arm, scene and ball): median {1000 * t_ours:.2f} ms per trajectory")
    print(f"coal pair by pair (arm and scene only): median {1000 * t_base:.2f} ms "
          f"-> ours is {t_base / t_ours:.0f}x faster")


if __name__ == "__main__":
    main()
