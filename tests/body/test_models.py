from __future__ import annotations

import shutil

import numpy as np
import pytest

from pipeline.body.models import (
    BodyModelError,
    body_layer,
    find_model_file,
    hand_pca,
    load_model_data,
)


def test_missing_model_names_what_was_looked_for(tmp_path):
    with pytest.raises(BodyModelError, match=r"no smplx male body model under .*SMPLX_MALE.npz"):
        find_model_file(tmp_path, "smplx", "male")


def test_wrong_family_is_named(tmp_path, body_models_root):
    (tmp_path / "smplx").mkdir()
    shutil.copy(body_models_root / "smplh" / "SMPLH_MALE.npz", tmp_path / "smplx" / "SMPLX_MALE.npz")
    with pytest.raises(BodyModelError, match=r"SMPLX_MALE.npz: v_template has shape \(6890, 3\), expected \(10475, 3\) for smplx \(that is a smplh model\)"):
        load_model_data(tmp_path, "smplx", "male")


def test_wrong_vertex_count_is_named(tmp_path, body_models_root):
    (tmp_path / "smplh").mkdir()
    data = dict(np.load(body_models_root / "smplh" / "SMPLH_FEMALE.npz"))
    data["v_template"] = data["v_template"][:-10]
    np.savez(tmp_path / "smplh" / "SMPLH_FEMALE.npz", **data)
    with pytest.raises(BodyModelError, match=r"v_template has shape \(6880, 3\), expected \(6890, 3\)"):
        body_layer(tmp_path, "smplh", "female")


def test_hand_pca_shapes(body_models_root):
    cl, ml, cr, mr = hand_pca(body_models_root, "smplx", "neutral")
    assert cl.shape == cr.shape == (45, 45) and ml.shape == mr.shape == (45,)
    np.testing.assert_allclose(cl @ cl.T, np.eye(45), atol=1e-6)
