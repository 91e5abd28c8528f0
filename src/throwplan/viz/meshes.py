"""The links' visual meshes for the viewer: found and loaded.

A robot imported from a URDF keeps its ``<visual>`` meshes (``visual_meshes`` of the
description: the reference as written, and the mesh's pose in its link's MDH frame).
A ``package://NAME/REST`` reference is searched in the folders given, then in each
``ROS_PACKAGE_PATH`` entry, then in the ``share`` folders of this Python's prefix and of
the installed cmeel prefix (where pip's ROS packages, example-robot-data among them,
put their files).

trimesh loads each mesh (COLLADA through pycollada), at full resolution: the UR arms'
visual meshes (up to 37 000 triangles each, 95 000 for the UR5) add about 1.1 MB to a
view (docs/benchmarks.md), and decimating them to a few thousand triangles each took
off visible features (26 mm of the UR10's upper arm at 4 000). A mesh over
``MAX_FACES_PER_MESH`` triangles is not drawn, so a view stays a file a browser opens.

A link whose mesh cannot be found or read is drawn as its collision boxes, and named
in ``LinkGeometry.missing`` so the caller can say so.
"""

from __future__ import annotations

import os
import site
import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np

from throwplan.errors import MissingDependencyError, RobotDescriptionError, require
from throwplan.robot import Robot
from throwplan.robot.box_fit import resolve_mesh

MAX_FACES_PER_MESH = 200_000
MAX_MESH_FILE_BYTES = 256 * 1024 * 1024
"""Bound on a mesh file read for the view (larger files are drawn as boxes)."""


class ViewMesh(NamedTuple):
    """One mesh to draw: its link, vertices (V, 3) in the mesh frame (scaled), faces
    (F, 3), and the mesh frame's pose in the link frame (4, 4)."""

    link: int
    vertices: np.ndarray
    faces: np.ndarray
    pose: np.ndarray


class LinkGeometry(NamedTuple):
    """What draws the arm: the meshes found, and the references that were not."""

    meshes: list[ViewMesh]
    missing: list[str]

    def links(self) -> set[int]:
        """The links drawn by meshes (the others are drawn as boxes)."""
        return {mesh.link for mesh in self.meshes}


def search_roots(package_dirs: tuple[str | Path, ...] = ()) -> tuple[Path, ...]:
    """Folders holding ROS packages, in the order they are searched (module docstring)."""
    roots = [Path(d) for d in package_dirs]
    roots += [Path(d) for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
    prefixes = [Path(sys.prefix)] + [Path(p) / "cmeel.prefix" for p in site.getsitepackages()]
    roots += [prefix / "share" for prefix in prefixes if (prefix / "share").is_dir()]
    return tuple(roots)


def _load(path: Path, scale, max_faces: int):
    trimesh = require("trimesh", "view", "drawing a URDF's meshes")
    if path.stat().st_size > MAX_MESH_FILE_BYTES:
        raise ValueError(f"{path.stat().st_size} bytes, over {MAX_MESH_FILE_BYTES}")
    mesh = trimesh.load(str(path), force="mesh")
    if len(mesh.faces) > max_faces:
        raise ValueError(f"{len(mesh.faces)} triangles, over the viewer's {max_faces}")
    vertices = np.asarray(mesh.vertices, dtype=float) * np.asarray(scale, dtype=float)
    return vertices, np.asarray(mesh.faces, dtype=np.int64)


def link_geometry(robot: Robot, package_dirs: tuple[str | Path, ...] = (),
                  max_faces: int = MAX_FACES_PER_MESH) -> LinkGeometry:
    """The robot's visual meshes, loaded (an empty list for a robot without any)."""
    visuals = robot.description.visual_meshes
    if not visuals:
        return LinkGeometry([], [])
    roots = search_roots(package_dirs)
    meshes, missing, broken = [], [], set()
    for visual in visuals:
        try:
            path = resolve_mesh(visual.mesh, None, roots)
            vertices, faces = _load(path, visual.scale, max_faces)
        except MissingDependencyError:
            raise
        except RobotDescriptionError:
            missing.append(visual.mesh)
            broken.add(visual.link)
            continue
        except (OSError, ValueError, KeyError, IndexError, TypeError, ImportError,
                AttributeError) as error:
            # A file trimesh cannot read (corrupt, unknown format, no reader installed).
            missing.append(f"{visual.mesh} ({type(error).__name__}: {error})")
            broken.add(visual.link)
            continue
        if len(faces) == 0 or not np.all(np.isfinite(vertices)):
            missing.append(f"{visual.mesh} (no finite triangles)")
            broken.add(visual.link)
            continue
        meshes.append(ViewMesh(visual.link, vertices, faces, visual.pose.matrix()))
    # A link is drawn by meshes only when all of its meshes loaded, else by its boxes.
    return LinkGeometry([m for m in meshes if m.link not in broken], missing)
