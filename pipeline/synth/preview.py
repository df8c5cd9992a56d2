"""A picture of SYNTHETIC clips: body and object at a few frames, one row per clip.

Each panel is drawn by the toolkit's software renderer (`pipeline.render`): the posed
body (the synthetic rig's full surface) and the object mesh over the ground plane y = 0,
seen from the body's front, 40 degrees to its right; matplotlib (Agg) lays the panels
out and writes the titles. The world is y-up.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pipeline.render.camera import Camera, follow_path  # noqa: E402
from pipeline.render.frame import BODY_COLOUR, OBJECT_COLOUR, draw  # noqa: E402
from pipeline.synth.clip import SYNTHETIC_LABEL, SynthClip  # noqa: E402
from pipeline.synth.motion_rig import posed_vertices, rig, rotvec_to_mat  # noqa: E402
from pipeline.synth.objects import object_mesh, object_names  # noqa: E402

SUPPORT_COLOUR = (0.7, 0.7, 0.65)
PANEL_PIXELS = 240


def clip_vertices(clip: SynthClip, body_models_root: str | Path, frames: np.ndarray | None = None) -> np.ndarray:
    """Posed body vertices (F,V,3) of ``clip`` at frame indices ``frames`` (all by default)."""
    body = rig(body_models_root, clip.body_model, clip.gender, clip.betas)
    idx = np.arange(clip.n_frames) if frames is None else np.asarray(frames)
    pose = np.zeros((idx.size, body.n_joints, 3))
    first = body.hand_joints["left"][0]
    pose[:, 0], pose[:, 1:22] = clip.global_orient[idx], clip.body_pose[idx]
    pose[:, first:first + 15], pose[:, first + 15:first + 30] = clip.left_hand_pose[idx], clip.right_hand_pose[idx]
    return posed_vertices(body, pose, clip.transl[idx])


def object_vertices(clip: SynthClip, source: str, frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World vertices (F,O,3) of the clip's object at ``frames``, and its faces (M,3)."""
    mesh = object_mesh(source, clip.object_name)
    rot = rotvec_to_mat(clip.object_rotation[frames])
    return np.einsum("fij,vj->fvi", rot, mesh.vertices) + clip.object_translation[frames, None], np.asarray(mesh.faces)


def _source_of(clip: SynthClip, sources: list[str] | None, k: int) -> str:
    """The source of the ``k``-th clip: given, or the only source with the clip's object."""
    if sources is not None:
        return sources[k]
    from pipeline.synth.motions import SOURCES

    having = [s for s in SOURCES if clip.object_name in object_names(s)]
    if len(having) != 1:
        raise ValueError(f"clip {clip.name}: object {clip.object_name!r} is in sources {having}; pass sources=")
    return having[0]


def render_preview(clips: list[SynthClip], body_models_root: str | Path, out_png: str | Path, frames: int = 4,
                   sources: list[str] | None = None, supports: list | None = None) -> Path:
    """Write a PNG with one row per clip and ``frames`` columns (evenly spread frames).

    ``sources`` names each clip's source (for its object mesh and the title; by default the
    one source whose library has the clip's object); ``supports`` optionally gives per clip the
    static object the clip's object stands on, (name, rotation (3,), translation (3,)) of
    the source's object ``name``, or None. The PNG's metadata carries the SYNTHETIC label.
    """
    out_png = Path(out_png)
    fig = plt.figure(figsize=(3.0 * frames, 3.3 * len(clips) + 0.3))
    rows = np.atleast_1d(fig.subfigures(len(clips), 1))
    for r, (clip, row) in enumerate(zip(clips, rows, strict=True)):
        source = _source_of(clip, sources, r)
        support = None if supports is None else supports[r]
        _render_row(row, clip, source, support, body_models_root, frames)
        row.suptitle(f"SYNTHETIC  {source}/{clip.name}  [{clip.action}]  {clip.text}", fontsize=9, x=0.01,
                     ha="left")
    fig.text(0.5, 0.001, SYNTHETIC_LABEL, fontsize=9, ha="center", va="bottom")
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=80, metadata={"Title": "InterAct synthetic clips (SYNTHETIC)",
                                           "Description": SYNTHETIC_LABEL})
    plt.close(fig)
    return out_png


def _render_row(row, clip: SynthClip, source: str, support, body_models_root, frames: int) -> None:
    body = rig(body_models_root, clip.body_model, clip.gender, clip.betas)
    idx = np.linspace(0, clip.n_frames - 1, frames + 2)[1:-1].round().astype(int)
    verts = clip_vertices(clip, body_models_root, idx)
    obj, obj_faces = object_vertices(clip, source, idx)
    extra = []
    if support is not None:
        name, rot, pos = support
        mesh = object_mesh(source, name)
        extra = [(mesh.vertices @ rotvec_to_mat(np.asarray(rot)).T + pos, np.asarray(mesh.faces), SUPPORT_COLOUR)]
    axes = np.atleast_1d(row.subplots(1, frames))
    row.subplots_adjust(left=0.0, right=1.0, bottom=0.0, top=0.93, wspace=0.0)
    for ax, f, v, o in zip(axes, idx, verts, obj, strict=True):
        pts = np.r_[v, o]
        centre = 0.5 * (pts.min(0) + pts.max(0))
        radius = 0.55 * max(np.ptp(pts, axis=0).max(), 1.0)
        eye, target = follow_path(centre[None], _heading(clip, f), radius, 40.0, fps=1.0)
        camera = Camera(eye=eye[0], target=target[0], width=PANEL_PIXELS, height=PANEL_PIXELS)
        meshes = [(o, obj_faces, OBJECT_COLOUR), (v, body.faces, BODY_COLOUR, True)] + extra
        ax.imshow(draw(meshes, camera), interpolation="antialiased")
        ax.set_axis_off()
        ax.set_title(f"t = {f / clip.fps:.2f} s", fontsize=8, y=0.97)


# the clip of each source shown by the fixture preview (index into fixture_clips)
PREVIEW_PICKS = {"grab": 0, "behave": 0, "intercap": 1, "chairs": 0, "hodome": 2, "omomo": 1, "imhd": 1}


def render_fixture_preview(body_models_root: str | Path, out_png: str | Path, seed: int = 0, frames: int = 5) -> Path:
    """The preview of one fixture clip per source (``PREVIEW_PICKS``), clean, at 30 fps."""
    from pipeline.synth.motions import fixture_clips

    scenes = [fixture_clips(source, seed=seed)[k].sample_scene(30.0, body_models_root)
              for source, k in PREVIEW_PICKS.items()]
    return render_preview([s.clip for s in scenes], body_models_root, out_png, frames=frames,
                          sources=list(PREVIEW_PICKS), supports=[s.support for s in scenes])


def main(argv: list[str] | None = None) -> None:
    """``python -m pipeline.synth.preview BODY_MODELS_ROOT OUT_PNG [--seed N] [--frames N]``."""
    import argparse

    parser = argparse.ArgumentParser(description="Draw one SYNTHETIC fixture clip per source to a PNG.")
    parser.add_argument("body_models_root", type=Path)
    parser.add_argument("out_png", type=Path)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--frames", type=int, default=5)
    args = parser.parse_args(argv)
    print(render_fixture_preview(args.body_models_root, args.out_png, seed=args.seed, frames=args.frames))


def _heading(clip: SynthClip, frame: int) -> float:
    """Heading of the body (rotation of +z about +y) at ``frame``."""
    fwd = rotvec_to_mat(clip.global_orient[frame])[:, 2]
    return float(np.arctan2(fwd[0], fwd[2]))


if __name__ == "__main__":
    main()
