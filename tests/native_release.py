"""What the reader tests (tests/sources) and the writer tests (tests/synth/native) share:
the float64 smplx layer both sides pose with, and each source's SYNTHETIC release of the
motion library's clips with the truth its layout can be held to, written once per test
process and source (both folders read the same files).

Built with smplx / numpy directly: never with the readers' nor the writers' own helpers.
"""

from __future__ import annotations

import dataclasses
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import smplx
import torch
from scipy.spatial.transform import Rotation

from pipeline.synth.clip import SynthClip

TOLERANCE_M = 1e-3
FPS = {"grab": 120.0, "behave": 30.0, "intercap": 30.0, "chairs": 10.0, "hodome": 60.0, "imhd": 60.0,
       "omomo": 30.0}
STORED_BETAS = {"behave": 10, "intercap": 10, "chairs": 10, "hodome": 10}  # the rest store 16
PCA_COMPS = {"grab": 24, "intercap": 12}  # hands stored as this many PCA coefficients
NO_HANDS = ("chairs", "omomo")  # layouts that store no hand pose
# The library clips sampled at every k-th frame of their native rate (fps kept): the same
# phases (reach, grasp, lift, carry, sit, put down), poses, contacts and object motion, in
# fewer frames. Every layout converts frame by frame, so this proves what the full clips
# would; IMHD keeps more than 240 frames per clip, for its files split in parts.
LIBRARY_STRIDE = {"grab": 8, "hodome": 4, "imhd": 2, "behave": 2, "intercap": 2, "omomo": 2, "chairs": 1}


# ------------------------------------------------------------------------ body models


_LAYERS: OrderedDict[tuple, torch.nn.Module] = OrderedDict()
MAX_LAYERS = 6  # a float64 SMPL-X layer holds ~150 MB (pose blend shapes): keep the recent ones


def layer(root: Path, family: str, gender: str, num_betas: int = 16, v_template: np.ndarray | None = None,
          use_pca: bool = False, num_pca_comps: int = 6, flat_hand_mean: bool = True):
    """A float64 smplx layer (default: full hands relative to the flat hand), cached per
    model, options and ``v_template`` (V,3)."""
    key = (str(root), family, gender, num_betas, use_pca, num_pca_comps, flat_hand_mean,
           None if v_template is None else np.asarray(v_template, dtype=np.float64).tobytes())
    if key not in _LAYERS:
        extra = {} if v_template is None else {"v_template": torch.as_tensor(v_template, dtype=torch.float64)}
        _LAYERS[key] = smplx.create(str(root), model_type=family, gender=gender, ext="npz", dtype=torch.float64,
                                    num_betas=num_betas, use_pca=use_pca, num_pca_comps=num_pca_comps,
                                    flat_hand_mean=flat_hand_mean, **extra)
        while len(_LAYERS) > MAX_LAYERS:
            _LAYERS.popitem(last=False)
    _LAYERS.move_to_end(key)
    return _LAYERS[key]


def forward(model, **params) -> np.ndarray:
    """Vertices (T,V,3) of a layer; per-frame params (T,...), absent face/expression inputs zero."""
    t = params["global_orient"].shape[0]
    inputs = {k: torch.as_tensor(np.asarray(v, dtype=np.float64)) for k, v in params.items()}
    if isinstance(model, smplx.SMPLX):
        for name in ("jaw_pose", "leye_pose", "reye_pose"):
            inputs.setdefault(name, torch.zeros(t, 3, dtype=torch.float64))
        inputs.setdefault("expression", torch.zeros(t, model.num_expression_coeffs, dtype=torch.float64))
    if "betas" in inputs:
        inputs["betas"] = inputs["betas"][:, : model.num_betas]
    with torch.no_grad():
        return model(**inputs).vertices.numpy()


def pca_projected(root: Path, clip: SynthClip, k: int) -> tuple[SynthClip, float]:
    """The clip with each hand replaced by its least-squares fit ``mean + c @ components``
    of a ``flat_hand_mean=False`` PCA-``k`` layer (what a PCA layout can carry), and the
    largest change (rad)."""
    pca = layer(root, clip.body_model, clip.gender, use_pca=True, num_pca_comps=k, flat_hand_mean=False)
    hands, change = {}, 0.0
    for side in ("left", "right"):
        comps = getattr(pca, f"{side}_hand_components").numpy()
        mean = getattr(pca, f"{side}_hand_mean").numpy()
        full = getattr(clip, f"{side}_hand_pose").reshape(clip.n_frames, 45)
        coeffs = np.linalg.lstsq(comps.T, (full - mean).T, rcond=None)[0].T
        fitted = coeffs @ comps + mean
        change = max(change, float(np.abs(fitted - full).max()))
        hands[f"{side}_hand_pose"] = fitted.reshape(-1, 15, 3)
    return dataclasses.replace(clip, **hands), change


# ------------------------------------------------------------------------ hand-made clips


def _smooth(rng: np.random.Generator, t: int, width: int, amplitude: float) -> np.ndarray:
    """(t, width) sums of two slow sinusoids per channel."""
    time = np.arange(t)[:, None] / t
    out = np.zeros((t, width))
    for _ in range(2):
        freq = rng.uniform(0.3, 1.5, width)
        phase = rng.uniform(0, 2 * np.pi, width)
        out += rng.uniform(0.3, 1.0, width) * np.sin(2 * np.pi * freq * time + phase)
    return amplitude * out / 2


def hand_in_pca_span(root: Path, model_type: str, gender: str, k: int, coeffs: np.ndarray, side: str) -> np.ndarray:
    """A flat-relative hand pose (T,15,3) that a ``flat_hand_mean=False`` PCA-``k`` layer
    carries exactly: mean + coeffs @ components."""
    pca = layer(root, model_type, gender, use_pca=True, num_pca_comps=k, flat_hand_mean=False)
    comps = getattr(pca, f"{side}_hand_components").numpy()
    mean = getattr(pca, f"{side}_hand_mean").numpy()
    return (coeffs[:, :k] @ comps + mean).reshape(-1, 15, 3)


def make_clip(
    root: Path,
    *,
    name: str,
    subject: str = "subject-a",
    gender: str = "neutral",
    body_model: str = "smplx",
    fps: float = 30.0,
    n_frames: int = 24,
    n_betas: int = 10,
    object_name: str = "box",
    action: str = "lift",
    text: str = "A person lifts the box.",
    pca_comps: int = 0,
    seed: int = 0,
) -> SynthClip:
    """A random smooth clip: a body turning and walking, an object carried near the hands.
    With ``pca_comps`` the hands lie in that PCA span of the model (so PCA layouts carry them)."""
    rng = np.random.default_rng(seed)
    t = n_frames
    betas = np.zeros(16)
    betas[:n_betas] = rng.normal(0, 1, n_betas)
    yaw = np.linspace(0, rng.uniform(0.5, 2.0), t)
    orient = Rotation.from_euler("y", yaw[:, None]) * Rotation.from_rotvec(_smooth(rng, t, 3, 0.2))
    transl = np.stack([np.linspace(0, 1.0, t), 0.9 + _smooth(rng, t, 1, 0.05)[:, 0], np.linspace(0, 0.5, t)], 1)
    if pca_comps:
        left = hand_in_pca_span(root, body_model, gender, pca_comps, _smooth(rng, t, pca_comps, 1.0), "left")
        right = hand_in_pca_span(root, body_model, gender, pca_comps, _smooth(rng, t, pca_comps, 1.0), "right")
    else:
        left = _smooth(rng, t, 45, 0.4).reshape(t, 15, 3)
        right = _smooth(rng, t, 45, 0.4).reshape(t, 15, 3)
    obj_rot = Rotation.from_euler("xyz", _smooth(rng, t, 3, 1.5)).as_rotvec()
    obj_trans = transl + np.array([0.0, 0.1, 0.35]) + _smooth(rng, t, 3, 0.1)
    return SynthClip(
        name=name,
        subject=subject,
        gender=gender,
        body_model=body_model,
        betas=betas,
        fps=fps,
        transl=transl,
        global_orient=orient.as_rotvec(),
        body_pose=_smooth(rng, t, 63, 0.3).reshape(t, 21, 3),
        left_hand_pose=left,
        right_hand_pose=right,
        object_name=object_name,
        object_rotation=obj_rot,
        object_translation=obj_trans,
        text=text,
        action=action,
    )


# ------------------------------------------------------------------------ the motion library's releases


@dataclass
class LibraryRelease:
    """A source's SYNTHETIC release of the motion library's clips (read-only: copy it to edit)."""

    source: str
    root: Path
    clips: dict[str, SynthClip]  # as written (betas the layout does not store set to 0)
    truth: dict[str, SynthClip]  # what a reader can be held to: hands as the layout carries them
    written: list  # WrittenClip, in writing order
    objects: dict  # what write_source took: meshes (CHAIRS: part dicts), GRAB's table
    hand_fit_change_rad: float  # largest hand change of the PCA fit (0 without PCA hands)

    def written_by_name(self) -> dict:
        return {w.native_name: w for w in self.written}


def library_clip(spec, fps: float, root: Path, stride: int) -> SynthClip:
    """``spec`` sampled at every ``stride``-th frame of ``fps`` (its fps kept)."""
    from pipeline.synth.motion_plan import evaluate
    from pipeline.synth.motions import scene_of

    plan = spec.plan(root)
    t = np.arange(0, spec.n_frames(fps), stride) / fps
    return scene_of(spec, plan, evaluate(plan, t), fps).clip


def source_objects(source: str, names) -> dict:
    """The generator's objects ``names`` of ``source`` as write_source takes them: meshes,
    CHAIRS part dicts."""
    from pipeline.synth.objects import chair_parts, object_mesh

    return {n: chair_parts(n) if source == "chairs" else object_mesh(source, n) for n in names}


def template_vertices(template) -> np.ndarray:
    """Truth vertices (N,3) of a centred template written by write_source; a CHAIRS part dict
    gives its parts in CHAIRS part order, concatenated."""
    from pipeline.synth.objects import CHAIR_PART_NAMES

    if isinstance(template, dict):
        return np.concatenate([np.asarray(template[p].vertices, dtype=np.float64)
                               for p in CHAIR_PART_NAMES if p in template])
    return np.asarray(template.vertices, dtype=np.float64)


_RELEASES: dict[tuple[str, str], LibraryRelease] = {}


def library_release(source: str, body_models_root: Path, tmp_path_factory) -> LibraryRelease:
    """The release of ``source``'s fixture clips, written the first time it is asked for."""
    key = (source, str(body_models_root))
    if key in _RELEASES:
        return _RELEASES[key]
    from pipeline.synth.motions import fixture_clips
    from pipeline.synth.native import write_source
    from pipeline.synth.objects import object_mesh

    clips, truth, change = {}, {}, 0.0
    for spec in fixture_clips(source):
        clip = library_clip(spec, FPS[source], body_models_root, LIBRARY_STRIDE[source])
        betas = clip.betas.copy()
        betas[STORED_BETAS.get(source, 16):] = 0.0
        clip = dataclasses.replace(clip, betas=betas)
        clips[clip.name] = truth[clip.name] = clip
        if source in PCA_COMPS:
            truth[clip.name], fitted = pca_projected(body_models_root, clip, PCA_COMPS[source])
            change = max(change, fitted)
        elif source in NO_HANDS:
            flat = np.zeros_like(clip.left_hand_pose)
            truth[clip.name] = dataclasses.replace(clip, left_hand_pose=flat, right_hand_pose=flat)
    objects = source_objects(source, sorted({c.object_name for c in clips.values()}))
    if source == "grab":
        objects["table"] = object_mesh("grab", "table")
    root = tmp_path_factory.mktemp(f"library-{source}") / source
    written = write_source(source, list(clips.values()), objects, body_models_root, root)
    for path in [root, *root.rglob("*")]:  # shared by every test: read-only
        path.chmod(path.stat().st_mode & ~0o222)
    _RELEASES[key] = LibraryRelease(source, root, clips, truth, written, objects, change)
    return _RELEASES[key]


@pytest.fixture(scope="session")
def library(body_models_root, tmp_path_factory):
    """``library(source)`` -> its `LibraryRelease` (imported by both folders' conftests; the
    releases themselves are cached per process, so both folders read one)."""
    return lambda source: library_release(source, body_models_root, tmp_path_factory)


# ------------------------------------------------------------------------ shared odds and ends


class Payload:
    """Unpickling this runs ``touch <target>``: what a malicious data file would do."""

    def __init__(self, target: Path):
        self.target = str(target)

    def __reduce__(self):
        import os

        return os.system, (f"touch {self.target}",)


def report(source: str, **figures) -> None:
    """Print a test's figures on one line (``pytest -s`` shows them)."""
    print(f"[{source}] " + ", ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}"
                                     for k, v in figures.items()))
