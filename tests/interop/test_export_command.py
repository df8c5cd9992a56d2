"""`interact export`: each format written from a stage folder, labelled SYNTHETIC; bad input named."""

from __future__ import annotations

import numpy as np
import pytest

from tests.interop.conftest import CLIPS
from tests.stages.conftest import REPO, interact, write_params

SEQ = next(iter(CLIPS))


@pytest.mark.slow
def test_export_writes_every_format(release_dir, body_models_root, tmp_path):
    params = write_params(tmp_path)
    (tmp_path / "bodies").symlink_to(body_models_root)
    common = ["--in", str(release_dir), "-p", str(params)]
    for fmt, name in (("gltf", "c.glb"), ("bvh", "c.bvh"), ("smplx-npz", "c.npz")):
        res = interact("export", fmt, SEQ, "--out", str(tmp_path / name), *common, cwd=REPO)
        assert res.returncode == 0, res.stderr[-3000:]
        assert "SYNTHETIC" in res.stdout + res.stderr and (tmp_path / name).stat().st_size > 0
    assert (tmp_path / "c.glb").read_bytes()[:4] == b"glTF"
    assert (tmp_path / "c.bvh").read_text().startswith("HIERARCHY\nROOT pelvis")
    assert np.load(tmp_path / "c.npz")["poses"].shape == (CLIPS[SEQ][2], 165)

    res = interact("export", "interact", "--out", str(tmp_path / "official"), *common, cwd=REPO)
    assert res.returncode == 0, res.stderr[-3000:]
    said = res.stdout + res.stderr
    assert "1 of 2 clips" in said and f"not written: {SEQ}: object/scale strays" in said
    assert (tmp_path / "official" / "behave" / "sequences" / "s2_box_push_0" / "human.npz").is_file()
    assert (tmp_path / "official" / "behave" / "objects" / "box" / "box.obj").is_file()
    assert not (tmp_path / "official" / "grab").exists()

    res = interact("export", "interact", "--out", str(tmp_path / "official"), *common, cwd=REPO)
    assert res.returncode == 1 and "expected an empty or new folder" in res.stderr
    res = interact("export", "gltf", "grab/s1_box_lift_9", *common, cwd=REPO)
    assert res.returncode == 1 and SEQ in res.stderr and "close ids" in res.stderr
    res = interact("export", "bvh", SEQ, "--out", str(tmp_path / "c.txt"), *common, cwd=REPO)
    assert res.returncode == 2 and "expected a .bvh file name" in res.stderr
    res = interact("export", "smplx-npz", SEQ, "--up", "x", *common, cwd=REPO)
    assert res.returncode == 2 and "--up 'x'" in res.stderr
