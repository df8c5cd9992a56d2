"""The SYNTHETIC object library: closed, centred, y-up meshes named as the sources name them."""

from __future__ import annotations

import igl
import numpy as np
import pytest
import trimesh

from pipeline.synth.motions import SOURCES, fixture_clips
from pipeline.synth.objects import (
    CHAIR_PART_NAMES,
    chair_parts,
    object_mesh,
    object_names,
    object_spec,
)

ALL = [(s, n) for s in SOURCES for n in object_names(s)]


def _sd(points: np.ndarray, mesh: trimesh.Trimesh) -> np.ndarray:
    return igl.signed_distance(np.atleast_2d(points), np.asarray(mesh.vertices), np.asarray(mesh.faces, np.int64))[0]


@pytest.mark.parametrize(("source", "name"), ALL)
def test_objects_are_closed_centred_and_sized(source, name):
    mesh = object_mesh(source, name)
    assert mesh.is_watertight, f"{source}/{name} is not closed"
    assert mesh.is_winding_consistent and mesh.volume > 0, f"{source}/{name} is inside out"
    assert np.abs(mesh.vertices.mean(axis=0)).max() < 1e-9, f"{source}/{name} is not centred at its vertex mean"
    assert 0.02 < mesh.extents.max() < 2.0, f"{source}/{name} extents {mesh.extents} m"


def test_names_follow_the_sources():
    assert object_names("intercap") == [f"{k:02d}" for k in range(1, 11)]
    expected = {
        "grab": {"mug", "cubesmall", "apple", "wineglass", "toothpaste", "binoculars", "table"},
        "behave": {"backpack", "boxlarge", "boxsmall", "chairwood", "stool", "tablesmall", "yogaball",
                   "basketball", "suitcase", "trashbin"},
        "omomo": {"largetable", "smallbox", "largebox", "woodchair", "plasticbox", "trashcan", "monitor",
                  "floorlamp", "clothesstand", "tripod", "whitechair", "suitcase", "mop", "vacuum"},
        "hodome": {"baseball", "chair", "desk", "suitcase"},
        "imhd": {"baseball", "broom", "chair", "dumbbell", "golf", "kettlebell", "pan", "skateboard", "suitcase",
                 "tennis"},
    }
    for source, names in expected.items():
        assert names <= set(object_names(source)), f"{source} lacks {sorted(names - set(object_names(source)))}"
    for source in SOURCES:
        for clip in fixture_clips(source, scale=2):
            assert clip.object in object_names(source), f"{clip.name} uses unknown object {clip.object}"


def test_unknown_names_are_refused_with_the_choices():
    with pytest.raises(KeyError, match="expected one of"):
        object_mesh("grab", "boxlarge")
    with pytest.raises(KeyError, match="unknown source"):
        object_names("amass")


def test_meshes_are_deterministic_and_copies():
    a, b = object_mesh("behave", "chairwood"), object_mesh("behave", "chairwood")
    assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
    a.apply_translation((1.0, 0.0, 0.0))
    assert np.abs(object_mesh("behave", "chairwood").vertices.mean(axis=0)).max() < 1e-9


@pytest.mark.parametrize("name", object_names("chairs"))
def test_chair_parts_unite_to_the_chair(name):
    parts = chair_parts(name)
    chair = object_mesh("chairs", name)
    assert set(parts) <= set(CHAIR_PART_NAMES) and {"seat", "base"} <= set(parts)
    for part, mesh in parts.items():
        assert mesh.is_watertight, f"chair {name} part {part} is not closed"
    union = trimesh.boolean.union(list(parts.values()), engine="manifold")
    assert np.allclose(union.bounds, chair.bounds, atol=1e-9)
    assert abs(union.volume - chair.volume) < 1e-6 * chair.volume


@pytest.mark.parametrize(("source", "name"), [(s, n) for s, n in ALL if object_spec(s, n).handle is not None])
def test_handles_lie_on_the_mesh(source, name):
    spec = object_spec(source, name)
    h = spec.handle
    side = np.cross(h.axis, [0.0, 1.0, 0.0] if abs(h.axis[1]) < 0.9 else [1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    assert _sd(h.point, spec.mesh)[0] < 0, f"{source}/{name}: handle axis point outside the mesh"
    surface = _sd(np.stack([h.point + h.radius * side, h.point - h.radius * side]), spec.mesh)
    assert np.abs(surface).max() < 1e-3, f"{source}/{name}: handle surface off by {surface} m"


@pytest.mark.parametrize(("source", "name"), [(s, n) for s, n in ALL if object_spec(s, n).kind in ("seat", "table")])
def test_seats_and_table_tops_are_where_they_say(source, name):
    spec = object_spec(source, name)
    top = spec.seat[0] if spec.seat is not None else spec.top_y
    probe = np.array([[0.0, top + 0.002, 0.0 if spec.seat is None else 0.5 * (spec.seat[1] + spec.seat[2])]])
    assert 0.0 < _sd(probe, spec.mesh)[0] < 0.004, f"{source}/{name}: no surface just below {top:.3f}"
    assert 0.3 < top + spec.rest_height < 0.9, f"{source}/{name}: top {top + spec.rest_height:.2f} m above ground"
