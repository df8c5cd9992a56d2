"""`pipeline.sources.interact_layout`: files laid out as the official InterAct processing
writes them (process/process_behave.py, process_grab.py, canonicalize_human.py, process_text.py:
np.savez of ``poses``/``betas`` or ``vtemp``/``trans``/``gender`` and ``angles``/``trans``/``name``,
``\\r``-separated text lines), posed the way the official code poses them (smplx.create with its
per-dataset hand settings) against our forward pass of what the adapter reads."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import smplx
import torch
import trimesh
from scipy.spatial.transform import Rotation

from pipeline.body.forward import body_vertices
from pipeline.body.models import body_layer, find_model_file
from pipeline.motion.world import frame_object_vertices
from pipeline.sources.base import SourceError
from pipeline.sources.interact_layout import (
    ADAPTER,
    DATASETS,
    InterActLayoutAdapter,
    Options,
    layout_adapter,
)

N = 6
SMPLX_V = 10475


def _official_human(dataset: str, rng: np.random.Generator) -> dict:
    """human.npz arrays as the official processing of ``dataset`` saves them."""
    width = {"behave": 156, "neuraldome": 156, "chairs": 165, "intercap": 90, "grab": 114}[dataset]
    poses = rng.normal(0.0, 0.3, (N, width))
    human = {"poses": poses, "trans": rng.normal(0.0, 0.2, (N, 3)) + [0.0, 0.9, 0.0],
             "gender": "female" if dataset == "chairs" else "male"}
    if dataset == "grab":
        human["vtemp"] = None  # filled from the model by the caller
    else:
        human["betas"] = rng.normal(0.0, 1.0, 16 if dataset == "neuraldome" else 10)
    return human


def _write_sequence(root: Path, seq: str, human: dict, obj_name: str, rng: np.random.Generator,
                    centred: bool = True) -> None:
    folder = root / "sequences" / seq
    folder.mkdir(parents=True)
    np.savez(folder / "human.npz", **human)
    np.savez(folder / "object.npz", angles=rng.normal(0.0, 0.5, (N, 3)), trans=rng.normal(0.0, 0.3, (N, 3)),
             name=obj_name)
    mesh_dir = root / "objects" / obj_name
    if not mesh_dir.exists():
        mesh_dir.mkdir(parents=True)
        mesh = trimesh.creation.box(extents=(0.3, 0.2, 0.5))
        mesh.vertices = mesh.vertices - mesh.vertices.mean(0) + (0 if centred else np.array([0.2, -0.1, 0.4]))
        mesh.export(mesh_dir / f"{obj_name}.obj")
    (folder / "text.txt").write_text(
        "a person lifts the box#a/DET person/NOUN lift/VERB the/DET box/NOUN#0.0#0.0\r"
        "someone raises the box#someone/PRON raise/VERB the/DET box/NOUN#0.0#0.0\r"
        "lift box#lift/VERB box/NOUN#0.0#0.0")
    (folder / "action.txt").write_text(f"A person lift the {obj_name}.")


def _official_vertices(body_models_root: Path, dataset: str, human: dict) -> np.ndarray:
    """The body as canonicalize_human.py's visualize_smpl / visualize_grab poses it."""
    p = {k: torch.as_tensor(np.asarray(v), dtype=torch.float32) for k, v in human.items()
         if k in ("poses", "trans", "betas", "vtemp")}
    poses = p["poses"]
    family = "smplh" if dataset in ("behave", "neuraldome") else "smplx"
    path = str(find_model_file(body_models_root, family, human["gender"]))
    if dataset == "neuraldome":  # human_body_prior's BodyModel: flat hands, 16 betas (our layer pads them)
        layer = body_layer(body_models_root, "smplh", human["gender"], num_betas=16)
        kwargs = dict(left_hand_pose=poses[:, 66:111], right_hand_pose=poses[:, 111:156],
                      betas=p["betas"][None].expand(N, -1))
    elif dataset == "intercap":
        layer = smplx.create(path, model_type="smplx", gender=human["gender"], num_pca_comps=12, use_pca=True,
                             flat_hand_mean=True, ext="npz")
        kwargs = dict(left_hand_pose=poses[:, 66:78], right_hand_pose=poses[:, 78:90],
                      betas=p["betas"][None].expand(N, -1))
    elif dataset == "grab":
        layer = smplx.create(path, model_type="smplx", gender=human["gender"], num_pca_comps=24,
                             v_template=p["vtemp"], batch_size=N, ext="npz")
        kwargs = dict(left_hand_pose=poses[:, 66:90], right_hand_pose=poses[:, 90:114])
    else:  # behave (SMPL-H), chairs (SMPL-X): smplx.create(use_pca=False), flat_hand_mean left at False
        layer = smplx.create(path, model_type=family, gender=human["gender"], use_pca=False, ext="npz")
        kwargs = dict(left_hand_pose=poses[:, 66:111], right_hand_pose=poses[:, 111:156],
                      betas=p["betas"][None].expand(N, -1))
    if family == "smplx":
        kwargs.update(jaw_pose=torch.zeros(N, 3), leye_pose=torch.zeros(N, 3), reye_pose=torch.zeros(N, 3),
                      expression=torch.zeros(N, 10))
    with torch.no_grad():
        out = layer(body_pose=poses[:, 3:66], global_orient=poses[:, :3], transl=p["trans"], **kwargs)
    return out.vertices.double().numpy()


@pytest.mark.parametrize("dataset", ["behave", "neuraldome", "chairs", "intercap", "grab"])
def test_adapter_reproduces_the_official_posing(dataset, body_models_root, body_models, tmp_path):
    rng = np.random.default_rng(sorted(DATASETS).index(dataset))
    human = _official_human(dataset, rng)
    if dataset == "chairs":  # SMPL-X files with jaw and eyes beyond the hands: zeroed here, not read
        human["poses"][:, 156:] = 0.0
    if dataset == "grab":
        human["vtemp"] = body_layer(body_models_root, "smplx", "male").v_template.numpy() * 1.05
    seq = "s1_box_lift_0" if dataset == "grab" else "Sub01_box_lift_0"
    _write_sequence(tmp_path, seq, human, "box", rng, centred=dataset != "grab")
    adapter = layout_adapter(dataset)
    assert adapter.items(tmp_path) == [f"sequences/{seq}"]
    [native] = adapter.read(tmp_path, f"sequences/{seq}", body_models)
    assert (native.fps, native.subject, native.object, native.gender) == (30.0, seq.split("_")[0], "box",
                                                                           human["gender"])
    assert native.text == ["a person lifts the box"]
    assert native.extra["texts"] == ["a person lifts the box", "someone raises the box", "lift box"]
    assert native.action == "Lift"

    template = None
    if dataset == "grab":
        subjects = adapter.subject_templates(tmp_path)
        assert list(subjects) == ["s1"] and np.allclose(subjects["s1"], human["vtemp"])
        template = subjects["s1"]
        assert native.extra["v_template"] == "s1" and native.betas.shape == (0,)
    family = native.body_model
    num_betas = max(native.betas.shape[0], 10)
    layer = body_layer(body_models_root, family, native.gender, num_betas=num_betas, v_template=template,
                       dtype=torch.float64)
    betas = np.zeros(num_betas)
    betas[: native.betas.shape[0]] = native.betas
    ours = body_vertices(layer, native.frames, betas)
    official = _official_vertices(body_models_root, dataset, human)
    assert np.abs(ours - official).max() < 1e-4

    # the object: the official v @ R^T + trans of the mesh file, vs the centred template posed
    obj = np.load(tmp_path / "sequences" / seq / "object.npz")
    mesh = trimesh.load(tmp_path / "objects" / "box" / "box.obj", force="mesh", process=False)
    official_obj = np.einsum("tij,vj->tvi", Rotation.from_rotvec(obj["angles"]).as_matrix(), mesh.vertices) \
        + obj["trans"][:, None]
    templates = adapter.objects(tmp_path)
    assert np.abs(templates["box"].vertices.mean(0)).max() < 1e-9
    ours_obj = frame_object_vertices(templates["box"].vertices, native.frames)
    assert np.abs(ours_obj - official_obj).max() < 1e-9


def test_hands_relative_to_the_mean_matter(body_models_root, body_models, tmp_path):
    """BEHAVE's stored hands are relative to hands_mean: reading them as flat would be wrong."""
    rng = np.random.default_rng(3)
    human = _official_human("behave", rng)
    _write_sequence(tmp_path, "Sub01_box_0", human, "box", rng)
    [native] = layout_adapter("behave").read(tmp_path, "sequences/Sub01_box_0", body_models)
    [as_flat] = layout_adapter("behave", {"dataset": "neuraldome"}).read(tmp_path, "sequences/Sub01_box_0",
                                                                         body_models)
    assert np.abs(native.frames["body/left_hand_pose"] - as_flat.frames["body/left_hand_pose"]).max() > 0.1


def test_canonical_folder_option(body_models, tmp_path):
    rng = np.random.default_rng(4)
    human = _official_human("behave", rng)
    _write_sequence(tmp_path, "Sub01_box_0", human, "box", rng)
    (tmp_path / "sequences").rename(tmp_path / "sequences_canonical")
    adapter = layout_adapter("behave", {"sequences": "sequences_canonical"})
    assert adapter.items(tmp_path) == ["sequences_canonical/Sub01_box_0"]
    assert adapter.read(tmp_path, adapter.items(tmp_path)[0], body_models)[0].extra["layout"] == "sequences_canonical"


def test_bad_files_are_named(body_models, tmp_path):
    rng = np.random.default_rng(5)
    human = _official_human("behave", rng)
    _write_sequence(tmp_path, "Sub01_box_0", human, "box", rng)
    adapter = layout_adapter("behave")
    folder = tmp_path / "sequences" / "Sub01_box_0"

    bad = dict(human, poses=human["poses"][:, :100])
    np.savez(folder / "human.npz", **bad)
    with pytest.raises(SourceError, match=r"human.npz: field 'poses': expected at least 156 values"):
        adapter.read(tmp_path, "sequences/Sub01_box_0", body_models)

    np.savez(folder / "human.npz", **{k: v for k, v in human.items() if k != "trans"})
    with pytest.raises(SourceError, match=r"human.npz: field 'trans': expected present"):
        adapter.read(tmp_path, "sequences/Sub01_box_0", body_models)

    np.savez(folder / "human.npz", **human)
    np.savez(folder / "object.npz", angles=np.zeros((N, 3)), trans=np.zeros((N, 3)), name="chair")
    with pytest.raises(SourceError, match=r"object.npz: field 'name': expected an object with a mesh"):
        adapter.read(tmp_path, "sequences/Sub01_box_0", body_models)

    (folder / "object.npz").unlink()
    with pytest.raises(SourceError, match=r"object.npz: field 'file': expected an existing file"):
        adapter.read(tmp_path, "sequences/Sub01_box_0", body_models)
    np.savez(folder / "object_base.npz", angles=np.zeros((N, 3)), trans=np.zeros((N, 3)), name="box_base")
    with pytest.raises(SourceError, match=r"multi-part objects"):
        adapter.read(tmp_path, "sequences/Sub01_box_0", body_models)

    (folder / "action.txt").write_text("lifting")
    np.savez(folder / "object.npz", angles=np.zeros((N, 3)), trans=np.zeros((N, 3)), name="box")
    with pytest.raises(SourceError, match=r"action.txt: field 'action'"):
        adapter.read(tmp_path, "sequences/Sub01_box_0", body_models)


def test_options_are_checked():
    with pytest.raises(ValueError, match="no official InterAct dataset"):
        layout_adapter("mysource")
    with pytest.raises(ValueError, match="sources.behave.options.fps"):
        layout_adapter("behave", {"fps": 0})
    assert layout_adapter("hodome").dataset == "neuraldome"
    assert layout_adapter("mine", {"dataset": "imhd"}).convention.num_betas == 16
    assert isinstance(ADAPTER, InterActLayoutAdapter) and Options().sequences == "sequences"
