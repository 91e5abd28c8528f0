"""Boxes fitted to URDF collision geometry: they contain every point of the meshes (vertices
and 10^4 sampled surface points each), primitives are bounded exactly, and a missing mesh
is named."""

import math
import xml.etree.ElementTree as ET
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from throwplan.errors import RobotDescriptionError
from throwplan.robot.box_fit import fit_link
from throwplan.robot.urdf import import_urdf_report

trimesh = pytest.importorskip("trimesh")

ROBOTS = Path(str(metadata.distribution("example-robot-data").locate_file(
    "cmeel.prefix/share/example-robot-data/robots")))
UR5_URDF = ROBOTS / "ur_description/urdf/ur5_robot.urdf"
INSIDE_TOL_M = 1e-9


def _inside_any(points, boxes):
    inside = np.zeros(len(points), dtype=bool)
    for box in boxes:
        local = (points - box.pose[:3, 3]) @ box.pose[:3, :3]
        inside |= np.all(np.abs(local) <= box.half_extents_m + INSIDE_TOL_M, axis=1)
    return inside


def _links():
    return {e.get("name"): e for e in ET.parse(UR5_URDF).getroot().findall("link")}


@pytest.mark.parametrize("link", ["base_link", "shoulder_link", "upper_arm_link",
                                  "forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link"])
def test_fitted_boxes_contain_the_whole_mesh(link):
    element = _links()[link]
    fit = fit_link(element, UR5_URDF)
    assert 1 <= len(fit.boxes) <= 3
    filename = element.find("collision/geometry/mesh").get("filename")
    mesh = trimesh.load(str(ROBOTS / filename.split("robots/", 1)[1]), force="mesh")
    assert np.all(_inside_any(mesh.vertices, fit.boxes))
    points, _ = trimesh.sample.sample_surface(mesh, 10_000, seed=16)
    assert np.all(_inside_any(points, fit.boxes))
    # Not wildly loose either: the UR5's links fit within 2.5 times their volume.
    assert 0.0 <= fit.overshoot < 1.5


def _primitive_link(geometry: str) -> ET.Element:
    return ET.fromstring(f'<link name="p"><collision><origin xyz="0.1 0 0" rpy="0 0 0.5"/>'
                         f"<geometry>{geometry}</geometry></collision></link>")


def test_primitives_are_bounded_exactly(tmp_path):
    box = fit_link(_primitive_link('<box size="0.2 0.1 0.4"/>'), tmp_path / "a.urdf")
    assert len(box.boxes) == 1 and box.overshoot == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(box.boxes[0].half_extents_m, [0.1, 0.05, 0.2])
    np.testing.assert_allclose(box.boxes[0].pose[:3, 3], [0.1, 0.0, 0.0])
    cylinder = fit_link(_primitive_link('<cylinder radius="0.05" length="0.3"/>'),
                        tmp_path / "a.urdf")
    np.testing.assert_allclose(cylinder.boxes[0].half_extents_m, [0.05, 0.05, 0.15])
    assert cylinder.overshoot == pytest.approx(4.0 / math.pi - 1.0)
    sphere = fit_link(_primitive_link('<sphere radius="0.07"/>'), tmp_path / "a.urdf")
    assert sphere.overshoot == pytest.approx(8.0 / (4.0 / 3.0 * math.pi) - 1.0)
    with pytest.raises(RobotDescriptionError, match="3 positive numbers"):
        fit_link(_primitive_link('<box size="0.2 -0.1 0.4"/>'), tmp_path / "a.urdf")


def test_a_missing_mesh_is_named(tmp_path):
    element = _primitive_link('<mesh filename="package://nowhere/meshes/arm.stl"/>')
    with pytest.raises(RobotDescriptionError, match="package://nowhere/meshes/arm.stl") as info:
        fit_link(element, tmp_path / "a.urdf")
    assert info.value.field == "mesh"


def test_an_overlay_without_boxes_gets_the_fitted_ones(tmp_path):
    import yaml

    from throwplan.collision import collision_model
    from throwplan.robot.robot import Robot

    overlay = yaml.safe_load(
        (Path(__file__).parents[2] / "src/throwplan/robot/data/overlays/ur5.yaml").read_text())
    overlay["collision_boxes"] = []
    overlay["disabled_collision_pairs"] = []
    path = tmp_path / "overlay.yaml"
    path.write_text(yaml.safe_dump(overlay))
    report = import_urdf_report(UR5_URDF, path, base="base_link", tip="tool0")
    names = {box.name for box in report.description.collision_boxes}
    assert {"forearm_link_1", "wrist_3_link_1", "base_link_1"} <= names
    links = {box.name: box.link for box in report.description.collision_boxes}
    assert links["base_link_1"] == 0 and links["forearm_link_1"] == 3
    assert links["wrist_3_link_1"] == 6
    assert {fit.link for fit in report.box_fits} >= {"forearm_link", "upper_arm_link"}
    collision_model(Robot.from_description(report.description))  # builds and proves pairs
