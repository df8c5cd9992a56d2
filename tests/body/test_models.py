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


def _posed(layer, num_betas: int, seed: int):
    """Vertices and joints of ``layer`` at random betas and pose (fixed by ``seed``)."""
    import torch

    g = torch.Generator().manual_seed(seed)
    kwargs = dict(betas=torch.randn(1, num_betas, generator=g), global_orient=torch.randn(1, 3, generator=g) * 0.3,
                  body_pose=torch.randn(1, 63, generator=g) * 0.3, transl=torch.randn(1, 3, generator=g),
                  left_hand_pose=torch.randn(1, 45, generator=g) * 0.3,
                  right_hand_pose=torch.randn(1, 45, generator=g) * 0.3)
    with torch.no_grad():
        out = layer(**kwargs)
    return out.vertices, out.joints


@pytest.mark.parametrize("family", ["smplx", "smplh"])
def test_a_subject_layer_is_the_one_smplx_builds_with_that_template(body_models_root, family):
    """The layer with a subject's template (shared buffers, own template) poses exactly as
    the layer smplx.create builds from the file with that template."""
    import smplx
    import torch

    from pipeline.body.models import _plain_npz

    n = {"smplx": 10475, "smplh": 6890}[family]
    template = np.asarray(load_model_data(body_models_root, family, "male")["v_template"]) * 1.05 + 0.01
    ours = body_layer(body_models_root, family, "male", num_betas=10, v_template=template)
    path = _plain_npz(find_model_file(body_models_root, family, "male"), family, pad_shapedirs=family == "smplh")
    extra = {"num_expression_coeffs": 10} if family == "smplx" else {}
    theirs = smplx.create(str(path), model_type=family, gender="male", num_betas=10, use_pca=False,
                          flat_hand_mean=True, ext="npz", v_template=torch.tensor(template, dtype=torch.float32),
                          **extra)
    assert ours.v_template.shape == (n, 3)
    for a, b in zip(_posed(ours, 10, seed=3), _posed(theirs, 10, seed=3), strict=True):
        assert torch.equal(a, b)


def test_layers_of_one_file_share_the_model_but_not_the_template(body_models_root):
    """Two subjects' layers hold one copy of the shape / pose directions; each has its own
    template, parameters and dtype conversions."""
    import torch

    rest = np.asarray(load_model_data(body_models_root, "smplx", "female")["v_template"])
    one = body_layer(body_models_root, "smplx", "female", num_betas=10, v_template=rest + 0.01)
    two = body_layer(body_models_root, "smplx", "female", num_betas=10, v_template=rest - 0.01)
    assert one.posedirs.data_ptr() == two.posedirs.data_ptr()
    assert one.shapedirs.data_ptr() == two.shapedirs.data_ptr()
    assert one.v_template.data_ptr() != two.v_template.data_ptr()
    assert torch.allclose(one.v_template - two.v_template, torch.full_like(one.v_template, 0.02), atol=1e-6)
    assert one.betas is not two.betas
    one.double()
    one.shapedirs = torch.zeros_like(one.shapedirs)
    assert two.shapedirs.dtype == torch.float32 and two.shapedirs.abs().max() > 0
    plain = body_layer(body_models_root, "smplx", "female", num_betas=10)
    assert torch.equal(plain.v_template, torch.as_tensor(rest, dtype=torch.float32))
