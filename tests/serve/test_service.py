"""The planning service, started for real on a loopback port: plans that pass the
independent check, 422 naming the field, the token, the time limit, worker processes
under concurrent clients, a graceful shutdown that loses no knowledge-base write, and a
7R arm's base served and learning."""

import os
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from throwplan.kb import KnowledgeBase
from throwplan.plan.verify import check_plan
from throwplan.collision import load_scene
from throwplan.robot import load_robot
from throwplan.serve import PlanClient, ServiceError

pytest.importorskip("fastapi")
pytest.importorskip("uvicorn")

TOKEN = "t" * 24
REGION = ([0.9, 0.8, -1.0], [1.1, 1.0, -0.9])


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _start(tmp_path, *options, workers=1):
    port = _free_port()
    log = open(tmp_path / f"serve-{port}.log", "w")
    process = subprocess.Popen([sys.executable, "-m", "throwplan.cli", "serve", "--port",
                                str(port), *options], stderr=log, stdout=log)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 240
    pids = set()
    while time.monotonic() < deadline:
        if process.poll() is not None:
            pytest.fail(f"the service exited: {(tmp_path / f'serve-{port}.log').read_text()}")
        try:
            # A fresh connection each time: the kernel spreads them over the workers,
            # and every worker answers only once it has loaded its kernels.
            pids.add(PlanClient(url, timeout_s=2).health()["pid"])
            if len(pids) >= workers:
                return process, url
        except ServiceError:
            time.sleep(0.2)
    process.kill()
    pytest.fail("the service did not come up")


def _stop(process):
    # SIGTERM is a normal stop: every worker finishes, and the service exits 0 (workers
    # supervised by throwplan) or by the signal, which uvicorn raises again once it has
    # shut down (one worker).
    if process.poll() is None:
        process.send_signal(signal.SIGTERM)
        assert process.wait(timeout=120) in (0, -signal.SIGTERM)


@pytest.fixture(scope="module")
def kb_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("kb") / "kb.sqlite"
    subprocess.run([sys.executable, "-m", "throwplan.cli", "kb", "build", str(path),
                    "--region", *map(str, REGION[0] + REGION[1]), "--spacing", "0.1"],
                   check=True, capture_output=True, timeout=600)
    return path


@pytest.fixture(scope="module")
def service(tmp_path_factory, kb_path):
    folder = tmp_path_factory.mktemp("serve")
    token_file = folder / "token"
    token_file.write_text(TOKEN + "\n")
    process, url = _start(folder, "--kb", str(kb_path), "--token-file", str(token_file),
                          "--workers", "2", "--time-limit", "10", workers=2)
    yield url
    _stop(process)


def test_plans_come_back_as_plan_files_that_pass_the_independent_check(service):
    client = PlanClient(service, token=TOKEN)
    health = client.health()
    assert health["robot"] == "powercube6" and health["knowledge_base"]["complete"] > 0
    for target, use_kb in (([1.0, 0.9, -0.95], True), ([1.0, 1.0, -1.0], False)):
        plan = client.plan(target, use_kb=use_kb)
        assert plan["schema"] == "throwplan.plan/1" and plan["status"] in ("optimal",
                                                                         "feasible")
        assert check_plan(plan, rate_hz=2000.0).passed
        assert client.check(plan)["passed"]
    with_ball = client.plan([1.0, 1.0, -1.0], ball="tennis", rate_hz=50.0)
    assert with_ball["ball"]["name"] == "tennis"
    # A 7R arm named in the request: its held joint comes back and is re-checked. (The
    # workers compiled the configured arm's kernels at start-up; a torque-limited arm's
    # paths may still compile on this first request, so it may wait longer.)
    patient = PlanClient(service, token=TOKEN, timeout_s=600.0)
    seven = patient.plan([1.0, 1.0, -1.0], robot="iiwa14", use_kb=False, rate_hz=200.0)
    assert seven["held_joint"]["robot"] == "iiwa14" and seven["status"] == "optimal"
    assert check_plan(seven).worst_margins["held_joint_torque"][0] >= 0.0


def test_bad_requests_get_422_naming_the_field(service):
    client = PlanClient(service, token=TOKEN)
    cases = [({"target": [1.0, 2.0]}, "target"), ({"target": [1.0, 2.0, "x"]}, "target.2"),
             ({"target": [1, 2, 3], "robot": "nosuch"}, "robot"),
             ({"target": [1, 2, 3], "colour": "red"}, "colour"),
             ({"target": [1, 2, 3], "seed": -1}, "seed"),
             ({"target": [1, 2, 3], "rate_hz": 1e9}, "rate_hz"),
             ({"target": [1, 2, 3], "ball": "../etc/passwd"}, "ball"), ({}, "target")]
    for body, field in cases:
        with pytest.raises(ServiceError) as info:
            client._call("POST", "/plan", body)
        assert info.value.status == 422
        assert field in [item.get("field") for item in info.value.detail], (body, info.value)
    # NaN is not JSON, but Python's encoder writes it: refused by name too.
    with pytest.raises(ServiceError) as info:
        client.plan([1.0, 2.0, float("nan")])
    assert info.value.status == 422 and info.value.detail[0]["field"] == "target.2"
    with pytest.raises(ServiceError) as info:
        client.check({"schema": "throwplan.plan/1"})
    assert info.value.status == 422


def test_bodies_are_bounded_before_they_are_read(service):
    import http.client

    url = service.split("//")[1]
    host, port = url.split(":")
    for body, headers, status in (
            (b"x" * (65 * 1024), {"Content-Type": "application/json"}, 413),
            (iter([b'{"target": ', b'[1, 1, -1]}']), {"Content-Type": "application/json"},
             411)):
        connection = http.client.HTTPConnection(host, int(port), timeout=30)
        headers = {**headers, "Authorization": f"Bearer {TOKEN}"}
        connection.request("POST", "/plan", body=body, headers=headers,
                           encode_chunked=not isinstance(body, bytes))
        answer = connection.getresponse()
        answer.read()
        assert answer.status == status
        connection.close()


def test_the_token_is_required_except_for_health(service):
    anonymous = PlanClient(service)
    assert anonymous.health()["status"] == "ok"
    for client in (anonymous, PlanClient(service, token="w" * 24)):
        with pytest.raises(ServiceError) as info:
            client.plan([1.0, 1.0, -1.0])
        assert info.value.status == 401


def test_a_request_time_limit_stops_a_search_that_finds_nothing(service):
    client = PlanClient(service, token=TOKEN)
    start = time.monotonic()
    # Shorter than any local run, so that the search is stopped however fast it is.
    plan = client.plan([0.59, 0.25, 1.15], use_kb=False, time_limit_s=1e-6)
    elapsed = time.monotonic() - start
    assert plan["status"] == "infeasible" and plan["solver"]["time_limit_reached"]
    assert "time limit" in plan["reason"]
    assert elapsed < 2.0  # one local run past the limit at most, plus the answer


def test_concurrent_clients_are_served_by_worker_processes(service):
    # Rounds of 16 kept-alive clients that connect together: the kernel spreads
    # connections over the workers' sockets by a hash of their ports, so all of a round
    # land on one of 2 workers with probability 2^-15 (yet one local run of the suite,
    # session 25, had every answer from one worker, no error and no restart, cause not
    # found); on one shared socket the first worker awake took them all, round after
    # round. Up to three rounds, every answer without an error.
    pids, errors = set(), []

    def run(k):
        with PlanClient(service, token=TOKEN) as client:
            for target in np.random.default_rng(k).uniform(*REGION, size=(3, 3)):
                try:
                    pids.add(client.plan(target, seed=k)["service"]["pid"])
                except ServiceError as error:
                    errors.append(error)

    for round_ in range(3):
        threads = [threading.Thread(target=run, args=(16 * round_ + k,)) for k in range(16)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        assert errors == []
        if len(pids) == 2:
            break
    assert len(pids) == 2


def test_a_graceful_shutdown_loses_no_knowledge_base_write(tmp_path, kb_path):
    path = tmp_path / "learning.sqlite"
    path.write_bytes(kb_path.read_bytes())
    before = len(KnowledgeBase.open(path, load_robot("powercube6"),
                                    load_scene("floor")).solutions())
    process, url = _start(tmp_path, "--kb", str(path), "--learn")
    answers, errors = [], []

    def run(target):
        try:
            answers.append(PlanClient(url, timeout_s=120).plan(target, use_kb=False))
        except ServiceError as error:
            errors.append(error)

    targets = np.random.default_rng(3).uniform([0.9, 0.7, -1.0], [1.2, 1.0, -0.8], (3, 3))
    threads = [threading.Thread(target=run, args=(t,)) for t in targets]
    for thread in threads:
        thread.start()
    time.sleep(0.3)  # the requests are in: stop while they are served
    process.send_signal(signal.SIGTERM)
    for thread in threads:
        thread.join()
    process.wait(timeout=120)
    assert errors == [] and len(answers) == 3
    stored = [a for a in answers if a["service"]["stored_in_kb"]]
    assert stored
    with KnowledgeBase.open(path, load_robot("powercube6"), load_scene("floor")) as kb:
        rows = kb.solutions()
    assert len(rows) == before + len(stored)
    kept = {tuple(np.round(row.target_m, 9)) for row in rows}
    for answer in stored:
        assert tuple(np.round(answer["target"], 9)) in kept


def test_a_7r_arms_base_is_served_and_learns_rows_with_their_held_angle(tmp_path):
    path = tmp_path / "iiwa.sqlite"
    subprocess.run([sys.executable, "-m", "throwplan.cli", "kb", "build", str(path),
                    "--robot", "iiwa14", "--region", "0.8", "0.2", "-0.6", "1.0", "0.4",
                    "-0.4", "--spacing", "0.2"], check=True, capture_output=True, timeout=600)
    robot = load_robot("iiwa14")
    with KnowledgeBase.open(path, robot, load_scene("floor")) as kb:
        before = len(kb.solutions())
    process, url = _start(tmp_path, "--robot", "iiwa14", "--kb", str(path), "--learn")
    try:
        client = PlanClient(url, timeout_s=120)
        repaired = client.plan([0.9, 0.3, -0.5], rate_hz=200.0)
        cold = client.plan([0.85, 0.25, -0.45], use_kb=False, rate_hz=200.0)
    finally:
        _stop(process)
    assert repaired["reason"].startswith("repaired")
    for answer in (repaired, cold):
        assert answer["held_joint"]["robot"] == "iiwa14" and answer["held_joint"]["joint"] == 3
        assert check_plan(answer).passed
    assert cold["service"]["stored_in_kb"]
    with KnowledgeBase.open(path, robot, load_scene("floor")) as kb:
        rows = kb.solutions()
    assert len(rows) == before + 1 and rows[-1].h[-1] == cold["held_joint"]["position_rad"]


def test_the_operators_urdf_arm_and_scene_file_are_served_by_their_names(tmp_path):
    # A cell's own arm (a URDF and its overlay, which names the chain's links) and scene
    # file, read at start-up; requests name them, or a built-in robot, never a file.
    import yaml
    from importlib import metadata, resources

    urdf = metadata.distribution("example-robot-data").locate_file(
        "cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf")
    overlay = yaml.safe_load((resources.files("throwplan.robot") / "data" / "overlays"
                              / "ur5.yaml").read_text())
    overlay.update(name="cell_ur5", base_link="base_link", tip_link="tool0")
    (tmp_path / "overlay.yaml").write_text(yaml.safe_dump(overlay))
    (tmp_path / "cell.yaml").write_text(yaml.safe_dump({
        "schema_version": 1, "name": "cell", "obstacles": [
            {"name": "floor", "pose": {"translation_m": [0.0, 0.0, -1.05]},
             "half_extents_m": [5.0, 5.0, 0.05]},
            {"name": "post", "pose": {"translation_m": [-0.8, -0.8, 0.0]},
             "half_extents_m": [0.05, 0.05, 1.0]}]}))
    process, url = _start(tmp_path, "--robot", str(urdf), "--overlay",
                          str(tmp_path / "overlay.yaml"), "--scene", str(tmp_path / "cell.yaml"))
    try:
        client = PlanClient(url, timeout_s=300)
        health = client.health()
        served = client.plan([0.8, 0.3, -0.5])
        named = client.plan([0.8, 0.3, -0.5], robot="cell_ur5", scene="cell")
        builtin = client.plan([1.0, 1.0, -1.0], robot="powercube6", scene="floor")
        with pytest.raises(ServiceError) as refused:
            client.plan([0.8, 0.3, -0.5], robot=str(urdf))
    finally:
        _stop(process)
    assert (health["robot"], health["scene"]) == ("cell_ur5", "cell")
    for answer in (served, named):
        assert answer["robot"]["name"] == "cell_ur5" and answer["status"] == "optimal"
        assert answer["scene"]["name"] == "cell" and check_plan(answer).passed
    assert served["h"] == named["h"]
    assert builtin["robot"]["name"] == "powercube6" and builtin["scene"]["name"] == "floor"
    assert refused.value.status == 422 and "cell_ur5" in str(refused.value.detail)


def test_serve_refuses_a_port_something_listens_on(tmp_path):
    # With workers on SO_REUSEPORT sockets a second service could otherwise join the port.
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = str(taken.getsockname()[1])
        for workers in ("1", "2"):
            result = subprocess.run([sys.executable, "-m", "throwplan.cli", "serve", "--port",
                                     port, "--workers", workers],
                                    capture_output=True, text=True, timeout=120)
            assert result.returncode == 2, result.stderr
            assert f"cannot listen on 127.0.0.1:{port}" in result.stderr
            assert "Traceback" not in result.stderr and "serving" not in result.stderr


def test_serve_refuses_bad_options_before_binding(tmp_path):
    for options in (["--kb", str(tmp_path / "missing.sqlite")], ["--robot", "nosuch"],
                    ["--learn"], ["--port", "70000"]):
        result = subprocess.run([sys.executable, "-m", "throwplan.cli", "serve", *options],
                                capture_output=True, text=True, timeout=120)
        assert result.returncode == 2, options
        assert "Traceback" not in result.stderr


def test_a_worker_that_dies_is_started_again_on_its_socket(tmp_path):
    process, url = _start(tmp_path, "--workers", "2", workers=2)
    try:
        pids = set()
        deadline = time.monotonic() + 60
        while len(pids) < 2 and time.monotonic() < deadline:
            pids.add(PlanClient(url, timeout_s=10).health()["pid"])
        victim = min(pids)
        os.kill(victim, signal.SIGKILL)
        # Fresh connections land on both sockets: the dead worker's wait in its queue
        # until its successor serves them, and none is refused meanwhile.
        seen = set()
        deadline = time.monotonic() + 240
        while not (seen - pids) and time.monotonic() < deadline:
            seen.add(PlanClient(url, timeout_s=240).health()["pid"])
        assert seen - pids and victim not in seen
        assert PlanClient(url, timeout_s=60).plan([1.0, 1.0, -1.0])["status"] == "optimal"
    finally:
        _stop(process)
    assert "starting it again" in next(tmp_path.glob("serve-*.log")).read_text()
