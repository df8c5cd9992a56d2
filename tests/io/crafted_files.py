"""Crafted and legitimate pickle / joblib / npz files for the restricted-unpickler tests.

Imported by test_safe_pickle.py (installed joblib and numpy) and run as a script there in a
subprocess whose PYTHONPATH starts with a ``pip install --target`` folder of other joblib /
numpy versions: the script writes the files with those versions, loads every one through
`pipeline.io.safe_pickle` and prints one JSON line saying what happened.

Usage: ``python tests/io/crafted_files.py FOLDER``
"""

from __future__ import annotations

import json
import os
import pickle
import sys
from pathlib import Path
from typing import Any

import joblib
import numpy as np

from pipeline.io.safe_pickle import UnsafePickleError, load_npz, load_pickle


class Payload:
    """Unpickled with the plain unpickler, this runs ``touch <marker>``."""

    def __init__(self, marker: str):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


CRAFTED = ("pickle", "pickle_object_array", "body_model_object_array", "npz_object_member",
           "joblib_object_array", "joblib_object_array_zlib", "joblib_object_array_body_model")
LEGITIMATE = ("omomo_joblib", "omomo_joblib_zlib", "omomo_joblib_gzip", "omomo_pickle", "grab_npz")


def _dump(path: Path, value: Any) -> Path:
    path.write_bytes(pickle.dumps(value, protocol=2))
    return path


def crafted_files(folder: Path, marker: Path) -> dict[str, tuple[Path, bool]]:
    """name -> (file, body_model): each file runs ``touch marker`` when unpickled unrestricted.

    The object-array cases are the ones joblib < 1.6 reads with a plain ``pickle.load``
    (``NumpyArrayWrapper.read_array``), bypassing any unpickler's ``find_class``.
    """
    folder.mkdir(parents=True, exist_ok=True)
    evil = Payload(str(marker))
    evil_array = np.array([evil], dtype=object)
    # an OMOMO-shaped sequence dict whose one object array carries the payload
    seq = {"seq_name": "sub1_largebox_000", "trans": np.zeros((4, 3)), "names": evil_array}
    files = {
        "pickle": (_dump(folder / "evil.pkl", {"x": evil}), False),
        "pickle_object_array": (_dump(folder / "evil_array.pkl", {"x": evil_array}), False),
        "body_model_object_array": (_dump(folder / "SMPLH_MALE.pkl", {"v_template": evil_array}), True),
        "npz_object_member": (folder / "evil.npz", False),
    }
    np.savez(folder / "evil.npz", body=evil_array, framerate=np.array(120.0))
    for name, compress in (("joblib_object_array", 0), ("joblib_object_array_zlib", 3)):
        path = folder / f"{name}.p"
        joblib.dump({0: seq}, path, compress=compress)
        files[name] = (path, False)
    files["joblib_object_array_body_model"] = (files["joblib_object_array"][0], True)
    assert tuple(files) == CRAFTED
    return files


def legitimate_values() -> dict[str, Any]:
    """What the legitimate files hold (compared after loading)."""
    rng = np.random.default_rng(0)
    omomo = {
        3: {
            "seq_name": "sub3_largebox_003",
            "gender": "male",
            "betas": rng.normal(size=(1, 16)).astype(np.float32),
            "trans": rng.normal(size=(7, 3)),
            "root_orient": np.asfortranarray(rng.normal(size=(7, 3))),  # F order
            "obj_scale": rng.normal(size=(7,)).astype(">f8"),  # big-endian
            "obj_com_pos": np.zeros((0, 3)),  # empty
            "fps": np.float64(30.0),
            "frame": np.array(5),  # 0-d
            "tags": np.array(["lift", "put down"], dtype=object),  # object array of str
        }
    }
    grab = {"body": {"params": {"transl": rng.normal(size=(5, 3))}}, "framerate": 120.0,
            "gender": "male"}
    return {"omomo": omomo, "grab": grab}


def legitimate_files(folder: Path) -> dict[str, tuple[Path, Any]]:
    """name -> (file, the value it should load as)."""
    folder.mkdir(parents=True, exist_ok=True)
    values = legitimate_values()
    files = {}
    for name, compress in (("omomo_joblib", 0), ("omomo_joblib_zlib", 3), ("omomo_joblib_gzip", ("gzip", 3))):
        path = folder / f"{name}.p"
        joblib.dump(values["omomo"], path, compress=compress)
        files[name] = (path, values["omomo"])
    files["omomo_pickle"] = (_dump(folder / "omomo.pkl", values["omomo"]), values["omomo"])
    grab = values["grab"]
    np.savez(folder / "grab.npz", body=np.array(grab["body"], dtype=object),
             framerate=np.array(grab["framerate"]), gender=np.array(grab["gender"]))
    files["grab_npz"] = (folder / "grab.npz", grab)
    assert tuple(files) == LEGITIMATE
    return files


def load(path: Path, body_model: bool = False) -> Any:
    return load_npz(path) if path.suffix == ".npz" else load_pickle(path, body_model=body_model)


def same(a: Any, b: Any) -> bool:
    """Deep equality of loaded and written values (arrays: dtype value, shape and entries)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return (a.shape == b.shape and a.dtype.newbyteorder("=") == b.dtype.newbyteorder("=")
                and bool(np.all(a == b)))
    return type(a) is type(b) and a == b


def main(folder: Path) -> dict[str, Any]:
    marker = folder / "pwned"
    report: dict[str, Any] = {
        lib.__name__: {"version": lib.__version__, "file": lib.__file__} for lib in (joblib, np)
    }
    report["crafted"] = {}
    for name, (path, body_model) in crafted_files(folder / "crafted", marker).items():
        try:
            load(path, body_model)
            report["crafted"][name] = {"refused": False, "error": None}
        except UnsafePickleError as err:
            report["crafted"][name] = {"refused": True, "error": str(err), "file": err.path,
                                       "global": f"{err.module}.{err.name}"}
        except Exception as err:  # reported, so the test shows what else happened
            report["crafted"][name] = {"refused": False, "error": f"{type(err).__name__}: {err}"}
    report["marker_created"] = marker.exists()
    report["legitimate"] = {}
    for name, (path, value) in legitimate_files(folder / "legitimate").items():
        try:
            report["legitimate"][name] = "same" if same(load(path), value) else "different"
        except Exception as err:
            report["legitimate"][name] = f"{type(err).__name__}: {err}"
    return report


if __name__ == "__main__":
    print(json.dumps(main(Path(sys.argv[1]))))
