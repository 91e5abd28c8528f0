"""Benchmark: the planning service on loopback, bounded in requests and time.

Builds a small knowledge base (or takes ``--kb``), starts ``throwplan serve`` as a
subprocess on a free loopback port and measures, with the package's client (one
kept-alive connection per client):

1. knowledge-base requests: targets inside the base's region, one client, ``--n``
   requests: p50 and p99 latency, and how many were answered by repair, by one SQP run
   from a neighbour, and by a plan;
2. cold plans (``use_kb: false``): p50 and p99 over ``--n-cold`` requests;
3. 8 concurrent clients for ``--duration`` s: requests, errors, throughput;
4. the same load against 1 and 2 worker processes: throughput per worker count.

Before them, ``--in-process`` repaired answers are timed step by step without HTTP.

Run:  python bench/bench_serve.py [--n 300] [--n-cold 60] [--duration 30] [--in-process 60]
"""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from throwplan.serve import PlanClient, ServiceError

REGION_LOW = np.array([0.8, 0.5, -1.0])
REGION_HIGH = np.array([1.2, 1.1, -0.6])


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _start(kb: Path, workers: int) -> tuple[subprocess.Popen, str]:
    port = _free_port()
    process = subprocess.Popen([sys.executable, "-m", "throwplan.cli", "serve", "--port",
                                str(port), "--kb", str(kb), "--workers", str(workers)],
                               stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        try:
            PlanClient(url, timeout_s=2).health()
            return process, url
        except ServiceError:
            time.sleep(0.2)
    process.kill()
    raise SystemExit("the service did not come up within 300 s")


def _stop(process: subprocess.Popen) -> None:
    process.terminate()
    process.wait(timeout=60)


def _inside(rng, n):
    margin = 0.05
    return rng.uniform(REGION_LOW + margin, REGION_HIGH - margin, size=(n, 3))


def _load(url: str, clients: int, duration_s: float) -> tuple[int, int, float]:
    done, errors = [0] * clients, [0] * clients
    stop_at = time.monotonic() + duration_s

    def client(k: int) -> None:
        rng = np.random.default_rng(100 + k)
        with PlanClient(url, timeout_s=60) as session:
            while time.monotonic() < stop_at:
                try:
                    session.plan(_inside(rng, 1)[0], seed=k)
                    done[k] += 1
                except ServiceError:
                    errors[k] += 1

    threads = [threading.Thread(target=client, args=(k,)) for k in range(clients)]
    start = time.monotonic()
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    return sum(done), sum(errors), sum(done) / (time.monotonic() - start)


def _in_process(kb: Path, n: int) -> None:
    """Where a repaired answer's time goes without HTTP: the repair, the plan's robustness
    and samples, its mapping as lists (the plan file's) and as arrays (the service's), and
    orjson; medians over the repaired ones of ``n`` answers."""
    import throwplan as tp
    from throwplan.serve.app import _dumps

    robot, scene = tp.load_robot(tp.DEFAULT_ROBOT), tp.load_scene()
    with tp.KnowledgeBase.open(kb, robot, scene) as base:
        planner = tp.KnowledgePlanner(base, robot, scene)
    rng = np.random.default_rng(5)
    steps = {"repair": [], "robustness and samples": [], "mapping as lists": [],
             "mapping as arrays": [], "orjson": []}
    for target in _inside(rng, n):
        began = time.perf_counter()
        plan = planner.plan(target, rate_hz=100.0)
        repaired = time.perf_counter()
        if not plan.solver.method.startswith("kb-repair"):
            continue
        plan.robustness, plan.trajectory  # noqa: B018 (computed on first use: timed here)
        derived = time.perf_counter()
        tp.plan_to_dict(plan)
        listed = time.perf_counter()
        body = tp.plan_to_dict(plan, arrays=True)
        arrayed = time.perf_counter()
        _dumps(body)
        done = time.perf_counter()
        for name, seconds in zip(steps, (repaired - began, derived - repaired,
                                         listed - derived, arrayed - listed, done - arrayed)):
            steps[name].append(seconds)
    print(f"in process, {len(steps['repair'])} repaired answers of {n}: " + ", ".join(
        f"{name} {1000 * np.median(values):.2f} ms" for name, values in steps.items()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kb", help="knowledge base of powercube6 in 'floor' (default: "
                                     "built over the bench region at 5 cm)")
    parser.add_argument("--n", type=int, default=300)
    parser.add_argument("--n-cold", type=int, default=60)
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--in-process", type=int, default=60,
                        help="repaired answers timed in this process, step by step (0: none)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        kb = Path(args.kb) if args.kb else Path(folder) / "kb.sqlite"
        if not args.kb:
            low, high = REGION_LOW.tolist(), REGION_HIGH.tolist()
            subprocess.run([sys.executable, "-m", "throwplan.cli", "kb", "build", str(kb),
                            "--region", *map(str, low + high), "--spacing", "0.05"],
                           check=True, stderr=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                           env={**os.environ, "NUMBA_NUM_THREADS": "1"})
        if args.in_process:
            _in_process(kb, args.in_process)
        process, url = _start(kb, 1)
        try:
            client = PlanClient(url)
            rng = np.random.default_rng(7)
            for target in _inside(rng, 10):  # connections and caches warm
                client.plan(target)
            latency, repaired, solved = [], 0, 0
            for k, target in enumerate(_inside(rng, args.n)):
                start = time.perf_counter()
                plan = client.plan(target, seed=k)
                latency.append(time.perf_counter() - start)
                repaired += plan["solver"]["method"].startswith("kb-repair")
                solved += plan["solver"]["method"] == "kb-solve"
            latency = 1000 * np.array(latency)
            print(f"knowledge base ({client.health()['knowledge_base']['rows']} rows), "
                  f"{args.n} requests: p50 {np.median(latency):.2f} ms, p99 "
                  f"{np.quantile(latency, 0.99):.2f} ms; repaired {repaired}/{args.n}, "
                  f"solved by one SQP run from a neighbour {solved}, planned "
                  f"{args.n - repaired - solved}")
            cold = []
            for k, target in enumerate(_inside(rng, args.n_cold)):
                start = time.perf_counter()
                client.plan(target, seed=k, use_kb=False)
                cold.append(time.perf_counter() - start)
            cold = 1000 * np.array(cold)
            print(f"cold plans, {args.n_cold} requests: p50 {np.median(cold):.1f} ms, p99 "
                  f"{np.quantile(cold, 0.99):.1f} ms")
            count, errors, rate = _load(url, 8, args.duration)
            print(f"8 clients for {args.duration:g} s, 1 worker: {count} requests, {errors} "
                  f"errors, {rate:.0f} requests/s")
        finally:
            _stop(process)
        process, url = _start(kb, 2)
        try:
            count, errors, rate2 = _load(url, 8, args.duration)
            print(f"8 clients for {args.duration:g} s, 2 workers: {count} requests, {errors} "
                  f"errors, {rate2:.0f} requests/s ({rate2 / rate:.2f}x one worker; this "
                  f"machine has {os.cpu_count()} cores, the clients share them)")
        finally:
            _stop(process)


if __name__ == "__main__":
    main()
