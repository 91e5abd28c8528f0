"""The planning service: an HTTP/JSON API on FastAPI, one planner per worker process.

``POST /plan`` takes a target (and optionally robot, scene, ball, seed, weights, rate and
time limit) and answers with the plan file's JSON (schema ``throwplan.plan/1``);
``POST /check`` takes a plan file's JSON and answers with its dense re-verification;
``GET /health`` says what the worker serves. Requests are validated by pydantic (422
naming the field); throwplan's own refusals (:class:`~throwplan.errors.InputError`) are
422 too, with their ``field``, ``value`` and ``allowed``.

Each worker (uvicorn runs ``--workers`` processes of :func:`app_from_environment`) loads
its robot, scene and optional knowledge base and compiles the kernels at start-up, before
it accepts a request. A worker plans one request at a time (the kernels hold the GIL);
concurrency comes from the workers. Robots, scenes and balls are named from the built-in
sets only: a request never makes the server read a file. With ``learn`` every plan made
without the knowledge base's repair is stored into it, in its own transaction before the
answer is sent, so a graceful shutdown (uvicorn finishes the requests in flight) loses
no write. With a token, every request but ``/health`` needs ``Authorization: Bearer``.
"""

# No "from __future__ import annotations": FastAPI reads the endpoints' annotations at
# run time, and the request model is a local class.
import asyncio
import hmac
import json
import math
import os
import time
from concurrent.futures import ThreadPoolExecutor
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
        robot: Built-in robot name (requests may name another built-in one).
        scene: Built-in scene name.
        kb: Knowledge base file for ``robot`` and ``scene`` (None: cold plans only).
        learn: Store every plan made without the base's repair into ``kb``.
        token: API token (None: no authentication).
        max_time_limit_s: Longest time limit a request may ask for, and the default.
    """

    robot: str = "powercube6"
    scene: str = "floor"
    kb: str | None = None
    learn: bool = False
    token: str | None = None
    max_time_limit_s: float = 5.0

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

    def __init__(self, config: ServeConfig):
        import throwplan as tp

        self.tp = tp
        self.config = config
        self.robots: dict[str, Any] = {}
        self.scene = tp.load_scene(config.scene)
        self.robot = self.robot_named(config.robot)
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

    def robot_named(self, name: str):
        if name not in self.robots:
            self.robots[name] = self.tp.load_robot(name)
        return self.robots[name]

    def close(self) -> None:
        if self.kb is not None:
            self.kb.close()


def _plan_request_model():
    pydantic = require("pydantic", "serve", "the planning service")
    from throwplan.collision import builtin_scene_names
    from throwplan.robot import builtin_robot_names
    from throwplan.throw import BUILTIN_BALLS

    finite = pydantic.confloat(allow_inf_nan=False)
    robots = Literal[tuple(builtin_robot_names())]  # type: ignore[valid-type]
    scenes = Literal[tuple(builtin_scene_names())]  # type: ignore[valid-type]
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

    config = config or ServeConfig()
    PlanRequest = _plan_request_model()
    state: dict[str, _Worker] = {}

    # Every planner call runs on one thread of the worker: the knowledge base's SQLite
    # connection lives there, and the kernels hold the GIL anyway.
    thread = ThreadPoolExecutor(max_workers=1, thread_name_prefix="throwplan-planner")

    async def run(function, *args):
        return await asyncio.get_running_loop().run_in_executor(thread, function, *args)

    @asynccontextmanager
    async def lifespan(_app):
        state["worker"] = await run(_Worker, config)
        try:
            yield
        finally:
            await run(state.pop("worker").close)
            thread.shutdown(wait=True)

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

    @app.middleware("http")
    async def authenticate(request, call_next):
        # Bodies are bounded before they are read: a declared length within the
        # endpoint's limit, or no body at all.
        if request.method == "POST":
            limit = MAX_CHECK_BYTES if request.url.path == "/check" else MAX_PLAN_REQUEST_BYTES
            declared = request.headers.get("content-length")
            if declared is None or not declared.isdigit():
                return JSONResponse(status_code=411, content={
                    "detail": "a Content-Length header is required"})
            if int(declared) > limit:
                return JSONResponse(status_code=413, content={
                    "detail": f"the body of {declared} bytes exceeds {limit} bytes"})
        if config.token is not None and request.url.path != "/health":
            header = request.headers.get("authorization", "")
            given = header[len("Bearer "):] if header.startswith("Bearer ") else ""
            if not hmac.compare_digest(given.encode(), config.token.encode()):
                return JSONResponse(status_code=401,
                                    content={"detail": "a valid 'Authorization: Bearer "
                                                       "<token>' header is required"})
        return await call_next(request)

    @app.get("/health")
    async def health() -> dict:
        return await run(_health)

    def _health() -> dict:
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
        return Response(content=await run(_plan, request), media_type="application/json")

    def _plan(request) -> str:
        worker = state["worker"]
        tp = worker.tp
        robot = worker.robot_named(request.robot or config.robot)
        scene = tp.load_scene(request.scene) if request.scene else worker.scene
        limit = min(request.time_limit_s or config.max_time_limit_s, config.max_time_limit_s)
        options = tp.PlannerOptions(seed=request.seed, rate_hz=request.rate_hz,
                                    check_collisions=request.check_collisions,
                                    time_limit_s=limit)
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
        return _dumps(body)

    @app.post("/check")
    async def check(plan_file: dict) -> dict:
        return await run(_check, plan_file)

    def _check(plan_file: dict) -> dict:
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
    """Run the service until SIGINT or SIGTERM (uvicorn; requests in flight finish)."""
    uvicorn = require("uvicorn", "serve", "the planning service")
    if not (isinstance(workers, int) and 1 <= workers <= 64):
        raise InputError(f"workers = {workers!r}; it must be in [1, 64]", field="workers",
                         value=workers, allowed="[1, 64]")
    if not (isinstance(port, int) and 0 <= port <= 65535):
        raise InputError(f"port = {port!r}; it must be in [0, 65535]", field="port", value=port)
    os.environ[CONFIG_ENVIRONMENT] = config.to_json()
    fast = {}
    try:
        import httptools  # noqa: F401
        fast["http"] = "httptools"
    except ImportError:
        pass
    uvicorn.run("throwplan.serve.app:app_from_environment", factory=True, host=host,
                port=port, workers=workers, log_level="warning",
                timeout_graceful_shutdown=int(math.ceil(config.max_time_limit_s)) + 5, **fast)

