"""File-level plumbing shared by the native writers: deterministic npz and pickle files,
mesh export, native id assignment, and the SYNTHETIC label every source root carries.

Nothing here knows a source's conventions; those live in the per-source modules.
"""

from __future__ import annotations

import io
import json
import pickle
import re
import zipfile
import zlib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from pipeline.synth.clip import SYNTHETIC_LABEL, SynthClip

PICKLE_PROTOCOL = 4
# A fixed zip entry time keeps npz files byte-identical between runs.
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)


@dataclass(frozen=True)
class WrittenClip:
    """Where one SynthClip went in a native layout, and what the layout changed about it.

    ``frames`` lists the clip frame indices kept, in file order (BEHAVE drops some);
    ``world_to_native`` is the 4x4 map from the toolkit world to the frame the body
    parameters are written in; ``notes`` holds recorded figures (e.g. PCA residuals).
    """

    clip: str
    native_name: str
    files: tuple[str, ...]
    frames: tuple[int, ...]
    world_to_native: tuple[tuple[float, ...], ...]
    notes: dict[str, float | str] = field(default_factory=dict)


def frame_map(rotation: np.ndarray, offset: np.ndarray) -> tuple[tuple[float, ...], ...]:
    """(3,3) rotation and (3,) offset -> a 4x4 homogeneous map as nested tuples."""
    m = np.eye(4)
    m[:3, :3] = rotation
    m[:3, 3] = offset
    return tuple(tuple(float(x) for x in row) for row in m)


def written_clip(clip: SynthClip, native_name: str, files: Sequence[str], rotation: np.ndarray,
                 offset: np.ndarray, frames: Sequence[int] | None = None,
                 notes: Mapping[str, float | str] | None = None) -> WrittenClip:
    """The record of ``clip`` written as ``native_name`` in ``files``, its body parameters in
    the frame ``rotation`` (3,3), ``offset`` (3,); ``frames``: the clip frames kept, in file
    order (None: every frame)."""
    return WrittenClip(
        clip=clip.name,
        native_name=native_name,
        files=tuple(files),
        frames=tuple(range(clip.n_frames)) if frames is None else tuple(int(i) for i in frames),
        world_to_native=frame_map(rotation, offset),
        notes=dict(notes or {}),
    )


def seed_for(*names: str) -> int:
    """A stable seed from names (crc32; Python's ``hash`` is salted per process)."""
    return zlib.crc32("/".join(names).encode())


def save_npz(path: Path, arrays: Mapping[str, np.ndarray], compress: bool = True) -> None:
    """``np.savez[_compressed]`` with fixed entry times, so equal inputs give equal bytes."""
    path.parent.mkdir(parents=True, exist_ok=True)
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with zipfile.ZipFile(path, "w", compression=method) as archive:
        for key, value in arrays.items():
            buffer = io.BytesIO()
            np.lib.format.write_array(buffer, np.asanyarray(value), allow_pickle=True)
            info = zipfile.ZipInfo(f"{key}.npy", date_time=_ZIP_TIME)
            info.compress_type = method
            archive.writestr(info, buffer.getvalue())


def object_scalar(value: object) -> np.ndarray:
    """A 0-d object array holding ``value`` (how GRAB stores every npz key)."""
    holder = np.empty((), dtype=object)
    holder[()] = value
    return holder


def save_pickle(path: Path, value: object) -> None:
    """Plain pickle of builtin containers and numpy arrays only."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(pickle.dumps(value, protocol=PICKLE_PROTOCOL))


def export_mesh(mesh: trimesh.Trimesh, path: Path) -> None:
    """Write ``mesh`` as .ply (binary) or .obj, keeping vertex order and count."""
    path.parent.mkdir(parents=True, exist_ok=True)
    plain = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    if path.suffix == ".obj":
        path.write_text(plain.export(file_type="obj", include_normals=False, include_texture=False))
    else:
        path.write_bytes(plain.export(file_type=path.suffix[1:]))


def shifted(mesh: trimesh.Trimesh, shift: np.ndarray, scale: float = 1.0) -> trimesh.Trimesh:
    """The mesh with vertices ``(v + shift) / scale`` (an uncentred raw template)."""
    return trimesh.Trimesh((np.asarray(mesh.vertices) + shift) / scale, mesh.faces, process=False)


def raw_templates(clips: Sequence[SynthClip], objects: Mapping[str, trimesh.Trimesh],
                  scale: Callable[[str], float] | None = None) -> dict[str, trimesh.Trimesh]:
    """The template of each object the clips use, by name (sorted), as a release's uncentred
    file holds it: shifted by its `raw_offset` (and divided by ``scale(name)`` where given)."""
    names = sorted({c.object_name for c in clips})
    return {name: shifted(objects[name], raw_offset(name), scale(name) if scale else 1.0) for name in names}


def raw_offset(name: str, radius: float = 0.4) -> np.ndarray:
    """A fixed per-object offset (3,) that takes a centred template off its mean, as a
    scanner frame would."""
    rng = np.random.default_rng(seed_for("raw-offset", name))
    return rng.uniform(-radius, radius, 3)


def assign_ids(clips: Sequence[SynthClip], pools: Mapping[str, Sequence[str]]) -> dict[str, str]:
    """Native subject id for each clip subject.

    A subject that already is an id of its gender's pool keeps it; the others take, in
    name order, the first id of their gender's pool that nobody uses yet (pools may be
    shared between genders). Raises ValueError naming the subject when its gender has no
    pool or the pool runs out.
    """
    genders: dict[str, str] = {}
    for clip in clips:
        if genders.setdefault(clip.subject, clip.gender) != clip.gender:
            raise ValueError(f"subject {clip.subject!r}: genders {genders[clip.subject]!r} and {clip.gender!r}")
        if clip.gender not in pools:
            raise ValueError(f"subject {clip.subject!r}: gender {clip.gender!r} not in {sorted(pools)}")
    ids = {s: s for s, g in genders.items() if s in pools[g]}
    used = set(ids.values())
    for subject in sorted(set(genders) - set(ids)):
        pool = pools[genders[subject]]
        free = [i for i in pool if i not in used]
        if not free:
            raise ValueError(
                f"subject {subject!r}: more {genders[subject]} subjects than the {len(pool)} ids {list(pool)}"
            )
        ids[subject] = free[0]
        used.add(free[0])
    return ids


def unique_name(preferred: str | None, generate, taken: set[str]) -> str:
    """``preferred`` (a clip name that already is a valid native name) unless it is None or
    taken, else the first ``generate(n)``, n = 0, 1, ..., not taken; the result is added
    to ``taken``."""
    name = preferred
    n = 0
    while name is None or name in taken:
        name = generate(n)
        n += 1
    taken.add(name)
    return name


def check_clip(
    clip: SynthClip, source: str, body_model: str, genders: Iterable[str], fps: float, object_pattern: str = r"[a-z0-9]+"
) -> None:
    """Refuse a clip the source's layout cannot carry, naming the field and expected value.
    ``object_pattern``: what an object name must look like (one ``_``-free token by default,
    since the layouts split names on ``_``)."""
    if not re.fullmatch(object_pattern, clip.object_name):
        raise ValueError(f"{source} clip {clip.name!r}: object name {clip.object_name!r} does not match {object_pattern!r}")
    if abs(clip.fps - fps) > 1e-6:
        raise ValueError(f"{source} clip {clip.name!r}: fps {clip.fps}, expected {fps}")
    if clip.body_model != body_model:
        raise ValueError(f"{source} clip {clip.name!r}: body_model {clip.body_model!r}, expected {body_model!r}")
    allowed = tuple(genders)
    if clip.gender not in allowed:
        raise ValueError(f"{source} clip {clip.name!r}: gender {clip.gender!r}, expected one of {allowed}")


def stored_betas(clip: SynthClip, source: str, width: int) -> np.ndarray:
    """The clip's betas cut to the ``width`` a source stores -> (width,).

    Raises ValueError when a dropped coefficient is non-zero (the layout could not carry it).
    """
    betas = np.zeros(width)
    used = min(width, clip.betas.shape[0])
    betas[:used] = clip.betas[:used]
    if np.any(clip.betas[width:] != 0):
        raise ValueError(
            f"{source} clip {clip.name!r}: betas[{width}:] must be 0 ({source} stores {width} betas)"
        )
    return betas


def write_label(root: Path, source: str, written: Sequence[WrittenClip], notes: str) -> None:
    """SYNTHETIC.md (for people) and SYNTHETIC.json (the clip -> native map) at ``root``."""
    lines = [
        f"# {SYNTHETIC_LABEL}",
        "",
        f"This folder imitates the on-disk layout of the {source} release. Every file in it",
        "was generated by the InterAct toolkit (`pipeline.synth.native`); none of it is",
        "captured data, and the body models it refers to are synthetic too.",
        "",
        notes.strip(),
        "",
        "SYNTHETIC.json maps each generated clip to its native name, files, kept frames and",
        "the world -> native frame map used for its body parameters.",
        "",
    ]
    (root / "SYNTHETIC.md").write_text("\n".join(lines))
    # One clip per line: readable, and diffs stay small.
    clips = ",\n  ".join(json.dumps(asdict(w), sort_keys=True) for w in written)
    head = json.dumps({"label": SYNTHETIC_LABEL, "source": source})[:-1]
    (root / "SYNTHETIC.json").write_text(f'{head}, "clips": [\n  {clips}\n]}}\n')
