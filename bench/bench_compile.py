"""Benchmark: where a first run's compile time goes, and where a warm process's time goes.

* default: a plan of the default robot from an empty Numba cache, compiled in this one
  process (``plan_throw``, no two-process warm-up), with the self time of every compiled
  function (its compile minus its callees') from Numba's ``numba:compile`` events;
* ``--warm``: ``throwplan plan`` (the CLI's command, in-process) with the cache filled,
  split into imports, loading each cached kernel (Numba's ``Cache.load_overload``) and
  the rest.

Each measurement runs in a fresh interpreter (``--child``) so that nothing is compiled or
imported before it starts.

Run:  python bench/bench_compile.py [--top 30] [--warm]
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import os
import subprocess
import sys
import tempfile
import time


def _first_run_child(top: int) -> None:
    from numba.core import event

    stack: list[list] = []
    own: collections.Counter = collections.Counter()

    class SelfTime(event.Listener):
        def on_start(self, ev):
            stack.append([time.perf_counter(), 0.0])

        def on_end(self, ev):
            began, children = stack.pop()
            total = time.perf_counter() - began
            function = getattr(ev.data["dispatcher"], "py_func", None)
            name = (f"{function.__module__}.{function.__name__}" if function is not None
                    else str(ev.data["dispatcher"]))
            own[name] += total - children
            if stack:
                stack[-1][1] += total

    start = time.perf_counter()
    with event.install_listener("numba:compile", SelfTime()):
        import throwplan as tp

        tp.plan_throw(tp.DEFAULT_ROBOT)
    print(f"first run in one process: {time.perf_counter() - start:.1f} s, of which compiling "
          f"{sum(own.values()):.1f} s; self time per compiled function:")
    for name, seconds in own.most_common(top):
        print(f"  {seconds:6.2f} s  {name}")


def _warm_child() -> None:
    start = time.perf_counter()
    from numba.core import caching

    loads: list[tuple[float, str]] = []
    load = caching.Cache.load_overload

    def timed(self, sig, target_context):
        began = time.perf_counter()
        result = load(self, sig, target_context)
        function = getattr(self, "_py_func", None)
        loads.append((time.perf_counter() - began,
                      function.__qualname__ if function is not None else str(self._name)))
        return result

    caching.Cache.load_overload = timed
    from throwplan import cli

    imported = time.perf_counter()
    with open(os.devnull, "w") as sink, contextlib.redirect_stdout(sink):
        cli.main(["plan"])
    done = time.perf_counter()
    loaded = sum(seconds for seconds, _ in loads)
    print(f"warm process: imports {imported - start:.2f} s, plan {done - imported:.2f} s, of "
          f"which loading {len(loads)} cached kernels {loaded:.2f} s:")
    for seconds, name in loads:
        print(f"  {1000 * seconds:7.1f} ms  {name}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--top", type=int, default=30)
    parser.add_argument("--warm", action="store_true")
    parser.add_argument("--child", choices=("first", "warm"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child == "first":
        _first_run_child(args.top)
        return
    if args.child == "warm":
        _warm_child()
        return
    with tempfile.TemporaryDirectory() as numba_cache, \
            tempfile.TemporaryDirectory() as throwplan_cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=numba_cache, THROWPLAN_CACHE_DIR=throwplan_cache)
        child = [sys.executable, __file__, "--top", str(args.top), "--child"]
        subprocess.run(child + ["first"], env=env, check=True, timeout=1800)
        if args.warm:
            # One CLI plan fills the cache with what the command adds (its samples' kernels).
            subprocess.run([sys.executable, "-m", "throwplan.cli", "plan"], env=env, check=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=1800)
            subprocess.run(child + ["warm"], env=env, check=True, timeout=600)


if __name__ == "__main__":
    main()
