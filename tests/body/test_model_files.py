"""Body-model file formats: real-style SMPL-H / SMPL-X .pkl (chumpy arrays and a sparse
J_regressor, as the MANO site's files hold them) and AMASS-style SMPL-H .npz, all loaded
without chumpy and matching the same SYNTHETIC model read from its plain .npz."""

from __future__ import annotations

import pickle
import sys
import types

import numpy as np
import pytest
import torch

from pipeline.body.models import body_layer, load_model_data

CHUMPY_KEYS = ("v_template", "shapedirs", "posedirs", "weights")


def _fake_module(monkeypatch, module: str, name: str) -> type:
    """A class that pickles under ``module.name`` (the test never imports chumpy)."""
    parent = module.rpartition(".")[0]
    if parent not in sys.modules:
        monkeypatch.setitem(sys.modules, parent, types.ModuleType(parent))
    mod = types.ModuleType(module)
    cls = type(name, (), {"__module__": module, "__qualname__": name})
    setattr(mod, name, cls)
    monkeypatch.setitem(sys.modules, module, mod)
    return cls


def _drop_fakes() -> None:
    for module in ("chumpy.ch", "chumpy.ch_ops", "chumpy", "scipy.sparse.csc"):
        if type(sys.modules.get(module)) is types.ModuleType and not hasattr(sys.modules[module], "__file__"):
            del sys.modules[module]


def _write_real_style_pkl(monkeypatch, data: dict, path) -> None:
    """Pickle ``data`` as the published .pkl files are: chumpy.ch.Ch objects whose state
    holds the array in 'x', a scipy.sparse.csc.csc_matrix J_regressor, protocol 2."""
    ch = _fake_module(monkeypatch, "chumpy.ch", "Ch")
    csc = _fake_module(monkeypatch, "scipy.sparse.csc", "csc_matrix")
    out = {}
    for key, value in data.items():
        value = np.asarray(value)
        if key in CHUMPY_KEYS:
            obj = ch.__new__(ch)
            obj.__dict__.update(x=value.astype(np.float64), _dirty_vars={"x"}, _itr=None,
                                _depends_on_deps={}, _make_dense=False, _make_sparse=False)
            out[key] = obj
        elif key == "J_regressor":
            cols = [np.flatnonzero(value[:, j]) for j in range(value.shape[1])]
            obj = csc.__new__(csc)
            obj.__dict__.update(
                data=np.concatenate([value[c, j] for j, c in enumerate(cols)]),
                indices=np.concatenate(cols).astype(np.int32),
                indptr=np.concatenate([[0], np.cumsum([len(c) for c in cols])]).astype(np.int32),
                _shape=value.shape, maxprint=50)
            out[key] = obj
        else:
            out[key] = value
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(pickle.dumps(out, protocol=2))
    _drop_fakes()


def _pose_both(a, b, family: str, num_betas: int, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    n = 6
    kw = dict(betas=torch.randn(n, num_betas, generator=g, dtype=torch.float64),
              global_orient=torch.randn(n, 3, generator=g, dtype=torch.float64),
              body_pose=torch.randn(n, 63, generator=g, dtype=torch.float64) * 0.4,
              left_hand_pose=torch.randn(n, 45, generator=g, dtype=torch.float64) * 0.4,
              right_hand_pose=torch.randn(n, 45, generator=g, dtype=torch.float64) * 0.4)
    if family == "smplx":
        z = torch.zeros(n, 3, dtype=torch.float64)
        kw.update(expression=torch.zeros(n, 10, dtype=torch.float64), jaw_pose=z, leye_pose=z, reye_pose=z)
    with torch.no_grad():
        return a(**kw).vertices, b(**kw).vertices


@pytest.mark.parametrize("family,gender", [("smplh", "male"), ("smplx", "female")])
def test_real_style_pkl_loads_without_chumpy_and_matches_npz(tmp_path, monkeypatch, body_models_root,
                                                              family, gender):
    assert "chumpy" not in sys.modules
    prefix = family.upper()
    data = dict(np.load(body_models_root / family / f"{prefix}_{gender.upper()}.npz"))
    pkl = tmp_path / family / f"{prefix}_{gender.upper()}.pkl"
    _write_real_style_pkl(monkeypatch, data, pkl)
    assert b"chumpy.ch" in pkl.read_bytes() and b"scipy.sparse.csc" in pkl.read_bytes()

    loaded = load_model_data(tmp_path, family, gender)
    for key in (*CHUMPY_KEYS, "J_regressor"):
        assert type(loaded[key]) is np.ndarray, key
        np.testing.assert_allclose(loaded[key], data[key], atol=1e-7, err_msg=key)
    from_pkl = body_layer(tmp_path, family, gender, num_betas=16, dtype=torch.float64)
    from_npz = body_layer(body_models_root, family, gender, num_betas=16, dtype=torch.float64)
    v_pkl, v_npz = _pose_both(from_pkl, from_npz, family, 16)
    assert (v_pkl - v_npz).abs().max().item() < 1e-9
    assert "chumpy" not in sys.modules


def test_chumpy_expression_without_values_is_refused(tmp_path, monkeypatch):
    add = _fake_module(monkeypatch, "chumpy.ch_ops", "add")
    obj = add.__new__(add)
    obj.__dict__.update(a=1.0, b=2.0)
    path = tmp_path / "expr.pkl"
    path.write_bytes(pickle.dumps({"v_template": obj}, protocol=2))
    _drop_fakes()
    from pipeline.io.safe_pickle import load_pickle

    with pytest.raises(pickle.UnpicklingError, match=r"expr.pkl: chumpy.ch_ops.add holds no stored array"):
        load_pickle(path, body_model=True)


@pytest.mark.parametrize("n_betas", [10, 16])
def test_amass_style_smplh_npz(tmp_path, body_models_root, n_betas):
    """AMASS ships SMPL-H as smplh/<gender>/model.npz, with 16 (or 10) shape directions."""
    data = dict(np.load(body_models_root / "smplh" / "SMPLH_FEMALE.npz"))
    data["shapedirs"] = data["shapedirs"][..., :n_betas]
    (tmp_path / "smplh" / "female").mkdir(parents=True)
    np.savez(tmp_path / "smplh" / "female" / "model.npz", **data)
    amass = body_layer(tmp_path, "smplh", "female", num_betas=16, dtype=torch.float64)
    assert amass.num_betas == 16
    reference = body_layer(body_models_root, "smplh", "female", num_betas=16, dtype=torch.float64)
    # betas beyond the file's directions contribute nothing (a new buffer: layers of one
    # file share theirs)
    reference.shapedirs = torch.cat([reference.shapedirs[..., :n_betas],
                                     torch.zeros_like(reference.shapedirs[..., n_betas:])], dim=-1)
    v_amass, v_ref = _pose_both(amass, reference, "smplh", 16, seed=1)
    assert (v_amass - v_ref).abs().max().item() < 1e-9


class _Plant:
    """Pickles to a call that creates a marker file (what a planted cache copy would run)."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def test_planted_cache_copy_is_rebuilt_not_loaded(tmp_path, body_models_root):
    """smplx opens converted copies with allow_pickle=True; the copies lived in a folder any
    user could write (/tmp/interact-body-models). A copy with an object array in it is rebuilt
    from the model file, and the cache folder is this user's alone (mode 0700)."""
    from pipeline.body.models import _has_object_arrays, _plain_npz

    data = dict(np.load(body_models_root / "smplh" / "SMPLH_FEMALE.npz"))
    (tmp_path / "smplh" / "female").mkdir(parents=True)
    model = tmp_path / "smplh" / "female" / "model.npz"
    np.savez(model, **data)
    copy = _plain_npz(model, "smplh", pad_shapedirs=True)
    assert copy != model and (copy.parent.stat().st_mode & 0o077) == 0
    marker = tmp_path / "planted-code-ran"
    planted = dict(np.load(copy))
    planted["kintree_table"] = np.array([_Plant(marker)], dtype=object)
    np.savez(copy, **planted)
    assert _has_object_arrays(copy)
    again = _plain_npz(model, "smplh", pad_shapedirs=True)
    assert again == copy and not _has_object_arrays(again)
    body_layer(tmp_path, "smplh", "female", num_betas=16, dtype=torch.float64)
    assert not marker.exists()


def test_cache_copies_are_keyed_by_content_not_path(tmp_path, body_models_root):
    """The same model file written to two folders (as every test session writes the synthetic
    models anew) maps to one converted copy; a changed file gets its own."""
    from pipeline.body.models import _plain_npz

    data = dict(np.load(body_models_root / "smplh" / "SMPLH_FEMALE.npz"))
    copies = []
    for folder in ("a", "b"):
        (tmp_path / folder / "smplh" / "female").mkdir(parents=True)
        model = tmp_path / folder / "smplh" / "female" / "model.npz"
        np.savez(model, **data)
        copies.append(_plain_npz(model, "smplh", pad_shapedirs=True))
    assert copies[0] == copies[1]
    data["v_template"] = data["v_template"] + 1e-3
    changed = tmp_path / "c" / "smplh" / "female" / "model.npz"
    changed.parent.mkdir(parents=True)
    np.savez(changed, **data)
    assert _plain_npz(changed, "smplh", pad_shapedirs=True) != copies[0]
