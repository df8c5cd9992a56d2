"""Shared writer plumbing: deterministic files, refusals that name the field."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.synth.native import write_source
from pipeline.synth.native.layout import assign_ids, save_npz, stored_betas

from .conftest import box, make_clip


def test_npz_files_are_byte_identical(tmp_path):
    arrays = {"a": np.arange(6.0).reshape(2, 3), "name": np.array("fit03")}
    save_npz(tmp_path / "x.npz", arrays)
    save_npz(tmp_path / "y.npz", arrays)
    assert (tmp_path / "x.npz").read_bytes() == (tmp_path / "y.npz").read_bytes()
    with np.load(tmp_path / "x.npz") as loaded:
        assert np.array_equal(loaded["a"], arrays["a"]) and str(loaded["name"]) == "fit03"


# source -> (body model, gender, fps, object, pca components, betas) of a clip it can carry
CARRIED = {
    "grab": ("smplx", "male", 120.0, "mug", 24, 16),
    "behave": ("smplh", "female", 30.0, "boxsmall", 0, 10),
    "intercap": ("smplx", "female", 30.0, "03", 12, 10),
    "chairs": ("smplx", "neutral", 10.0, "17", 0, 10),
    "hodome": ("smplx", "neutral", 60.0, "box", 0, 10),
    "omomo": ("smplx", "male", 30.0, "vacuum", 0, 16),
    "imhd": ("smplh", "neutral", 60.0, "pan", 0, 10),
}


@pytest.mark.parametrize("source", sorted(CARRIED))
def test_write_source_is_deterministic_and_labelled(source, tmp_path, body_models_root):
    body_model, gender, fps, name, pca, n_betas = CARRIED[source]
    clip = make_clip(body_models_root, name="det", gender=gender, body_model=body_model, fps=fps,
                     object_name=name, pca_comps=pca, n_betas=n_betas, n_frames=14, seed=21)
    objects = {name: {"seat": box(), "back": box((0.4, 0.5, 0.05))} if source == "chairs" else box()}
    for run in ("one", "two"):
        write_source(source, [clip], objects, body_models_root, tmp_path / run)
    files = sorted(p.relative_to(tmp_path / "one") for p in (tmp_path / "one").rglob("*") if p.is_file())
    assert {"SYNTHETIC.md", "SYNTHETIC.json"} <= {str(f) for f in files}
    assert (tmp_path / "one" / "SYNTHETIC.md").read_text().startswith("# SYNTHETIC")
    assert not (tmp_path / "one.partial").exists()
    for rel in files:
        assert (tmp_path / "one" / rel).read_bytes() == (tmp_path / "two" / rel).read_bytes(), rel


def test_write_source_refuses_an_existing_root_and_unknown_sources(tmp_path, body_models_root):
    clip = make_clip(body_models_root, name="r", n_frames=2)
    (tmp_path / "there").mkdir()
    with pytest.raises(FileExistsError):
        write_source("hodome", [clip], {"box": box()}, body_models_root, tmp_path / "there")
    with pytest.raises(KeyError, match="unknown source"):
        write_source("amass", [clip], {}, body_models_root, tmp_path / "three")


def test_refusals_name_the_field(body_models_root):
    clip = make_clip(body_models_root, name="b", n_betas=16, n_frames=2)
    with pytest.raises(ValueError, match=r"betas\[10:\] must be 0"):
        stored_betas(clip, "BEHAVE", 10)
    many = [dataclasses.replace(clip, subject=f"s{i}", gender="female") for i in range(4)]
    with pytest.raises(ValueError, match="more female subjects than the 3 ids"):
        assign_ids(many, {"female": ("Sub06", "Sub07", "Sub08")})


@pytest.mark.parametrize("source", ["grab", "behave", "intercap"])
def test_the_fixture_subjects_get_native_ids_at_scale_16(source):
    """The generator's subjects of every repeat must fit the native writer's id pools: at
    scale >= 8 InterCap's repeats reached subject 09, which the writer leaves out (its
    gender is disputed), and synth-sources stopped ("more female subjects than the 4 ids")."""
    from importlib import import_module

    from pipeline.synth.motions import fixture_clips

    pools = import_module(f"pipeline.synth.native.{source}").SUBJECT_POOLS
    clips = fixture_clips(source, scale=16)
    ids = assign_ids(clips, pools)
    assert all(ids[c.subject] in pools[c.gender] for c in clips)
    assert sorted(set(ids.values())) == sorted(ids.values())  # one native id per subject
