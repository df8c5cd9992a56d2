"""What a build recorded in its lock files, and two builds compared output by output.

DVC writes one ``dvc.lock`` beside each dvc.yaml (the root's and ``dag/<stage>/``'s): per
stage, the hash of every dep and out. Two clean builds of one commit are deterministic
where every out hashes the same; a stage whose outs differ made other bytes from the same
inputs (or from other inputs, where an upstream stage already differed: `compare_builds`
reports both, and which differing stages have only identical inputs).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from pipeline.dag.code_deps import DVC_FILES

HASH_KEYS = ("md5", "etag", "checksum")  # what DVC names an entry's content hash by, remote kind aside


@dataclass(frozen=True)
class Entry:
    """One dep or out of a locked stage."""

    stage: str  # as DVC names it, `correct@grab`
    lockfile: str  # relative to the project root, `dag/correct/dvc.lock`
    path: str
    hash: str | None  # None where the lock holds no content hash (an out never built)


@dataclass
class Comparison:
    """Two builds' lock files compared: outs (and deps) keyed by (lockfile, stage, path)."""

    same: list[Entry] = field(default_factory=list)
    differ: list[tuple[Entry, Entry]] = field(default_factory=list)
    only_first: list[Entry] = field(default_factory=list)
    only_second: list[Entry] = field(default_factory=list)
    # stages whose outs differ although every dep and param they recorded is the same in both builds
    from_same_inputs: set[str] = field(default_factory=set)

    def stages(self, entries: Iterable[Entry]) -> list[str]:
        return sorted({e.stage for e in entries})

    def differing_stages(self) -> list[str]:
        return self.stages(a for a, _ in self.differ)


def lock_files(root: Path) -> list[Path]:
    """The project's lock files, one beside each of its dvc.yaml files, the root's first."""
    root = Path(root)
    found = [p.with_name("dvc.lock") for pattern in DVC_FILES for p in sorted(root.glob(pattern))]
    return [p for p in found if p.is_file()]


def _hash(item: dict) -> str | None:
    return next((str(item[k]) for k in HASH_KEYS if item.get(k)), None)


def locked_stages(root: Path) -> dict[tuple[str, str], dict]:
    """(lockfile, stage) -> what the stage's lock entry records (cmd, deps, params, outs), for
    every lock file of the project, each read once. Raises ValueError naming a lock file DVC
    would not read."""
    root = Path(root)
    out: dict[tuple[str, str], dict] = {}
    for path in lock_files(root):
        rel = path.relative_to(root).as_posix()
        try:
            doc = yaml.safe_load(path.read_text())
        except yaml.YAMLError as err:
            raise ValueError(f"{path}: not YAML ({err})") from None
        stages = (doc or {}).get("stages")
        if not isinstance(stages, dict):
            raise ValueError(f"{path}: field 'stages': expected a mapping of stage -> deps/outs, found {type(stages).__name__}")
        out.update({(rel, stage): body or {} for stage, body in stages.items()})
    return out


def _entries(stages: dict[tuple[str, str], dict], kind: str) -> dict[tuple[str, str, str], Entry]:
    return {(rel, stage, item["path"]): Entry(stage, rel, item["path"], _hash(item))
            for (rel, stage), body in stages.items() for item in body.get(kind) or []}


def locked_entries(root: Path, kind: str = "outs") -> dict[tuple[str, str, str], Entry]:
    """(lockfile, stage, path) -> `Entry` for every ``kind`` (``outs`` | ``deps``) of every
    stage in the project's lock files (see `locked_stages`)."""
    return _entries(locked_stages(root), kind)


def compare_builds(first: Path, second: Path) -> Comparison:
    """Every out the two projects' lock files record, compared by content hash."""
    stages_a, stages_b = locked_stages(first), locked_stages(second)
    a, b = _entries(stages_a, "outs"), _entries(stages_b, "outs")
    result = Comparison()
    for key, entry in a.items():
        if key not in b:
            result.only_first.append(entry)
        elif entry.hash is not None and entry.hash == b[key].hash:
            result.same.append(entry)
        else:
            result.differ.append((entry, b[key]))
    result.only_second = [e for k, e in b.items() if k not in a]
    deps_a, deps_b = _entries(stages_a, "deps"), _entries(stages_b, "deps")
    for stage in result.differing_stages():
        mine = {k: e.hash for k, e in deps_a.items() if k[1] == stage}
        if (mine and mine == {k: e.hash for k, e in deps_b.items() if k[1] == stage}
                and _params(stages_a, stage) == _params(stages_b, stage)):
            result.from_same_inputs.add(stage)
    return result


def _params(stages: dict[tuple[str, str], dict], stage: str) -> list:
    """The params values (file -> {key: value}) that ``stage``'s lock entries recorded."""
    return [body.get("params") or {} for (_, name), body in sorted(stages.items()) if name == stage]
