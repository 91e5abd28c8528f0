"""A first run's kernels, compiled on two cores.

Numba compiles in one thread per process (a global lock), so a first ``throwplan plan``
spends its first minutes compiling on one core. Its kernels fall in two halves that share
only the throw model's batched core (``run_kernel_in``, which compiles the IK and the
evaluation stages with it):

* the optimiser: the compiled SQP (``_sqp_run``, its value and difference layers, the QP
  solver) and, before them, the batched core;
* the rest, first the kernels of the helper's chain that it needs late
  (:func:`early_compiles`: the later stages of the batched core's branch evaluation and
  the SQP's QP solver, which the helper then loads from the cache), then the
  throw model's Python-facing wrapper (``run_kernel``), the collision sweep, the spline
  sampling, the inverse dynamics, the forward kinematics and Jacobian.

On a first run (no cached throw model of the problem's kernel types: a robot with another
IK solver, a ball with drag or a release window has its own) :func:`compile_in_parallel`
starts a helper process (:func:`main`, in a new interpreter) that compiles the optimiser
into Numba's cache, while this process compiles the rest; it takes the batched core from
the cache as soon as the helper has written it (its cache index changes), and waits for
the helper before planning, so the plan loads the optimiser instead of compiling it. Nothing depends on the helper: where it fails or is
late, what is missing is compiled here, as without it. The halves compile the same
specialisations as a plan (the same wrappers, on arguments of the same types), so each
kernel is compiled once.
"""

from __future__ import annotations

import contextlib
import gc
import json
import os
import pickle
import subprocess
import sys
import time
from typing import Any, Callable, NamedTuple

import numpy as np

HELPER_TIMEOUT_S = 900.0
"""Longest wait for the helper (it compiles for about a minute on a 2-core machine)."""
POLL_S = 0.2
"""How often the wait looks at the helper and the cache, s."""
HEARTBEAT_S = 10.0
"""How often a wait says that the helper is still at work, s."""


def _index_path(dispatcher) -> str | None:
    """Where Numba's cache indexes ``dispatcher``'s compiled versions (None: not cached or
    not known to this Numba)."""
    try:
        return dispatcher._cache._cache_file._index_path
    except AttributeError:
        return None


def first_run(problem) -> bool:
    """Whether the throw model of ``problem``'s kernel types has never been compiled into
    the cache this process uses."""
    from throwplan.throw import _kernel

    if os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"):
        return False
    outer = _kernel.run_kernel
    if _index_path(outer) is None or _index_path(_kernel.run_kernel_in) is None:
        return False
    if not os.path.exists(_index_path(outer)):
        return True
    try:  # the index of the compiled versions, keyed by argument types (Numba's own key)
        cache = outer._cache
        types = tuple(outer.typeof_pyval(value) for value in _kernel_arguments(problem))
        return cache._index_key(types, outer.targetctx.codegen()) not in \
            cache._cache_file._load_index()
    except (AttributeError, TypeError, ValueError, EOFError, OSError, pickle.UnpicklingError):
        return False  # an index this Numba cannot read: no helper, the plan compiles


def _middle_h(problem) -> np.ndarray:
    """The middle of ``problem``'s h box, as a one-row batch (1, 8)."""
    return np.array([(problem.bounds.lower + problem.bounds.upper) / 2.0])


def _kernel_arguments(problem) -> tuple:
    """The arguments of the throw model's wrapper for a one-row batch of ``problem``."""
    return (_middle_h(problem), np.full(1, -1, dtype=np.int64), problem.kernel_inputs(),
            tuple(problem.kernel_outputs(1)))


def helper_command() -> list[str]:
    """The helper's command line (its problem comes on stdin)."""
    return [sys.executable, "-c", "from throwplan._precompile import main; main()"]


def _problem_spec(problem) -> dict:
    """What the helper needs to build a problem of the same kernel types."""
    ball = problem.ball
    window = problem.window
    return {"robot": problem.robot.description.model_dump(mode="json"),
            "target_m": problem.target_m.tolist(),
            "ball": None if ball is None else ball.as_dict(),
            "window": None if window is None else [window.jitter_s, window.tolerance_m]}


def _helper_problem(spec: dict):
    from throwplan.robot import robot_from_mapping
    from throwplan.throw import Ball, ReleaseWindow, ThrowModelOptions, ThrowProblem

    ball = Ball(**spec["ball"]) if spec["ball"] is not None else None
    window = ReleaseWindow(*spec["window"]) if spec["window"] is not None else None
    return ThrowProblem(robot_from_mapping(spec["robot"], "the first run's problem"),
                        spec["target_m"], ball=ball, window=window,
                        options=ThrowModelOptions(current_check="quick"))


def compile_optimiser(problem) -> None:
    """Compile (or load) the compiled SQP of ``problem``'s kernel types: one iteration
    from the middle of the h box, counted as converged (a loose tolerance)."""
    from throwplan.plan import PlannerOptions
    from throwplan.plan.sqp import solve_sqp

    defaults = PlannerOptions()
    solve_sqp(problem, np.full(8, 0.5), np.full(problem.layout.width, defaults.safety_margin),
              branch=0, finite_difference_step=defaults.finite_difference_step,
              max_iterations=1, tolerance=1e9)


class EarlyCompile(NamedTuple):
    """A kernel the helper's chain types, with arguments of the types it gives it."""

    kernel: Any
    """A Numba dispatcher."""
    arguments: tuple
    """Values of those types (only their types matter: the kernel is compiled, not run)."""


def compile_early(problem) -> None:
    """Compile (or load) :func:`early_compiles`'s kernels, without running them: the
    helper's chain then loads them from the cache instead of compiling them itself."""
    for item in early_compiles(problem):
        item.kernel.compile(signature_of(item))


def signature_of(item: EarlyCompile) -> tuple:
    """The Numba argument types of ``item``'s call (omitted defaults folded in, as a call
    folds them)."""
    _, types = item.kernel.fold_argument_types(
        tuple(item.kernel.typeof_pyval(value) for value in item.arguments), {})
    return tuple(types)


def early_compiles(problem) -> list[EarlyCompile]:
    """The kernels of the helper's chain this process compiles first, in the order the
    helper needs them (it compiles the throw model's stages in their order in the code,
    so this process takes the later ones; a kernel both compile costs only time): the
    branch evaluation's stages of the batched core, then the QP solver and its Cholesky
    factor (typed after the batched core). Their arguments are plain-Python workspaces
    (the SQP's own, and the chunk's, allocated by plain Python), of the types the
    compiled allocations make."""
    from throwplan.plan.qp import cholesky, solve_qp_in
    from throwplan.plan.sqp import _sqp_workspace
    from throwplan.throw import _kernel

    n_g, n_cand, n_sup = problem.layout.width, problem.ik.n_candidates, problem.n_supplies
    sqp = _sqp_workspace(n_g)
    w = _kernel._chunk_workspace(n_cand, n_sup,
                                         problem.options.current_samples_per_segment, 1)
    c, out = problem.kernel_constants, problem.kernel_outputs(1)
    h, q_cand = np.empty((1, 8)), np.empty((1, n_cand, 6))
    flags, pinned = np.empty((1, n_cand), dtype=np.uint8), np.empty(1, dtype=np.int64)
    block = w.branch_block
    return [EarlyCompile(_kernel._gather_branches, (flags, pinned, 0, 0, w)),
            EarlyCompile(_kernel._release_rates_stage, (block, c)),
            EarlyCompile(_kernel._lu_solve_with_condition, (w.jac, w.rhs, w.qd, w.lu, w.perm,
                                                            w.y)),
            EarlyCompile(_kernel._current_margins, (c, w, out)),
            EarlyCompile(_kernel._kinematic_margins_and_samples, (h, q_cand, flags, c, w, out)),
            EarlyCompile(_kernel._quick_currents_of_chosen, (q_cand, c, w, out)),
            EarlyCompile(_kernel._violation_lanes, (block, c.lower, c.upper, c.velocity,
                                                    c.acceleration, c.jerk)),
            EarlyCompile(cholesky, (sqp.hessian, 8, sqp.chol)),
            EarlyCompile(solve_qp_in, (sqp.hessian, sqp.vectors[4], sqp.qp_c, sqp.qp_b,
                                       sqp.vectors[2], sqp.lam, sqp.active, sqp.qp))]


def compile_rest(problem, collisions) -> None:
    """Compile (or load) what a plan runs besides the optimiser and the throw model's
    batched core, on arguments of the types a plan gives them."""
    from throwplan.dynamics import inverse_dynamics
    from throwplan.kinematics import ball_pose
    from throwplan.kinematics.jacobian import ball_jacobian
    from throwplan.throw.spline import TwoSegmentSpline

    robot = problem.robot
    q = np.ascontiguousarray((robot.position_lower_rad + robot.position_upper_rad)[None] / 2.0)
    qd = np.full((1, 6), 0.1)
    ball_pose(robot, q)
    ball_jacobian(robot, q)
    inverse_dynamics(robot, q, qd, qd)
    spline = TwoSegmentSpline(q, qd, np.array([0.5]), np.array([0.2]))
    spline.sample(np.linspace(0.0, 0.7, 8))
    if collisions is not None:
        p0 = np.ascontiguousarray(ball_pose(robot, q[0])[:3, 3])
        collisions.check_throw(q[0], qd[0], 0.5, 0.2, p0, np.array([1.0, 0.0, 1.0]), 0.5,
                               problem.target_m, problem.gravity_m_s2, problem.drag,
                               problem.ball.radius_m if problem.ball is not None else None)


def compile_in_parallel(problem, scene, say: Callable[[str], None]) -> bool:
    """On a first run of ``problem``'s kernel types, compile the kernels of a plan of it in
    ``scene`` (None: without collisions) in this process and a helper (module docstring);
    returns whether a helper ran. ``say`` gets progress lines."""
    if not first_run(problem):
        return False
    try:
        spec = json.dumps(_problem_spec(problem)).encode()
    except (AttributeError, TypeError, ValueError):  # a robot without a description
        return False
    began = time.time()  # the clock of file modification times
    try:
        helper = subprocess.Popen(helper_command(),
                                  stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL)
        helper.stdin.write(spec)
        helper.stdin.close()
    except OSError:
        return False
    say("throwplan: first run: compiling the SQP optimiser in a second process while this "
        "one compiles the rest...")
    started = time.perf_counter()
    try:
        from throwplan.collision import collision_model

        # The helper's later kernels first, while it compiles its first ones.
        say("throwplan:   compiling the throw model's later stages and the QP solver for "
            "the second process...")
        compile_early(problem)
        # The collision model's pair proofs compile here, after the helper has started.
        compile_rest(problem, collision_model(problem.robot, scene) if scene is not None
                     else None)
        from throwplan.throw import _kernel

        # The batched core comes from the helper's cache: wait until it is there (or the
        # helper is gone), then the wrapper compiles around it; then wait for the helper
        # to exit (nothing else is awaited).
        index = _index_path(_kernel.run_kernel_in)
        _wait(lambda: _written_since(index, began), helper, started, say)
        problem.evaluate(_middle_h(problem))
        _wait(lambda: False, helper, started, say)
    finally:
        if helper.poll() is None:
            helper.kill()
            helper.wait()
    so_far = f"({time.perf_counter() - started:.0f} s so far)"
    if helper.returncode == 0:
        say(f"throwplan:   SQP optimiser compiled in the second process {so_far}")
    else:
        say(f"throwplan:   the second process stopped (exit {helper.returncode}); the SQP "
            f"optimiser compiles here {so_far}")
    return True


def _written_since(path: str, since: float) -> bool:
    """Whether the file at ``path`` exists and was written at or after ``since``."""
    try:
        return os.stat(path).st_mtime >= since
    except OSError:
        return False


def _wait(ready: Callable[[], bool], helper: subprocess.Popen, started: float,
          say: Callable[[str], None]) -> None:
    """Until ``ready()``, the helper's exit or HELPER_TIMEOUT_S, saying every HEARTBEAT_S
    that the helper is still at work."""
    beat = time.perf_counter() + HEARTBEAT_S
    while not ready() and helper.poll() is None:
        now = time.perf_counter()
        if now - started > HELPER_TIMEOUT_S:
            return
        if now >= beat:
            say(f"throwplan:   ... still compiling the SQP optimiser in the second process "
                f"({now - started:.0f} s so far)")
            beat = now + HEARTBEAT_S
        time.sleep(POLL_S)


def load_kernels(robot, target_m, weights=None, scene=None, ball=None, window=None,
                 check_collisions: bool = True,
                 say: Callable[[str], None] | None = None) -> float:
    """Load the compiled kernels a plan of ``robot`` uses (compile them on a first run, in
    two processes: :func:`compile_in_parallel`), so that the next plan's time is its own.

    Args:
        robot: The arm (a :class:`~throwplan.robot.Robot` or a built-in name).
        target_m: A target of the plans to come (any: every target's kernels are the
            same).
        weights, scene, ball, window: As the plans to come will have them (the kernels
            differ by the arm's IK solver, a ball's drag and a release window).
        check_collisions: Whether those plans check collisions.
        say: Gets progress lines on a first run (None: silent).

    Returns:
        The wall time taken, s.
    """
    from throwplan.collision import load_scene
    from throwplan.plan import PlannerOptions, plan_throw
    from throwplan.robot import load_robot
    from throwplan.throw import ThrowProblem

    start = time.perf_counter()
    with _collection_paused():
        robot = load_robot(robot) if isinstance(robot, str) else robot
        if robot.redundant:
            # A 7R arm's throws are 6R throws of the arm with one joint held
            # (throwplan.plan.redundant): the kernels are that arm's, wherever it is held.
            from throwplan.plan.redundant import held_joint_of
            from throwplan.robot import lock_joint

            joint = held_joint_of(robot)
            robot = lock_joint(robot, joint, float(robot.position_lower_rad[joint - 1]
                                                   + robot.position_upper_rad[joint - 1]) / 2.0)
        scene = scene if scene is not None else load_scene()
        problem = ThrowProblem(robot, target_m, weights=weights, ball=ball, window=window)
        compiling = first_run(problem)
    # A first run's compilation keeps the collector: its minute of type inference makes
    # garbage in cycles all along.
    with contextlib.nullcontext() if compiling else _collection_paused():
        compile_in_parallel(problem, scene if check_collisions else None,
                            say if say is not None else (lambda _text: None))
        if compiling:
            byte_compile_package()
        # One throw of a few milliseconds. Its one SQP iteration counts as converged (a
        # loose tolerance): a run stopped at the iteration limit would hand over to SciPy's
        # SLSQP, whose import alone costs 0.3 s.
        plan_throw(robot, target_m, weights=weights, scene=scene, ball=ball,
                   options=PlannerOptions(global_samples=8, local_starts=1, max_iterations=1,
                                          tolerance=1e9, collision_fallback_starts=0,
                                          restart_samples=0,
                                          check_collisions=check_collisions,
                                          release_window=window))
    return time.perf_counter() - start


def byte_compile_package(directory: str | None = None) -> bool:
    """Write the bytecode of the modules in ``directory`` (by default throwplan's own)
    that lack a current one: the first run's other cache. An editable install has none,
    and where PYTHONDONTWRITEBYTECODE is set imports never write it, so every later
    process would compile each module's source again. Like pip's install-time compile,
    this writes ``__pycache__`` files beside the sources, where Numba writes the kernels'
    cache; returns whether every module compiled (False on a read-only install, which is
    left as it is)."""
    # Measured: importing the CLI from sources without bytecode took 0.49-0.62 s against
    # 0.41-0.45 s with it (docs/benchmarks.md, session 23).
    import compileall

    if directory is None:
        import throwplan

        directory = os.path.dirname(throwplan.__file__)
    try:
        return bool(compileall.compile_dir(directory, quiet=2))
    except OSError:
        return False


@contextlib.contextmanager
def _collection_paused():
    """No cyclic garbage collection inside: loading the cached kernels makes Numba's types
    and compiled libraries by the ten thousand, and the collector's passes over them are
    a warm process's cost for nothing. The collector's state is restored after."""
    # Measured: a warm `throwplan plan` with the collector off throughout took 0.92-0.97 s
    # against 0.99-1.05 s (docs/benchmarks.md, session 22).
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def main() -> None:
    """The helper: compile the optimiser for the problem given as JSON on stdin."""
    compile_optimiser(_helper_problem(json.loads(sys.stdin.read())))


if __name__ == "__main__":
    main()
