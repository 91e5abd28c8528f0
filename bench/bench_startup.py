"""Benchmark: what a user waits for before a plan, as whole processes.

* warm process: ``throwplan plan`` end to end with the compiled kernels cached (median of
  ``--repeats`` runs after one that fills the caches);
* Numba's floor: a process that only imports numpy and Numba and calls one trivial cached
  compiled function (what any Numba program pays before its own work);
* with ``--first-run``: ``throwplan plan`` from empty Numba and throwplan caches (the
  first command after an install; about a minute and a half).

Run:  python bench/bench_startup.py [--repeats 5] [--first-run]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

FLOOR = """
import numpy as np
import numba

@numba.njit(cache=True)
def tiny(x):
    return x[0] + 1.0

tiny(np.zeros(2))
"""


def _seconds(argv: list[str], env: dict[str, str]) -> float:
    start = time.perf_counter()
    subprocess.run(argv, env=env, check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL, timeout=900)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--first-run", action="store_true")
    args = parser.parse_args()
    plan = [sys.executable, "-m", "throwplan.cli", "plan"]
    with tempfile.TemporaryDirectory() as numba_cache, \
            tempfile.TemporaryDirectory() as throwplan_cache, \
            tempfile.TemporaryDirectory() as floor_dir:
        env = dict(os.environ, NUMBA_CACHE_DIR=numba_cache, THROWPLAN_CACHE_DIR=throwplan_cache)
        first = _seconds(plan, env)  # fills both caches
        if args.first_run:
            print(f"first run, empty caches: {first:.1f} s")
        warm = [_seconds(plan, env) for _ in range(args.repeats)]
        floor_script = os.path.join(floor_dir, "floor.py")
        with open(floor_script, "w", encoding="utf-8") as handle:
            handle.write(FLOOR)
        floor_env = dict(os.environ, NUMBA_CACHE_DIR=floor_dir)
        _seconds([sys.executable, floor_script], floor_env)
        floor = [_seconds([sys.executable, floor_script], floor_env)
                 for _ in range(args.repeats)]
    print(f"warm 'throwplan plan' process: median {statistics.median(warm):.2f} s "
          f"({min(warm):.2f}-{max(warm):.2f}, {args.repeats} runs)")
    print(f"Numba's floor (imports + one cached njit call): median "
          f"{statistics.median(floor):.2f} s ({min(floor):.2f}-{max(floor):.2f}); the plan "
          f"process is {statistics.median(warm) / statistics.median(floor):.1f}x that")


if __name__ == "__main__":
    main()
