"""The shared readers and checks: meshes read as listed, poses of re-centred templates,
hand PCA, rotation checks; failures are `SourceError`s naming file and field."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.sources.base import SourceError
from pipeline.sources.common import (
    check_rotations,
    hands_from_pca,
    matrices_to_axis_angle,
    read_mesh,
    recentre_pose,
    rotation_matrices,
    template_mean,
)
from tests.sources.conftest import assert_source_error

# Four vertices, three triangles, texture coordinates that give vertex 1 (OBJ) / several
# corners (PLY) more than one UV: a reader that splits at seams lists more vertices.
CORNERS = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
SEAM_OBJ = ("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\n"
            "f 1/1 2/2 3/3\nf 1/4 3/3 4/1\nf 2/2 4/4 3/3\n")
SEAM_PLY = ("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
            "property float z\nelement face 3\nproperty list uchar int vertex_indices\n"
            "property list uchar float texcoord\nend_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n"
            "3 0 1 2 6 0 0 1 0 0 1\n3 0 2 3 6 1 1 0 1 0 0\n3 1 3 2 6 0.5 0.5 1 1 0 1\n")


@pytest.mark.parametrize("suffix, content", [(".obj", SEAM_OBJ), (".ply", SEAM_PLY)])
def test_mesh_vertices_are_read_as_listed(tmp_path, suffix, content):
    """A textured mesh: trimesh would split vertices at UV seams and move the vertex mean."""
    path = tmp_path / f"t{suffix}"
    path.write_text(content)
    vertices, faces = read_mesh(path)
    np.testing.assert_array_equal(vertices, CORNERS)
    assert faces.shape == (3, 3)
    np.testing.assert_allclose(template_mean(path), CORNERS.mean(axis=0))


def test_mesh_from_an_archive_member_reads_the_same(tmp_path):
    path = tmp_path / "t.obj"
    path.write_text(SEAM_OBJ)
    from_bytes = read_mesh(tmp_path / "member.obj", io.BytesIO(SEAM_OBJ.encode()))
    for a, b in zip(from_bytes, read_mesh(path), strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("case", ["missing", "empty", "garbage"])
def test_bad_mesh_is_named(tmp_path, case):
    path = tmp_path / "t.ply"
    if case == "empty":
        path.write_text("ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
                        "property float z\nend_header\n")
    elif case == "garbage":
        path.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 9\n\x00\x01")
    with pytest.raises(SourceError) as err:
        read_mesh(path)
    assert_source_error(err, "t.ply", "file" if case == "missing" else "mesh")


def test_recentred_pose_moves_the_centred_template_like_the_raw_one():
    rng = np.random.default_rng(0)
    raw = rng.normal(size=(20, 3)) + [0.3, -1.0, 2.0]
    centre = raw.mean(axis=0)
    rotation = Rotation.random(5, random_state=1).as_matrix()
    translation = rng.normal(size=(5, 3))
    axis_angle, moved = recentre_pose(rotation, translation, centre)
    posed_raw = np.einsum("tij,vj->tvi", rotation, raw) + translation[:, None]
    posed_centred = np.einsum("tij,vj->tvi", rotation_matrices(axis_angle), raw - centre) + moved[:, None]
    np.testing.assert_allclose(posed_centred, posed_raw, atol=1e-12)


def test_axis_angle_round_trip():
    axis_angle = Rotation.random(7, random_state=2).as_rotvec()
    np.testing.assert_allclose(matrices_to_axis_angle(rotation_matrices(axis_angle)), axis_angle, atol=1e-10)


def test_hands_from_pca_spans_the_first_components_plus_the_mean():
    rng = np.random.default_rng(3)
    components, mean = rng.normal(size=(45, 45)), rng.normal(size=45)
    coefficients = rng.normal(size=(4, 6))
    full = hands_from_pca(coefficients, components, mean, flat_hand_mean=False)
    assert full.shape == (4, 15, 3)
    np.testing.assert_allclose(full.reshape(4, 45), coefficients @ components[:6] + mean)
    rest = hands_from_pca(np.zeros((2, 0)), components, mean, flat_hand_mean=True)
    np.testing.assert_array_equal(rest, np.zeros((2, 15, 3)))


def test_reflections_and_skewed_matrices_are_not_rotations(tmp_path):
    good = Rotation.random(3, random_state=4).as_matrix()
    np.testing.assert_array_equal(check_rotations(Path("x.npz"), "R", good, 3), good)
    for bad in (good * np.array([1.0, 1.0, -1.0]), good * 1.01):
        with pytest.raises(SourceError) as err:
            check_rotations(Path("x.npz"), "R", bad, 3)
        assert_source_error(err, "x.npz", "R")
