"""Fixtures for the adapter tests: each source's SYNTHETIC native layout (written by
``pipeline.synth.native``, from hand-made clips or the motion library's, the latter shared
with the writer tests through tests/native_release.py), the truth to compare against
(posed through the library's own world change and smplx), and runners for the real stages.

The adapters never import ``pipeline.synth``; only these tests do, to build inputs and the
truth the adapters' output is checked against.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import typer
import yaml
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

from pipeline.body.forward import body_vertices, rest_pelvis
from pipeline.motion.world import frame_object_vertices, transform_sequence
from pipeline.sources.base import BodyModels, NativeSequence
from pipeline.store import StageReader
from pipeline.synth.clip import SynthClip
from pipeline.synth.native import chairs as synth_chairs
from pipeline.synth.native import write_source
from tests.native_release import (  # noqa: F401
    FPS,
    PCA_COMPS,
    TOLERANCE_M,
    Payload,
    layer,
    library_release,
    make_clip,
    report,
    source_objects,
    template_vertices,
)

# TOLERANCE_M, Payload, report: for the tests

# CHAIRS ships no gender: the fixture writer picks one (the adapter's `gender` option reads it)
CHAIRS_GENDER = synth_chairs.GENDER
CAMERA_SOURCES = ("behave", "intercap", "chairs")  # arbitrary camera tilt, yaw and offset


# ------------------------------------------------------------------------ body models


@pytest.fixture(scope="session")
def body_models(body_models_root) -> BodyModels:
    """The body models the ingest stage gives ``adapter.read``."""
    return BodyModels(str(body_models_root))


# ------------------------------------------------------------------------ posing and fitting


def posed(frames: dict, betas: np.ndarray, family: str, gender: str, root: Path, template: np.ndarray,
          world_to_yup: np.ndarray, v_template: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Body (T,V,3) and object (T,N,3) vertices of contract ``frames`` (with ``object/scale``
    where they have it), turned by ``world_to_yup`` (3,3) through the library's own world
    change (smplx turns the body about its rest pelvis J0); ``betas`` (B<=16,)."""
    model = layer(root, family, gender, 16, v_template)
    betas16 = np.zeros(16)
    betas16[: betas.shape[0]] = betas
    frames = transform_sequence(frames, world_to_yup, np.zeros(3), rest_pelvis(model, betas16))
    return body_vertices(model, frames, betas16), frame_object_vertices(template, frames)


def clip_frames(clip: SynthClip, frames, hands: tuple[np.ndarray, np.ndarray] | None = None) -> dict:
    """The clip's contract frame arrays at clip ``frames``; ``hands`` (left, right) (T,15,3)
    replace its hand poses (for layouts that carry other ones)."""
    idx = np.asarray(frames)
    left, right = hands if hands is not None else (clip.left_hand_pose[idx], clip.right_hand_pose[idx])
    return {"body/transl": clip.transl[idx], "body/global_orient": clip.global_orient[idx],
            "body/body_pose": clip.body_pose[idx], "body/left_hand_pose": left, "body/right_hand_pose": right,
            "object/rotation": clip.object_rotation[idx], "object/translation": clip.object_translation[idx]}


def adapter_vertices(seq: NativeSequence, world_to_yup: np.ndarray, root: Path, template: np.ndarray,
                     v_template: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Body (T,V,3) and object (T,N,3) vertices of a NativeSequence brought to y-up."""
    return posed(seq.frames, seq.betas, seq.body_model, seq.gender, root, template, world_to_yup, v_template)


def truth_vertices(clip: SynthClip, frames, root: Path, template: np.ndarray,
                   hands: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The clip's clean world body (T,V,3) and object (T,N,3) vertices at clip ``frames``;
    ``hands`` replaces the clip's hand poses (for layouts that carry none)."""
    return posed(clip_frames(clip, frames, hands), clip.betas, clip.body_model, clip.gender, root, template,
                 np.eye(3))


@dataclass
class Fit:
    """A rigid map ``p -> rotation @ p + translation`` fitted from adapter to truth points."""

    rotation: np.ndarray
    translation: np.ndarray
    body_error_m: float  # largest vertex distance after the fit
    object_error_m: float
    tilt_deg: float  # angle between the fitted rotation's image of +y and +y
    turn_deg: float  # the fitted rotation's turn about +y

    def __str__(self) -> str:
        return (f"body {self.body_error_m * 1e3:.4f} mm, object {self.object_error_m * 1e3:.4f} mm, "
                f"tilt {self.tilt_deg:.2f} deg, turn {self.turn_deg:.2f} deg")


def fit_rigid(ours: tuple[np.ndarray, np.ndarray], truth: tuple[np.ndarray, np.ndarray], yaw_only: bool,
              nearest: bool = False) -> Fit:
    """Least-squares rotation (about y only, or free) and translation taking our body and
    object points onto the truth's (Kabsch over all vertices of all frames). ``nearest``:
    our object vertices are not the truth's (a template split in parts): the fit is from the
    body alone and the object error is each of our vertices' distance to the nearest truth vertex."""
    pairs = [(ours[0], truth[0])] if nearest else list(zip(ours, truth, strict=True))
    a = np.concatenate([x.reshape(-1, 3) for x, _ in pairs])
    b = np.concatenate([y.reshape(-1, 3) for _, y in pairs])
    ca, cb = a.mean(0), b.mean(0)
    h = (a - ca).T @ (b - cb)
    if yaw_only:
        angle = np.arctan2(h[2, 0] - h[0, 2], h[0, 0] + h[2, 2])
        rot = Rotation.from_rotvec([0.0, angle, 0.0]).as_matrix()
    else:
        u, _, vt = np.linalg.svd(h)
        d = np.sign(np.linalg.det(vt.T @ u.T))
        rot = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    t = cb - rot @ ca

    def err(x, y):
        return float(np.linalg.norm(x @ rot.T + t - y, axis=-1).max())

    if nearest:
        moved = ours[1] @ rot.T + t
        object_error = max(float(cKDTree(w).query(m)[0].max()) for m, w in zip(moved, truth[1], strict=True))
    else:
        object_error = err(ours[1], truth[1])
    tilt = float(np.degrees(np.arccos(np.clip(rot[1, 1], -1.0, 1.0))))
    turn = float(np.degrees(np.arctan2(rot[0, 2], rot[0, 0])))
    return Fit(rot, t, err(ours[0], truth[0]), object_error, tilt, turn)


def compare_with_truth(fixture: NativeFixture, adapter, body_models: BodyModels, root: Path, truth_hands=None) -> list[tuple[str, Fit]]:
    """Read every item of a fixture, pose it and fit it onto the clip's truth (yaw-only for
    fixed-world sources, free rotation for camera sources). ``truth_hands(clip, written, seq)``
    may give the hands the truth is posed with (for layouts that cannot carry the clip's)."""
    objects, subjects = adapter.objects(fixture.root), adapter.subject_templates(fixture.root)
    fits = []
    for item in adapter.items(fixture.root):
        (seq,) = adapter.read(fixture.root, item, body_models)
        clip, written = fixture.clip_of(item)
        assert seq.n_frames == len(written.frames), (item, seq.n_frames, len(written.frames))
        ours = adapter_vertices(seq, adapter.world_to_yup, root, objects[seq.object].vertices,
                                subjects.get(seq.extra.get("v_template")))
        override = truth_hands(clip, written, seq) if truth_hands else None
        truth = truth_vertices(clip, written.frames, root, fixture.templates[clip.object_name], override)
        fit = fit_rigid(ours, truth, yaw_only=fixture.source not in CAMERA_SOURCES)
        report(fixture.source, item=item, frames=seq.n_frames, fit=str(fit))
        fits.append((item, fit))
    worst = max(max(f.body_error_m, f.object_error_m) for _, f in fits)
    report(fixture.source, sequences=len(fits), max_vertex_error_mm=f"{worst * 1e3:.4f}")
    return fits


# ------------------------------------------------------------------------ synthetic native fixtures


@dataclass
class NativeFixture:
    source: str
    root: Path
    clips: dict[str, SynthClip]
    written: list  # WrittenClip
    templates: dict[str, np.ndarray]  # clip object name -> truth template (N,3), clip frame

    def clip_of(self, item: str):
        """(SynthClip, WrittenClip) an item was written from (CHAIRS: native name '<seq>/<view>')."""
        file, _, seq = item.partition("#")
        for w in self.written:
            if (w.native_name.split("/")[0] == seq) if seq else any(f == file or f.startswith(file + "/") for f in w.files):
                return self.clips[w.clip], w
        raise KeyError(f"no written clip for item {item}")


def _hand_made_clips(source: str, root: Path) -> list[SynthClip]:
    """Three short random clips per source (the writer tests' `make_clip`), in the body model,
    frame rate, betas and hand PCA span (GRAB 24, InterCap 12) the layout carries."""
    plan = {
        "grab": [("male", "mug", "lift", 30), ("female", "apple", "pass", 26), ("male", "toothpaste", "use", 24)],
        "behave": [("male", "backpack", "hand", 40), ("female", "boxsmall", "lift", 33), ("male", "stool", "sit", 28)],
        "intercap": [("male", "01", "lift", 24), ("female", "06", "carry", 20), ("female", "09", "drink", 22)],
        "chairs": [(CHAIRS_GENDER, "17", "sit", 14), (CHAIRS_GENDER, "46", "sit", 12), (CHAIRS_GENDER, "24", "sit", 10)],
    }[source]
    return [make_clip(root, name=f"{source}-{i}", subject=f"{source}-subject-{i}", gender=gender,
                      body_model="smplh" if source == "behave" else "smplx", fps=FPS[source], n_frames=n,
                      n_betas=16 if source == "grab" else 10, object_name=obj, action=action,
                      text=f"a person uses the {obj}", pca_comps=PCA_COMPS.get(source, 0), seed=100 * i + len(source))
            for i, (gender, obj, action, n) in enumerate(plan)]


_FIXTURES: dict[tuple[str, bool], NativeFixture] = {}


@pytest.fixture(scope="session")
def native_fixture(tmp_path_factory, body_models_root):
    """``native_fixture(source, library=False)`` -> the source's SYNTHETIC release, written
    once per session from hand-made clips, or the motion library's (shared with the writer
    tests; its clips are the truth each layout can carry, see tests/native_release.py)."""

    def build(source: str, library: bool = False) -> NativeFixture:
        key = (source, library)
        if key not in _FIXTURES and library:
            release = library_release(source, body_models_root, tmp_path_factory)
            templates = {n: template_vertices(o) for n, o in release.objects.items() if n != "table"}
            _FIXTURES[key] = NativeFixture(source, release.root, release.truth, release.written, templates)
        if key not in _FIXTURES:
            clips = _hand_made_clips(source, body_models_root)
            objects = source_objects(source, sorted({c.object_name for c in clips}))
            templates = {n: template_vertices(o) for n, o in objects.items()}
            root = tmp_path_factory.mktemp(f"native-{source}") / source
            written = write_source(source, clips, objects, body_models_root, root)
            _FIXTURES[key] = NativeFixture(source, root, {c.name: c for c in clips}, written, templates)
        return _FIXTURES[key]

    return build


# ------------------------------------------------------------------------ running the stage


@dataclass
class StageRun:
    exit_code: int
    output: str
    out: Path

    def reader(self) -> StageReader:
        return StageReader(self.out)


@pytest.fixture
def run_ingest(tmp_path, body_models_root):
    """``run_ingest(source, root, on_error='skip')`` runs the real ``interact ingest`` stage."""
    from stages.ingest import ingest

    app = typer.Typer()
    app.command()(ingest)
    count = iter(range(1000))

    def run(source: str, root: Path, on_error: str = "skip", options: dict | None = None) -> StageRun:
        k = next(count)
        out = tmp_path / f"ingest-{source}-{k}"
        params = tmp_path / f"params-{k}.yaml"
        params.write_text(yaml.safe_dump({
            "data_dir": str(tmp_path / "data"), "synthetic": True,
            "sources": {source: {"root": str(root), "options": options or {}}},
            "body_models": {"root": str(body_models_root)},
            "executor": {"kind": "serial", "workers": 1, "progress": False},
            "on_error": on_error,
        }))
        result = CliRunner().invoke(app, ["--source", source, "--in", str(root), "--out", str(out), "-p", str(params)])
        if result.exception and not isinstance(result.exception, SystemExit):
            raise result.exception
        return StageRun(result.exit_code, result.output, out)

    return run


@pytest.fixture
def run_stages(tmp_path, body_models_root):
    """``run_stages(source, root, options=None, **params)`` runs the real ingest, resample and
    align commands on a release root (``params``: extra params sections, e.g. ``align={...}``);
    returns the data folder (``<data>/<stage>/<source>``)."""
    from stages.align import align
    from stages.ingest import ingest
    from stages.resample import resample

    def run(source: str, root: Path, options: dict | None = None, **sections) -> Path:
        params = tmp_path / "stages-params.yaml"
        params.write_text(yaml.safe_dump({
            "data_dir": str(tmp_path / "data"), "synthetic": True,
            "sources": {source: {"root": str(root), "options": options or {}}},
            "body_models": {"root": str(body_models_root)},
            "executor": {"kind": "serial", "workers": 1, "progress": False}, "on_error": "fail", **sections}))
        for stage in (ingest, resample, align):
            app = typer.Typer()
            app.command()(stage)
            result = CliRunner().invoke(app, ["--source", source, "-p", str(params)])
            if result.exception and not isinstance(result.exception, SystemExit):
                raise result.exception
            assert result.exit_code == 0, f"{stage.__name__}: {result.output}"
        return tmp_path / "data"

    return run


def copy_tree(src: Path, dst: Path) -> Path:
    """A writable copy of a release folder (the fixtures are shared by the session, the
    real samples are read-only)."""
    shutil.copytree(src, dst)
    for path in [dst, *dst.rglob("*")]:
        path.chmod(path.stat().st_mode | 0o200)
    return dst


# ------------------------------------------------------------------------ breaking inputs


def save_npz(path: Path, arrays: dict, object_scalars: bool = False) -> None:
    """An .npz of ``arrays``; ``object_scalars`` stores each value as a 0-d object array (GRAB)."""
    out = {}
    for key, value in arrays.items():
        if object_scalars:
            holder = np.empty((), dtype=object)
            holder[()] = value
            value = holder
        out[key] = value
    with open(path, "wb") as f:
        np.savez(f, **out)


def truncate(path: Path, keep: float = 0.5) -> None:
    """Cut a file to a fraction of its bytes (a broken download)."""
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])


def assert_source_error(err, file_part: str, field_part: str) -> None:
    """A SourceError naming the file and the field."""
    message = str(err.value)
    assert file_part in err.value.path and file_part in message, message
    assert field_part in err.value.field and f"'{err.value.field}'" in message, message
    assert "expected" in message, message


def stage_rejects(run: StageRun) -> dict[str, dict]:
    """item -> reject row of a stage run."""
    return {r["item"]: r for r in run.reader().rejects().to_pylist()}


def assert_rejected(run: StageRun, cases: dict[str, tuple[str, str]]) -> None:
    """Every item of ``cases`` (item -> (file part, field)) is rejected with a reason that
    names the file and the field, and nothing else is (in = out + rejected)."""
    rejects = stage_rejects(run)
    for item, (file, field) in cases.items():
        row = rejects[item]
        print(f"rejected {item}: {row['reason']}")
        assert file in row["file"] and row["field"] == field, row
        assert file in row["reason"] and f"'{field}'" in row["reason"] and "expected" in row["reason"]
    assert check_counts(run)[2] == len(cases)


def check_counts(run: StageRun) -> tuple[int, int, int]:
    """(n_input, n_sequences, n_rejected) of a stage run, asserting in = out + rejected."""
    m = run.reader().manifest()
    assert m.n_input == m.n_sequences + m.n_rejected, m
    assert len(run.reader().seq_ids) == m.n_sequences
    return m.n_input, m.n_sequences, m.n_rejected
