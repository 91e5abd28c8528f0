"""The 3D viewer in a real browser: headless Chromium (Debian's package, which ``.ci/run``
installs) driven by Playwright, with software WebGL (SwiftShader).

What the screenshots must show, and why each check can fail:

* not blank: the canvas holds more than the background (an empty scene fails);
* the arm's colour (``ARM_RGB``, shaded) inside the image region where the arm's boxes
  project, from the view's own camera at the frame's plan time (a scene whose arm is
  missing, misplaced or posed at another instant fails);
* two seeked plan times give different arm pixels (an animation that does not move the
  arm fails), and, left alone, the player advances by itself (a recording that does not
  play fails);
* the page asks the network for nothing: every request is the file itself, or data/blob
  URLs.
"""

import itertools
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import throwplan as tp
import throwplan.viz
from throwplan.collision.model import collision_model
from throwplan.viz.frames import plan_frames
from throwplan.viz.viewer import ARM_RGB

VIEWPORT = {"width": 640, "height": 480}
PLAYBACK_BAR_PX = 40
"""Height of the player's bar under the canvas at this viewport (measured: the projected
arm's box matches the rendered arm to 3 px with a 440 px canvas)."""
NOTIFICATION_BOX_PX = (300, 150)
"""The top-left notice that rendering is in software (viser's; orange too): not scored."""
MARGIN_PX = 12
FOV_DEG = 75.0
"""viser's default vertical field of view."""
CHROMIUM_ARGS = ["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run", "--disable-quic"]


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "chromium-headless-shell", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


@pytest.fixture(scope="module")
def browser():
    executable = _chromium()
    if executable is None:
        if os.environ.get("THROWPLAN_REQUIRE_BROWSER") == "1":
            pytest.fail("no Chromium found; .ci/run installs Debian's 'chromium' package")
        pytest.skip("no Chromium on this machine (apt install chromium)")
    playwright = pytest.importorskip("playwright.sync_api")
    with playwright.sync_playwright() as driver:
        instance = driver.chromium.launch(executable_path=executable, headless=True,
                                          args=CHROMIUM_ARGS)
        yield instance
        instance.close()


TARGETS = {"powercube6": [1.0, 1.0, -1.0], "ur5": [1.2, 0.4, -0.2]}
"""A throw per arm: the paper's, and one the UR5 (drawn with its URDF's meshes) reaches."""


@pytest.fixture(scope="module")
def plan():
    return tp.plan_throw(tp.load_robot("powercube6"), TARGETS["powercube6"])


@pytest.fixture(scope="module")
def plan_html_file(plan, tmp_path_factory):
    path = tmp_path_factory.mktemp("view") / "plan.html"
    tp.viz.view(plan, path)
    return path


@pytest.fixture(scope="module", params=sorted(TARGETS))
def arm_view(request, tmp_path_factory):
    plan = tp.plan_throw(tp.load_robot(request.param), TARGETS[request.param])
    assert plan.found
    path = tmp_path_factory.mktemp("view") / f"{request.param}.html"
    written = tp.viz.view(plan, path)
    return plan, written


def _open(browser, url: str):
    page = browser.new_page(viewport=VIEWPORT)
    requests: list[str] = []
    page.on("request", lambda request: requests.append(request.url))
    page.goto(url)
    page.wait_for_selector("canvas", timeout=60_000)
    return page, requests


def _open_recording(browser, url: str):
    """Open a recorded view and wait for its player (shown once the recording loaded)."""
    page, requests = _open(browser, url)
    page.wait_for_selector("input", timeout=60_000)
    return page, requests


def _pixels(page) -> np.ndarray:
    import io

    from PIL import Image

    image = Image.open(io.BytesIO(page.screenshot())).convert("RGB")
    return np.asarray(image).astype(int)


def _arm_mask(pixels: np.ndarray) -> np.ndarray:
    """Pixels of the arm's orange under any shading: red well above blue, green between."""
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    ref_r, ref_g, _ = ARM_RGB
    ratio = ref_g / ref_r
    mask = (r > 110) & (r - b > 80) & (g > 0.6 * ratio * r) & (g < 1.4 * ratio * r)
    mask[:NOTIFICATION_BOX_PX[1], :NOTIFICATION_BOX_PX[0]] = False
    return mask


def _not_blank(pixels: np.ndarray) -> bool:
    """More than 2 % of the canvas differs from its background (the notice not counted)."""
    canvas = pixels[:-PLAYBACK_BAR_PX]
    background = np.median(canvas.reshape(-1, 3), axis=0)
    differs = np.abs(canvas - background).sum(axis=-1) > 30
    differs[:NOTIFICATION_BOX_PX[1], :NOTIFICATION_BOX_PX[0]] = False
    return differs.mean() > 0.02


def _camera(plan, frames):
    """The view's camera, as viewer._frame_camera places it."""
    points = np.vstack([frames.link_poses[:, :, :3, 3].reshape(-1, 3), frames.ball_m,
                        np.asarray(plan.target_m)[None]])
    low, high = points.min(axis=0), points.max(axis=0)
    centre = (low + high) / 2.0
    extent = max(float(np.linalg.norm(high - low)), 0.5)
    direction = np.array([1.0, -1.4, 0.8]) / np.linalg.norm([1.0, -1.4, 0.8])
    return centre + 1.3 * extent * direction, centre


def _arm_region(plan, t_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Pixel box (low, high) where the arm's boxes (links 1-6) project at plan time t
    (a URDF's visual meshes lie within the boxes fitted to its collision meshes, up to
    the margin)."""
    frames = plan_frames(plan)
    eye, look = _camera(plan, frames)
    model = collision_model(plan.robot, plan.scene)
    q = plan.spline.sample(np.array([min(t_s, float(plan.spline.duration_s[0]))]))[0][0, 0]
    signs = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))
    corners = np.vstack([pose[:3, 3] + (signs * half) @ pose[:3, :3].T
                         for pose, half, link in zip(model.box_poses(q), model.half,
                                                     model.link) if link > 0])
    forward = (look - eye) / np.linalg.norm(look - eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = corners - eye
    width, height = VIEWPORT["width"], VIEWPORT["height"] - PLAYBACK_BAR_PX
    focal = (height / 2.0) / np.tan(np.radians(FOV_DEG) / 2.0)
    depth = rel @ forward
    u = width / 2.0 + focal * (rel @ right) / depth
    v = height / 2.0 - focal * (rel @ up) / depth
    return np.array([u.min(), v.min()]), np.array([u.max(), v.max()])


def _settled_pixels(page, timeout_s: float = 30.0) -> np.ndarray:
    """The screenshot once two in a row agree (a paused or static scene has rendered):
    software WebGL may take a few frames to draw a scene after it loads or seeks."""
    previous = _pixels(page)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        page.wait_for_timeout(300)
        current = _pixels(page)
        if np.array_equal(current, previous):
            return current
        previous = current
    pytest.fail(f"the view did not settle within {timeout_s:.0f} s")


def _seek(page, t_s: float) -> np.ndarray:
    """Type a plan time into the player's time field (it seeks there and pauses), and
    return the settled screenshot."""
    field, typed = page.locator("input").first, f"{t_s:.2f}"
    for _ in range(3):
        # The player may still be running when the field is typed into: the clock can
        # overwrite it before it pauses. Seek again until the field holds the time.
        field.fill(typed)
        pixels = _settled_pixels(page)
        if field.input_value() == typed:
            return pixels
    return pixels


def _arm_inside(mask: np.ndarray, region) -> float:
    low, high = region
    ys, xs = np.nonzero(mask)
    inside = ((xs >= low[0] - MARGIN_PX) & (xs <= high[0] + MARGIN_PX)
              & (ys >= low[1] - MARGIN_PX) & (ys <= high[1] + MARGIN_PX))
    return float(inside.mean()) if xs.size else 0.0


def test_plan_view_shows_the_arm_where_it_is_at_two_seeked_times_and_it_moved(
        browser, arm_view):
    plan, written = arm_view
    assert written.size_bytes < 5e6
    # powercube6 has no meshes (boxes); the UR5 is drawn with its URDF's, all links.
    assert written.mesh_links == (() if plan.robot.name == "powercube6" else tuple(range(7)))
    plan_html_file = written.path
    page, requests = _open_recording(browser, plan_html_file.as_uri())
    duration = float(plan.spline.duration_s[0])
    masks = []
    for t in (0.25 * duration, 0.75 * duration):
        pixels = _seek(page, t)
        assert _not_blank(pixels)
        mask = _arm_mask(pixels)
        assert mask.sum() > 150, f"the arm's colour is missing at t = {t:.2f} s"
        assert _arm_inside(mask, _arm_region(plan, t)) > 0.97, (
            f"the arm is not where its boxes project at t = {t:.2f} s")
        masks.append(mask)
    changed = (masks[0] ^ masks[1]).sum() / (masks[0] | masks[1]).sum()
    assert changed > 0.2, "the arm did not move between the two times"
    page.close()
    foreign = [url for url in requests
               if not url.startswith((plan_html_file.as_uri(), "data:", "blob:"))]
    assert foreign == []


def test_plan_view_plays_by_itself(browser, plan_html_file):
    page, _ = _open_recording(browser, plan_html_file.as_uri())
    first = page.locator("input").first.input_value()
    # Polled rather than read once after a fixed wait: on a loaded machine the page's
    # clock may start late (a CI run with another job on its 2 cores saw the same value
    # 700 ms apart). A clock that does not run still fails, after 20 s.
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    try:
        page.wait_for_function("v => document.querySelector('input').value !== v", arg=first,
                               timeout=20_000)
    except PlaywrightTimeout as error:
        raise AssertionError(f"the player's clock does not run (stays at {first})") from error
    page.close()


def test_the_checks_fail_on_an_empty_scene(browser, tmp_path):
    from throwplan.viz.viewer import _quiet_server

    with _quiet_server() as server:
        html = server.get_scene_serializer().as_html()
    path = tmp_path / "empty.html"
    path.write_text(html)
    page, _ = _open(browser, path.as_uri())
    pixels = _settled_pixels(page)
    assert not _not_blank(pixels)
    assert _arm_mask(pixels).sum() == 0
    page.close()


def test_knowledge_base_view_shows_points_and_the_arm(browser, tmp_path):
    kb_path = tmp_path / "kb.sqlite"
    robot, scene = tp.load_robot("powercube6"), tp.load_scene("floor")
    targets = tp.grid_targets([0.8, 0.8, -1.0], [1.2, 1.2, -0.6], 0.2)
    with tp.KnowledgeBase.create(kb_path, robot, scene) as kb:
        tp.build_knowledge_base(kb, kb.problem, targets, workers=1, progress=None)
    html = tmp_path / "kb.html"
    tp.viz.view_knowledge_base(kb_path, html, color_by="objective")
    page, requests = _open(browser, html.as_uri())
    pixels = _settled_pixels(page)
    assert _not_blank(pixels)
    assert _arm_mask(pixels).sum() > 150
    # viridis points: blue-green or yellow, neither background nor arm.
    r, g = pixels[..., 0], pixels[..., 1]
    assert ((g > r + 30) & (g > 80)).sum() > 50
    page.close()
    assert [url for url in requests if not url.startswith((html.as_uri(), "data:", "blob:"))] == []


def test_live_view_serves_the_scene_and_its_controls(browser, plan):
    stop, urls = threading.Event(), []
    thread = threading.Thread(target=tp.viz.serve_plan, args=(plan,),
                              kwargs={"port": 0, "stop": stop, "ready": urls.append},
                              daemon=True)
    thread.start()
    try:
        deadline = time.monotonic() + 30.0
        while not urls and time.monotonic() < deadline:
            time.sleep(0.05)
        assert urls, "the live view did not start"
        page, _ = _open(browser, urls[0])
        page.wait_for_selector("text=time [s]", timeout=60_000)
        deadline = time.monotonic() + 30.0
        while _arm_mask(_pixels(page)).sum() <= 150:
            assert time.monotonic() < deadline, "the live view shows no arm"
            page.wait_for_timeout(300)
        text = page.inner_text("body")
        for control in ("play", "time [s]", "speed"):
            assert control in text
        page.close()
    finally:
        stop.set()
        thread.join(10.0)
    assert not thread.is_alive()


def test_cli_view_writes_html_and_refuses_bad_files(plan, tmp_path):
    plan_path = tmp_path / "p.json"
    tp.write_plan_json(plan, plan_path)
    run = [sys.executable, "-m", "throwplan.cli", "view"]
    done = subprocess.run(run + [str(plan_path)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    html = plan_path.with_suffix(".html")
    text = html.read_text()
    assert "__VISER_EMBED_DATA__" in text and html.stat().st_size < 5e6
    (tmp_path / "bad.json").write_bytes(b"\x00\xff garbage")
    (tmp_path / "foreign.json").write_text('{"schema": "something/else"}')
    (tmp_path / "fake.sqlite").write_bytes(b"SQLite format 3\x00" + b"\x00" * 100)
    for bad, words in (("missing.json", "is not a file"), ("bad.json", "not UTF-8"),
                       ("foreign.json", "schema"), ("fake.sqlite", "knowledge base")):
        done = subprocess.run(run + [str(tmp_path / bad)], capture_output=True, text=True)
        assert done.returncode == 2, (bad, done.stderr)
        assert words in done.stderr and "Traceback" not in done.stderr
    done = subprocess.run(run + [str(plan_path), "--color-by", "objective"],
                          capture_output=True, text=True)
    assert done.returncode == 2 and "--color-by" in done.stderr


def test_plan_view_flag_writes_both_plots(tmp_path):
    png, html = tmp_path / "p.png", tmp_path / "p.html"
    done = subprocess.run([sys.executable, "-m", "throwplan.cli", "plan", "--plot", str(png),
                           "--view", str(html)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert png.stat().st_size > 0 and Path(html).read_text().startswith("<!doctype html>")


def test_reach_map_view_shows_planned_targets_and_the_arm(browser, tmp_path):
    targets = tp.grid_targets([0.8, -0.4, -1.0], [1.2, 0.4, -0.6], 0.2)
    path = tmp_path / "reach.json"
    tp.reach_map(tp.load_robot("powercube6"), targets).write(path)
    done = subprocess.run([sys.executable, "-m", "throwplan.cli", "view", str(path)],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    page, requests = _open(browser, path.with_suffix(".html").as_uri())
    pixels = _settled_pixels(page)
    page.close()
    assert _arm_mask(pixels).sum() > 150
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    assert ((g > r + 60) & (g > b + 60)).sum() > 50  # the planned targets' green
