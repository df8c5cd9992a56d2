"""GRAB: ``grab/s<k>/<object>_<intent>[_<n>].npz`` plus ``tools/`` meshes, read as released.

Every npz key is a 0-d pickled object array (read through the restricted unpickler).
120 fps, z-up world, SMPL-X with the subject's own rest mesh
``tools/subject_meshes/<gender>/s<k>.ply`` as ``v_template`` (no betas) and 24 PCA hand
coefficients for a ``flat_hand_mean=False`` layer (the official ``smplx.create`` call).
Objects are the raw ``tools/object_meshes/contact_meshes/<object>.ply`` posed by the
official ``ObjectModel`` as ``verts = v @ rodrigues(global_orient) + transl`` (row vectors):
the rotation acting on column vectors is the transpose.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

from pipeline.sources.base import (
    BodyModels,
    NativeSequence,
    ObjectTemplate,
    SourceError,
    check_array,
    check_frames,
)
from pipeline.sources.common import (
    Z_UP_TO_Y_UP,
    AdapterBase,
    AdapterOptions,
    hands_from_pca,
    mesh_template,
    need,
    positive_number,
    read_mesh,
    read_npz,
    read_templates,
    recentre_pose,
    rotation_matrices,
    template_mean,
    text,
)

GENDERS = ("male", "female")
SEQUENCES = "grab"
OBJECT_MESHES = Path("tools/object_meshes/contact_meshes")
SUBJECT_MESHES = Path("tools/subject_meshes")
_SUBJECT_MESH = re.compile(r"^s\d+\.ply$")


class Options(AdapterOptions):
    flat_hand_mean: bool = False
    """False: the PCA coefficients are relative to the model's mean hand (the official
    GRAB loader builds smplx with the default flat_hand_mean=False); True: to the flat hand."""


@dataclass
class GrabAdapter(AdapterBase):
    options: Options = field(default_factory=Options)
    name: str = "grab"
    world_to_yup: np.ndarray = field(default_factory=lambda: Z_UP_TO_Y_UP.copy())

    def items(self, root: Path) -> list[str]:
        base = Path(root) / SEQUENCES
        return sorted(p.relative_to(root).as_posix() for p in base.glob("*/*.npz"))

    def read(self, root: Path, item: str, models: BodyModels) -> list[NativeSequence]:
        root = Path(root)
        path = root / item
        data = read_npz(path)
        gender = text(path, "gender", need(path, data, "gender"))
        if gender not in GENDERS:
            raise SourceError(path, "gender", "'male' or 'female'", gender)
        subject = text(path, "sbj_id", need(path, data, "sbj_id"))
        if not (root / SUBJECT_MESHES / gender / f"{subject}.ply").is_file():
            raise SourceError(path, "sbj_id", f"a subject with a mesh {SUBJECT_MESHES}/{gender}/<sbj_id>.ply", subject)
        obj = text(path, "obj_name", need(path, data, "obj_name"))
        fps = positive_number(path, "framerate", need(path, data, "framerate"))
        n_comps = int(positive_number(path, "n_comps", need(path, data, "n_comps")))

        params = need(path, need(path, data, "body"), "params", "body")
        transl = check_array(path, "body.params.transl", need(path, params, "transl", "body.params"), (-1, 3))
        n = transl.shape[0]
        check_frames(path, "body.params.transl", n)
        if "n_frames" in data and int(np.asarray(data["n_frames"])) != n:
            raise SourceError(path, "n_frames", f"{n} (the frames of body.params.transl)", int(np.asarray(data["n_frames"])))

        def body(key: str, width: int) -> np.ndarray:
            return check_array(path, f"body.params.{key}", need(path, params, key, "body.params"), (n, width))

        comps_l, mean_l, comps_r, mean_r = models.hand_pca("smplx", gender)
        flat = self.options.flat_hand_mean
        left = hands_from_pca(body("left_hand_pose", n_comps), comps_l, mean_l, flat)
        right = hands_from_pca(body("right_hand_pose", n_comps), comps_r, mean_r, flat)

        obj_params = need(path, need(path, data, "object"), "params", "object")
        obj_orient = check_array(path, "object.params.global_orient",
                                 need(path, obj_params, "global_orient", "object.params"), (n, 3))
        obj_transl = check_array(path, "object.params.transl", need(path, obj_params, "transl", "object.params"), (n, 3))
        mesh = root / OBJECT_MESHES / f"{obj}.ply"
        if not mesh.is_file():
            raise SourceError(path, "obj_name", f"an object with a mesh {OBJECT_MESHES}/<obj_name>.ply", obj)
        centre = template_mean(mesh)
        # row vectors: v @ R == R.T @ v, so the column-vector rotation is R transposed
        applied = np.swapaxes(rotation_matrices(obj_orient), -1, -2)
        rotation, translation = recentre_pose(applied, obj_transl, centre)

        folder = Path(item).parent.name
        return [NativeSequence(
            name=f"{folder}_{Path(item).stem}", subject=subject, object=obj, gender=gender,
            body_model="smplx", fps=fps, file=str(path), betas=np.zeros(0),
            frames={
                "body/transl": transl, "body/global_orient": body("global_orient", 3),
                "body/body_pose": body("body_pose", 63).reshape(n, 21, 3),
                "body/left_hand_pose": left, "body/right_hand_pose": right,
                "object/rotation": rotation, "object/translation": translation,
            },
            extra={"v_template": subject, "n_comps": n_comps, "flat_hand_mean": flat,
                   "vtemp": data["body"].get("vtemp"), "motion_intent": data.get("motion_intent"),
                   "object_mean": centre},
        )]

    def objects(self, root: Path, failed: dict[str, SourceError] | None = None) -> dict[str, ObjectTemplate]:
        return read_templates({p.stem: partial(mesh_template, p)
                               for p in sorted((Path(root) / OBJECT_MESHES).glob("*.ply"))}, failed)

    def subject_templates(self, root: Path) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        for gender in GENDERS:
            for p in sorted((Path(root) / SUBJECT_MESHES / gender).glob("s*.ply")):
                if _SUBJECT_MESH.match(p.name):
                    out[p.stem] = read_mesh(p)[0]
        return out


ADAPTER = GrabAdapter()
