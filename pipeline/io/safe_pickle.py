"""Restricted unpickling for the pickle-based releases (GRAB npz object arrays, OMOMO
joblib, InterCap and IMHD pkl).

Unpickling runs whatever callables a file names. These loaders admit only the globals
needed to rebuild numpy arrays, dtypes, scalars and builtin containers; a file that asks
for anything else is refused with `UnsafePickleError` naming the file and the global,
before that global is imported or called.
"""

from __future__ import annotations

import io
import os
import pickle
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
from joblib import numpy_pickle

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
        ("joblib.numpy_pickle", "NumpyArrayWrapper"),
        ("collections", "OrderedDict"),
        ("builtins", "set"),
        ("builtins", "frozenset"),
        ("builtins", "slice"),
        ("builtins", "complex"),
        ("builtins", "bytearray"),
        ("_codecs", "encode"),  # how protocol-2 pickles spell bytes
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


def _checked(path: str, module: str, name: str) -> None:
    if (module, name) not in ALLOWED_GLOBALS:
        raise UnsafePickleError(path, module, name)


class _RestrictedUnpickler(numpy_pickle.NumpyUnpickler):
    """joblib's unpickler (reads plain pickles and joblib's array wrappers) with an allowlist."""

    def __init__(self, path: str, fobj):
        super().__init__(path, fobj, ensure_native_byte_order=True)
        self.encoding = "latin1"  # py2-era pickles store numpy buffers as latin-1 str

    def find_class(self, module: str, name: str):
        _checked(self.filename, module, name)
        if module == "copy_reg":
            module = "copyreg"
        return super().find_class(module, name)


def load_pickle(path: str | os.PathLike) -> Any:
    """Load a pickle or joblib file (optionally compressed) through the allowlist."""
    path = Path(path)
    with open(path, "rb") as f:
        with numpy_pickle._validate_fileobject_and_memmap(f, str(path), None) as (fobj, _):
            try:
                return _RestrictedUnpickler(str(path), fobj).load()
            except UnsafePickleError:
                raise
            except (pickle.UnpicklingError, EOFError, ValueError, TypeError, IndexError) as exc:
                raise pickle.UnpicklingError(f"{path}: corrupt or truncated pickle ({exc})") from exc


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
