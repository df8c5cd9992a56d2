"""Groups of release arrays and their train-split normalisation."""

from __future__ import annotations

import numpy as np

from pipeline.bench.data.representation import Normalisation, fit_normalisation, group_values


def test_groups_concatenate_flattened_arrays_in_order():
    arrays = {"markers": np.ones((4, 77, 3)), "features/object_rot6d": np.full((4, 6), 2.0),
              "features/object_translation": np.full((4, 3), 3.0)}
    groups = group_values(arrays, {"human": ("markers",),
                                   "object": ("features/object_rot6d", "features/object_translation")})
    assert groups["human"].shape == (4, 231) and groups["human"].dtype == np.float32
    assert groups["object"].tolist() == [[2.0] * 6 + [3.0] * 3] * 4


def test_fit_counts_only_valid_frames_and_floors_the_std():
    mask = np.array([True, True, True, False])
    a = {"g": np.array([[1.0, 5.0], [2.0, 5.0], [3.0, 5.0], [100.0, 100.0]])}
    b = {"g": np.array([[4.0, 5.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])}
    norm = fit_normalisation("t2i", [(a, mask), (b, np.array([True, False, False, False]))], std_floor=0.5)
    np.testing.assert_allclose(norm.mean["g"], [2.5, 5.0])
    np.testing.assert_allclose(norm.std["g"], [np.std([1, 2, 3, 4]), 0.5])
    assert (norm.n_samples, norm.n_frames) == (2, 4)


def test_normalise_round_trips_and_saves(tmp_path):
    norm = Normalisation("o2h", {"g": np.array([1.0, -2.0])}, {"g": np.array([0.5, 4.0])}, 3, 30)
    x = np.array([[2.0, 2.0], [0.0, -6.0]], dtype=np.float32)
    np.testing.assert_allclose(norm.normalise("g", x), [[2.0, 1.0], [-2.0, -1.0]])
    np.testing.assert_allclose(norm.denormalise("g", norm.normalise("g", x)), x, atol=1e-6)
    norm.save(tmp_path / "n.npz")
    back = Normalisation.load(tmp_path / "n.npz")
    assert (back.task, back.n_samples, back.n_frames) == ("o2h", 3, 30)
    np.testing.assert_array_equal(back.std["g"], norm.std["g"])

