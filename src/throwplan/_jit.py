"""Compile options shared by the kernels.

The evaluation kernels take dozens of arrays (the model's constants, a workspace, the
outputs). Numba counts a reference to every array argument on entry and releases it on
exit; its pruning pass removes such pairs only in small functions, so in the kernels they
stay: about 230 atomic increments and as many decrements per call, a third of the time of
the optimiser's one-candidate evaluations. (Counted with ``gdb -batch -ex 'break
NRT_incref' -ex 'ignore 1 100000000' -ex run -ex 'info breakpoints' --args python ...``
over a script that calls ``run_kernel_in`` on one candidate 1 and 101 times: the
difference over 100; the share by sampling stacks with gdb while such a loop runs.) The kernels allocate nothing (their scratch comes in a
workspace), so they can run without Numba's runtime (``_nrt=False``), which has no
reference counts to keep: ``NO_RUNTIME``. A callee that does not set the option inherits
it, so everything such a kernel calls must be allocation-free too; Numba refuses to
compile otherwise ("NRT required but not enabled").

``_nrt`` is one of Numba's default target options (``numba.core.options.DefaultOptions``)
though not a documented one: where a Numba version lacks it, ``NO_RUNTIME`` is empty and
the kernels run with the runtime, as before.
"""

import threading
import time
from contextlib import contextmanager

import numba as nb
from numba.core import event
from numba.core.options import DefaultOptions

NO_RUNTIME = {"_nrt": False} if hasattr(DefaultOptions, "_nrt") else {}
"""Keyword options of ``numba.njit`` for allocation-free kernels (see the module)."""


@nb.njit(cache=True, inline="always")
def copy_into(source, target):
    """target[:] = source for 1-D arrays of source's length, as a loop: without the runtime,
    Numba has no array-to-array slice assignment (it may need a temporary)."""
    for i in range(source.shape[0]):
        target[i] = source[i]


KERNEL_NAMES = {
    "run_kernel": "throw model",
    "run_kernel_in": "throw model (batched core)",
    "_sqp_run": "SQP optimiser",
    "_sweep_kernel": "collision sweep",
    "_grid_min_separation": "collision pair proofs",
    "_rnea_kernel": "inverse dynamics",
    "_sample_kernel": "spline sampling",
    "_ik_kernel": "inverse kinematics",
    "_ball_kernel": "forward kinematics",
    "_jacobian_kernel": "ball Jacobian",
    "_release_rates_stage": "release joint rates",
    "_kinematic_margins_and_samples": "whole-motion margins",
    "_current_margins": "current margins",
    "solve_qp_in": "QP solver",
}
"""The compiled entry points a user waits for on a first run, by what they compute."""


class CompileReporter(event.Listener):
    """Says on a stream when a kernel is compiled rather than loaded from Numba's cache.

    Numba's ``numba:compile`` event fires only on a real compilation (a cache miss), so
    nothing is printed on later runs. The first line says that this happens once; each
    entry point of ``KERNEL_NAMES`` then gets a line with its time, and while one takes
    long a line every ``heartbeat_s`` says it is still going (the largest compiles for
    half a minute without an event).
    """

    def __init__(self, stream, heartbeat_s: float = 10.0):
        self.stream = stream
        self.heartbeat_s = heartbeat_s
        self.started = None
        self._open: list[tuple[str, float]] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._ticker: threading.Thread | None = None

    def _name(self, ev) -> str | None:
        dispatcher = ev.data["dispatcher"]
        function = getattr(dispatcher, "py_func", None)
        if function is None or not function.__module__.startswith("throwplan."):
            return None
        return KERNEL_NAMES.get(function.__name__)

    def on_start(self, ev) -> None:
        if self.started is None:
            self.started = time.perf_counter()
            self._write("throwplan: compiling the throw kernels (first run only; cached "
                        "afterwards)...")
            self._ticker = threading.Thread(target=self._tick, daemon=True)
            self._ticker.start()
        name = self._name(ev)
        if name is not None:
            with self._lock:
                self._open.append((name, time.perf_counter()))
            self._write(f"throwplan:   compiling {name}...")

    def on_end(self, ev) -> None:
        name = self._name(ev)
        if name is not None and self._open:
            with self._lock:
                name, start = self._open.pop()
            self._write(f"throwplan:   {name} compiled in {time.perf_counter() - start:.0f} s "
                        f"({time.perf_counter() - self.started:.0f} s so far)")

    def _tick(self) -> None:
        while not self._stop.wait(self.heartbeat_s):
            with self._lock:
                current = self._open[-1][0] if self._open else None
            if current is not None:
                self._write(f"throwplan:   ... still compiling {current} "
                            f"({time.perf_counter() - self.started:.0f} s so far)")

    def close(self) -> None:
        """Stop the heartbeat."""
        self._stop.set()

    def _write(self, text: str) -> None:
        try:
            print(text, file=self.stream, flush=True)
        except (OSError, ValueError):  # a closed or broken stderr must not stop the plan
            pass


@contextmanager
def report_compilation(stream, heartbeat_s: float = 10.0):
    """Context manager that installs a :class:`CompileReporter` on ``stream``."""
    reporter = CompileReporter(stream, heartbeat_s)
    try:
        with event.install_listener("numba:compile", reporter):
            yield reporter
    finally:
        reporter.close()
