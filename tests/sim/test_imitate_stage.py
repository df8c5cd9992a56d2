"""`interact imitate` and `interact export-sim` in process on SYNTHETIC shards: the fixture
generator's walk (tests/sim/walking.py) as a raw and a corrected clip beside a box, and a clip
whose object is flat (no collision hull: reported, the others go on)."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from stages.export_sim import export_sim
from stages.imitate import imitate
from tests.release.factories import Clip, write_split
from tests.sim.conftest import BOX
from tests.sim.walking import BOX_AT, walking_clip
from tests.stages.conftest import REPO

FRAMES = 12


def _shards(folder, walk, nudge: float):
    def motion(clip, rng):
        n = clip.n_frames
        frames = {k: np.asarray(v[:n], dtype=np.float32) for k, v in walk.items()}
        frames["body/body_pose"] = frames["body/body_pose"] + np.float32(nudge)  # raw: a little off
        frames["body/left_hand_pose"] = frames["body/right_hand_pose"] = np.zeros((n, 15, 3), np.float32)
        frames["object/scale"] = np.ones(n, np.float32)
        return frames, {"betas": np.zeros(16, np.float32)}

    def assets(name, rng):
        vertices = BOX.astype(np.float32)
        if name == "plate":
            vertices[:, 1] = 0.0
        return {"vertices": vertices, "faces": np.array([[0, 1, 3], [0, 3, 2]], dtype=np.int64)}

    clips = [Clip("walk", object="box", n_frames=FRAMES + 4), Clip("flat", object="plate", n_frames=FRAMES + 4)]
    return write_split(folder, "synth", clips, motion=motion, assets=assets)


@pytest.fixture(scope="module")
def shards(tmp_path_factory, body_models_root):
    folder = tmp_path_factory.mktemp("imitate-stage")
    _, walk = walking_clip(str(body_models_root))
    release = _shards(folder / "release", walk, 0.0)
    _shards(folder / "raw", walk, 0.02)
    return folder, release


def _run(command, *args):
    app = typer.Typer()
    app.command()(command)
    app.command("other")(lambda: None)  # two commands: typer keeps the subcommand's name
    return CliRunner().invoke(app, [command.__name__.replace("_", "-"), *args], catch_exceptions=False)


@pytest.mark.slow
def test_imitate_tracks_raw_and_corrected_and_reports_the_failed_clip(shards, body_models_root, tmp_path):
    folder, release = shards
    out, metrics = tmp_path / "imitate", tmp_path / "metrics" / "imitate.json"
    res = _run(imitate, "--release", str(release), "--raw", str(folder / "raw"), "--clip", "synth/walk",
               "--clip", "synth/flat", "--max-frames", str(FRAMES), "--body-models", str(body_models_root),
               "--out", str(out), "--metrics", str(metrics), "--params", str(REPO / "params.yaml"))
    assert res.exit_code == 0, res.output
    report = json.loads(metrics.read_text())
    assert report["synthetic"] is True
    for variant in ("raw", "corrected"):
        for controller in ("pd", "mpc"):
            m = report["imitation"][variant][controller]
            assert m["clips"] == 1 and m["failed"] == 1 and m["unstable"] == 0
            assert 0 <= m["success_rate"] <= 1 and m["body_error_mm"] > 0
            targets = np.load(out / variant / controller / "synth__walk.npz")["pd_targets"]
            assert targets.shape[1] == 63 + 2 and 1 <= len(targets) <= FRAMES - 1
            assert (out / "renders" / variant / controller / "synth__walk.png").stat().st_size > 1000
    rows = json.loads((out / "results.json").read_text())
    assert rows and all("seconds" not in r for r in rows)  # wall time is no result: the same inputs, the same bytes
    flat = [r for r in rows if r["seq_id"] == "synth/flat"]
    assert len(flat) == 4 and all("object 'plate'" in r["failure"] and "no volume" in r["failure"] for r in flat)
    assert "| raw |" in (out / "success.md").read_text()
    # the raw clip is not the corrected one: its errors differ
    raw = next(r for r in rows if r["seq_id"] == "synth/walk" and r["variant"] == "raw" and r["controller"] == "pd")
    cor = next(r for r in rows if r["seq_id"] == "synth/walk" and r["variant"] == "corrected" and r["controller"] == "pd")
    assert raw["body_error_mm"] != cor["body_error_mm"]


def test_export_sim_writes_a_scene_and_its_reference(shards, body_models_root, tmp_path):
    _, release = shards
    out = tmp_path / "export"
    res = _run(export_sim, "synth/walk", "--release", str(release), "--body-models", str(body_models_root),
               "--out", str(out), "--params", str(REPO / "params.yaml"))
    assert res.exit_code == 0, res.output
    model = mujoco.MjModel.from_xml_path(str(out / "scene.xml"))
    ref = np.load(out / "reference.npz")
    n = FRAMES + 4
    assert ref["qpos"].shape == (n, model.nq) and ref["pd_targets"].shape == (n, model.nu)
    assert list(ref["joints"]) == [model.joint(i).name for i in range(model.njnt)]
    data = mujoco.MjData(model)
    data.qpos[:] = ref["qpos"][3]
    mujoco.mj_kinematics(model, data)
    np.testing.assert_allclose(data.xpos[model.body("object").id], BOX_AT, atol=1e-6)
    np.testing.assert_allclose(data.xpos[model.body("pelvis").id], ref["key_positions"][3, 0], atol=1e-9)
    meta = json.loads((out / "meta.json").read_text())
    assert meta["synthetic"] is True and meta["frames"] == n and meta["seq_id"] == "synth/walk"


def test_export_sim_names_a_missing_clip(shards, body_models_root, tmp_path):
    _, release = shards
    res = _run(export_sim, "synth/nosuch", "--release", str(release), "--body-models", str(body_models_root),
               "--out", str(tmp_path / "x"), "--params", str(REPO / "params.yaml"))
    assert res.exit_code == 1 and "no sequence 'synth/nosuch'" in res.output
