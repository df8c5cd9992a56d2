"""A broken set-up fails the stage before any per-item work, and the smaller faults of a
messy release reject only what they touch. Each test names the failure it guards (what
the stage did before); all run the real `interact` CLI on SYNTHETIC GRAB / BEHAVE
releases written by `interact synth-sources` into a temporary project."""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

import pytest
import yaml

from pipeline.store import StageReader
from tests.stages.conftest import REPO, interact, write_params

SOURCES = ("grab", "behave")


@pytest.fixture(scope="module")
def releases(tmp_path_factory, body_models_root) -> Path:
    """SYNTHETIC GRAB and BEHAVE releases (clean: no capture artifacts) on the session's models."""
    folder = tmp_path_factory.mktemp("setup-errors")
    params = _params(folder, body_models_root)
    res = interact("synth-sources", "-p", str(params), cwd=REPO)
    assert res.returncode == 0, res.stderr[-3000:]
    return folder / "sources"


def _params(folder: Path, bodies: Path, **overrides) -> Path:
    sources = {s: {"root": str(folder / "sources" / s)} for s in SOURCES}
    return write_params(folder, **{"synth.artifacts": False, "synth.bodies_dir": str(bodies),
                                   "body_models.root": str(bodies), "executor.kind": "serial",
                                   "executor.progress": False, "sources": sources, **overrides})


def _copy(releases: Path, source: str, tmp_path: Path) -> Path:
    return Path(shutil.copytree(releases / source, tmp_path / "release" / source, symlinks=True))


def _ingest(tmp_path: Path, bodies: Path, source: str, root: Path, **overrides):
    params = _params(tmp_path, bodies, **overrides)
    out = tmp_path / "out"
    res = interact("ingest", "--source", source, "--in", str(root), "--out", str(out), "-p", str(params), cwd=REPO)
    return res, out


def _ledger(out: Path) -> tuple[StageReader, dict[str, str]]:
    """The output and its rejects (item -> reason), asserting in = out + rejected."""
    reader = StageReader(out)
    m = reader.manifest()
    assert m.n_input == m.n_sequences + m.n_rejected, m
    return reader, {r["item"]: r["reason"] for r in reader.rejects().to_pylist()}


# ------------------------------------------------------------------ body models


@pytest.mark.slow
@pytest.mark.parametrize("root", ["nowhere", "empty"])
def test_bad_body_model_root_stops_ingest_before_any_item(releases, tmp_path, body_models_root, root):
    """Guards: `body_models.root` pointing nowhere made ingest exit 0 with every sequence
    rejected (each for a missing model), and the next stages ran on the empty shard."""
    bodies = tmp_path / root
    if root == "empty":
        bodies.mkdir()
    params = _params(tmp_path, body_models_root, **{"body_models.root": str(bodies)})
    out = tmp_path / "out"
    res = interact("ingest", "--source", "grab", "--in", str(releases / "grab"), "--out", str(out),
                   "-p", str(params), cwd=REPO)
    assert res.returncode == 1, res.stdout + res.stderr
    reason = "no such folder" if root == "nowhere" else "no body model file found"
    assert f"body_models.root {bodies}: {reason}" in res.stderr, res.stderr
    assert "smplx/SMPLX_{NEUTRAL,MALE,FEMALE}.npz" in res.stderr  # the files expected ...
    assert "set body_models.root in params.yaml" in res.stderr  # ... and what to do
    assert "rejected" not in res.stderr and "Traceback" not in res.stderr
    assert not out.exists()


@pytest.mark.slow
def test_model_missing_for_the_sources_family_stops_ingest(releases, tmp_path, body_models_root):
    """Guards: a model missing for one (family, gender) rejected each of its items one by
    one (exit 0); it is set-up, so the stage stops naming the file it looked for."""
    bodies = tmp_path / "bodies-smplh-only"
    shutil.copytree(body_models_root / "smplh", bodies / "smplh")  # GRAB needs SMPL-X
    res, out = _ingest(tmp_path, body_models_root, "grab", releases / "grab", **{"body_models.root": str(bodies)})
    assert res.returncode == 1, res.stdout + res.stderr
    assert f"body model under {bodies}" in res.stderr and "smplx/SMPLX_" in res.stderr, res.stderr
    assert not out.exists()


# ------------------------------------------------------------------ a messy release


@pytest.mark.slow
def test_unreadable_object_mesh_rejects_only_its_clips(releases, tmp_path, body_models_root):
    """Guards: one unreadable object mesh stopped the whole ingest stage
    (`adapter.objects()` raised); now only the sequences using it are rejected."""
    root = _copy(releases, "behave", tmp_path)
    objects = sorted(p.name for p in (root / "objects").iterdir())
    broken = objects[0]
    mesh = next((root / "objects" / broken).glob("*.ply"))
    mesh.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 3\nend_header\n0 0\n")  # cut short
    res, out = _ingest(tmp_path, body_models_root, "behave", root)
    assert res.returncode == 0, res.stdout + res.stderr
    reader, rejects = _ledger(out)
    using = {s for s in (p.name for p in (root / "sequences").iterdir()) if f"_{broken}_" in s}
    assert using and set(rejects) == {f"sequences/{s}" for s in using}
    for reason in rejects.values():
        assert f"object {broken!r}" in reason and str(mesh) in reason and "readable triangle mesh" in reason
    assert reader.manifest().n_sequences == len(objects) - len(using) > 0
    assert broken not in reader.objects() and set(reader.objects()) == set(objects) - {broken}


@pytest.mark.slow
def test_empty_behave_sequence_folder_is_rejected(releases, tmp_path, body_models_root):
    """Guards: an empty BEHAVE sequence folder vanished (not listed, not rejected), where
    InterCap's is rejected; now it is an item in rejects.parquet."""
    root = _copy(releases, "behave", tmp_path)
    n = len(list((root / "sequences").iterdir()))
    (root / "sequences" / "Date09_Sub01_boxlarge_hand").mkdir()
    res, out = _ingest(tmp_path, body_models_root, "behave", root)
    assert res.returncode == 0, res.stdout + res.stderr
    reader, rejects = _ledger(out)
    assert reader.manifest().n_input == n + 1 and reader.manifest().n_sequences == n
    (reason,) = rejects.values()
    assert list(rejects) == ["sequences/Date09_Sub01_boxlarge_hand"]
    assert "smpl_fit_all.npz and object_fit_all.npz" in reason and "neither" in reason


@pytest.mark.slow
def test_symlinked_subject_folder_is_ingested_once(releases, tmp_path, body_models_root):
    """Guards: a subject folder linked under a second name (grab/s11 -> s1) was ingested
    twice under two seq_ids; now its items are read once and the links rejected naming both paths."""
    root = _copy(releases, "grab", tmp_path)
    subject = sorted(p.name for p in (root / "grab").iterdir())[0]
    (root / "grab" / "s99").symlink_to(subject, target_is_directory=True)
    linked = sorted(f"grab/s99/{p.name}" for p in (root / "grab" / subject).glob("*.npz"))
    res, out = _ingest(tmp_path, body_models_root, "grab", root)
    assert res.returncode == 0, res.stdout + res.stderr
    reader, rejects = _ledger(out)
    assert linked and sorted(rejects) == linked
    assert not any(sid.startswith("grab/s99_") for sid in reader.seq_ids)
    assert reader.manifest().n_sequences == len(list((releases / "grab" / "grab").glob("*/*.npz")))
    for item, reason in rejects.items():
        assert str(root / item) in reason and str(root / "grab" / subject / Path(item).name) in reason


@pytest.mark.slow
def test_ray_without_ray_stops_the_stage_with_a_message(releases, tmp_path, body_models_root):
    """Guards: `executor.kind: ray` without ray installed ended the stage in a traceback."""
    if importlib.util.find_spec("ray") is not None:
        pytest.skip("ray is installed here")
    res, out = _ingest(tmp_path, body_models_root, "grab", releases / "grab", **{"executor.kind": "ray"})
    assert res.returncode == 1, res.stdout + res.stderr
    assert "'ray' is not installed" in res.stderr and "pip install -e '.[ray]'" in res.stderr
    assert "Traceback" not in res.stderr and not out.exists()


# ------------------------------------------------------------------ tools


def _tool_params(tmp_path: Path) -> Path:
    raw = yaml.safe_load((REPO / "params.yaml").read_text())
    raw["data_dir"] = str(tmp_path / "data")
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


@pytest.mark.parametrize("fps", ["0", "-5"])
def test_render_refuses_fps_not_above_zero(tmp_path, fps):
    """Guards: `interact render --fps 0` went on to render (a video of 0 fps)."""
    res = interact("render", "grab/s1_mug_lift", "--fps", fps, "--in", str(tmp_path / "absent"),
                   "-p", str(_tool_params(tmp_path)), cwd=REPO)
    assert res.returncode == 2, res.stdout + res.stderr
    assert f"--fps {fps}: expected frames per second above 0" in res.stderr


def test_inspect_missing_folder_says_so(tmp_path):
    """Guards: `interact inspect` on a missing folder ended in a traceback."""
    res = interact("inspect", str(tmp_path / "absent"), cwd=REPO)
    assert res.returncode == 2, res.stdout + res.stderr
    assert f"{tmp_path / 'absent'}: no such folder" in res.stderr and "Traceback" not in res.stderr
    (tmp_path / "notes").mkdir()
    res = interact("inspect", str(tmp_path / "notes"), cwd=REPO)
    assert res.returncode == 1 and "not a readable stage output folder" in res.stderr, res.stderr
    assert "Traceback" not in res.stderr
