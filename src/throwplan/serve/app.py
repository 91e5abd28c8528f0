"""The planning service: an HTTP/JSON API on FastAPI, one planner per worker process.

``POST /plan`` takes a target (and optionally robot, scene, ball, seed, weights, rate and
time limit) and answers with the plan file's JSON (schema ``throwplan.plan/1``);
``POST /check`` takes a plan file's JSON and answers with its dense re-verification;
``GET /health`` says what the worker serves. Requests are validated by pydantic (422
naming the field); throwplan's own refusals (:class:`~throwplan.errors.InputError`) are
422 too, with their ``field``, ``value`` and ``allowed``.

Each worker (a process serving :func:`app_from_environment` with uvicorn; :func:`serve`
starts them) loads its robot, scene and optional knowledge base and compiles the kernels
at start-up, before it accepts a request. A worker plans one request at a time, on its
event loop's thread (the kernels hold the GIL, so a planner thread would only add a
hand-over per request); concurrency comes from the workers, each listening on its own
socket of the port on Linux so that the kernel spreads connections over them. The served
robot and scene may be the operator's files (a description, or a URDF with its overlay; a
scene file), read at start-up; a request names them by their names, or another robot,
scene or ball of the built-in sets: a request never makes the server read a file. With ``learn`` every plan made
without the knowledge base's repair is stored into it, in its own transaction before the
answer is sent, so a graceful shutdown (uvicorn finishes the requests in flight) loses
no write. With a token, every request but ``/health`` needs ``Authorization: Bearer``.
"""

# No "from __future__ import annotations": FastAPI reads the endpoints' annotations at
# run time, and the request model is a local class.
import functools
import hmac
import json
import math
import multiprocessing
import os
import signal
import socket
import sys
import threading
import time
from contextlib import asynccontextmanager
from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np

from throwplan.errors import InputError, ThrowplanError, require

CONFIG_ENVIRONMENT = "THROWPLAN_SERVE_CONFIG"
"""The environment variable that hands a :class:`ServeConfig` (JSON) to the workers."""
MAX_PLAN_REQUEST_BYTES = 64 * 1024
"""Largest body of a plan request (one is a few hundred bytes)."""
MAX_CHECK_BYTES = 64 * 1024 * 1024
"""Largest plan file ``/check`` takes (the plan file reader's limit)."""
DEFAULT_RATE_HZ = 100.0
"""Sampling rate of the answered trajectory unless a request asks for another: the spline
defines the plan; 100 Hz keeps an answer small (a few tens of kB)."""


@dataclass(frozen=True)
class ServeConfig:
    """What a worker serves.

    Attributes:
        robot: The served robot: a built-in name, a description file or a URDF (with
            ``overlay``). Requests name it by its name, or another built-in robot.
        scene: The served scene: a built-in name or a scene file. Requests name it by its
            name, or another built-in scene.
        kb: Knowledge base file for ``robot`` and ``scene`` (None: cold plans only).
        learn: Store every plan made without the base's repair into ``kb``.
        token: API token (None: no authentication).
        max_time_limit_s: Longest time limit a request may ask for, and the default.
        overlay: The overlay YAML of a URDF ``robot`` (None otherwise).
    """

    robot: str = "powercube6"
    scene: str = "floor"
    kb: str | None = None
    learn: bool = False
    token: str | None = None
    max_time_limit_s: float = 5.0
    overlay: str | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.max_time_limit_s, (int, float))
                and math.isfinite(self.max_time_limit_s) and 0.0 < self.max_time_limit_s <= 600):
            raise InputError(f"max_time_limit_s = {self.max_time_limit_s!r}; it must be in "
                             "(0, 600] s", field="max_time_limit_s",
                             value=self.max_time_limit_s, allowed="(0, 600]")
        if self.learn and self.kb is None:
            raise InputError("learn needs a knowledge base (kb)", field="learn", value=True)
        if self.token is not None and len(self.token) < 16:
            raise InputError("the API token must have at least 16 characters", field="token")

    def to_json(self) -> str:
        return json.dumps(asdict(self))

    @classmethod
    def from_json(cls, text: str) -> "ServeConfig":
        return cls(**json.loads(text))


class _Worker:
    """The planner state of one worker process: robots, scenes, the knowledge base."""

    def __init__(self, config: ServeConfig, robot, scene):
        import throwplan as tp

        self.tp = tp
        self.config = config
        self.robots: dict[str, Any] = {}
        self.scene = scene
        self.robot = robot
        self.kb = None
        self.kb_planner = None
        self.stored = 0
        if config.kb is not None:
            self.kb = tp.KnowledgeBase.open(config.kb, self.robot, self.scene)
            self.kb_planner = tp.KnowledgePlanner(self.kb, self.robot, self.scene)
        start = time.perf_counter()
        # Compile (or load) the kernels before the first request, and import SciPy's
        # optimisers, which a plan whose compiled SQP stops early hands over to (0.3 s).
        tp.load_kernels(self.robot, [1.0, 1.0, -1.0], scene=self.scene)
        import scipy.optimize  # noqa: F401
        self.warm_s = time.perf_counter() - start
        self.started = time.time()

    def robot_named(self, name: str | None):
        """The served robot (None, or its name: it shadows a built-in one of that name),
        or a built-in one, loaded once."""
        if name is None or name == self.robot.name:
            return self.robot
        if name not in self.robots:
            self.robots[name] = self.tp.load_robot(name)
        return self.robots[name]

    def scene_named(self, name: str | None):
        """The served scene (None, or its name), or a built-in one."""
        if name is None or name == self.scene.name:
            return self.scene
        return self.tp.load_scene(name)

    def close(self) -> None:
        if self.kb is not None:
            self.kb.close()


def _plan_request_model(robot_name: str, scene_name: str):
    """The plan request's model: robots and scenes the built-in ones and the served
    ``robot_name`` and ``scene_name``."""
    pydantic = require("pydantic", "serve", "the planning service")
    from throwplan.collision import builtin_scene_names
    from throwplan.robot import builtin_robot_names
    from throwplan.throw import BUILTIN_BALLS

    finite = pydantic.confloat(allow_inf_nan=False)
    robots = Literal[tuple(sorted({*builtin_robot_names(), robot_name}))]  # type: ignore[valid-type]
    scenes = Literal[tuple(sorted({*builtin_scene_names(), scene_name}))]  # type: ignore[valid-type]
    balls = Literal[tuple(sorted(BUILTIN_BALLS))]  # type: ignore[valid-type]

    class PlanRequest(pydantic.BaseModel):
        """A throw to plan."""

        model_config = pydantic.ConfigDict(extra="forbid")
        target: pydantic.conlist(finite, min_length=3, max_length=3)
        robot: robots | None = None
        scene: scenes | None = None
        ball: balls | None = None
        seed: pydantic.conint(ge=0, le=2 ** 31) = 0
        weights: pydantic.conlist(pydantic.confloat(ge=0.0, le=1e6, allow_inf_nan=False),
                                  min_length=3, max_length=3) | None = None
        rate_hz: pydantic.confloat(ge=1.0, le=10_000.0) = DEFAULT_RATE_HZ
        time_limit_s: pydantic.confloat(gt=0.0, le=600.0) | None = None
        use_kb: bool = True
        check_collisions: bool = True

    return PlanRequest


def create_app(config: ServeConfig | None = None):
    """The FastAPI application of one worker serving ``config``.

    Raises:
        MissingDependencyError: without FastAPI (the ``serve`` extra).
    """
    fastapi = require("fastapi", "serve", "the planning service")
    from fastapi.exceptions import RequestValidationError
    from fastapi.responses import JSONResponse, Response

    import throwplan as tp
    from throwplan import PlannerOptions

    config = config or ServeConfig()
    # Loaded here, before the request model: a request may name the served robot and
    # scene, whose names their files give.
    robot = tp.load_robot(config.robot, config.overlay)
    scene = tp.load_scene(config.scene)
    PlanRequest = _plan_request_model(robot.name, scene.name)
    state: dict[str, _Worker] = {}

    @asynccontextmanager
    async def lifespan(_app):
        # Everything runs on the loop's thread: the knowledge base's SQLite connection is
        # made here and used by the endpoints.
        state["worker"] = _Worker(config, robot, scene)
        try:
            yield
        finally:
            state.pop("worker").close()

    app = fastapi.FastAPI(title="throwplan", lifespan=lifespan,
                          description="Optimal throws for robot arms: plan and check.")

    @app.exception_handler(RequestValidationError)
    async def invalid(_request, error: RequestValidationError):
        # FastAPI's own answer echoes the input, which fails to render for NaN.
        detail = [{"field": ".".join(str(part) for part in item["loc"][1:]) or "body",
                   "loc": [str(part) for part in item["loc"]], "msg": item["msg"],
                   "type": item["type"]} for item in error.errors()]
        return JSONResponse(status_code=422, content={"detail": detail})

    @app.exception_handler(ThrowplanError)
    async def refused(_request, error: ThrowplanError):
        detail = {"msg": str(error), "field": error.field,
                  "value": _jsonable(error.value), "allowed": error.allowed}
        return JSONResponse(status_code=422, content={"detail": [detail]})

    app.add_middleware(_Guard, token=config.token)

    @functools.lru_cache(maxsize=1024)
    def planner_options(seed: int, rate_hz: float, check_collisions: bool,
                        time_limit_s: float):
        # Built and validated once per distinct request: PlannerOptions is frozen.
        return PlannerOptions(seed=seed, rate_hz=rate_hz, check_collisions=check_collisions,
                              time_limit_s=time_limit_s)

    @app.get("/health")
    async def health() -> dict:
        worker = state["worker"]
        kb = worker.kb
        return {"status": "ok", "pid": os.getpid(), "robot": worker.robot.name,
                "scene": worker.scene.name, "kernels_load_s": worker.warm_s,
                "uptime_s": time.time() - worker.started,
                "knowledge_base": None if kb is None else {
                    "path": str(kb.path), "learn": config.learn, "stored": worker.stored,
                    **kb.counts()},
                "max_time_limit_s": config.max_time_limit_s}

    @app.post("/plan")
    async def plan(request: PlanRequest) -> Response:
        worker = state["worker"]
        tp = worker.tp
        robot = worker.robot_named(request.robot)
        scene = worker.scene_named(request.scene)
        limit = min(request.time_limit_s or config.max_time_limit_s, config.max_time_limit_s)
        options = planner_options(request.seed, request.rate_hz, request.check_collisions,
                                  limit)
        same_problem = (robot is worker.robot and scene is worker.scene
                        and request.weights is None and request.ball is None
                        and request.check_collisions)
        if worker.kb_planner is not None and request.use_kb and same_problem:
            result = worker.kb_planner.plan(np.array(request.target),
                                            rate_hz=request.rate_hz, options=options)
        else:
            result = tp.plan_throw(robot, request.target, weights=request.weights,
                                   options=options, scene=scene, ball=request.ball)
        stored = False
        if (config.learn and same_problem and result.found
                and not result.solver.method.startswith("kb-repair")):
            from throwplan.kb.build import plan_rows

            for row in plan_rows(result, "serve"):
                worker.kb.add(row["target"], row["h"], row["status"], row["groups"],
                              row["objective"], row["margins"], row["source"],
                              row["ik_candidate"])
            worker.stored += 1
            stored = True
        body = tp.plan_to_dict(result, arrays=_ORJSON is not None)
        body["service"] = {"pid": os.getpid(), "stored_in_kb": stored,
                           "time_limit_s": limit}
        return Response(content=_dumps(body), media_type="application/json")

    @app.post("/check")
    async def check(plan_file: dict) -> dict:
        worker = state["worker"]
        result = worker.tp.check_plan(plan_file, source="the posted plan")
        return {"passed": result.passed,
                "worst_margins": {name: {"margin": margin, "index": index}
                                  for name, (margin, index) in result.worst_margins.items()},
                "landing_error_m": result.landing_error_m,
                "inconsistencies": list(result.inconsistencies),
                "collision": worker.tp.collision_to_dict(result.collision),
                "rate_hz": result.rate_hz}

    return app


class _Guard:
    """Pure ASGI middleware in front of the endpoints: bodies bounded by their declared
    length before they are read, and the API token (every path but ``/health``).

    Starlette's ``BaseHTTPMiddleware`` did the same at a cost per request that showed in
    the service's latency (it runs the endpoint in a task behind memory streams;
    docs/benchmarks.md).
    """

    def __init__(self, app, token: str | None):
        self.app = app
        self.token = None if token is None else token.encode()

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = dict(scope["headers"])
        refusal = None
        if scope["method"] == "POST":
            limit = MAX_CHECK_BYTES if scope["path"] == "/check" else MAX_PLAN_REQUEST_BYTES
            declared = headers.get(b"content-length", b"").decode("latin-1")
            if not declared.isdigit():
                refusal = 411, {"detail": "a Content-Length header is required"}
            elif int(declared) > limit:
                refusal = 413, {"detail": f"the body of {declared} bytes exceeds {limit} bytes"}
        if refusal is None and self.token is not None and scope["path"] != "/health":
            header = headers.get(b"authorization", b"")
            given = header[len(b"Bearer "):] if header.startswith(b"Bearer ") else b""
            if not hmac.compare_digest(given, self.token):
                refusal = 401, {"detail": "a valid 'Authorization: Bearer <token>' header is "
                                          "required"}
        if refusal is None:
            await self.app(scope, receive, send)
            return
        status, content = refusal
        body = json.dumps(content).encode()
        await send({"type": "http.response.start", "status": status,
                    "headers": [(b"content-type", b"application/json"),
                                (b"content-length", str(len(body)).encode())]})
        await send({"type": "http.response.body", "body": body})


def _orjson():
    try:
        import orjson
    except ImportError:
        return None
    return orjson


_ORJSON = _orjson()
"""orjson, the serve extra's: it writes a plan's 10^4 floats in a tenth of the json
module's time, from the numpy arrays themselves (bench/bench_serve.py)."""


def _dumps(body: dict) -> bytes:
    """The answer's JSON (orjson where installed), whose non-finite numbers become null."""
    if _ORJSON is None:
        return json.dumps(body, allow_nan=False, default=_jsonable).encode()
    return _ORJSON.dumps(body, option=_ORJSON.OPT_SERIALIZE_NUMPY)


def _jsonable(value: Any) -> Any:
    try:
        json.dumps(value)
        return value
    except (TypeError, ValueError):
        return repr(value)


def app_from_environment():
    """The application of the configuration in ``THROWPLAN_SERVE_CONFIG`` (how uvicorn's
    worker processes build theirs)."""
    text = os.environ.get(CONFIG_ENVIRONMENT)
    return create_app(ServeConfig.from_json(text) if text else ServeConfig())


def serve(config: ServeConfig, host: str = "127.0.0.1", port: int = 8765,
          workers: int = 1) -> None:
    """Run the service until SIGINT or SIGTERM (uvicorn; requests in flight finish).

    More than one worker on Linux: each worker process listens on its own socket of the
    same port (``SO_REUSEPORT``), so the kernel spreads the connections over the workers.
    With one shared socket (uvicorn's ``--workers``) a worker takes every connection
    waiting when it wakes, and kept-alive clients that connected together could all land
    on one worker. Elsewhere uvicorn's workers serve.

    Raises:
        InputError: for a worker count or port out of range.
        ThrowplanError: when a worker stopped on its own (its start-up failed, say).
    """
    uvicorn = require("uvicorn", "serve", "the planning service")
    if not (isinstance(workers, int) and 1 <= workers <= 64):
        raise InputError(f"workers = {workers!r}; it must be in [1, 64]", field="workers",
                         value=workers, allowed="[1, 64]")
    if not (isinstance(port, int) and 0 <= port <= 65535):
        raise InputError(f"port = {port!r}; it must be in [0, 65535]", field="port", value=port)
    check_address(host, port)
    os.environ[CONFIG_ENVIRONMENT] = config.to_json()
    options = {"log_level": "warning",
               "timeout_graceful_shutdown": int(math.ceil(config.max_time_limit_s)) + 5}
    try:
        import httptools  # noqa: F401
        options["http"] = "httptools"
    except ImportError:
        pass
    if workers > 1 and sys.platform.startswith("linux"):
        _serve_workers(config, _listening_sockets(host, port, workers), options)
        return
    uvicorn.run(APP_FACTORY, factory=True, host=host, port=port, workers=workers, **options)


APP_FACTORY = "throwplan.serve.app:app_from_environment"
"""What uvicorn imports in each worker to build its application."""


def _family(host: str) -> socket.AddressFamily:
    return socket.AF_INET6 if ":" in host else socket.AF_INET


def check_address(host: str, port: int) -> None:
    """Refuse a (host, port) something listens on already. Bound without
    ``SO_REUSEPORT``, the probe fails on any listening socket there, another service's
    workers' included (which the workers' sockets would otherwise silently join).

    Raises:
        InputError: naming the host and port and why they cannot be bound.
    """
    try:
        with socket.socket(_family(host), socket.SOCK_STREAM) as probe:
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            probe.bind((host, port))
    except OSError as error:
        raise InputError(f"cannot listen on {host}:{port}: {error.strerror or error}",
                         field="port", value=port,
                         allowed="a free port on an address of this machine") from None


def _listening_sockets(host: str, port: int, count: int) -> list[socket.socket]:
    """``count`` TCP sockets listening on one (host, port), each with ``SO_REUSEPORT``
    (port 0: the others take the port the first was given)."""
    sockets: list[socket.socket] = []
    try:
        for _ in range(count):
            sock = socket.socket(_family(host), socket.SOCK_STREAM)
            sockets.append(sock)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
            sock.bind((host, port))
            port = sock.getsockname()[1]
            sock.listen(2048)
    except OSError as error:
        for sock in sockets:
            sock.close()
        raise InputError(f"cannot listen on {host}:{port}: {error.strerror or error}",
                         field="port", value=port) from None
    return sockets


def _run_worker(config_json: str, sock: socket.socket, options: dict[str, Any]) -> None:
    """One worker process: uvicorn serving the application on its own socket."""
    import uvicorn

    os.environ[CONFIG_ENVIRONMENT] = config_json
    server = uvicorn.Server(uvicorn.Config(APP_FACTORY, factory=True, **options))
    server.run(sockets=[sock])
    if not server.started:
        sys.exit(STARTUP_FAILURE)


STARTUP_FAILURE = 3
"""Exit code of a worker whose start-up failed (uvicorn's)."""


def _serve_workers(config: ServeConfig, sockets: list[socket.socket],
                   options: dict[str, Any]) -> None:
    """Start a worker process per socket and supervise them: SIGINT and SIGTERM are passed
    on (each worker finishes its requests in flight and closes its knowledge base); a
    worker that dies while serving is started again on its socket (whose connections wait
    in its queue meanwhile), at most ``RESTARTS_PER_MINUTE`` times a minute; one whose
    start-up fails stops the service."""
    context = multiprocessing.get_context("spawn")

    def start(k: int):
        child = context.Process(target=_run_worker, args=(config.to_json(), sockets[k],
                                                          options),
                                name=f"throwplan-serve-{k + 1}")
        child.start()
        return child

    children: list = []
    stopping = threading.Event()

    def stop(_signum=None, _frame=None) -> None:
        stopping.set()
        for child in children:
            if child.pid is not None and child.exitcode is None:
                os.kill(child.pid, signal.SIGTERM)

    previous = {number: signal.signal(number, stop) for number in (signal.SIGINT,
                                                                     signal.SIGTERM)}
    failed = None
    restarts: list[float] = []
    try:
        children.extend(start(k) for k in range(len(sockets)))
        while any(child.exitcode is None for child in children):
            for k, child in enumerate(children):
                child.join(timeout=0.2)
                if child.exitcode in (None, 0) or stopping.is_set():
                    continue
                now = time.monotonic()
                restarts[:] = [t for t in restarts if now - t < 60.0] + [now]
                if child.exitcode == STARTUP_FAILURE or len(restarts) > RESTARTS_PER_MINUTE:
                    failed = child
                    stop()
                    break
                print(f"throwplan: {child.name} stopped (exit code {child.exitcode}); "
                      "starting it again", file=sys.stderr, flush=True)
                children[k] = start(k)
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
        stop()
        for child in children:
            child.join()
        for sock in sockets:
            sock.close()
    if failed is not None:
        raise ThrowplanError(f"{failed.name} stopped with exit code {failed.exitcode}; the "
                             "service stopped")


RESTARTS_PER_MINUTE = 5
"""Most worker restarts a minute before the service gives up (a worker that keeps dying)."""
