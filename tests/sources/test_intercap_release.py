"""InterCap as the release lays it out, written here from the official code (not through
the fixture writers in pipeline/synth/native).

The layout: ``Res/<sub>/<obj>/Seg_<k>/res.pkl`` and no template folder; each segment has
``Mesh/%05d_second_obj.ply`` for every frame. What the files hold follows InterCap's
fitting code (YinghaoHuang91/InterCap, ``prox_second/prox/fit_single_frame.py``): the result
is ``pickle.dump(result, protocol=2)`` of a dict with ``camera_*`` parameters, the SMPL-X
parameters (``betas`` (T,10), ``transl``, ``global_orient``, ``jaw_pose``, ``leye_pose``,
``reye_pose`` (T,3), ``left_hand_pose`` / ``right_hand_pose`` (T,12), ``expression`` (T,10)),
``pose_embedding`` and ``body_pose`` decoded by VPoser as ``view(1, -1)``, i.e. (1, T*63),
and ``ob_pose`` / ``ob_trans`` as lists of T arrays; each frame's object mesh is
``trimesh.Trimesh(ob_v @ Rodrigues(ob_pose[i]).T + ob_trans[i], ob_f, process=False)``
exported as .ply. InterAct's ``process/process_intercap.py`` reads ``ob_pose[0]`` with
``Rotation.from_rotvec``, so a frame's pose is a (3,) axis-angle.

Guards (each reproduced on the adapter before the change): it required a template folder
``objs/<id>.ply`` that the release does not have, so every segment was rejected ("expected
an object with a mesh objs/08.ply"); it refused ``body_pose`` stored (1, T*63) as the
fitting code stores it; it named object 08 ``bottle`` (InterAct: ``fantabottle``) and the
sequences without the object name InterAct's names carry.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from pipeline.sources.intercap import FIRST_MESH
from tests.sources.conftest import TOLERANCE_M, report

SOURCE = "intercap"
# (subject, object id, segment, frames); object 08 in two segments, to check they agree
SEGMENTS = (("01", "08", "Seg_0", 9), ("03", "08", "Seg_1", 7), ("02", "03", "Seg_0", 8))


def scanned_objects() -> dict[str, trimesh.Trimesh]:
    """The objects' scanned meshes ``ob_v`` / ``ob_f`` (uncentred, as scanned)."""
    bottle = trimesh.creation.cylinder(radius=0.035, height=0.2, sections=24)
    ball = trimesh.creation.icosphere(subdivisions=2, radius=0.11)
    return {"08": trimesh.Trimesh(bottle.vertices + [0.31, -0.12, 0.07], bottle.faces, process=False),
            "03": trimesh.Trimesh(ball.vertices + [-0.2, 0.05, 0.4], ball.faces, process=False)}


def write_segment(folder: Path, n: int, obj: trimesh.Trimesh, seed: int, body_pose_layout: str) -> None:
    """One segment: res.pkl and every frame's posed object mesh, as InterCap's fitting writes them."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, n)[:, None]
    f32 = np.float32
    # camera frame (OpenCV: y down, z forward): a body about 2.5 m in front, upright = -y
    orient = (Rotation.from_euler("x", np.pi) * Rotation.from_rotvec(0.1 * rng.normal(size=(n, 3)))).as_rotvec()
    ob_pose = Rotation.from_rotvec(rng.normal(size=3)) * Rotation.from_rotvec(0.8 * t * rng.normal(size=3))
    ob_trans = np.array([0.2, 0.3, 2.4]) + 0.3 * t * rng.normal(size=3)
    body_pose = (0.2 * rng.normal(size=(n, 63))).astype(f32)
    result = {
        "camera_translation": np.zeros((1, 3), f32), "camera_rotation": np.eye(3, dtype=f32)[None],
        "camera_center": np.array([[960.0, 540.0]], f32),
        "betas": np.tile(rng.normal(0, 0.5, 10), (n, 1)).astype(f32),
        "transl": (np.array([0.0, 0.1, 2.5]) + 0.2 * t * rng.normal(size=3)).astype(f32),
        "global_orient": orient.astype(f32),
        "jaw_pose": np.zeros((n, 3), f32), "leye_pose": np.zeros((n, 3), f32), "reye_pose": np.zeros((n, 3), f32),
        "left_hand_pose": rng.normal(0, 0.5, (n, 12)).astype(f32),
        "right_hand_pose": rng.normal(0, 0.5, (n, 12)).astype(f32),
        "expression": np.zeros((n, 10), f32),
        "pose_embedding": rng.normal(size=(1, n * 32)).astype(f32),
        "body_pose": body_pose.reshape(1, -1) if body_pose_layout == "vposer" else body_pose,
        "ob_pose": list(ob_pose.as_rotvec().astype(f32)),
        "ob_trans": list(ob_trans.astype(f32)),
    }
    folder.mkdir(parents=True)
    (folder / "res.pkl").write_bytes(pickle.dumps(result, protocol=2))
    for i in range(n):
        rot = Rotation.from_rotvec(result["ob_pose"][i]).as_matrix()  # cv2.Rodrigues in the official code
        posed = np.asarray(obj.vertices, f32) @ rot.T + result["ob_trans"][i]
        mesh = trimesh.Trimesh(posed, obj.faces, process=False)
        (folder / "Mesh").mkdir(exist_ok=True)
        mesh.export(folder / "Mesh" / f"{i:05d}_second_obj.ply")


def write_release(root: Path, segments=SEGMENTS) -> Path:
    objects = scanned_objects()
    for k, (sub, obj, seg, n) in enumerate(segments):
        write_segment(root / "Res" / sub / obj / seg, n, objects[obj], seed=10 + k,
                      body_pose_layout="vposer" if k % 2 == 0 else "per-frame")
    return root


def frame_meshes(folder: Path) -> np.ndarray:
    """Every frame's posed object vertices (T,V,3) of a segment, as exported."""
    files = sorted((folder / "Mesh").glob("*_second_obj.ply"))
    return np.stack([trimesh.load(f, process=False).vertices for f in files])


def test_release_without_template_folder_ingests_and_matches_every_frame_mesh(tmp_path, run_ingest):
    """Every segment ingests; under InterAct's names; the object, posed as the contract poses
    it (``R(rotation) @ centred template + translation``), lies on the segment's own posed
    mesh in every frame, within 1 mm; the two segments of object 08 agree on its template."""
    root = write_release(tmp_path / "intercap")
    assert not (root / "objs").exists()
    run = run_ingest(SOURCE, root, on_error="fail")
    assert run.exit_code == 0, run.output
    reader = run.reader()
    assert reader.seq_ids == sorted(f"intercap/Sub{s}_Object{o}_{g}_{'fantabottle' if o == '08' else 'soccerball'}"
                                    for s, o, g, _ in SEGMENTS)
    objects = reader.objects()
    assert sorted(objects) == ["fantabottle", "soccerball"]
    worst = 0.0
    for sub, obj, seg, n in SEGMENTS:
        sid = next(s for s in reader.seq_ids if s.startswith(f"intercap/Sub{sub}_Object{obj}_{seg}_"))
        row, frames = reader.row(sid), reader.frames(sid)
        assert row["n_frames"] == n and row["gender"] == ("male" if sub in ("01", "02") else "female")
        template = np.asarray(objects[row["object"]]["vertices"], dtype=np.float64)
        np.testing.assert_allclose(template.mean(axis=0), 0.0, atol=1e-6)  # the contract's centring
        rot = Rotation.from_rotvec(np.asarray(frames["object/rotation"], dtype=np.float64)).as_matrix()
        ours = np.einsum("tij,vj->tvi", rot, template) + np.asarray(frames["object/translation"])[:, None]
        error = float(np.linalg.norm(ours - frame_meshes(root / "Res" / sub / obj / seg), axis=-1).max())
        report(SOURCE, sequence=sid, frames=n, object_vs_frame_meshes_mm=f"{error * 1e3:.4f}")
        worst = max(worst, error)
        assert error < TOLERANCE_M, (sid, error)
    notes = _object_attrs(reader, "fantabottle")
    report(SOURCE, max_object_error_mm=f"{worst * 1e3:.4f}", fantabottle=notes)
    assert notes["template"] == f"Res/01/08/Seg_0/{FIRST_MESH}" and notes["template_segments"] == 2
    assert notes["template_spread_m"] < 1e-5 and notes["template_segments_unread"] == 0
    assert "object fantabottle" in run.output and "template_spread_m" in run.output


def _object_attrs(reader, name: str) -> dict:
    import zarr

    return dict(zarr.open_group(reader.path / "objects.zarr", mode="r")[name].attrs)


def test_segment_whose_first_frame_mesh_disagrees_is_rejected(tmp_path, run_ingest):
    """A segment whose own first-frame mesh is not the template posed by its first pose is
    rejected naming that mesh; the spread in the object's notes shows it; the rest ingest."""
    root = write_release(tmp_path / "intercap")
    bad = root / "Res" / "03" / "08" / "Seg_1" / FIRST_MESH
    mesh = trimesh.load(bad, process=False)
    trimesh.Trimesh(mesh.vertices * 1.05, mesh.faces, process=False).export(bad)
    run = run_ingest(SOURCE, root, on_error="skip")
    assert run.exit_code == 0, run.output
    rejects = {r["item"]: r for r in run.reader().rejects().to_pylist()}
    assert list(rejects) == ["Res/03/08/Seg_1"]
    assert rejects["Res/03/08/Seg_1"]["field"] == "vertices" and FIRST_MESH in rejects["Res/03/08/Seg_1"]["reason"]
    notes = _object_attrs(run.reader(), "fantabottle")
    assert notes["template_worst_segment"] == "Res/03/08/Seg_1" and notes["template_spread_m"] > 0.01
    assert len(run.reader().seq_ids) == 2


def _interact_objects_folder(root: Path, out: Path, scale: float = 1.0) -> Path:
    """Templates as InterAct's process_intercap.py writes them: the first-frame mesh loaded
    with trimesh's defaults, taken back by the first pose, saved as ``<name>/<name>.obj``."""
    for sub, obj, seg, _ in SEGMENTS[::2]:  # one segment per object id
        folder = root / "Res" / sub / obj / seg
        result = pickle.loads((folder / "res.pkl").read_bytes())
        mesh = trimesh.load(folder / FIRST_MESH, force="mesh")
        mesh.vertices -= result["ob_trans"][0]
        mesh.vertices = mesh.vertices @ Rotation.from_rotvec(-result["ob_pose"][0]).as_matrix().T * scale
        name = {"08": "fantabottle", "03": "soccerball"}[obj]
        (out / name).mkdir(parents=True)
        mesh.export(out / name / f"{name}.obj")
    return out


def test_template_folder_option_is_checked_before_use(tmp_path, run_ingest):
    """A template folder (InterAct's objects/<name>/<name>.obj) that matches the first-frame
    meshes is used and gives the same motion; one that does not stops the stage, naming it."""
    root = write_release(tmp_path / "intercap")
    good = _interact_objects_folder(root, tmp_path / "objects")
    run = run_ingest(SOURCE, root, on_error="fail", options={"templates": str(good)})
    assert run.exit_code == 0, run.output
    reader = run.reader()
    assert _object_attrs(reader, "fantabottle")["template"] == str(good / "fantabottle" / "fantabottle.obj")
    sid = "intercap/Sub01_Object08_Seg_0_fantabottle"
    frames = reader.frames(sid)
    template = np.asarray(reader.objects()["fantabottle"]["vertices"], dtype=np.float64)
    rot = Rotation.from_rotvec(np.asarray(frames["object/rotation"], dtype=np.float64)).as_matrix()
    ours = np.einsum("tij,vj->tvi", rot, template) + np.asarray(frames["object/translation"])[:, None]
    truth = frame_meshes(root / "Res" / "01" / "08" / "Seg_0")
    # trimesh's default load may merge vertices: compare as point sets
    gap = max(float(np.linalg.norm(ours[i][:, None] - truth[i][None], axis=-1).min(axis=1).max())
              for i in range(len(truth)))
    assert gap < TOLERANCE_M

    wrong = _interact_objects_folder(root, tmp_path / "objects-scaled", scale=1.02)
    run = run_ingest(SOURCE, root, on_error="skip", options={"templates": str(wrong)})
    assert run.exit_code == 1
    assert "objects-scaled/soccerball/soccerball.obj" in run.output and "00000_second_obj.ply" in run.output, run.output
