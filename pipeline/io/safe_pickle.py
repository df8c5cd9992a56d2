"""Restricted unpickling for the pickle-based releases (GRAB npz object arrays, OMOMO
joblib, InterCap and IMHD pkl) and for body-model .pkl files.

Unpickling runs whatever callables a file names. These loaders admit only the globals
needed to rebuild numpy arrays, dtypes, scalars and builtin containers; a file that asks
for anything else is refused with `UnsafePickleError` naming the file and the global,
before that global is imported or called.

Body-model pickles (SMPL-H from the MANO site, SMPL-X .pkl) store their arrays as chumpy
objects and the joint regressor as a scipy.sparse matrix. With ``body_model=True`` those
globals are answered by inert stand-ins that only record the pickled state, and the
result holds plain numpy arrays in their place (a chumpy array's ``x``, the sparse
matrix densified); chumpy is never imported and nothing of scipy is called.

joblib files (OMOMO) hold each array as a ``NumpyArrayWrapper`` followed by its data in the
stream. The arrays are read here, not by joblib: an object array is a nested pickle, and
joblib < 1.6 reads it with a plain ``pickle.load`` that no ``find_class`` restricts. joblib
only opens a compressed file here and unpickles nothing, so its version does not matter to
what may run (pyproject pins the tested range of that helper).
"""

from __future__ import annotations

import io
import math
import os
import pickle
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
from joblib.numpy_pickle_utils import _validate_fileobject_and_memmap

ALLOWED_GLOBALS = frozenset(
    {
        ("numpy.core.multiarray", "_reconstruct"),
        ("numpy._core.multiarray", "_reconstruct"),
        ("numpy.core.multiarray", "scalar"),
        ("numpy._core.multiarray", "scalar"),
        ("numpy", "ndarray"),
        ("numpy", "dtype"),
        ("numpy.core.numeric", "_frombuffer"),
        ("numpy._core.numeric", "_frombuffer"),
        ("collections", "OrderedDict"),
        ("builtins", "set"),
        ("builtins", "frozenset"),
        ("builtins", "slice"),
        ("builtins", "complex"),
        ("builtins", "bytearray"),
        ("builtins", "bytes"),
        ("__builtin__", "set"),  # the same builtins as spelled by protocol <= 2 pickles
        ("__builtin__", "frozenset"),
        ("__builtin__", "slice"),
        ("__builtin__", "complex"),
        ("__builtin__", "bytearray"),
        ("__builtin__", "bytes"),  # protocol 2: empty bytes (an empty array's data) as bytes()
        ("_codecs", "encode"),  # protocol 2: other bytes as _codecs.encode(str, "latin1")
        ("copy_reg", "_reconstructor"),
    }
)


class UnsafePickleError(pickle.UnpicklingError):
    """A pickle that asks for a global outside `ALLOWED_GLOBALS`."""

    def __init__(self, path: str | os.PathLike, module: str, name: str):
        self.path, self.module, self.name = str(path), module, name
        super().__init__(
            f"{path}: refused to unpickle global '{module}.{name}': only numpy arrays, dtypes "
            f"and builtin containers are allowed in a data file (nothing in it was run)"
        )


# scipy's sparse matrix classes under their old (<= 1.7) and current module names
SPARSE_GLOBALS = frozenset(
    (f"scipy.sparse{sep}{fmt}", f"{fmt}_matrix") for sep in (".", "._") for fmt in ("csc", "csr")
)


def _checked(path: str, module: str, name: str) -> None:
    if (module, name) not in ALLOWED_GLOBALS:
        raise UnsafePickleError(path, module, name)


class DamagedPickleError(pickle.UnpicklingError):
    """A pickle that cannot be read as data (truncated, or an array that contradicts itself);
    the message names the file."""


class _PickledState:
    """An inert stand-in for a body-model pickle's chumpy or scipy.sparse object: it keeps
    the class's name and the state the file gives it, and runs nothing."""

    def __init__(self, *args, **kwargs):
        self.args, self.state = args, {}

    def __setstate__(self, state):
        self.state = state if isinstance(state, dict) else {"state": state}


def _stand_in(module: str, name: str) -> type:
    return type(name, (_PickledState,), {"source": f"{module}.{name}"})


# joblib's placeholder for an array whose data follows it in the stream (joblib/numpy_pickle.py)
JOBLIB_ARRAY = ("joblib.numpy_pickle", "NumpyArrayWrapper")
READ_CHUNK = 1 << 24  # bytes per read of an array's data (decompressors handle any size)


class _JoblibArray(_PickledState):
    """joblib's ``NumpyArrayWrapper`` as pickled: its state (dtype, shape, order, ...) only."""

    source = ".".join(JOBLIB_ARRAY)


class _RestrictedUnpickler(pickle._Unpickler):
    """The pure-Python unpickler (its BUILD opcode can be hooked, as joblib's own does) with an
    allowlist; it also reads the arrays of joblib files (see `_read_joblib_array`)."""

    dispatch = pickle._Unpickler.dispatch.copy()

    def __init__(self, where: str, fobj, body_model: bool = False):
        super().__init__(fobj, encoding="latin1")  # py2-era pickles store numpy buffers as latin-1 str
        self.where, self.fobj, self.body_model = where, fobj, body_model

    def find_class(self, module: str, name: str):
        if self.body_model and (module.split(".")[0] == "chumpy" or (module, name) in SPARSE_GLOBALS):
            return _stand_in(module, name)
        if (module, name) == JOBLIB_ARRAY:
            return _JoblibArray
        _checked(self.where, module, name)
        if module == "copy_reg":
            module = "copyreg"
        return super().find_class(module, name)

    def load_build(self):
        pickle._Unpickler.load_build(self)
        if isinstance(self.stack[-1], _JoblibArray):
            wrapper = self.stack.pop()
            self.stack.append(_read_joblib_array(self.where, wrapper.state, self.fobj, self.body_model))

    dispatch[pickle.BUILD[0]] = load_build


def _read_exact(fobj, size: int, where: str) -> bytearray:
    """``size`` bytes of ``fobj``, read in chunks, so a shape larger than the file allocates
    no more than the file holds."""
    data = bytearray()
    while len(data) < size:
        chunk = fobj.read(min(READ_CHUNK, size - len(data)))
        if not chunk:
            raise DamagedPickleError(f"{where}: file ends inside an array's data "
                                     f"({len(data)} of {size} bytes)")
        data += chunk
    return data


def _read_joblib_array(where: str, state: dict, fobj, body_model: bool) -> np.ndarray:
    """The array that follows a joblib ``NumpyArrayWrapper`` in ``fobj``, laid out as joblib
    writes it (``NumpyArrayWrapper.write_array``, joblib/numpy_pickle.py): an object array as a
    nested pickle, read here with the restricted unpickler; any other array as a padding-length
    byte and that many padding bytes (when ``numpy_array_alignment_bytes`` is set, joblib >= 1.2
    on uncompressed files), then its raw data in ``order``. Returned in native byte order."""
    dtype, shape, order = state.get("dtype"), state.get("shape"), state.get("order", "C")
    if (not isinstance(dtype, np.dtype) or order not in ("C", "F") or not isinstance(shape, tuple)
            or not all(isinstance(n, int | np.integer) and not isinstance(n, bool) and n >= 0 for n in shape)):
        raise DamagedPickleError(
            f"{where}: joblib array with dtype {dtype!r}, shape {shape!r}, order {order!r}: "
            f"expected a numpy dtype, a tuple of sizes and 'C' or 'F'"
        )
    if dtype.hasobject:
        array = _RestrictedUnpickler(where, fobj, body_model).load()
        if not isinstance(array, np.ndarray):
            raise DamagedPickleError(f"{where}: joblib object array holds a {type(array).__name__}")
        return array
    if state.get("numpy_array_alignment_bytes") is not None:
        _read_exact(fobj, _read_exact(fobj, 1, where)[0], where)
    count = math.prod(int(n) for n in shape)
    array = np.frombuffer(_read_exact(fobj, count * dtype.itemsize, where), dtype=dtype, count=count)
    array = array.reshape(shape[::-1]).T if order == "F" else array.reshape(shape)
    return array if dtype.isnative else array.astype(dtype.newbyteorder("="))


def _as_array(path: Path, obj: _PickledState) -> np.ndarray:
    state = obj.state
    if {"data", "indices", "indptr"} <= state.keys():
        shape = tuple(int(v) for v in state.get("_shape", state.get("shape", ())))
        if len(shape) != 2:
            raise pickle.UnpicklingError(f"{path}: {obj.source} without a 2-d shape (found {shape})")
        indptr, indices, data = (np.asarray(state[k]) for k in ("indptr", "indices", "data"))
        by_column = obj.source.endswith("csc_matrix")
        major_shape = shape[::-1] if by_column else shape  # (compressed axis, other axis)
        if (indptr.shape != (major_shape[0] + 1,) or indices.shape != data.shape
                or indptr[0] != 0 or indptr[-1] != data.size or (np.diff(indptr) < 0).any()
                or (indices.size and not 0 <= indices.min() <= indices.max() < major_shape[1])):
            raise pickle.UnpicklingError(f"{path}: {obj.source} with inconsistent indptr/indices/data")
        dense = np.zeros(major_shape, dtype=data.dtype)
        np.add.at(dense, (np.repeat(np.arange(major_shape[0]), np.diff(indptr)), indices), data)
        return dense.T if by_column else dense
    if "x" in state:
        return np.asarray(state["x"])
    raise pickle.UnpicklingError(
        f"{path}: {obj.source} holds no stored array (keys {sorted(state)}): only chumpy arrays "
        f"with their values ('x') and sparse matrices are read from a body model (nothing was run)"
    )


def _resolve(path: Path, value: Any) -> Any:
    """``value`` with every stand-in replaced by its numpy array (dicts, lists, tuples)."""
    if isinstance(value, _PickledState):
        return _as_array(path, value)
    if isinstance(value, dict):
        return {k: _resolve(path, v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return type(value)(_resolve(path, v) for v in value)
    return value


def load_pickle(path: str | os.PathLike, body_model: bool = False) -> Any:
    """Load a pickle or joblib file (optionally compressed) through the allowlist.

    ``body_model``: also read chumpy arrays and scipy.sparse matrices, as plain numpy
    arrays (SMPL-H / SMPL-X .pkl files; see the module docstring).
    """
    path = Path(path)
    with open(path, "rb") as f:
        with _validate_fileobject_and_memmap(f, str(path), None) as (fobj, _):
            if isinstance(fobj, str):  # joblib's answer for its < 0.10 format (arrays in side files)
                raise DamagedPickleError(f"{path}: a joblib < 0.10 file, which is not read: "
                                         f"load and dump it again with a current joblib")
            try:
                value = _RestrictedUnpickler(str(path), fobj, body_model=body_model).load()
            except (UnsafePickleError, DamagedPickleError):
                raise
            except (pickle.UnpicklingError, EOFError, ValueError, TypeError, IndexError, KeyError,
                    AttributeError, ImportError, MemoryError) as exc:
                raise DamagedPickleError(f"{path}: corrupt or truncated pickle "
                                         f"({type(exc).__name__}: {exc})") from exc
    return _resolve(path, value) if body_model else value


def loads(data: bytes, where: str) -> Any:
    """Restricted unpickling of an in-memory pickle (``where`` names it in errors)."""
    return _RestrictedUnpickler(where, io.BytesIO(data)).load()


def load_npz(path: str | os.PathLike) -> dict[str, Any]:
    """Read every array of an .npz; object arrays (pickled) go through the allowlist.

    ``np.load(allow_pickle=True)`` would run any pickle inside; here each member's .npy
    header is parsed and only its payload is unpickled, restricted. 0-d object arrays are
    returned as their element (GRAB stores dicts that way, read with ``.item()``).
    """
    path = Path(path)
    out: dict[str, Any] = {}
    try:
        archive = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise ValueError(f"{path}: not a readable .npz archive ({exc})") from exc
    with archive:
        for member in archive.namelist():
            key = member[:-4] if member.endswith(".npy") else member
            with archive.open(member) as f:
                version = np.lib.format.read_magic(f)
                read_header = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                               else np.lib.format.read_array_header_2_0)
                shape, _, dtype = read_header(f)
                if dtype.hasobject:
                    value = loads(f.read(), f"{path}[{key}]")
                    if shape == () and isinstance(value, np.ndarray) and value.shape == ():
                        value = value.item()
                    out[key] = value
                else:
                    f.seek(0)
                    out[key] = np.lib.format.read_array(f, allow_pickle=False)
    return out
