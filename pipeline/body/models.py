"""Load SMPL-H / SMPL-X body models (real or the toolkit's synthetic ones) through smplx.

The user lays models out as the smplx package expects under ``body_models.root``:
``smplx/SMPLX_{NEUTRAL,MALE,FEMALE}.npz`` (or .pkl), ``smplh/SMPLH_{MALE,FEMALE,NEUTRAL}.pkl``
(or .npz), or the AMASS layout ``smplh/{male,female,neutral}/model.npz`` (10 or 16 betas).
Files are read here without running pickled code (`pipeline.io.safe_pickle`; the chumpy
arrays and sparse J_regressor of the published .pkl files become numpy arrays, chumpy is
not needed). smplx itself unpickles whatever file it is given, so it only ever gets an
.npz of plain arrays: the original when it holds nothing else, otherwise a converted copy
in a cache folder.
"""

from __future__ import annotations

import copy
import hashlib
import os
import tempfile
import zipfile
from collections.abc import Iterable
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.io.safe_pickle import load_npz, load_pickle

FAMILIES = {"smplx": ("SMPLX", 10475, 55), "smplh": ("SMPLH", 6890, 52)}
GENDERS = ("neutral", "male", "female")


class BodyModelError(FileNotFoundError):
    """A body model file that is missing, unreadable or not of the family asked for."""


def find_model_file(root: str | os.PathLike, family: str, gender: str) -> Path:
    """The model file for ``family`` (smplx | smplh) and ``gender`` under ``root``."""
    if family not in FAMILIES:
        raise BodyModelError(f"body model family {family!r}: expected one of {sorted(FAMILIES)}")
    if gender not in GENDERS:
        raise BodyModelError(f"body model gender {gender!r}: expected one of {GENDERS}")
    root = Path(root)
    prefix = FAMILIES[family][0]
    candidates = [root / family / f"{prefix}_{gender.upper()}.{ext}" for ext in ("npz", "pkl")]
    candidates += [root / family / gender / "model.npz", root / f"{prefix}_{gender.upper()}.npz"]
    for path in candidates:
        if path.is_file():
            return path
    raise BodyModelError(
        f"no {family} {gender} body model under {root}: looked for "
        f"{', '.join(str(c.relative_to(root)) for c in candidates)}. Put the model files there "
        f"(smplx package layout) or set body_models.root in params.yaml."
    )


LAYOUT = ("smplx/SMPLX_{NEUTRAL,MALE,FEMALE}.npz (or .pkl), smplh/SMPLH_{NEUTRAL,MALE,FEMALE}.pkl "
          "(or .npz) or smplh/{neutral,male,female}/model.npz (AMASS)")


def check_body_models(root: str | os.PathLike, needs: Iterable[tuple[str, str]] | None = None) -> None:
    """Stop a stage before any per-item work when its body models are not there.

    ``needs``: the (family, gender) pairs the stage uses, each built as an smplx layer
    (a missing, unreadable or wrong-family file is a `BodyModelError` naming it);
    None: the stage does not know them yet (ingest reads them from the items), so every
    model file under ``root`` is read and checked (`load_model_data`, cheaper than a
    layer) and at least one must exist. ``root`` not a folder, or none found, is a
    `BodyModelError` naming the folder, the files expected there and what to do.
    """
    root = Path(root)
    todo = "Put the SMPL-H / SMPL-X files there or set body_models.root in params.yaml"
    if not root.is_dir():
        raise BodyModelError(f"body_models.root {root}: no such folder; expected the smplx layout there: "
                             f"{LAYOUT}. {todo} (the SYNTHETIC build writes them: `interact synth-bodies`).")
    if needs is None:
        present = [(f, g) for f in sorted(FAMILIES) for g in GENDERS if _present(root, f, g)]
        if not present:
            raise BodyModelError(f"body_models.root {root}: no body model file found; expected the smplx "
                                 f"layout: {LAYOUT}. {todo}.")
        for family, gender in present:
            load_model_data(root, family, gender)
        return
    for family, gender in sorted(set(needs)):
        body_layer(root, family, gender)


def _present(root: Path, family: str, gender: str) -> bool:
    try:
        find_model_file(root, family, gender)
    except BodyModelError:
        return False
    return True


@lru_cache(maxsize=16)
def _load_cached(path: str) -> dict[str, Any]:
    p = Path(path)
    try:
        data = load_npz(p) if p.suffix == ".npz" else load_pickle(p, body_model=True)
    except Exception as exc:
        raise BodyModelError(f"{p}: unreadable body model file ({exc})") from exc
    if not isinstance(data, dict):
        raise BodyModelError(f"{p}: expected a dict of model arrays, found {type(data).__name__}")
    return data


def load_model_data(root: str | os.PathLike, family: str, gender: str) -> dict[str, Any]:
    """The model's arrays, checked to be of ``family`` (vertex and joint counts)."""
    path = find_model_file(root, family, gender)
    data = _load_cached(str(path))
    _, n_verts, n_joints = FAMILIES[family]
    v = np.asarray(data.get("v_template", np.zeros((0, 3))))
    if v.shape != (n_verts, 3):
        other = [f for f, (_, nv, _) in FAMILIES.items() if v.shape == (nv, 3)]
        hint = f" (that is a {other[0]} model)" if other else ""
        raise BodyModelError(
            f"{path}: v_template has shape {v.shape}, expected ({n_verts}, 3) for {family}{hint}"
        )
    kintree = np.asarray(data.get("kintree_table", np.zeros((2, 0))))
    if kintree.shape[-1] != n_joints:
        raise BodyModelError(f"{path}: kintree_table has {kintree.shape[-1]} joints, expected {n_joints} for {family}")
    return data


def hand_pca(root: str | os.PathLike, family: str, gender: str) -> tuple[np.ndarray, ...]:
    """(components_left (45,45), mean_left (45,), components_right, mean_right) of a model."""
    data = load_model_data(root, family, gender)
    path = find_model_file(root, family, gender)
    out = []
    for side in ("l", "r"):
        comps = np.asarray(data.get(f"hands_components{side}"), dtype=np.float64)
        mean = np.asarray(data.get(f"hands_mean{side}"), dtype=np.float64)
        if comps.shape != (45, 45) or mean.shape != (45,):
            raise BodyModelError(f"{path}: hands_components{side}/hands_mean{side} have shapes "
                                 f"{comps.shape}/{mean.shape}, expected (45, 45)/(45,)")
        out += [comps, mean]
    return tuple(out)


def body_layer(
    root: str | os.PathLike,
    family: str,
    gender: str,
    num_betas: int = 16,
    v_template: np.ndarray | None = None,
    batch_size: int = 1,
    dtype: Any = None,
):
    """An smplx layer (full 45-dim hands, flat hand mean) built from the model file.

    Each call returns a module of its own, but the layers of one model file, ``num_betas``,
    ``batch_size`` and ``dtype`` share their buffers within a process (shape and pose
    directions, joint regressor, skinning weights: ~70 MB for SMPL-X); ``v_template`` (a
    subject's own template, GRAB) replaces only this layer's. A layer per subject then costs
    its template, not a model. Replace a buffer (``layer.posedirs = ...``) rather than
    changing it in place: an in-place change would reach every layer of the file.
    """
    import torch

    load_model_data(root, family, gender)  # checks family, counts, readability
    path = _plain_npz(find_model_file(root, family, gender), family, pad_shapedirs=family == "smplh")
    dtype = dtype or torch.float32
    stat = path.stat()
    base = _file_layer(str(path), stat.st_mtime_ns, stat.st_size, family, gender, num_betas, batch_size, dtype)
    layer = copy.deepcopy(base, memo={id(buffer): buffer for buffer in base.buffers()})
    if v_template is not None:
        layer.v_template = torch.tensor(np.asarray(v_template), dtype=dtype)
    return layer


@lru_cache(maxsize=8)
def _file_layer(path: str, mtime_ns: int, size: int, family: str, gender: str, num_betas: int, batch_size: int,
                dtype: Any):
    """The smplx layer of the plain .npz ``path`` with the file's own template (mtime and
    size in the key: a file rewritten in place is read again)."""
    import smplx

    kwargs: dict[str, Any] = dict(
        model_type=family, gender=gender, num_betas=num_betas, use_pca=False,
        flat_hand_mean=True, batch_size=batch_size, ext="npz", dtype=dtype,
    )
    if family == "smplx":
        kwargs["num_expression_coeffs"] = 10
    return smplx.create(path, **kwargs)


# smplx 0.1.28 caps any model with fewer than 300 shape directions at 10 betas, which
# would silently drop betas 10-15 of 16-beta SMPL-H data (OMOMO, IMHD, HODome legacy).
# Zero directions appended up to 300 lift the cap and change no vertex.
SMPLX_SHAPE_SPACE = 300


def _plain_npz(path: Path, family: str, pad_shapedirs: bool = False) -> Path:
    """``path`` itself if it is an .npz of plain arrays named as smplx expects, else a
    converted cached copy (smplx takes the model type from the file name's first
    ``_``-separated word, which AMASS's ``<gender>/model.npz`` does not carry)."""
    prefix = FAMILIES[family][0]
    needs_pad = pad_shapedirs and np.shape(_load_cached(str(path))["shapedirs"])[-1] < SMPLX_SHAPE_SPACE
    named = path.name.split("_")[0].lower() == family
    if path.suffix == ".npz" and named and not needs_pad and not _has_object_arrays(path):
        return path
    digest = _content_digest(str(path.resolve()), path.stat().st_mtime_ns, needs_pad)
    out = _private_cache() / f"{prefix}_{path.parent.name}-{path.stem}-{digest}.npz"
    # smplx opens the copy with allow_pickle=True: a copy holding an object array (planted,
    # or damaged) is rebuilt from the model file, never handed over.
    if not out.exists() or _has_object_arrays(out):
        arrays = {}
        for key, value in _load_cached(str(path)).items():
            if hasattr(value, "toarray"):
                value = value.toarray()
            value = np.asarray(value) if not isinstance(value, dict) else None
            if value is not None and value.dtype != object:
                arrays[key] = value
        if needs_pad:
            dirs = arrays["shapedirs"]
            pad = np.zeros((*dirs.shape[:2], SMPLX_SHAPE_SPACE - dirs.shape[2]), dtype=dirs.dtype)
            arrays["shapedirs"] = np.concatenate([dirs, pad], axis=2)
        tmp = out.with_suffix(f".{os.getpid()}.tmp.npz")
        np.savez(tmp, **arrays)
        os.replace(tmp, out)
    return out


@lru_cache(maxsize=64)
def _content_digest(path: str, mtime_ns: int, needs_pad: bool) -> str:
    """The cache key of a model file's converted copy: a hash of its bytes (and the padding),
    not of its path, so the same model written again elsewhere (every test session writes
    the synthetic ones anew) reuses one copy instead of adding another 100-200 MB file to
    the cache folder. ``mtime_ns`` only keys this memo."""
    digest = hashlib.sha256(b"padded" if needs_pad else b"plain")
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()[:16]


def _private_cache() -> Path:
    """This user's folder of converted model copies (mode 0700, refused if someone else owns it)."""
    folder = Path(tempfile.gettempdir()) / f"interact-body-models-{os.getuid()}"
    folder.mkdir(mode=0o700, exist_ok=True)
    info = folder.stat()
    if info.st_uid != os.getuid() or info.st_mode & 0o077:
        raise PermissionError(f"{folder}: the body-model cache must be this user's alone (mode 0700); "
                              "remove it and rerun")
    return folder


def _has_object_arrays(path: Path) -> bool:
    with zipfile.ZipFile(path) as archive:
        for member in archive.namelist():
            with archive.open(member) as f:
                version = np.lib.format.read_magic(f)
                read = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                        else np.lib.format.read_array_header_2_0)
                if read(f)[2].hasobject:
                    return True
    return False
