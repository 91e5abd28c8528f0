"""The first run says what it compiles, and keeps saying it while a compile takes long."""

import io
import time

import numba as nb
import numpy as np

from throwplan import _jit


def test_compile_reporter_announces_compiles_and_beats_while_they_last(monkeypatch):
    # A fresh function compiled under a KERNEL_NAMES name of throwplan's: the reporter
    # sees a real compilation (no cache) and its heartbeat ticks while it runs.
    source = "def run_kernel(x):\n    return x.sum() + 1.0\n"
    namespace: dict = {"__name__": "throwplan.throw._kernel"}
    exec(compile(source, "<test>", "exec"), namespace)
    function = namespace["run_kernel"]
    slow = nb.njit(function)
    stream = io.StringIO()
    original = _jit.CompileReporter.on_start

    def slow_start(self, ev):  # hold the compile open long enough for two beats
        original(self, ev)
        time.sleep(0.35)

    monkeypatch.setattr(_jit.CompileReporter, "on_start", slow_start)
    with _jit.report_compilation(stream, heartbeat_s=0.1):
        assert slow(np.ones(3)) == 4.0
    text = stream.getvalue()
    assert "compiling the throw kernels (first run only" in text
    assert "compiling throw model..." in text and "throw model compiled in" in text
    assert "still compiling throw model" in text


def test_nothing_is_said_when_nothing_compiles():
    compiled = nb.njit(lambda x: x + 1.0)
    compiled(1.0)  # compiled before the reporter listens
    stream = io.StringIO()
    with _jit.report_compilation(stream, heartbeat_s=0.01):
        compiled(2.0)
        time.sleep(0.05)
    assert stream.getvalue() == ""
