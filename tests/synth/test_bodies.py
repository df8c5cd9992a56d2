"""SYNTHETIC body models: loadable and posable by smplx, closed, person-shaped, with a
plausible shape space, coinciding SMPL-H/SMPL-X surfaces and markers on their places.

Run with ``pytest -s`` to see the figures.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import smplx
import torch
import trimesh
from scipy.spatial import ConvexHull, cKDTree
from smplx.vertex_ids import vertex_ids as SMPLX_VERTEX_IDS

from pipeline.body.marker_sets import MARKER_SET_DIR, PACKAGED_MARKER_SETS, load_marker_set
from pipeline.synth import bodies
from pipeline.synth.body_mesh import rest_joints

FAMILIES = ("smplh", "smplx")
GENDERS = ("neutral", "male", "female")
N_VERTICES = {"smplh": 6890, "smplx": 10475}
N_JOINTS = {"smplh": 52, "smplx": 55}
MARKERS_MD = Path(__file__).resolve().parents[3] / "shared" / "reference" / "markers.md"

# The kinematic trees written out by joint name (the real models' trees), independent of
# the index lists in the code under test.
BODY_PARENT = {
    "left_hip": "pelvis", "right_hip": "pelvis", "spine1": "pelvis", "left_knee": "left_hip",
    "right_knee": "right_hip", "spine2": "spine1", "left_ankle": "left_knee",
    "right_ankle": "right_knee", "spine3": "spine2", "left_foot": "left_ankle",
    "right_foot": "right_ankle", "neck": "spine3", "left_collar": "spine3",
    "right_collar": "spine3", "head": "neck", "left_shoulder": "left_collar",
    "right_shoulder": "right_collar", "left_elbow": "left_shoulder",
    "right_elbow": "right_shoulder", "left_wrist": "left_elbow", "right_wrist": "right_elbow",
    "jaw": "head", "left_eye_smplhf": "head", "right_eye_smplhf": "head",
}

# Every loading option is exercised by some gender of each family.
LOAD_CONFIGS = [
    {"num_betas": 10, "use_pca": True, "num_pca_comps": 12, "flat_hand_mean": False},
    {"num_betas": 16, "use_pca": True, "num_pca_comps": 24, "flat_hand_mean": True},
    {"num_betas": 16, "use_pca": False, "flat_hand_mean": False},
    {"num_betas": 10, "use_pca": False, "flat_hand_mean": True},
    {"num_betas": 16, "use_pca": True, "num_pca_comps": 12, "flat_hand_mean": True},
    {"num_betas": 10, "use_pca": True, "num_pca_comps": 24, "flat_hand_mean": False},
]


@pytest.fixture(scope="session")
def model_data(body_models_root) -> dict[tuple[str, str], dict[str, np.ndarray]]:
    out = {}
    for family in FAMILIES:
        for gender in GENDERS:
            # posedirs (all zeros, the bulk of each file) is read only where it is checked
            with np.load(body_models_root / family / f"{family.upper()}_{gender.upper()}.npz") as f:
                out[family, gender] = {k: f[k] for k in f.files if k != "posedirs"}
    return out


@pytest.fixture(scope="session")
def surfaces() -> bodies.SyntheticSurfaces:
    return bodies.synthetic_surfaces()


def create(root: Path, family: str, gender: str = "neutral", **kwargs) -> torch.nn.Module:
    return smplx.create(str(root), model_type=family, gender=gender, ext="npz", **kwargs)


def pose_kwargs(family: str, batch: int, n_betas: int, hand_dim: int, seed: int,
                scale: float = 0.3) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    kw = {
        "betas": 4.0 * torch.rand(batch, n_betas, generator=g) - 2.0,
        "global_orient": scale * torch.randn(batch, 3, generator=g),
        "body_pose": scale * torch.randn(batch, 63, generator=g),
        "left_hand_pose": scale * torch.randn(batch, hand_dim, generator=g),
        "right_hand_pose": scale * torch.randn(batch, hand_dim, generator=g),
        "transl": torch.randn(batch, 3, generator=g),
    }
    if family == "smplx":
        kw.update(jaw_pose=torch.zeros(batch, 3), leye_pose=torch.zeros(batch, 3),
                  reye_pose=torch.zeros(batch, 3), expression=torch.zeros(batch, 10))
    return kw


def shaped(data: dict[str, np.ndarray], betas: np.ndarray) -> np.ndarray:
    """Rest-pose vertices (V,3) for betas (B,): pose correctives are zero, so this is what
    smplx gives at zero pose."""
    return data["v_template"] + data["shapedirs"][:, :, : len(betas)] @ betas


def joint_index(data: dict[str, np.ndarray]) -> dict[str, int]:
    return {str(n): k for k, n in enumerate(data["joint_names"])}


def test_files_are_labelled_synthetic(body_models_root, model_data):
    readme = (body_models_root / "SYNTHETIC.md").read_text()
    assert "SYNTHETIC" in readme and "NOT the SMPL-H or SMPL-X models" in readme
    for (family, gender), data in model_data.items():
        assert "SYNTHETIC" in str(data["SYNTHETIC"]), f"{family}/{gender} lacks the SYNTHETIC label"
        assert str(data["gender"]) == gender


@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("gender", GENDERS)
def test_loads_and_poses_in_smplx(body_models_root, family, gender):
    for k, config in enumerate(LOAD_CONFIGS[2 * GENDERS.index(gender): 2 * GENDERS.index(gender) + 2]):
        model = create(body_models_root, family, gender, **config)
        # smplx 0.1.28 caps SMPL-H at 10 betas unless the file has 300 shape directions, as
        # for the real 16-beta SMPL-H (smplx issue #109); SMPL-X gives what is asked
        expected_betas = 10 if family == "smplh" else config["num_betas"]
        assert model.num_betas == expected_betas
        hand_dim = config["num_pca_comps"] if config["use_pca"] else 45
        kw = pose_kwargs(family, 4, model.num_betas, hand_dim, seed=k)
        out = model(**kw)
        assert out.vertices.shape == (4, N_VERTICES[family], 3)
        assert torch.isfinite(out.vertices).all() and torch.isfinite(out.joints).all()
        assert out.joints.shape[1] >= N_JOINTS[family]
        # joints follow the translation: the posed pelvis is the rest pelvis moved by transl
        still = {k: torch.zeros_like(t) if k not in ("betas", "transl") else t for k, t in kw.items()}
        rest = model(**{**still, "transl": torch.zeros_like(kw["transl"])}).joints[:, 0]
        assert torch.allclose(out.joints[:, 0] - kw["transl"], rest, atol=1e-5)


@pytest.mark.parametrize("family", FAMILIES)
def test_counts_trees_and_rig_arrays(body_models_root, model_data, family):
    data = model_data[family, "neutral"]
    n_v, n_j = N_VERTICES[family], N_JOINTS[family]
    names = [str(n) for n in data["joint_names"]]
    assert data["v_template"].shape == (n_v, 3)
    assert data["f"].min() == 0 and data["f"].max() == n_v - 1
    assert len(names) == n_j
    parents = data["kintree_table"][0].astype(np.int64)
    for j, name in enumerate(names[1:], start=1):
        finger = re.fullmatch(r"(left|right)_(index|middle|ring|pinky|thumb)([123])", name)
        if finger:
            side, digit, level = finger.groups()
            expected = f"{side}_wrist" if level == "1" else f"{side}_{digit}{int(level) - 1}"
        else:
            expected = BODY_PARENT[name]
        assert names[parents[j]] == expected, f"parent of {name}"
    with np.load(body_models_root / family / f"{family.upper()}_NEUTRAL.npz") as f:
        posedirs = f["posedirs"]
    assert posedirs.shape == (n_v, 3, 9 * (n_j - 1)) and not posedirs.any()
    n_shape = 16 if family == "smplh" else 400
    assert data["shapedirs"].shape == (n_v, 3, n_shape)
    w = data["weights"]
    assert w.shape == (n_v, n_j) and (w >= 0).all() and np.allclose(w.sum(axis=1), 1.0)
    reg = data["J_regressor"]
    assert (reg >= 0).all() and np.allclose(reg.sum(axis=1), 1.0)
    intended = np.array([rest_joints()[n] for n in names])
    err = np.abs(reg @ data["v_template"] - intended).max()
    print(f"\n{family}: max influences per vertex {int((w > 0).sum(axis=1).max())}, "
          f"regressor vertices per joint {int((reg > 0).sum(axis=1).min())}-"
          f"{int((reg > 0).sum(axis=1).max())}, joint reproduction error {err:.1e} m")
    assert (w > 0).sum(axis=1).max() <= 5
    assert err < 1e-5


@pytest.mark.parametrize("family", FAMILIES)
def test_surface_is_closed_and_person_sized(model_data, family):
    data = model_data[family, "neutral"]
    mesh = trimesh.Trimesh(data["v_template"], data["f"], process=False)
    angles = np.degrees(mesh.face_angles.min(axis=1))
    print(f"\n{family}: watertight {mesh.is_watertight}, euler {mesh.euler_number}, volume "
          f"{1000 * mesh.volume:.1f} l, area {mesh.area:.2f} m2, edges "
          f"{1000 * mesh.edges_unique_length.min():.1f}-{1000 * mesh.edges_unique_length.max():.1f} mm, "
          f"triangles under 10 deg {(angles < 10).sum()} of {len(angles)}")
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.euler_number == 2  # one closed genus-0 surface
    assert 0.04 < mesh.volume < 0.1  # 40-100 litres: a person, not a box
    assert mesh.area_faces.min() > 0


@pytest.mark.parametrize("family", FAMILIES)
def test_height_and_girth_follow_beta0_and_beta1(model_data, family):
    sweep = np.linspace(-2.0, 2.0, 9)
    for gender in GENDERS:
        data = model_data[family, gender]
        spine1 = joint_index(data)["spine1"]
        heights, waists = [], []
        for b in sweep:
            v = shaped(data, np.array([b, 0.0]))
            heights.append(v[:, 1].max() - v[:, 1].min())
            v = shaped(data, np.array([0.0, b]))
            waist_y = (data["J_regressor"][spine1] @ v)[1]
            ring = v[np.abs(v[:, 1] - waist_y) < 0.015][:, [0, 2]]
            waists.append(ConvexHull(ring).area)  # the perimeter, in 2-D
        heights, waists = np.array(heights), np.array(waists)
        print(f"\n{family}/{gender}: height {heights.min():.3f}-{heights.max():.3f} m over beta0 in [-2, 2]; "
              f"waist {100 * waists.min():.0f}-{100 * waists.max():.0f} cm over beta1 in [-2, 2]")
        assert 1.5 <= heights.min() and heights.max() <= 1.95
        assert np.all(np.diff(heights) > 0) and np.all(np.diff(waists) > 0)


def test_genders_differ_plausibly(model_data):
    for family in FAMILIES:
        fig = {}
        for gender in GENDERS:
            data = model_data[family, gender]
            v, jx = data["v_template"], joint_index(data)
            joints = data["J_regressor"] @ v
            hips = v[np.abs(v[:, 1] - joints[jx["left_hip"], 1]) < 0.02]
            hips = hips[np.abs(hips[:, 0]) < 0.25]  # the pelvis, not the hands
            fig[gender] = (v[:, 1].max() - v[:, 1].min(),
                           np.linalg.norm(joints[jx["left_shoulder"]] - joints[jx["right_shoulder"]]),
                           np.ptp(hips[:, 0]))
            print(f"\n{family}/{gender}: height {fig[gender][0]:.3f} m, shoulder joints "
                  f"{100 * fig[gender][1]:.1f} cm apart, hip width {100 * fig[gender][2]:.1f} cm")
        assert fig["male"][0] > fig["neutral"][0] > fig["female"][0]
        assert fig["male"][1] > fig["female"][1]
        assert fig["female"][2] / fig["female"][1] > fig["male"][2] / fig["male"][1]


def test_smplh_and_smplx_coincide(body_models_root, model_data):
    h, x = model_data["smplh", "neutral"], model_data["smplx", "neutral"]
    shared = [joint_index(x)[str(n)] for n in h["joint_names"]]
    rng = np.random.default_rng(0)
    rest_d, joint_d = [], []
    for _ in range(8):
        betas = rng.uniform(-2, 2, 16)
        vh, vx = shaped(h, betas), shaped(x, betas)
        rest_d.append(cKDTree(vx).query(vh)[0])
        joint_d.append(np.abs(h["J_regressor"] @ vh - (x["J_regressor"] @ vx)[shared]).max())
    rest_d = np.concatenate(rest_d)
    # every SMPL-X vertex lies on the SMPL-H surface
    mesh_h = trimesh.Trimesh(h["v_template"], h["f"], process=False)
    _, off_surface, _ = trimesh.proximity.closest_point(mesh_h, x["v_template"][::7])
    model_h = create(body_models_root, "smplh", use_pca=False, flat_hand_mean=True)
    model_x = create(body_models_root, "smplx", use_pca=False, flat_hand_mean=True)
    kw = pose_kwargs("smplx", 16, 10, 45, seed=1)
    posed_x = model_x(**kw).vertices.detach().numpy()
    kw = {k: v for k, v in kw.items() if k not in ("jaw_pose", "leye_pose", "reye_pose", "expression")}
    posed_h = model_h(**kw).vertices.detach().numpy()
    posed_d = np.concatenate([cKDTree(posed_x[b]).query(posed_h[b])[0] for b in range(len(posed_h))])
    print(f"\nSMPL-H vertex to nearest SMPL-X vertex: rest (8 random betas) mean {rest_d.mean():.1e} max "
          f"{rest_d.max():.1e} m; posed (16 random poses and betas) mean {1000 * posed_d.mean():.2f} "
          f"p99 {1000 * np.percentile(posed_d, 99):.2f} max {1000 * posed_d.max():.2f} mm; SMPL-X vertex "
          f"to SMPL-H surface max {off_surface.max():.1e} m; shared joints differ by {max(joint_d):.1e} m")
    assert rest_d.max() < 1e-6 and off_surface.max() < 1e-6 and max(joint_d) < 1e-6
    assert np.percentile(posed_d, 99) < 0.002 and posed_d.max() < 0.01


SYNTHETIC_SETS = ("synthetic_smplh", "synthetic_smplx")


def test_marker_files_agree(body_models_root, surfaces):
    """The sets written with the models are the procedure's ids on the surfaces of this very
    run. Guards the packaged sets of old: picked on another machine's surfaces (mesh booleans
    differ in the last bits between machines), 65 of their 77 SMPL-H ids were other vertices
    here, shoulder markers 0.66 m from the shoulder joint (tests/stages/test_fixture_markers.py)."""
    sets = {name: load_marker_set(name, body_models_root) for name in (*PACKAGED_MARKER_SETS, *SYNTHETIC_SETS)}
    for name, m in sets.items():
        assert m.names == sets["smplh"].names, name
        assert {k: v.tolist() for k, v in m.roles.items()} == bodies.MARKER_ROLES, name
    assert sets["synthetic_smplh"].ids.max() < N_VERTICES["smplh"]
    assert sets["synthetic_smplx"].ids.max() < N_VERTICES["smplx"]
    assert (sets["smplh"].ids != sets["synthetic_smplh"].ids).sum() > 50  # own ids, not the real ones
    docs = bodies.marker_documents(surfaces)
    for name in SYNTHETIC_SETS:
        assert (body_models_root / f"{name}.json").is_file()
        assert docs[name]["ids"] == sets[name].ids.tolist(), name


def test_synthetic_sets_are_not_packaged(tmp_path):
    """Only the published sets ship; a synthetic set is found in the body-models folder or
    not at all, with a message that says who writes it."""
    assert sorted(p.stem for p in MARKER_SET_DIR.glob("*.json")) == sorted(PACKAGED_MARKER_SETS)
    with pytest.raises(ValueError, match="no body-models folder"):
        load_marker_set("synthetic_smplx")
    with pytest.raises(ValueError, match=r"synthetic_smplx\.json does not exist.*interact synth-bodies"):
        load_marker_set("synthetic_smplx", tmp_path)


@pytest.mark.skipif(not MARKERS_MD.is_file(), reason="../shared/reference/markers.md is absent")
def test_published_ids_match_reference():
    blocks = re.findall(r"```\n(.*?)```", MARKERS_MD.read_text(), re.S)
    for family, block in zip(("smplh", "smplx"), blocks[:2], strict=True):
        assert load_marker_set(family).ids.tolist() == [int(i) for i in re.findall(r"\d+", block)]


@pytest.mark.parametrize("family", FAMILIES)
def test_markers_sit_on_their_body_parts(body_models_root, model_data, family):
    data = model_data[family, "neutral"]
    markers = load_marker_set(f"synthetic_{family}", body_models_root)
    v, w, jx = data["v_template"], data["weights"], joint_index(data)
    names = [str(n) for n in data["joint_names"]]
    joints = data["J_regressor"] @ v
    dominant = [names[j] for j in np.argmax(w[markers.ids], axis=1)]
    for k, place in enumerate(bodies.marker_places()):
        owner = "head" if dominant[k] == "jaw" else dominant[k]
        assert owner in place.joints, f"marker {k} {place.label} is moved by {dominant[k]}"
        x = v[markers.ids[k], 0]
        side = place.label[0] if place.label not in ("C7", "CLAV", "STRN", "T10") else "C"
        assert {"L": x > 0.01, "R": x < -0.01, "C": abs(x) < 0.02}[side], f"{place.label} at x = {x:.3f}"
    # fingertips: the vertex of the distal phalanx farthest from the wrist
    for side in ("right", "left"):
        for k, finger in zip(markers.roles[f"{side}_fingertips"], ("thumb", "index", "middle", "ring", "pinky"),
                             strict=True):
            segment = np.flatnonzero(np.argmax(w, axis=1) == jx[f"{side}_{finger}3"])
            reach = np.linalg.norm(v[segment] - joints[jx[f"{side}_wrist"]], axis=1)
            tip = markers.ids[k]
            assert tip in segment and reach.max() - np.linalg.norm(v[tip] - joints[jx[f"{side}_wrist"]]) < 1e-9
    # feet: contact markers on a sole, heel or toes (below the ankle joint) of their own side;
    # the lower-limb feature markers on their own leg, below the hip
    for k in markers.roles["foot_contact"]:
        side = "left" if v[markers.ids[k], 0] > 0 else "right"
        assert markers.names[k][0] == side[0].upper()
        assert v[markers.ids[k], 1] < joints[jx[f"{side}_ankle"], 1]
    for side in ("left", "right"):
        chain = {f"{side}_{j}" for j in ("hip", "knee", "ankle", "foot")}
        for k in markers.roles[f"{side}_foot"]:
            assert np.sign(v[markers.ids[k], 0]) == (1 if side == "left" else -1)
            assert v[markers.ids[k], 1] < joints[jx[f"{side}_hip"], 1]
            assert dominant[k] in chain


def test_smplh_and_smplx_markers_coincide(body_models_root, model_data):
    h, x = model_data["smplh", "neutral"], model_data["smplx", "neutral"]
    ids_h = load_marker_set("synthetic_smplh", body_models_root).ids
    ids_x = load_marker_set("synthetic_smplx", body_models_root).ids
    rng = np.random.default_rng(2)
    rest = max(np.abs(shaped(h, b)[ids_h] - shaped(x, b)[ids_x]).max() for b in rng.uniform(-2, 2, (8, 16)))
    model_h = create(body_models_root, "smplh", use_pca=False, flat_hand_mean=True)
    model_x = create(body_models_root, "smplx", use_pca=False, flat_hand_mean=True)
    kw = pose_kwargs("smplx", 64, 10, 45, seed=3, scale=0.4)
    posed_x = model_x(**kw).vertices.detach().numpy()[:, ids_x]
    kw = {k: v for k, v in kw.items() if k not in ("jaw_pose", "leye_pose", "reye_pose", "expression")}
    posed_h = model_h(**kw).vertices.detach().numpy()[:, ids_h]
    err = np.linalg.norm(posed_h - posed_x, axis=-1)
    print(f"\nSMPL-H vs SMPL-X marker k: rest max {rest:.1e} m; 64 random poses: mean "
          f"{1000 * err.mean():.3f} mm, max {1000 * err.max():.3f} mm (the paper reports < 10 mm)")
    assert rest < 1e-6 and err.max() < 0.01


@pytest.mark.parametrize("family", FAMILIES)
def test_smplx_keypoint_ids_are_anatomical(body_models_root, model_data, family):
    data = model_data[family, "neutral"]
    v = data["v_template"]
    ids = SMPLX_VERTEX_IDS[family]
    head = v[:, 1] > 0.55
    assert ids["nose"] == np.flatnonzero(head)[np.argmax(v[head, 2])]
    for side, sign in (("l", 1), ("r", -1)):
        assert sign * v[ids[f"{side}ear"], 0] == (sign * v[head, 0]).max()
        big = side.upper()
        assert v[ids[f"{big}Heel"], 2] < v[ids[f"{big}BigToe"], 2] - 0.2
        assert v[ids[f"{big}BigToe"], 1] < -0.9 and v[ids[f"{big}Heel"], 1] < -0.9
    tips = load_marker_set(f"synthetic_{family}", body_models_root)
    assert [ids[f"r{f}"] for f in ("thumb", "index", "middle", "ring", "pinky")] == \
        tips.ids[tips.roles["right_fingertips"]].tolist()


def test_hand_pca(body_models_root, model_data):
    for family in FAMILIES:
        data = model_data[family, "neutral"]
        for side in "lr":
            c = data[f"hands_components{side}"]
            assert c.shape == (45, 45) and np.allclose(c @ c.T, np.eye(45), atol=1e-10)
        mirror = np.tile([1.0, -1.0, -1.0], 15)
        assert np.allclose(data["hands_componentsl"], data["hands_componentsr"] * mirror)
        assert np.allclose(data["hands_meanl"], data["hands_meanr"] * mirror)
        assert np.linalg.norm(data["hands_meanr"]) > 0.5
    data = model_data["smplx", "neutral"]
    # a full hand pose converts to 45 PCA coefficients of the non-flat model exactly
    full = create(body_models_root, "smplx", use_pca=False, flat_hand_mean=True)
    pca = create(body_models_root, "smplx", use_pca=True, num_pca_comps=45, flat_hand_mean=False)
    theta = 0.4 * torch.randn(1, 45, generator=torch.Generator().manual_seed(4), dtype=torch.float64)
    coeffs = {s: (theta.numpy() - data[f"hands_mean{s}"]) @ data[f"hands_components{s}"].T for s in "lr"}
    v_full = full(left_hand_pose=theta.float(), right_hand_pose=theta.float()).vertices
    v_pca = pca(left_hand_pose=torch.tensor(coeffs["l"]).float(),
                right_hand_pose=torch.tensor(coeffs["r"]).float()).vertices
    assert torch.allclose(v_full, v_pca, atol=1e-5)
    # the first 24 components hold every finger flexion: a pure curl needs nothing beyond them
    c = data["hands_componentsr"]
    curl = c[0] * 1.3 + c[3] * 0.4 - c[4] * 0.2
    assert np.abs((curl @ c.T)[24:]).max() < 1e-12
    # the relaxed mean curls the fingertips towards the palm (palms face down at rest)
    relaxed = create(body_models_root, "smplx", use_pca=True, num_pca_comps=12, flat_hand_mean=False)
    tips = load_marker_set("synthetic_smplx", body_models_root)
    tip_ids = tips.ids[np.concatenate([tips.roles["right_fingertips"], tips.roles["left_fingertips"]])]
    drop = (full().vertices - relaxed().vertices)[0, tip_ids, 1].detach().numpy()
    print(f"\nrelaxed hand mean lowers the fingertips by {1000 * drop.min():.0f}-{1000 * drop.max():.0f} mm")
    assert (drop > 0.003).all()


def test_face_landmarks_and_expressions(body_models_root, model_data):
    model = create(body_models_root, "smplx", use_face_contour=True, num_expression_coeffs=10)
    out = model(expression=torch.zeros(1, 10), jaw_pose=torch.tensor([[0.3, 0.0, 0.0]]))
    head = out.joints[0, 15]
    landmarks = out.joints[0, 55 + 21:]
    assert landmarks.shape == (51 + 17, 3)
    assert (landmarks[:51, 2] > head[2] + 0.05).all()  # on the face, in front of the head joint
    data = model_data["smplx", "neutral"]
    expr = data["shapedirs"][:, :, 300:310]
    moved = np.linalg.norm(expr, axis=1).max(axis=1) > 1e-6
    v = data["v_template"]
    assert moved.any() and (v[moved, 1] > 0.5).all() and (v[moved, 2] > 0.02).all()
    assert not data["shapedirs"][:, :, 310:].any()


def test_writing_is_deterministic(tmp_path, body_models_root):
    written = bodies.write_body_models(tmp_path)
    for key, path in written.items():
        again = path.read_bytes()
        first = (body_models_root / path.relative_to(tmp_path)).read_bytes()
        assert again == first, f"{key}: a second write differs from the first"
