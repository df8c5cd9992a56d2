"""SYNTHETIC fixtures in the seven sources' native on-disk layouts.

Each module writes a list of :class:`~pipeline.synth.clip.SynthClip` (clean toolkit-world
motion) exactly as ``shared/reference/sources.md`` describes one source's release: file
and folder names, keys, shapes, dtypes, frame rate, body model conventions, world frame,
object conventions and the known quirks. Every source root gets ``SYNTHETIC.md`` and
``SYNTHETIC.json`` (clip -> native name, files, kept frames, world -> native frame).

Independence: this package imports nothing from ``pipeline.sources`` or
``pipeline.geometry``; its frame and rotation conventions are its own (``frames.py``).
"""

from __future__ import annotations

import shutil
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from pipeline.synth.clip import SynthClip
from pipeline.synth.native import behave, chairs, grab, hodome, imhd, intercap, omomo
from pipeline.synth.native.layout import WrittenClip, write_label

# source -> write(clips, objects, body_models_root, out_root) -> list[WrittenClip]
WRITERS: dict[str, Callable[..., list[WrittenClip]]] = {
    "grab": grab.write,
    "behave": behave.write,
    "intercap": intercap.write,
    "chairs": chairs.write,
    "hodome": hodome.write,
    "omomo": omomo.write,
    "imhd": imhd.write,
}
_MODULES = {
    "grab": grab, "behave": behave, "intercap": intercap, "chairs": chairs,
    "hodome": hodome, "omomo": omomo, "imhd": imhd,
}

__all__ = ["WRITERS", "WrittenClip", "write_source"]


def write_source(
    source: str,
    clips: Sequence[SynthClip],
    objects: Mapping[str, object],
    body_models_root: Path,
    out_root: Path,
) -> list[WrittenClip]:
    """Write ``clips`` of ``source`` in its native layout as the folder ``out_root``.

    ``objects`` maps each clip's ``object_name`` to its centred template (a trimesh mesh;
    for CHAIRS a dict part -> mesh in the template frame). ``body_models_root`` holds
    ``smplx/`` and ``smplh/`` model files. The layout is built in a sibling temporary
    folder and renamed into place, so an interrupted run leaves no half-written root.
    Raises FileExistsError if ``out_root`` exists, KeyError for an unknown source.
    """
    if source not in WRITERS:
        raise KeyError(f"unknown source {source!r}: expected one of {sorted(WRITERS)}")
    out_root = Path(out_root)
    if out_root.exists():
        raise FileExistsError(f"{out_root}: exists; write_source writes a fresh source root")
    staging = out_root.with_name(out_root.name + ".partial")
    if staging.exists():
        shutil.rmtree(staging)
    staging.mkdir(parents=True)
    clips = sorted(clips, key=lambda c: c.name)
    written = WRITERS[source](clips, objects, Path(body_models_root), staging)
    write_label(staging, _MODULES[source].SOURCE, written, _MODULES[source].NOTES)
    staging.rename(out_root)
    return written


# Layouts that store no hand pose at all (the reader gets flat hands).
NO_HANDS = ("chairs", "omomo")


def carried(source: str, clip: SynthClip, body_models_root: Path) -> SynthClip:
    """``clip`` reduced to what ``source``'s format can carry: betas beyond the ones it
    stores set to 0, hands projected onto its PCA span (GRAB 24, InterCap 12 components),
    flat hands where it stores none. Writing ``carried(clip)`` loses nothing, so it is the
    truth a reader of that source can be held to."""
    from dataclasses import replace

    import numpy as np

    from pipeline.synth.native import body_model as bm

    module = _MODULES[source]
    betas = np.array(clip.betas, dtype=float, copy=True)
    betas[getattr(module, "N_BETAS", betas.shape[0]):] = 0.0
    left, right = clip.left_hand_pose, clip.right_hand_pose
    if source in NO_HANDS:
        left, right = np.zeros_like(left), np.zeros_like(right)
    elif hasattr(module, "N_COMPS"):
        (_, lfull, _), (_, rfull, _) = bm.clip_hand_pca(body_models_root, clip, module.N_COMPS)
        left, right = lfull.reshape(left.shape), rfull.reshape(right.shape)
    return replace(clip, betas=betas, left_hand_pose=left, right_hand_pose=right)
