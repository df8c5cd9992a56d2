import time

import numpy as np

from pipeline.release.files import tree_sha256, write_npz


def test_npz_reads_back_with_numpy_and_its_bytes_do_not_depend_on_the_time(tmp_path):
    arrays = {"markers/mean": np.arange(6.0).reshape(2, 3), "seq_ids": np.array(["grab/a", "omomo/b"]),
              "n_frames": np.int64(7)}
    write_npz(tmp_path / "a.npz", arrays)
    time.sleep(2.1)  # zip times have 2 s resolution
    write_npz(tmp_path / "b.npz", dict(reversed(list(arrays.items()))))
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    with np.load(tmp_path / "a.npz") as z:
        assert sorted(z.files) == sorted(arrays)
        np.testing.assert_array_equal(z["markers/mean"], arrays["markers/mean"])
        assert z["seq_ids"].tolist() == ["grab/a", "omomo/b"] and int(z["n_frames"]) == 7


def test_tree_hash_changes_with_a_byte_and_with_a_name(tmp_path):
    (tmp_path / "d" / "sub").mkdir(parents=True)
    (tmp_path / "d" / "sub" / "x").write_bytes(b"abc")
    first = tree_sha256(tmp_path / "d")
    (tmp_path / "d" / "sub" / "x").write_bytes(b"abd")
    second = tree_sha256(tmp_path / "d")
    (tmp_path / "d" / "sub" / "x").rename(tmp_path / "d" / "sub" / "y")
    assert len({first, second, tree_sha256(tmp_path / "d")}) == 3
