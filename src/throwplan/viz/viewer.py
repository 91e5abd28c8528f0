"""3D views of plans and knowledge bases in the browser, built on viser.

Why viser: it is a maintained 3D viewer for robotics made for exactly this (a scene tree of
frames, boxes, meshes, lines and labels driven from Python), and it writes a recorded
scene as one self-contained HTML file: its own compiled client with the recording
embedded, no CDN and no server, which opens from disk and plays with play/pause, a time
slider and a speed control. The same scene code also serves live (``serve``), with the
time, speed and play controls as GUI widgets.

viser's scene API lives on its server, whose messages the recorder stores. Writing a file
therefore starts a server on a free loopback port for the duration of the recording,
with its console banner silenced, and stops it.

The scene, in the base frame (z up): the arm in ``ARM_RGB``, drawn with its URDF's visual
meshes where it has them (:mod:`throwplan.viz.meshes`) and its collision boxes elsewhere,
one scene frame per link moved at every display frame (:mod:`throwplan.viz.frames`); the
scene's
obstacles; the target; the ball, in the hand and then in flight, with its whole path
drawn; the release point; and each collision category's closest approach as a segment
labelled with its clearance.
"""

from __future__ import annotations

import contextlib
import io
import math
import threading
import time
from enum import StrEnum
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from throwplan._atomic import write_text_atomic
from throwplan.errors import InputError, enum_member, require
from throwplan.kinematics.mdh import link_frames
from throwplan.plan.motion import JointMotion
from throwplan.plan.result import ThrowPlan
from throwplan.viz.frames import (
    DEFAULT_FRAME_RATE_HZ,
    PlanFrames,
    ball_radius_m,
    contact_segments,
    plan_frames,
)
from throwplan.viz.meshes import LinkGeometry, link_geometry

ARM_RGB = (235, 120, 20)
"""The arm's colour (the browser test looks for it)."""
BASE_RGB = (120, 120, 130)
OBSTACLE_RGB = (170, 175, 185)
BALL_RGB = (40, 160, 60)
TARGET_RGB = (220, 30, 30)
FLIGHT_RGB = (30, 90, 220)
CONTACT_RGB = {"robot-robot": (200, 0, 200), "robot-obstacle": (120, 60, 0),
               "ball-robot": (0, 150, 150), "ball-obstacle": (90, 90, 90)}
INFEASIBLE_RGB = (150, 150, 150)
SPEEDS = ("0.1x", "0.25x", "0.5x", "1x", "2x")
DEFAULT_PORT = 8080
COLOR_QUANTITIES = ("duration", "objective", "peak_current_ratio")
"""What a knowledge base's targets can be coloured by: the optimal duration H_s, the
objective J, or the peak effort (motor current, supply current or torque) over its limit."""


def _viser():
    return require("viser", "view", "the 3D viewer")


@contextlib.contextmanager
def _quiet_server(host: str = "127.0.0.1", port: int = 0):
    """A viser server whose console banner is silenced (it prints unconditionally)."""
    viser = _viser()
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host=host, port=port, verbose=False)
    try:
        yield server
    finally:
        with contextlib.redirect_stdout(io.StringIO()):
            server.stop()


def _wxyz(rotations: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) of rotation matrices (..., 3, 3)."""
    from scipy.spatial.transform import Rotation

    shape = rotations.shape[:-2]
    xyzw = Rotation.from_matrix(rotations.reshape(-1, 3, 3)).as_quat()
    return np.roll(xyzw, 1, axis=-1).reshape(*shape, 4)


class _PlanHandles(NamedTuple):
    links: list[Any]
    ball: Any
    drawing: Any
    target: Any  # the moving target's marker (None for a still target)


class Geometry(StrEnum):
    """What draws the arm."""

    AUTO = "auto"
    """The URDF's visual meshes where the robot has them, the collision boxes elsewhere."""
    BOXES = "boxes"
    """The collision boxes only (what the collision check sees)."""


class ViewFile(NamedTuple):
    """A view written to disk.

    Attributes:
        path: The HTML file.
        size_bytes: Its size.
        frames: Display frames recorded (0 for a knowledge base's still scene).
        mesh_links: The links drawn by visual meshes (the others by their boxes).
        missing_meshes: Mesh references that could not be found or read.
    """

    path: Path
    size_bytes: int
    frames: int
    mesh_links: tuple[int, ...]
    missing_meshes: tuple[str, ...]


class _ArmDrawing(NamedTuple):
    mesh_links: tuple[int, ...]
    missing_meshes: tuple[str, ...]


def _add_arm(scene, robot, geometry: Geometry, package_dirs: tuple) -> _ArmDrawing:
    """The arm's geometry as children of ``/robot/link{j}`` (which the caller poses)."""
    geometry = enum_member(Geometry, geometry, "geometry")
    drawn = LinkGeometry([], [])
    if geometry is Geometry.AUTO:
        drawn = link_geometry(robot, package_dirs)
    mesh_links = drawn.links()
    for k, mesh in enumerate(drawn.meshes):
        scene.add_mesh_simple(f"/robot/link{mesh.link}/mesh{k}", mesh.vertices, mesh.faces,
                              color=BASE_RGB if mesh.link == 0 else ARM_RGB,
                              wxyz=tuple(_wxyz(mesh.pose[:3, :3])),
                              position=tuple(mesh.pose[:3, 3]))
    # The base's boxes stay: they include the stand the arm is mounted on, which a URDF's
    # base mesh does not show but the collision check does.
    boxes = [b for b in robot.description.collision_boxes
             if b.link == 0 or b.link not in mesh_links]
    for box in boxes:
        pose = box.pose.matrix()
        scene.add_box(f"/robot/link{box.link}/{box.name}",
                      color=BASE_RGB if box.link == 0 else ARM_RGB,
                      dimensions=tuple(2.0 * np.asarray(box.half_extents_m)),
                      wxyz=tuple(_wxyz(pose[:3, :3])), position=tuple(pose[:3, 3]))
    drawn_links = mesh_links | {b.link for b in boxes}
    for j in sorted(set(range(1, 7)) - drawn_links):
        # A link with neither meshes nor boxes: a small cube at its joint, so it shows.
        scene.add_box(f"/robot/link{j}/joint", color=ARM_RGB, dimensions=(0.05, 0.05, 0.05))
    return _ArmDrawing(tuple(sorted(mesh_links)), tuple(drawn.missing))


def _add_arm_at_home(scene, robot, geometry: Geometry) -> tuple[_ArmDrawing, np.ndarray]:
    """The arm posed at :func:`_home_q` for scale; also its frames' origins (7, 3)."""
    poses = np.concatenate([np.eye(4)[None], link_frames(robot, _home_q(robot))])
    wxyz = _wxyz(poses[:, :3, :3])
    for j in range(7):
        scene.add_frame(f"/robot/link{j}", show_axes=False, position=tuple(poses[j, :3, 3]),
                        wxyz=tuple(wxyz[j]))
    return _add_arm(scene, robot, geometry, ()), poses[:, :3, 3]


def _add_obstacles(scene, obstacles) -> None:
    for obstacle in obstacles:
        pose = obstacle.pose.matrix()
        scene.add_box(f"/scene/{obstacle.name}", color=OBSTACLE_RGB,
                      dimensions=tuple(2.0 * np.asarray(obstacle.half_extents_m)),
                      wxyz=tuple(_wxyz(pose[:3, :3])), position=tuple(pose[:3, 3]),
                      opacity=0.6)


def _frame_camera(server, points: np.ndarray) -> None:
    """Look at the middle of ``points`` (N, 3) from a distance that shows them all."""
    low, high = points.min(axis=0), points.max(axis=0)
    centre = (low + high) / 2.0
    extent = max(float(np.linalg.norm(high - low)), 0.5)
    direction = np.array([1.0, -1.4, 0.8]) / np.linalg.norm([1.0, -1.4, 0.8])
    server.initial_camera.look_at = tuple(centre)
    server.initial_camera.position = tuple(centre + 1.3 * extent * direction)


def _build_plan_scene(server, plan: ThrowPlan, frames: PlanFrames, geometry: Geometry,
                      package_dirs: tuple) -> _PlanHandles:
    """The static scene and the moving nodes of a plan (at frame 0)."""
    scene = server.scene
    scene.set_up_direction("+z")
    links = [scene.add_frame(f"/robot/link{j}", show_axes=False) for j in range(7)]
    drawing = _add_arm(scene, plan.robot, geometry, package_dirs)
    if plan.scene is not None:
        _add_obstacles(scene, plan.scene.obstacles)
    radius = ball_radius_m(plan)
    target = np.asarray(plan.target_m, dtype=float)
    marker = scene.add_icosphere("/target/marker", radius=max(radius, 0.02), color=TARGET_RGB,
                                 position=tuple(frames.target_m[0]), opacity=0.5)
    moving = "" if plan.target_motion is None else (
        f", caught moving at {np.linalg.norm(plan.target_motion.velocity_m_s):.2f} m/s, "
        f"t = {plan.catch_time_s:.3f} s")
    scene.add_label("/target/label", f"target ({target[0]:.2f}, {target[1]:.2f}, "
                    f"{target[2]:.2f}) m{moving}", position=tuple(target + [0.0, 0.0, 0.08]))
    ball = scene.add_icosphere("/ball", radius=radius, color=BALL_RGB,
                               position=tuple(frames.ball_m[0]))
    flying = frames.ball_m[frames.released]
    if len(flying) >= 2:
        scene.add_spline_catmull_rom("/flight/path", flying, color=FLIGHT_RGB,
                                     thickness=0.006)
    release = plan.release
    scene.add_icosphere("/release/point", radius=0.6 * radius, color=FLIGHT_RGB,
                        position=tuple(release.ball_position_m))
    speed = float(np.linalg.norm(release.ball_velocity_m_s))
    scene.add_label("/release/label", f"release t = {release.t_s:.3f} s, {speed:.2f} m/s",
                    position=tuple(release.ball_position_m + [0.0, 0.0, 0.08]))
    for segment in contact_segments(plan):
        points = np.array([[segment.points.first_m, segment.points.second_m]])
        rgb = CONTACT_RGB.get(segment.category, (0, 0, 0))
        path = "/closest/" + segment.category
        scene.add_line_segments(f"{path}/segment", points, colors=rgb, thickness=0.004)
        scene.add_label(f"{path}/label", f"{segment.category}: {segment.first} / "
                        f"{segment.second} {1000 * segment.clearance_m:.1f} mm at "
                        f"t = {segment.t_s:.3f} s",
                        position=tuple(points[0].mean(axis=0)), font_screen_scale=0.8)
    bodies = frames.link_poses[:, :, :3, 3].reshape(-1, 3)
    _frame_camera(server, np.vstack([bodies, frames.ball_m, frames.target_m]))
    # Only a moving target's marker is updated frame by frame (a still one never moves).
    handles = _PlanHandles(links, ball, drawing,
                           marker if plan.target_motion is not None else None)
    _show_frame(handles, frames, 0, _wxyz(frames.link_poses[:, :, :3, :3]))
    return handles


def _show_frame(handles: _PlanHandles, frames: PlanFrames, k: int, wxyz: np.ndarray) -> None:
    for j in range(1, 7):
        handles.links[j].position = tuple(frames.link_poses[k, j, :3, 3])
        handles.links[j].wxyz = tuple(wxyz[k, j])
    handles.ball.position = tuple(frames.ball_m[k])
    if handles.target is not None:
        handles.target.position = tuple(frames.target_m[k])


class _Document(NamedTuple):
    html: str
    frames: int
    drawing: _ArmDrawing


def _plan_document(plan: ThrowPlan, rate_hz: float, dark_mode: bool, geometry: Geometry,
                   package_dirs: tuple, cycle: JointMotion | None = None) -> _Document:
    frames = plan_frames(plan, rate_hz, cycle=cycle)
    wxyz = _wxyz(frames.link_poses[:, :, :3, :3])
    with _quiet_server() as server:
        handles = _build_plan_scene(server, plan, frames, geometry, package_dirs)
        recorder = server.get_scene_serializer()
        for k in range(1, frames.t_s.size):
            recorder.insert_sleep(float(frames.t_s[k] - frames.t_s[k - 1]))
            _show_frame(handles, frames, k, wxyz)
        return _Document(recorder.as_html(dark_mode=dark_mode), int(frames.t_s.size),
                         handles.drawing)


def plan_html(plan: ThrowPlan, rate_hz: float = DEFAULT_FRAME_RATE_HZ,
              dark_mode: bool = False, geometry: Geometry | str = Geometry.AUTO,
              package_dirs: tuple[str | Path, ...] = ()) -> str:
    """The plan's animated 3D view as one self-contained HTML document (module docstring).

    Args:
        plan: A plan that found a throw.
        rate_hz: Display frames per second of plan time (:mod:`throwplan.viz.frames`).
        dark_mode: The viewer's dark colour scheme.
        geometry: What draws the arm (:class:`Geometry`).
        package_dirs: Folders holding the ROS packages of ``package://`` mesh references.

    Raises:
        InputError: for a plan without a throw, a bad rate or geometry.
        MissingDependencyError: without viser (``pip install "throwplan[view]"``).
    """
    return _plan_document(plan, rate_hz, dark_mode, geometry, tuple(package_dirs)).html


def view(plan: ThrowPlan, path: str | Path, rate_hz: float = DEFAULT_FRAME_RATE_HZ,
         dark_mode: bool = False, geometry: Geometry | str = Geometry.AUTO,
         package_dirs: tuple[str | Path, ...] = (), cycle: JointMotion | None = None
         ) -> ViewFile:
    """Write the plan's 3D view (:func:`plan_html`, same arguments) to ``path``, atomically;
    with ``cycle`` (:class:`~throwplan.plan.motion.JointMotion`) the whole cycle plays.

    Returns:
        What was written (:class:`ViewFile`).
    """
    document = _plan_document(plan, rate_hz, dark_mode, geometry, tuple(package_dirs), cycle)
    return _write(path, document)


def _write(path: str | Path, document: _Document) -> ViewFile:
    write_text_atomic(path, document.html)
    target = Path(path)
    return ViewFile(target, target.stat().st_size, document.frames,
                    document.drawing.mesh_links, document.drawing.missing_meshes)


def serve_plan(plan: ThrowPlan, host: str = "127.0.0.1", port: int = DEFAULT_PORT,
               rate_hz: float = DEFAULT_FRAME_RATE_HZ, stop: threading.Event | None = None,
               ready=None, geometry: Geometry | str = Geometry.AUTO,
               package_dirs: tuple[str | Path, ...] = ()) -> None:
    """Serve the plan's 3D view live until ``stop`` is set (or the process is
    interrupted), with play/pause, a time slider and a speed control as GUI widgets.

    Args:
        plan: A plan that found a throw.
        host, port: Where to listen (loopback by default).
        rate_hz: Display frames per second of plan time.
        stop: Ends the loop when set; None: run until interrupted.
        ready: Called with the server's URL once it listens.
        geometry, package_dirs: As for :func:`plan_html`.
    """
    frames = plan_frames(plan, rate_hz)
    wxyz = _wxyz(frames.link_poses[:, :, :3, :3])
    stop = stop if stop is not None else threading.Event()
    with _quiet_server(host, port) as server:
        handles = _build_plan_scene(server, plan, frames, geometry, tuple(package_dirs))
        end = float(frames.t_s[-1])
        playing = server.gui.add_checkbox("play", initial_value=True)
        slider = server.gui.add_slider("time [s]", min=0.0, max=end, step=0.001,
                                       initial_value=0.0)
        speed = server.gui.add_dropdown("speed", SPEEDS, initial_value="1x")
        if ready is not None:
            ready(f"http://{host}:{server.get_port()}")
        clock = time.monotonic()
        shown = 0
        while not stop.is_set():
            now = time.monotonic()
            if playing.value:
                t = (slider.value + (now - clock) * float(speed.value[:-1])) % max(end, 1e-9)
                slider.value = t
            clock = now
            k = int(np.clip(np.searchsorted(frames.t_s, slider.value, side="right") - 1,
                            0, frames.t_s.size - 1))
            if k != shown:
                _show_frame(handles, frames, k, wxyz)
                shown = k
            stop.wait(1.0 / 60.0)


def _home_q(robot) -> np.ndarray:
    """A pose to show the arm in for scale: q = 0 where it is within the joint limits,
    else the middle of the joint's range."""
    low, high = robot.position_lower_rad, robot.position_upper_rad
    return np.where((low <= 0.0) & (0.0 <= high), 0.0, (low + high) / 2.0)


def _check_color_by(color_by: str) -> None:
    if color_by not in COLOR_QUANTITIES:
        raise InputError(f"color_by = {color_by!r}; allowed: {', '.join(COLOR_QUANTITIES)}",
                         field="color_by", value=color_by, allowed=", ".join(COLOR_QUANTITIES))


def _quantity(row, name: str) -> float:
    if name == "duration":
        return float(row.h[6])
    if name == "objective":
        return float(row.objective)
    effort = [np.min(np.asarray(row.margins[g], dtype=float))
              for g in ("motor_current", "torque", "supply_current") if g in row.margins]
    return 1.0 - min(effort) if effort else math.nan


def knowledge_base_html(kb_path: str | Path, color_by: str = "duration",
                        dark_mode: bool = False) -> str:
    """A knowledge base's stored targets as a 3D point cloud coloured by ``color_by``
    (one of ``COLOR_QUANTITIES``), targets without a complete solution in grey, and the
    arm at its home pose for scale, as one self-contained HTML document.

    Raises:
        InputError: for an unknown quantity or an empty base.
        KnowledgeBaseError: for a missing, corrupt or foreign file.
    """
    return _knowledge_base_document(kb_path, color_by, dark_mode).html


def _knowledge_base_document(kb_path: str | Path, color_by: str, dark_mode: bool) -> _Document:
    _check_color_by(color_by)
    with _quiet_server() as server:
        drawing = _build_knowledge_base_scene(server, kb_path, color_by)
        return _Document(server.get_scene_serializer().as_html(dark_mode=dark_mode), 0,
                         drawing)


def _build_knowledge_base_scene(server, kb_path: str | Path, color_by: str) -> _ArmDrawing:
    colormaps = require("matplotlib", "view", "colouring a knowledge base's view").colormaps

    from throwplan.collision.scene import scene_from_mapping
    from throwplan.kb import KnowledgeBase
    from throwplan.kb.store import describe
    from throwplan.robot import robot_from_mapping

    info = describe(kb_path)
    with KnowledgeBase(kb_path, info["problem"], create=False) as kb:
        rows = kb.solutions()
    if not rows:
        raise InputError(f"knowledge base '{kb_path}' holds no rows to show")
    problem = info["problem"]
    robot = robot_from_mapping(problem["robot"], source=f"embedded in '{kb_path}'")
    scene_description = scene_from_mapping(problem["scene"], f"embedded in '{kb_path}'")
    targets = np.array([row.target_m for row in rows])
    complete = np.array([row.complete for row in rows])
    values = np.array([_quantity(row, color_by) for row in rows])
    scene = server.scene
    scene.set_up_direction("+z")
    # A base's robot holds no visual meshes (they are not part of its problem).
    drawing, origins = _add_arm_at_home(scene, robot, Geometry.BOXES)
    _add_obstacles(scene, scene_description.obstacles)
    shown = complete & np.isfinite(values)
    size = 0.35 * _spacing(targets)
    if shown.any():
        low, high = float(values[shown].min()), float(values[shown].max())
        scale = (values[shown] - low) / (high - low) if high > low else np.zeros(shown.sum())
        rgb = (255 * colormaps["viridis"](scale)[:, :3]).astype(np.uint8)
        scene.add_point_cloud("/targets/complete", targets[shown], colors=rgb,
                              point_size=size, point_shape="circle")
        unit = {"duration": "s", "objective": "", "peak_current_ratio": ""}[color_by]
        top = targets.max(axis=0)
        scene.add_label("/targets/legend", f"{color_by}: {low:.3g} {unit} (dark) to "
                        f"{high:.3g} {unit} (yellow); grey: no complete solution",
                        position=tuple(top + [0.0, 0.0, 0.15]))
    if (~shown).any():
        scene.add_point_cloud("/targets/incomplete", targets[~shown],
                              colors=INFEASIBLE_RGB, point_size=0.6 * size,
                              point_shape="diamond")
    _frame_camera(server, np.vstack([targets, origins]))
    return drawing


def _spacing(points: np.ndarray) -> float:
    """A typical distance between neighbouring points (for the point size)."""
    if len(points) < 2:
        return 0.1
    extent = np.ptp(points, axis=0)
    volume = float(np.prod(np.maximum(extent, 1e-3)))
    return float(np.clip((volume / len(points)) ** (1.0 / 3.0), 0.01, 0.3))


def view_knowledge_base(kb_path: str | Path, path: str | Path, color_by: str = "duration",
                        dark_mode: bool = False) -> ViewFile:
    """Write :func:`knowledge_base_html` to ``path``, atomically.

    Returns:
        What was written (:class:`ViewFile`).
    """
    return _write(path, _knowledge_base_document(kb_path, color_by, dark_mode))


REACH_RGB = {0: (30, 160, 60), 1: (160, 160, 160), 2: (240, 140, 20)}
"""Planned (green), proven out of reach (grey), not found (orange), by ``Reach`` code."""


def _reach_map_document(reach_map, dark_mode: bool) -> _Document:
    from throwplan.collision.scene import builtin_scene_names, load_scene
    from throwplan.plan.reach_map import Reach
    from throwplan.robot import builtin_robot_names, load_robot

    with _quiet_server() as server:
        scene = server.scene
        scene.set_up_direction("+z")
        drawing = _ArmDrawing((), ())
        points = [reach_map.targets_m]
        if reach_map.robot in builtin_robot_names():
            # The map names its robot; a built-in one is drawn at home for scale.
            drawing, origins = _add_arm_at_home(scene, load_robot(reach_map.robot),
                                                Geometry.AUTO)
            points.append(origins)
        if reach_map.scene in builtin_scene_names():
            _add_obstacles(scene, load_scene(reach_map.scene).obstacles)
        size = 0.35 * _spacing(reach_map.targets_m)
        for status in Reach:
            chosen = reach_map.reach == status
            if chosen.any():
                scene.add_point_cloud(f"/reach/{status.name.lower()}",
                                      reach_map.targets_m[chosen],
                                      colors=REACH_RGB[int(status)], point_size=size,
                                      point_shape="circle")
        counts = ", ".join(f"{name.replace('_', ' ')} {count}"
                           for name, count in reach_map.counts().items())
        top = reach_map.targets_m.max(axis=0)
        scene.add_label("/reach/legend", f"green: planned, grey: proven out of reach, "
                        f"orange: not found ({counts})", position=tuple(top + [0, 0, 0.15]))
        _frame_camera(server, np.vstack(points))
        return _Document(server.get_scene_serializer().as_html(dark_mode=dark_mode), 0,
                         drawing)


def view_reach_map(reach_map, path: str | Path, dark_mode: bool = False) -> ViewFile:
    """Write a reach map's 3D view (:class:`~throwplan.plan.reach_map.ReachMap`): its
    targets as points coloured by what the map says of them (``REACH_RGB``), the robot
    at home for scale when it is a built-in one, and its built-in scene.

    Returns:
        What was written (:class:`ViewFile`).
    """
    return _write(path, _reach_map_document(reach_map, dark_mode))


def serve_knowledge_base(kb_path: str | Path, color_by: str = "duration",
                         host: str = "127.0.0.1", port: int = DEFAULT_PORT,
                         stop: threading.Event | None = None, ready=None) -> None:
    """Serve :func:`knowledge_base_html`'s scene live until ``stop`` is set."""
    _check_color_by(color_by)
    stop = stop if stop is not None else threading.Event()
    with _quiet_server(host, port) as server:
        _build_knowledge_base_scene(server, kb_path, color_by)
        if ready is not None:
            ready(f"http://{host}:{server.get_port()}")
        while not stop.is_set():
            stop.wait(0.5)
