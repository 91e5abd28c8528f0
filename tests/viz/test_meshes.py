"""The viewer's meshes: trimesh's reading of the UR visuals against Pinocchio's (assimp,
through coal), and the fallback to boxes for what cannot be read or is too large."""

from importlib import metadata

import numpy as np
import pytest

import throwplan as tp
from throwplan.robot import robot_from_mapping
from throwplan.viz.meshes import link_geometry

pin = pytest.importorskip("pinocchio")

READ_TOL_M = 1e-6
"""The same files, read by two libraries: their vertices agree to float precision."""


def _pinocchio_meshes(name: str):
    share = str(metadata.distribution("example-robot-data").locate_file("cmeel.prefix/share"))
    urdf = f"{share}/example-robot-data/robots/ur_description/urdf/{name}_robot.urdf"
    model = pin.buildModelFromUrdf(urdf)
    geometry = pin.buildGeomFromUrdf(model, urdf, pin.GeometryType.VISUAL, package_dirs=[share])
    return [np.asarray(g.geometry.vertices()) for g in geometry.geometryObjects]


@pytest.mark.parametrize("name", ["ur5", "ur10"])
def test_meshes_read_as_assimp_reads_them(name):
    robot = tp.load_robot(name)
    reference = _pinocchio_meshes(name)
    geometry = link_geometry(robot)
    assert geometry.missing == [] and len(geometry.meshes) == len(reference)
    for ours, theirs in zip(geometry.meshes, reference):
        np.testing.assert_allclose(ours.vertices.min(axis=0), theirs.min(axis=0), atol=READ_TOL_M)
        np.testing.assert_allclose(ours.vertices.max(axis=0), theirs.max(axis=0), atol=READ_TOL_M)
        assert len(ours.faces) > 1000


def test_a_mesh_over_the_triangle_bound_is_not_drawn():
    geometry = link_geometry(tp.load_robot("ur5"), max_faces=5000)
    assert {m.split("/")[-1].split(" ")[0] for m in geometry.missing} == {
        "shoulder.dae", "upperarm.dae", "forearm.dae", "wrist1.dae", "wrist2.dae"}
    assert geometry.links() == {0, 6}


def test_a_missing_or_corrupt_mesh_leaves_its_link_to_the_boxes(tmp_path):
    mapping = tp.load_robot("ur5").description.model_dump()
    corrupt = tmp_path / "forearm.stl"
    corrupt.write_bytes(b"solid nonsense\n\x00\xff\x00")
    mapping["visual_meshes"][1]["mesh"] = "package://no-such-package/shoulder.dae"
    mapping["visual_meshes"][3]["mesh"] = str(corrupt)
    geometry = link_geometry(robot_from_mapping(mapping))
    assert len(geometry.missing) == 2
    assert "no-such-package" in geometry.missing[0] and "forearm.stl" in geometry.missing[1]
    assert geometry.links() == {0, 2, 4, 5, 6}
