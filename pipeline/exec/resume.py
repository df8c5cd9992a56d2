"""Checkpoints of a per-sequence stage, so that a stage killed half-way and run again does
only the sequences it had not finished.

The stage process saves each sequence's result as it arrives in the stage's working folder,
``.<out>.resume/`` beside the output folder (outside it: DVC removes a stage's outputs
before it runs the stage, and the output is replaced whole at commit). A rerun whose
fingerprint is the same (`run_fingerprint`: stage, source, the input folder's files, the
tasks' settings, the code the worker runs) loads those results instead of running
them; with any other fingerprint the folder is emptied first. After the output is committed
the folder is removed. Each checkpoint is written whole (a temporary name, then a rename),
so a kill mid-write leaves no half of one.

Checkpoints are pickles: they are written and read by the stage process alone, in a folder
the stage owns, and hold exactly what the worker returned (rows with their Python and numpy
values, arrays), so that a resumed output is byte for byte an uninterrupted one.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import pickle
import shutil
import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

RESUME_MARK = ".resume"
FINGERPRINT_FILE = "fingerprint.json"
CHECKPOINT_SUFFIX = ".pkl"
TMP_MARK = ".tmp-"


def resume_dir(out_dir: str | os.PathLike) -> Path:
    """The working folder of the stage writing ``out_dir``: ``<parent>/.<name>.resume``."""
    out = Path(out_dir)
    return out.parent / f".{out.name}{RESUME_MARK}"


def canonical(value: Any, modules: set[str] | None = None) -> Any:
    """``value`` as JSON-able data whose text is the same in every process (dict keys and
    sets sorted, arrays by their bytes' hash, a `Path` with its size and modification time,
    so that a settings file that changed changes the fingerprint). ``modules`` collects the
    modules of the dataclasses and pydantic models met (their code is the settings' meaning).
    Anything else is taken by its repr: where that holds a memory address, the fingerprint
    differs between runs and the stage starts over (never reuses a wrong result)."""
    def walk(v: Any) -> Any:
        if v is None or isinstance(v, (bool, int, float, str)):
            return v
        if isinstance(v, np.generic):
            return v.item()
        if isinstance(v, np.ndarray):
            return {"ndarray": v.dtype.str, "shape": list(v.shape),
                    "sha256": hashlib.sha256(np.ascontiguousarray(v).tobytes()).hexdigest()}
        if isinstance(v, Path):
            st = v.stat() if v.exists() else None
            return {"path": str(v), "size": st and st.st_size, "mtime_ns": st and st.st_mtime_ns}
        if hasattr(v, "model_dump") and not isinstance(v, type):  # a pydantic model
            if modules is not None:
                modules.add(type(v).__module__)
            return {"model": type(v).__qualname__,
                    "fields": walk({name: getattr(v, name) for name in type(v).model_fields})}
        if dataclasses.is_dataclass(v) and not isinstance(v, type):
            if modules is not None:
                modules.add(type(v).__module__)
            return {"dataclass": type(v).__qualname__,
                    "fields": {f.name: walk(getattr(v, f.name)) for f in dataclasses.fields(v)}}
        if isinstance(v, dict):
            return {"dict": sorted(([walk(k), walk(x)] for k, x in v.items()), key=json.dumps)}
        if isinstance(v, (set, frozenset)):
            return {"set": sorted((walk(x) for x in v), key=json.dumps)}
        if isinstance(v, (list, tuple)):
            return [walk(x) for x in v]
        return {"repr": repr(v)}

    return walk(value)


def folder_files(folder: str | os.PathLike) -> list[tuple[str, int, int]]:
    """(relative path, size, modification time in ns) of every file under ``folder``, sorted:
    a rebuilt input (a new upstream run, a `dvc checkout` of another version) differs."""
    root = Path(folder)
    out = []
    for path in sorted(root.rglob("*")):
        if path.is_file():
            st = path.stat()
            out.append((path.relative_to(root).as_posix(), st.st_size, st.st_mtime_ns))
    return out


def code_digest(modules: Iterable[str]) -> str:
    """sha256 over the names and bytes of every ``.py`` file of the top-level packages of
    ``modules`` (imported module names; ``pipeline``, ``stages``, ``schemas``): a fix to the
    code that made the checkpoints makes them stale. Whole packages, where the stage runs a
    part of them: which modules a process has imported depends on how it was started, and an
    edit anywhere in them only costs a fresh start. A package's folder is found from the
    module's file, the same however the process imported it."""
    roots: dict[str, Path] = {}
    for name in modules:
        module = sys.modules.get(name)
        file = getattr(module, "__file__", None)
        if file is None:
            continue
        path = Path(file).resolve()
        depth = name.count(".") + (path.name == "__init__.py")
        roots[name.split(".")[0]] = path.parents[depth - 1] if depth else path
    h = hashlib.sha256()
    for top, root in sorted(roots.items()):
        for path in sorted(root.rglob("*.py")) if root.is_dir() else [root]:
            h.update(f"{top}:{path.relative_to(root).as_posix()}".encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def run_fingerprint(stage: str, source: str, in_dir: str | os.PathLike, worker: Callable, config: Any
                    ) -> dict[str, str]:
    """What decides a stage's per-sequence results, part name -> sha256: ``stage`` and
    ``source``, ``input`` (the input folder's files, `folder_files`), ``worker`` (its name),
    ``settings`` (the tasks' config, `canonical`) and ``code`` (the packages of the
    worker, of the stage loop and of the settings' types, `code_digest`)."""
    worker_module = getattr(worker, "__module__", None) or type(worker).__module__
    modules = {worker_module, "pipeline.exec.stage_loop"}
    settings = canonical(config, modules)
    parts = {"stage": [stage, source], "input": folder_files(in_dir),
             "worker": f"{worker_module}.{getattr(worker, '__qualname__', repr(worker))}", "settings": settings,
             "code": code_digest(modules)}
    return {k: hashlib.sha256(json.dumps(v, sort_keys=True).encode()).hexdigest() for k, v in sorted(parts.items())}


class Checkpoints:
    """The per-sequence results saved in one stage's working folder (`resume_dir`).

    Opening with a fingerprint (`run_fingerprint`) other than the folder's removes it;
    ``stale`` then names the parts that differed (what a killed write left half-done is
    dropped too). `save` writes one sequence's result whole (the folder is made at the
    first); `load` gives it back; `has` says whether a sequence is saved."""

    def __init__(self, folder: str | os.PathLike, fingerprint: dict[str, str]):
        self.folder = Path(folder)
        stamp = self.folder / FINGERPRINT_FILE
        self.stale: list[str] = []
        if self.folder.is_dir():
            try:
                saved = json.loads(stamp.read_text())
            except (OSError, ValueError):
                saved = {}
            self.stale = sorted(k for k in set(saved) | set(fingerprint) if saved.get(k) != fingerprint.get(k))
            if self.stale:
                shutil.rmtree(self.folder)
            else:
                for tmp in self.folder.glob(f".*{TMP_MARK}*"):
                    tmp.unlink()
        self._fingerprint = fingerprint

    def _path(self, seq_id: str) -> Path:
        return self.folder / f"{hashlib.sha256(seq_id.encode()).hexdigest()[:32]}{CHECKPOINT_SUFFIX}"

    def has(self, seq_id: str) -> bool:
        return self._path(seq_id).is_file()

    def save(self, seq_id: str, result: Any) -> None:
        if not self.folder.is_dir():  # made at the first result: a stage refused before any leaves none
            self.folder.mkdir(parents=True)
            _write_whole(self.folder / FINGERPRINT_FILE, json.dumps(self._fingerprint, indent=1, sort_keys=True).encode())
        _write_whole(self._path(seq_id), pickle.dumps((seq_id, result), protocol=pickle.HIGHEST_PROTOCOL))

    def load(self, seq_id: str) -> Any:
        path = self._path(seq_id)
        with path.open("rb") as f:
            saved_id, result = pickle.load(f)
        if saved_id != seq_id:
            raise ValueError(f"{path}: checkpoint of {saved_id!r}, expected {seq_id!r}")
        return result

    def remove(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)


def _write_whole(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}{TMP_MARK}{os.getpid()}")
    with tmp.open("wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
