"""A tiny SYNTHETIC correct-stage input: two short GRAB-like clips written as an align-stage
shard, then the real `interact markers` on it (markers, features, object assets), plus the
hand-limits file the correct stage's hand step reads. Seconds, where the fixture build's
chain (synth-sources, ingest, resample, align, markers) takes minutes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from tests.stages.conftest import interact, write_params

SOURCE = "grab"
N_CLIPS = 2
CLIP_FRAMES = 24  # at 30 fps: long enough for the features' finite differences, cheap to correct
# Iterations far below the published ones: the tests are about execution, not the optimum.
FAST_CORRECT = {"body_iterations": 4, "hand_iterations": 4, "threads": 1}


def _align_shard(out: Path, bodies: Path) -> None:
    """``out``: an align-stage shard of the first `N_CLIPS` SYNTHETIC GRAB fixture clips at
    30 fps with GRAB's capture artifacts, each cut to `CLIP_FRAMES` frames from a few frames
    before a hand first holds the object (so that the correction has contact to work on)."""
    from pipeline.store import StageWriter
    from pipeline.synth.artifacts import ARTIFACT_PROFILES, inject_artifacts
    from pipeline.synth.motions import fixture_clips
    from pipeline.synth.objects import object_mesh

    with StageWriter(out, "align", SOURCE, synthetic=True) as writer:
        names = set()
        specs = fixture_clips(SOURCE)[:N_CLIPS]
        writer.n_input = len(specs)
        for i, spec in enumerate(specs):
            scene = spec.sample_scene(30.0, bodies)
            clip = inject_artifacts(scene.clip, ARTIFACT_PROFILES[SOURCE], seed=i, contacts=scene)
            start = max(0, int(np.argmax(scene.holding.any(axis=1))) - 4)
            cut = slice(start, start + CLIP_FRAMES)
            row = dict(seq_id=f"{SOURCE}/{clip.name}", source=SOURCE, subject=clip.subject, object=clip.object_name,
                       gender=clip.gender, body_model=clip.body_model, fps=30.0, n_frames=CLIP_FRAMES,
                       origin="mocap", text=[clip.text])
            frames = {"body/transl": clip.transl[cut], "body/global_orient": clip.global_orient[cut],
                      "body/body_pose": clip.body_pose[cut], "body/left_hand_pose": clip.left_hand_pose[cut],
                      "body/right_hand_pose": clip.right_hand_pose[cut],
                      "object/rotation": clip.object_rotation[cut], "object/translation": clip.object_translation[cut],
                      "time": np.arange(CLIP_FRAMES) / 30.0}
            writer.add_sequence(row, {k: np.asarray(v, np.float32) for k, v in frames.items()},
                                {"betas": np.asarray(clip.betas, np.float32)})
            names.add(clip.object_name)
        for name in sorted(names):
            mesh = object_mesh(SOURCE, name)
            writer.add_object(name, {"vertices": np.asarray(mesh.vertices, np.float32),
                                     "faces": np.asarray(mesh.faces, np.int64)})


def correct_params(folder: Path, bodies: Path, project: Path | None = None, **sections) -> Path:
    """params.yaml of a temporary project in ``folder`` with the one source, the SYNTHETIC body
    models ``bodies``, the hand limits of ``project`` (default: ``folder``), `FAST_CORRECT` and
    ``sections`` (section -> values) updated."""
    folder.mkdir(parents=True, exist_ok=True)
    limits = (project or folder) / "data" / "hand_limits" / "hand_limits.json"
    path = write_params(folder, **{"executor.kind": "serial", "executor.progress": False,
                                   "correct.hand_limits": str(limits), "hand_limits.out": str(limits)},
                        sources={SOURCE: {"root": str(folder / "sources" / SOURCE)}})
    params = yaml.safe_load(path.read_text())
    params["body_models"]["root"] = str(bodies)
    for section, values in {"correct": FAST_CORRECT, **sections}.items():
        params[section].update(values)
    path.write_text(yaml.safe_dump(params))
    return path


@pytest.fixture(scope="session")
def tiny_markers(tmp_path_factory, body_models_root) -> Path:
    """A project folder whose data/markers/grab is the markers stage's output on two short
    SYNTHETIC clips and whose data/hand_limits holds the hand limits (`correct_params`)."""
    from pipeline.optim.hand_limits import hand_limits_from_stages, save_hand_limits

    folder = tmp_path_factory.mktemp("tiny-markers")
    align = folder / "data" / "align" / SOURCE
    _align_shard(align, body_models_root)
    params = correct_params(folder, body_models_root)
    res = interact("markers", "--source", SOURCE, "-p", str(params), cwd=folder)
    assert res.returncode == 0, res.stderr[-3000:]
    limits = folder / "data" / "hand_limits" / "hand_limits.json"
    limits.parent.mkdir(parents=True)
    save_hand_limits(hand_limits_from_stages([align]), limits)
    return folder


def correct_run(project: Path, bodies: Path, out: Path, *, run=interact, **sections):
    """`interact correct` (``run``: in this process, or `interact_process`) from ``project``'s
    markers into ``out``, metrics beside it as ``out``.json; its params.yaml in ``out``'s
    parent folder."""
    params = correct_params(out.parent, bodies, project, **sections)
    return run("correct", "--source", SOURCE, "--in", str(project / "data" / "markers" / SOURCE), "--out", str(out),
               "--metrics", str(out.with_suffix(".json")), "-p", str(params), cwd=out.parent)


@pytest.fixture(scope="session")
def process_correct(tiny_markers, body_models_root, tmp_path_factory) -> Path:
    """The correct stage's output on `tiny_markers`, uninterrupted, on the local process pool
    (2 workers); its metrics beside it (``.json``)."""
    out = tmp_path_factory.mktemp("process-correct") / "correct"
    res = correct_run(tiny_markers, body_models_root, out, executor={"kind": "process", "workers": 2})
    assert res.returncode == 0, res.stderr[-3000:]
    assert f"correct {SOURCE}: {N_CLIPS} in, {N_CLIPS} out, 0 rejected" in res.stderr, res.stderr[-2000:]
    return out


def differing_files(a: Path, b: Path) -> list[str]:
    """Relative paths of the files that differ between folders ``a`` and ``b`` (present in one
    only, or with other bytes): every zarr chunk and metadata file, the Parquet files, the
    manifest."""
    files = {p.relative_to(a) for p in a.rglob("*") if p.is_file()} | {p.relative_to(b) for p in b.rglob("*") if p.is_file()}
    return sorted(str(f) for f in files
                  if not ((a / f).is_file() and (b / f).is_file() and (a / f).read_bytes() == (b / f).read_bytes()))
