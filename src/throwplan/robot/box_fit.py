"""Collision boxes fitted to a URDF's collision geometry: 1-3 oriented boxes per link.

Primitives are bounded exactly (a box is itself; a cylinder or a sphere gets its bounding
box). Meshes (read by trimesh) get their minimum-volume oriented bounding box, or 2-3 boxes
that share its orientation, one per slab of equal length along its longest side, when that
saves a tenth of the boxes' volume per extra box. Each slab's box bounds the mesh
clipped to the slab (its triangles cut at the slab's planes), so the boxes together
contain every point of the mesh and the solid it encloses: the proven swept-volume
collision guarantees keep holding with the fitted boxes.

Each link's fit reports its overshoot, the boxes' volume over the geometry's (the mesh's
own volume when it is watertight, else its convex hull's) less one.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from throwplan.errors import RobotDescriptionError, require

# Each box beyond the first must save a tenth of the boxes' volume: more boxes cost a
# collision check each (the UR5's forearm: 1 box 143 % over its mesh, 3 boxes 73 %).
_COST_PER_EXTRA_BOX = 0.1
MAX_BOXES_PER_LINK = 3


@dataclass(frozen=True)
class FittedBox:
    """One box in its link's (URDF) frame: pose (4, 4) and half extents (3,), metres."""

    pose: np.ndarray
    half_extents_m: np.ndarray

    @property
    def volume_m3(self) -> float:
        return float(8.0 * np.prod(self.half_extents_m))


@dataclass(frozen=True)
class LinkFit:
    """The boxes of one link and how much they overstate its geometry."""

    link: str
    boxes: tuple[FittedBox, ...]
    geometry_volume_m3: float

    @property
    def box_volume_m3(self) -> float:
        return sum(b.volume_m3 for b in self.boxes)

    @property
    def overshoot(self) -> float:
        """Boxes' volume over the geometry's, less one (0: exact)."""
        if self.geometry_volume_m3 <= 0.0:
            return math.inf
        return self.box_volume_m3 / self.geometry_volume_m3 - 1.0


def origin_matrix(element: ET.Element | None) -> np.ndarray:
    """The 4x4 transform of a URDF ``<origin xyz rpy>`` (identity when absent)."""
    from throwplan.robot.description import Pose

    if element is None:
        return np.eye(4)
    xyz = [float(v) for v in (element.get("xyz") or "0 0 0").split()]
    rpy = [math.degrees(float(v)) for v in (element.get("rpy") or "0 0 0").split()]
    return Pose(translation_m=xyz, rpy_deg=rpy).matrix()


def resolve_mesh(filename: str, urdf_path: Path | None,
                 package_dirs: tuple[Path, ...] = ()) -> Path:
    """The file a URDF mesh reference names: ``package://NAME/REST`` (searched in
    ``package_dirs`` and the URDF's ancestor folders named NAME), ``file://PATH``, or a
    path relative to the URDF (``urdf_path`` None: a robot description's reference, with
    no URDF to search from; relative paths are then refused).

    Raises:
        RobotDescriptionError: naming the reference when no such file exists.
    """
    where = f"URDF '{urdf_path}'" if urdf_path is not None else "robot description"
    if filename.startswith("package://"):
        name, _, rest = filename[len("package://"):].partition("/")
        ancestors = ([p for p in urdf_path.resolve().parents if p.name == name]
                     if urdf_path is not None else [])
        roots = [d / name for d in package_dirs] + ancestors
        for root in roots:
            if (root / rest).is_file():
                return root / rest
        raise RobotDescriptionError(
            f"{where}: mesh '{filename}' not found (package '{name}' searched in "
            f"{[str(r) for r in roots] or 'no folder'}; give --package-dir)",
            field="mesh", value=filename)
    path = Path(filename[len("file://"):]) if filename.startswith("file://") else Path(filename)
    if not path.is_absolute():
        if urdf_path is None:
            raise RobotDescriptionError(f"{where}: mesh '{filename}' is a relative path; "
                                        "only package:// and absolute references resolve "
                                        "without the URDF", field="mesh", value=filename)
        path = urdf_path.parent / path
    if not path.is_file():
        raise RobotDescriptionError(f"{where}: mesh '{filename}' not found",
                                    field="mesh", value=filename)
    return path


def _primitive_box(geometry: ET.Element, origin: np.ndarray, link: str) -> FittedBox | None:
    box, cylinder, sphere = (geometry.find(k) for k in ("box", "cylinder", "sphere"))
    if box is not None:
        half = np.array([float(v) for v in (box.get("size") or "").split()]) / 2.0
    elif cylinder is not None:
        r, length = float(cylinder.get("radius")), float(cylinder.get("length"))
        half = np.array([r, r, length / 2.0])
    elif sphere is not None:
        r = float(sphere.get("radius"))
        half = np.array([r, r, r])
    else:
        return None
    if half.shape != (3,) or not np.all(np.isfinite(half)) or np.any(half <= 0.0):
        raise RobotDescriptionError(f"link '{link}': collision primitive with sizes "
                                    f"{(2 * half).tolist()}; they must be 3 positive numbers",
                                    field=f"link {link} collision", value=(2 * half).tolist())
    return FittedBox(origin, half)


def _primitive_volume(geometry: ET.Element) -> float:
    box, cylinder, sphere = (geometry.find(k) for k in ("box", "cylinder", "sphere"))
    if box is not None:
        return float(np.prod([float(v) for v in box.get("size").split()]))
    if cylinder is not None:
        return math.pi * float(cylinder.get("radius")) ** 2 * float(cylinder.get("length"))
    return 4.0 / 3.0 * math.pi * float(sphere.get("radius")) ** 3


def _clipped_bounds(vertices: np.ndarray, edges: np.ndarray, axis: int, low: float,
                    high: float) -> tuple[np.ndarray, np.ndarray] | None:
    """Bounds of a surface clipped to the slab low <= x[axis] <= high: its vertices inside
    and the points where its edges cross the slab's planes (a triangle's clipped part is
    the convex hull of those)."""
    inside = vertices[(vertices[:, axis] >= low) & (vertices[:, axis] <= high)]
    a, b = vertices[edges[:, 0]], vertices[edges[:, 1]]
    points = [inside]
    for plane in (low, high):
        da, db = a[:, axis] - plane, b[:, axis] - plane
        crossing = (da * db) < 0.0
        if np.any(crossing):
            t = da[crossing] / (da[crossing] - db[crossing])
            points.append(a[crossing] + t[:, None] * (b[crossing] - a[crossing]))
    points = np.vstack(points)
    if points.shape[0] == 0:
        return None
    return points.min(axis=0), points.max(axis=0)


def _slab_boxes(mesh, count: int) -> list[FittedBox]:
    """``count`` boxes along the longest side of the mesh's oriented bounding box, each
    bounding the mesh clipped to its slab."""
    trimesh = require("trimesh", "urdf", "fitting collision boxes to meshes")
    to_obb, extents = trimesh.bounds.oriented_bounds(mesh)
    from_obb = np.linalg.inv(to_obb)
    vertices = trimesh.transform_points(mesh.vertices, to_obb)
    edges = mesh.edges_unique
    axis = int(np.argmax(extents))
    cuts = np.linspace(vertices[:, axis].min(), vertices[:, axis].max(), count + 1)
    boxes = []
    for k in range(count):
        bounds = _clipped_bounds(vertices, edges, axis, cuts[k], cuts[k + 1])
        if bounds is None:
            continue
        lo, hi = bounds
        pose = np.eye(4)
        pose[:3, 3] = (lo + hi) / 2.0
        half = np.maximum((hi - lo) / 2.0, 1e-4)  # a flat slab still gets a thickness
        boxes.append(FittedBox(from_obb @ pose, half))
    return boxes


def fit_link(link: ET.Element, urdf_path: Path, package_dirs: tuple[Path, ...] = ()
             ) -> LinkFit | None:
    """The boxes of one URDF ``<link>`` from its ``<collision>`` elements (None without)."""
    name = link.get("name") or ""
    collisions = link.findall("collision")
    if not collisions:
        return None
    boxes: list[FittedBox] = []
    meshes = []
    volume = 0.0
    for collision in collisions:
        origin = origin_matrix(collision.find("origin"))
        geometry = collision.find("geometry")
        if geometry is None:
            raise RobotDescriptionError(f"link '{name}': <collision> without <geometry>",
                                        field=f"link {name} collision")
        primitive = _primitive_box(geometry, origin, name)
        if primitive is not None:
            boxes.append(primitive)
            volume += _primitive_volume(geometry)
            continue
        mesh_element = geometry.find("mesh")
        if mesh_element is None:
            raise RobotDescriptionError(f"link '{name}': collision geometry is none of box, "
                                        "cylinder, sphere, mesh", field=f"link {name} collision")
        trimesh = require("trimesh", "urdf", "fitting collision boxes to meshes")
        path = resolve_mesh(mesh_element.get("filename") or "", urdf_path, package_dirs)
        try:
            mesh = trimesh.load(str(path), force="mesh")
        except (ValueError, OSError) as error:
            raise RobotDescriptionError(f"link '{name}': mesh '{path}' cannot be read: {error}",
                                        field=f"link {name} mesh", value=str(path)) from None
        scale = np.array([float(v) for v in (mesh_element.get("scale") or "1 1 1").split()])
        transform = origin @ np.diag(np.append(scale, 1.0))
        mesh.apply_transform(transform)
        if mesh.vertices.shape[0] < 4:
            raise RobotDescriptionError(f"link '{name}': mesh '{path}' has no volume",
                                        field=f"link {name} mesh", value=str(path))
        meshes.append(mesh)
        volume += float(mesh.volume if mesh.is_watertight else mesh.convex_hull.volume)
    for mesh in meshes:
        fits = [_slab_boxes(mesh, count) for count in range(1, MAX_BOXES_PER_LINK + 1)]
        boxes.extend(min(fits, key=lambda fit: sum(b.volume_m3 for b in fit)
                         * (1.0 + _COST_PER_EXTRA_BOX * (len(fit) - 1))))
    return LinkFit(name, tuple(boxes), volume)
