"""The official InterAct processed layout (github.com/wzyabcas/InterAct), for any of its
datasets in place of the raw release's adapter (``sources.<name>.format: interact``).

Layout under ``sources.<name>.root`` (= the official ``data/<dataset>/``; README.md,
"Dataset Download"):

- ``<sequences>/<id>/human.npz``: ``poses`` (T,W) axis-angle, root [:3], body [3:66], then the
  hands; ``trans`` (T,3); ``betas`` (B,) (10 or 16) or, for GRAB, ``vtemp`` (10475,3), the
  subject's rest mesh; ``gender`` (str); where `interact export interact` wrote the file,
  also ``native_name`` and ``subject`` (else the folder name and its first ``_`` token,
  canonicalize_human.py ``_safe_subject_id``). Written by ``process/process_<dataset>.py``
  (e.g. process_behave.py ``human = {'poses', 'betas': betas[0], 'trans', 'gender'}``;
  process_grab.py ``{'poses', 'trans', 'vtemp', 'gender'}``).
- ``<sequences>/<id>/object.npz``: ``angles`` (T,3) axis-angle, ``trans`` (T,3), ``name``
  (str): the object's vertices are ``v @ R(angles).T + trans`` of ``objects/<name>/<name>.obj``
  (process_behave.py mean-centres the mesh it saves; canonicalize_human.py poses
  ``np.matmul(obj_verts, R^T) + trans``). A template that is not centred is re-centred here
  (the translation takes ``R c``), so every template is centred at its vertex mean.
  Multi-part objects (``object_<part>.npz``, ParaHome / ARCTIC) are not read.
- ``<sequences>/<id>/text.txt``: ``\\r``-separated lines ``caption#tokens#0.0#0.0``
  (process_text.py: the natural, changed and shortened descriptions); ``action.txt``: one
  line ``A person <action> the <object>.`` (process_text.py writes the label lower-cased).
  Attached as the sequence's ``text`` (the first, natural caption), ``extra['texts']`` (all
  lines) and its ``action`` (the label, capitalised: ingest's ``source_action`` column,
  which annotate takes as the clip's action where it is one of ``annotate.labels``). ``markers.npy``,
  ``joints.npy``, ``motion.npy`` are derived and not read.

``<sequences>`` is ``sequences`` (the processed world) or ``sequences_canonical``
(canonicalize_human.py: the first frame's root turned to face +z about y, the first pelvis
at the origin, the floor shifted to y = 0). Either way the world is y-up, metres, ground at
y = 0 (process_behave.py turns BEHAVE by -pi about x, process_grab.py GRAB by -pi/2, then
lowers both so the lowest body / object vertex of the first 30 frames is at y = 0):
``world_to_yup`` is the identity. Frame rate 30 fps: process_grab.py keeps every 4th frame
of GRAB's 120, process_behave.py reads BEHAVE's 30 fps release; the files carry no rate
(``options.fps`` overrides it).

Body models per dataset (canonicalize_human.py ``visualize_smpl`` and its dataset switch):
BEHAVE SMPL-H 10 betas through ``smplx.create(use_pca=False)``, whose ``flat_hand_mean``
default is False, so the stored hands are relative to ``hands_mean``; NEURALDOME (HODome)
and IMHD SMPL-H 16 betas and OMOMO SMPL-X 16 betas through human_body_prior's BodyModel,
hands as stored (flat); CHAIRS SMPL-X 10 betas, ``use_pca=False``, relative to the mean;
InterCap SMPL-X 10 betas, 12 PCA coefficients per hand ([66:78], [78:90]) with
``flat_hand_mean=True``; GRAB SMPL-X on ``vtemp``, 24 PCA coefficients per hand ([66:90],
[90:114]), ``flat_hand_mean`` False. Here every hand becomes full 15x3 axis-angle relative
to the flat hand (the contract). The official script loads the 16-beta SMPL-H ``male``
model from ``female/model.npz`` and vice versa for its own floor and centroid; the stored
parameters are read with the gender they name.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np
from pydantic import Field

from pipeline.sources.base import (
    BodyModels,
    NativeSequence,
    ObjectTemplate,
    SourceError,
    check_array,
    check_frames,
)
from pipeline.sources.common import (
    AdapterBase,
    AdapterOptions,
    check_gender,
    hands_from_pca,
    mesh_template,
    need,
    read_npz,
    read_templates,
    recentre_pose,
    rotation_matrices,
    template_mean,
    text,
)

FPS = 30.0
OBJECTS = "objects"
HUMAN, OBJECT, TEXT, ACTION = "human.npz", "object.npz", "text.txt", "action.txt"


@dataclass(frozen=True)
class Convention:
    """How one official dataset's human.npz is posed by the official code."""

    body_model: str                # smplh | smplx
    num_betas: int | None          # None: the subject's ``vtemp`` instead of betas (GRAB)
    hand_pca: int | None           # None: 45 axis-angle values per hand; k: k PCA coefficients
    flat_hand_mean: bool           # False: the hand pose is relative to the model's hands_mean

    @property
    def pose_width(self) -> int:
        """Values per frame of ``poses`` the official loader slices (SMPL-X files may carry
        jaw and eyes beyond them, [156:165])."""
        return 66 + 2 * (45 if self.hand_pca is None else self.hand_pca)


# official dataset name -> its convention (canonicalize_human.py, see the module docstring)
DATASETS = {
    "behave": Convention("smplh", 10, None, False),
    "neuraldome": Convention("smplh", 16, None, True),
    "imhd": Convention("smplh", 16, None, True),
    "chairs": Convention("smplx", 10, None, False),
    "intercap": Convention("smplx", 10, 12, True),
    "omomo": Convention("smplx", 16, None, True),
    "grab": Convention("smplx", None, 24, False),
}
# our source name -> the official dataset folder's name
OFFICIAL_NAMES = {"behave": "behave", "hodome": "neuraldome", "imhd": "imhd", "chairs": "chairs",
                  "intercap": "intercap", "omomo": "omomo", "grab": "grab"}
GENDERS = ("male", "female", "neutral")


class Options(AdapterOptions):
    """Reading choices of the official layout (``sources.<name>.options``)."""

    dataset: str | None = None
    """The official dataset the folder holds (behave, neuraldome, imhd, chairs, intercap,
    omomo, grab); default: the one of the source's name (hodome -> neuraldome)."""
    sequences: str = "sequences"
    """The sequence folder: ``sequences`` or ``sequences_canonical``."""
    fps: float = Field(FPS, gt=0)
    """Frames per second of the files (they do not say; the official processing writes 30)."""


@dataclass
class InterActLayoutAdapter(AdapterBase):
    """Reads one dataset of the official processed layout; see the module docstring."""

    options: Options = field(default_factory=Options)
    name: str = "interact"
    world_to_yup: np.ndarray = field(default_factory=lambda: np.eye(3))

    @property
    def dataset(self) -> str:
        return official_dataset(self.name, self.options.dataset)

    @property
    def convention(self) -> Convention:
        return DATASETS[self.dataset]

    def items(self, root: Path) -> list[str]:
        base = Path(root) / self.options.sequences
        return sorted(p.relative_to(root).as_posix() for p in base.glob("*") if p.is_dir())

    def read(self, root: Path, item: str, models: BodyModels) -> list[NativeSequence]:
        root, folder = Path(root), Path(root) / item
        conv = self.convention
        human_path, object_path = folder / HUMAN, folder / OBJECT
        if not object_path.is_file() and any(folder.glob("object_*.npz")):
            raise SourceError(object_path, "file", "one object.npz (multi-part objects, object_<part>.npz, "
                              "are not read)", "object_*.npz files")
        human, obj = read_npz(human_path), read_npz(object_path)
        poses = check_array(human_path, "poses", need(human_path, human, "poses"), (-1, -1))
        n = poses.shape[0]
        check_frames(human_path, "poses", n)
        if poses.shape[1] < conv.pose_width:
            raise SourceError(human_path, "poses", f"at least {conv.pose_width} values per frame ({self.dataset}: "
                              f"root, 21 body joints, {'45' if conv.hand_pca is None else conv.hand_pca} per hand)",
                              poses.shape[1])
        transl = check_array(human_path, "trans", need(human_path, human, "trans"), (n, 3))
        gender = check_gender(human_path, "gender", need(human_path, human, "gender"), GENDERS)
        # written by `interact export interact` beside the official keys; else from the id
        name = text(human_path, "native_name", human["native_name"]) if "native_name" in human else folder.name
        subject = text(human_path, "subject", human["subject"]) if "subject" in human else _subject(folder.name)
        extra: dict = {"dataset": self.dataset, "layout": self.options.sequences}
        if conv.num_betas is None:
            betas = np.zeros(0)
            check_array(human_path, "vtemp", need(human_path, human, "vtemp"), (-1, 3))
            extra["v_template"] = subject
        else:
            raw = check_array(human_path, "betas", need(human_path, human, "betas"), (-1,))
            if raw.shape[0] not in (10, 16):
                raise SourceError(human_path, "betas", f"10 or 16 values ({self.dataset}: {conv.num_betas})",
                                  raw.shape[0])
            betas = raw[: conv.num_betas]
        left, right = self._hands(human_path, poses, conv, gender, models)

        angles = check_array(object_path, "angles", need(object_path, obj, "angles"), (n, 3))
        obj_trans = check_array(object_path, "trans", need(object_path, obj, "trans"), (n, 3))
        obj_name = text(object_path, "name", need(object_path, obj, "name"))
        mesh = root / OBJECTS / obj_name / f"{obj_name}.obj"
        if not mesh.is_file():
            raise SourceError(object_path, "name", f"an object with a mesh {OBJECTS}/<name>/<name>.obj", obj_name)
        centre = template_mean(mesh)
        rotation, translation = recentre_pose(rotation_matrices(angles), obj_trans, centre)
        extra["object_mean"] = centre
        texts, action = _annotations(folder)
        extra["texts"] = texts
        return [NativeSequence(
            name=name, subject=subject, object=obj_name, gender=gender,
            body_model=conv.body_model, fps=self.options.fps, betas=betas, file=str(human_path),
            text=texts[:1], action=action,
            frames={"body/transl": transl, "body/global_orient": poses[:, :3],
                    "body/body_pose": poses[:, 3:66].reshape(n, 21, 3),
                    "body/left_hand_pose": left, "body/right_hand_pose": right,
                    "object/rotation": rotation, "object/translation": translation},
            extra=extra,
        )]

    def _hands(self, path: Path, poses: np.ndarray, conv: Convention, gender: str, models: BodyModels
               ) -> tuple[np.ndarray, np.ndarray]:
        """(left, right) (T,15,3) relative to the flat hand."""
        comps_l, mean_l, comps_r, mean_r = models.hand_pca(conv.body_model, gender)
        if conv.hand_pca is None:
            left, right = poses[:, 66:111], poses[:, 111:156]
            if not conv.flat_hand_mean:
                left, right = left + mean_l, right + mean_r
            return left.reshape(-1, 15, 3), right.reshape(-1, 15, 3)
        k = conv.hand_pca
        return (hands_from_pca(poses[:, 66:66 + k], comps_l, mean_l, conv.flat_hand_mean),
                hands_from_pca(poses[:, 66 + k:66 + 2 * k], comps_r, mean_r, conv.flat_hand_mean))

    def objects(self, root: Path, failed: dict[str, SourceError] | None = None) -> dict[str, ObjectTemplate]:
        folders = sorted(p for p in (Path(root) / OBJECTS).glob("*") if p.is_dir())
        return read_templates({f.name: partial(mesh_template, f / f"{f.name}.obj") for f in folders}, failed)

    def subject_templates(self, root: Path) -> dict[str, np.ndarray]:
        """GRAB: each subject's ``vtemp`` from its first sequence (by name); others: none."""
        if self.convention.num_betas is not None:
            return {}
        out: dict[str, np.ndarray] = {}
        for item in self.items(root):
            path = Path(root) / item / HUMAN
            human = read_npz(path)
            subject = text(path, "subject", human["subject"]) if "subject" in human else _subject(Path(item).name)
            if subject not in out:
                out[subject] = check_array(path, "vtemp", need(path, human, "vtemp"), (-1, 3))
        return out


def _subject(name: str) -> str:
    """The subject of a sequence id: its first ``_`` token (canonicalize_human.py ``_safe_subject_id``)."""
    return name.split("_", 1)[0]


def _annotations(folder: Path) -> tuple[list[str], str]:
    """(captions of text.txt, the action word of action.txt) where the files exist."""
    texts: list[str] = []
    path = folder / TEXT
    if path.is_file():
        try:
            content = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise SourceError(path, "file", "UTF-8 text", f"{type(exc).__name__}: {exc}") from None
        for line in content.replace("\r\n", "\r").replace("\n", "\r").split("\r"):
            if line.strip():
                caption = line.split("#", 1)[0].strip()
                if not caption:
                    raise SourceError(path, "caption", "'caption#tokens#start#end' lines with a caption", line[:60])
                texts.append(caption)
    action = ""
    path = folder / ACTION
    if path.is_file():
        words = path.read_text(encoding="utf-8").strip().split()
        if len(words) < 3 or words[:2] != ["A", "person"]:
            raise SourceError(path, "action", "'A person <action> the <object>.'", " ".join(words)[:60])
        action = words[2].capitalize()
    return texts, action


ADAPTER = InterActLayoutAdapter()


def layout_adapter(source: str, options: dict | None = None) -> InterActLayoutAdapter:
    """The official-layout adapter reading as ``source`` (``sources.<source>.format: interact``)."""
    from pipeline.sources.common import parse_options

    adapter = InterActLayoutAdapter(parse_options(Options, source, options), name=source)
    official_dataset(source, adapter.options.dataset)  # an unknown one fails here, at params check
    return adapter


def official_dataset(source: str, dataset: str | None) -> str:
    """The official dataset a source reads: ``dataset`` where given, else the source's own."""
    name = dataset or OFFICIAL_NAMES.get(source, source)
    if name not in DATASETS:
        raise ValueError(f"sources.{source}.options.dataset: {name!r} is no official InterAct dataset; "
                         f"expected one of {', '.join(DATASETS)}")
    return name
