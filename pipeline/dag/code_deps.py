"""Which project files a DVC stage's command runs, and which of them its deps leave out.

A stage whose code changed must show as changed in ``dvc status``; DVC only knows the
files listed under ``deps``. The files a command runs are found statically: the module
that defines the ``interact`` subcommand, then every project module it imports
(transitively, imports inside functions included), the ``__init__`` of every package on
the way (importing ``a.b.c`` runs ``a/__init__.py`` and ``a/b/__init__.py``), and the
data files that ship beside those modules (JSON, prompts: package data read at run time).

``stages/cli.py`` (the dispatcher) counts as a dependency of every stage, but not the
modules of the other subcommands: its ``COMMANDS`` table maps names to modules, imported
only for the subcommand that runs.

What this cannot see: modules imported by a computed name (``import_module(f"...{x}")``).
A stage that does that lists the whole package as a dep (``pipeline/synth`` for the
fixture build).
"""

from __future__ import annotations

import ast
import shlex
from collections.abc import Iterable
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import yaml

PROJECT_PACKAGES = ("pipeline", "stages", "schemas")
CLI_MODULE = "stages.cli"
DATA_SUFFIXES = {".json", ".yaml", ".yml", ".txt", ".md", ".npy", ".npz", ".csv"}
PACKAGE_SHARE = 0.5  # a pipeline package stands for its files where a stage runs this share of them
# the build DAG's files: the root's, and one per stage that runs per source (each with its lock)
DVC_FILES = ("dvc.yaml", "dag/*/dvc.yaml")


def dvc_files(root: Path) -> list[Path]:
    """The project's dvc.yaml files (``DVC_FILES``), the root's first."""
    root = Path(root)
    return [p for pattern in DVC_FILES for p in sorted(root.glob(pattern)) if p.is_file()]


def pipeline_entries(root: Path) -> dict[str, dict]:
    """Every entry of the project's dvc.yaml files as written (stage or ``foreach`` group name
    -> its body, ``foreach`` unexpanded), across the files; a name in two files is refused."""
    out: dict[str, dict] = {}
    for path in dvc_files(root):
        for name, body in (yaml.safe_load(path.read_text()) or {}).get("stages", {}).items():
            if name in out:
                raise ValueError(f"{path}: stage {name!r} is defined in another dvc.yaml as well")
            out[name] = body
    return out


@dataclass(frozen=True)
class StageCode:
    """One expanded DVC stage (``ingest@grab``): its command, code deps and what they miss."""

    name: str
    cmd: str
    dvcfile: str  # the dvc.yaml that defines it, relative to the project root
    files: tuple[str, ...]  # project files the command runs (relative, posix)
    deps: tuple[str, ...]  # every dep path of the stage as dvc.yaml resolves it
    missing: tuple[str, ...]  # files not covered by any dep


def module_path(module: str, root: Path) -> Path | None:
    """The source file of a project module (``pipeline.store`` -> pipeline/store/__init__.py)."""
    base = root.joinpath(*module.split("."))
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def _resolve_relative(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    parts = module.split(".")
    if not is_package:
        parts = parts[:-1]
    if node.level > 1:
        parts = parts[: len(parts) - (node.level - 1)]
    return ".".join([*parts, node.module] if node.module else parts)


def _is_module_name(text: str) -> bool:
    parts = text.split(".")
    return len(parts) > 1 and parts[0] in PROJECT_PACKAGES and all(p.isidentifier() for p in parts)


@dataclass
class Imports:
    """What one file names of the project: ``modules`` it imports (or names as a string
    constant, e.g. for ``import_module``), ``by_key`` modules picked at run time from a dict
    literal ``{"grab": "pipeline.sources.grab", ...}`` (the stage's ``--source`` chooses one),
    and ``prefixes`` of computed names (``f"pipeline.synth.native.{source}"``)."""

    modules: set[str]
    by_key: dict[str, str]
    prefixes: set[str]


def imported_modules(path: Path, module: str) -> Imports:
    """See `_imported_modules`; parsed once per file version (a check walks ~60 stages)."""
    return _imported_modules(str(path), module, path.stat().st_mtime_ns)


@lru_cache(maxsize=4096)
def _imported_modules(path_str: str, module: str, _mtime_ns: int) -> Imports:
    """Project modules named by one file (import statements anywhere in it, module-name
    strings, keyed module tables and computed-name prefixes).

    ``from pkg import name`` yields ``pkg`` and ``pkg.name`` (kept only where a file exists).
    """
    path = Path(path_str)
    tree = ast.parse(path.read_text(), filename=str(path))
    is_package = path.name == "__init__.py"
    found: set[str] = set()
    by_key: dict[str, str] = {}
    prefixes: set[str] = set()
    keyed_values: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            pairs = [(k.value, v.value) for k, v in zip(node.keys, node.values, strict=True)
                     if isinstance(k, ast.Constant) and isinstance(v, ast.Constant)
                     and isinstance(k.value, str) and isinstance(v.value, str)]
            if pairs and all(_is_module_name(v) for _, v in pairs):
                by_key.update(pairs)
                keyed_values.update(id(v) for v in node.values)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = _resolve_relative(node, module, is_package) if node.level else (node.module or "")
            found.add(base)
            found.update(f"{base}.{alias.name}" for alias in node.names)
        elif (isinstance(node, ast.Constant) and isinstance(node.value, str)
              and id(node) not in keyed_values and _is_module_name(node.value)):
            found.add(node.value)
        elif (isinstance(node, ast.JoinedStr) and node.values and isinstance(node.values[0], ast.Constant)
              and str(node.values[0].value).startswith(PROJECT_PACKAGES)
              and str(node.values[0].value).endswith(".")):
            prefixes.add(str(node.values[0].value).rstrip("."))
    keep = {m for m in found if m.split(".")[0] in PROJECT_PACKAGES}
    return Imports(keep, by_key, prefixes)


def _with_parents(module: str) -> list[str]:
    parts = module.split(".")
    return [".".join(parts[: i + 1]) for i in range(len(parts))]


def _data_files(module_file: Path) -> list[Path]:
    """Non-Python files beside a module and in its data folders (sub-folders that are not packages)."""
    folder = module_file.parent
    out = [p for p in folder.iterdir() if p.is_file() and p.suffix in DATA_SUFFIXES]
    for sub in folder.iterdir():
        if sub.is_dir() and not (sub / "__init__.py").exists() and sub.name != "__pycache__":
            out.extend(p for p in sub.rglob("*") if p.is_file() and p.suffix in DATA_SUFFIXES)
    return out


def _package_modules(package: str, root: Path) -> list[str]:
    folder = root.joinpath(*package.split("."))
    return [".".join(p.relative_to(root).with_suffix("").parts) for p in folder.rglob("*.py")
            if "__pycache__" not in p.parts]


def import_closure(modules: Iterable[str], root: Path, key: str | None = None) -> set[Path]:
    """Every project file that importing ``modules`` runs, plus the data files beside them.

    ``key`` is the stage's ``--source``: of a keyed module table only its entry is taken
    (all entries without a key); a computed-name prefix takes its whole package.
    """
    seen: set[str] = set()
    files: set[Path] = set()
    todo = [m for name in modules for m in _with_parents(name)]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        path = module_path(name, root)
        if path is None:
            continue
        files.add(path)
        files.update(_data_files(path))
        named = imported_modules(path, name)
        picked = [named.by_key[key]] if key in named.by_key else ([] if key else list(named.by_key.values()))
        wider = [m for prefix in named.prefixes for m in _package_modules(prefix, root)]
        for dep in [*named.modules, *picked, *wider]:
            todo.extend(m for m in _with_parents(dep) if m not in seen)
    return files


def subcommand_modules(root: Path) -> dict[str, str]:
    """``interact`` subcommand name -> module that defines it, read from the ``COMMANDS``
    table of stages/cli.py (``{"name": ("module", "attribute", panel), ...}``)."""
    cli = module_path(CLI_MODULE, root)
    tree = ast.parse(cli.read_text(), filename=str(cli))
    for node in ast.walk(tree):
        target = node.target if isinstance(node, ast.AnnAssign) else (
            node.targets[0] if isinstance(node, ast.Assign) and len(node.targets) == 1 else None)
        if isinstance(target, ast.Name) and target.id == "COMMANDS" and isinstance(node.value, ast.Dict):
            return {key.value: value.elts[0].value for key, value in zip(node.value.keys, node.value.values, strict=True)
                    if isinstance(key, ast.Constant) and isinstance(value, ast.Tuple)
                    and isinstance(value.elts[0], ast.Constant)}
    raise ValueError(f"{cli}: no COMMANDS table of subcommand -> (module, attribute, panel)")


def command_module(cmd: str, commands: dict[str, str]) -> tuple[str | None, str | None]:
    """(module behind a stage command such as ``interact ingest --source grab``, its source)."""
    words = shlex.split(cmd)
    if len(words) < 2 or words[0] != "interact":
        return None, None
    source = None
    for flag in ("--source", "-s"):
        if flag in words[:-1]:
            source = words[words.index(flag) + 1]
    return commands.get(words[1]), source


def covered(path: str, deps: Iterable[str]) -> bool:
    """True where a dep is the file itself or a folder above it."""
    return any(path == d or path.startswith(d.rstrip("/") + "/") for d in deps)


def command_files(module: str, root: Path, source: str | None = None) -> set[str]:
    """Relative paths of every project file a subcommand's module runs (dispatcher included)."""
    files = import_closure([module], root, source) | {module_path(CLI_MODULE, root)}
    return {p.relative_to(root).as_posix() for p in files}


def check_stages(dvc_root: Path, code_root: Path | None = None) -> list[StageCode]:
    """Every stage of ``dvc_root``'s dvc.yaml files (``DVC_FILES``; foreach expanded by DVC
    itself) with the code files its command runs and the ones its deps miss. ``code_root``
    holds the project's packages (default: ``dvc_root``)."""
    import tempfile

    from dvc.repo import Repo

    code_root = Path(code_root or dvc_root).resolve()
    dvc_root = Path(dvc_root).resolve()
    commands = subcommand_modules(code_root)
    out: list[StageCode] = []
    # DVC reads the dvc.lock beside each dvc.yaml, and a `dvc repro` running meanwhile may have
    # one half-written (an empty lock fails DVC's schema): read a copy without them.
    with tempfile.TemporaryDirectory(prefix="interact-dag-") as tmp:
        copy = Path(tmp)
        (copy / ".dvc").mkdir()
        for path in [*dvc_files(dvc_root), dvc_root / "params.yaml"]:
            if path.is_file():
                target = copy / path.relative_to(dvc_root)
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_bytes(path.read_bytes())
        with Repo(str(copy), config={"core": {"no_scm": True}}) as repo:
            for stage in repo.index.stages:
                cmd = stage.cmd if isinstance(stage.cmd, str) else " && ".join(stage.cmd)
                deps = tuple(str(d.def_path) for d in stage.deps)  # relative to the stage's wdir, the root
                module, source = command_module(cmd, commands)
                files = tuple(sorted(command_files(module, code_root, source))) if module else ()
                missing = tuple(f for f in files if not covered(f, deps))
                dvcfile = Path(stage.dvcfile.path).relative_to(copy).as_posix()
                out.append(StageCode(stage.name, cmd, dvcfile, files, deps, missing))
    return out


def is_code_dep(dep: str) -> bool:
    """A dep that names project code (as opposed to data, params or body models)."""
    return dep.split("/")[0] in PROJECT_PACKAGES


def minimal_cover(files: Iterable[str], root: Path) -> list[str]:
    """Short list of paths covering ``files``: a package folder of ``pipeline`` stands for
    its files where the stage runs at least ``PACKAGE_SHARE`` of them, any other folder
    (``schemas``, which every stage imports whole) where it runs all of them; else files
    are listed. Each dep is four lines of dvc.lock, which DVC parses and rewrites in full
    after every stage it runs (68 stages x ~1700 deps made that 150 s of a fixture build):
    a folder that stands for a few files a stage does not run costs that stage a rerun when
    one of them changes (its outputs then hash the same, so nothing downstream reruns); a
    file it runs is never left out."""
    wanted = set(files)
    listed: dict[str, set[str]] = {}

    def all_files(folder: str) -> set[str]:
        if folder not in listed:
            listed[folder] = {p.relative_to(root).as_posix() for p in (root / folder).rglob("*")
                              if p.is_file() and (p.suffix == ".py" or p.suffix in DATA_SUFFIXES)
                              and "__pycache__" not in p.parts}
        return listed[folder]

    def stands_for(folder: str) -> bool:
        every = all_files(folder)
        used = len(every & wanted)
        if folder.startswith("pipeline/"):
            return used >= PACKAGE_SHARE * len(every)
        return folder in PROJECT_PACKAGES[1:] and every <= wanted  # stages, schemas: whole or not at all

    out: set[str] = set()
    for f in sorted(wanted):
        parts = f.split("/")
        chosen = f
        for depth in range(1, len(parts)):  # the highest folder that may stand for it
            folder = "/".join(parts[:depth])
            if folder != "pipeline" and stands_for(folder):
                chosen = folder
                break
        out.add(chosen)
    return sorted(out)


def group_code_deps(stages: Iterable[StageCode], root: Path) -> dict[str, list[str]]:
    """Code deps per dvc.yaml entry (a stage, or a ``foreach`` group ``name@key``): files all
    members run, plus per-member files written once as a ``${key}`` template where the
    member's key names them (``pipeline/sources/${key}.py``); anything else is listed whole."""
    members: dict[str, dict[str, set[str]]] = {}
    for stage in stages:
        name, _, key = stage.name.partition("@")
        members.setdefault(name, {})[key] = set(stage.files)
    out: dict[str, list[str]] = {}
    for name, by_key in members.items():
        common = set.intersection(*by_key.values())
        templated: set[str] = set()
        extra: set[str] = set()
        for key, files in by_key.items():
            for f in files - common:
                stem = f.replace(f"/{key}.py", "/${key}.py").replace(f"/{key}/", "/${key}/")
                templated.add(stem) if key and stem != f else extra.add(f)
        ok = {t for t in templated
              if all(t.replace("${key}", k) in fs for k, fs in by_key.items())}
        extra |= {t.replace("${key}", k) for t in templated - ok for k in by_key
                  if t.replace("${key}", k) in by_key[k]}
        cover = minimal_cover(common | extra, root)
        out[name] = [*cover, *sorted(t for t in ok if not covered(t, cover))]
    return out


def write_code_deps(dvc_root: Path, code_root: Path | None = None) -> dict[str, list[str]]:
    """Rewrite the code deps of every stage in the project's dvc.yaml files from the imports.
    Returns stage (or foreach group) -> new code deps.

    Each file is edited line by line: only the lines of code deps change (the old ones go,
    the new ones follow the stage's other deps; one that stays keeps its line), so every
    other line - data and params deps with their comments, blank lines, comments between
    stages - stays as written."""
    dvc_root = Path(dvc_root).resolve()
    code_root = Path(code_root or dvc_root).resolve()
    per_group = group_code_deps(check_stages(dvc_root, code_root), code_root)
    written: dict[str, list[str]] = {}
    for path in dvc_files(dvc_root):
        written |= _rewrite_code_deps(path, per_group)
    return written


def _rewrite_code_deps(path: Path, per_group: dict[str, list[str]]) -> dict[str, list[str]]:
    """Write ``per_group``'s code deps into the entries of one dvc.yaml (`write_code_deps`)."""
    text = path.read_text()
    lines = text.splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines[-1] += "\n"  # a dep may be written after the last line
    dropped: set[int] = set()
    inserted: dict[int, list[str]] = {}  # line index -> lines written before it
    written: dict[str, list[str]] = {}
    for name, deps in _deps_lists(text, path):
        if name not in per_group:
            continue
        code = [i for i, d in enumerate(deps) if is_code_dep(str(d))]
        kept = [i for i in range(len(deps)) if i not in code]
        at = [deps.lc.item(i)[0] for i in range(len(deps))]  # each dep's line
        first = code[0] if code else kept[-1]
        prefix = lines[at[first]][: deps.lc.item(first)[1]]  # indent and "- " as written
        if code and (not kept or at[code[0]] > at[kept[-1]]):
            where = at[code[0]]  # where the code deps were
        else:
            where = at[kept[-1]] + 1  # after the other deps
        dropped.update(at[i] for i in code)
        before = {str(deps[i]): lines[at[i]] for i in code}  # a dep that stays keeps its line
        inserted[where] = [before.get(dep) or f"{prefix}{_plain(dep, path)}\n" for dep in per_group[name]]
        written[name] = per_group[name]
    out = []
    for i, line in enumerate([*lines, ""]):
        out.extend(inserted.get(i, []))
        if i not in dropped:
            out.append(line)
    path.write_text("".join(out))
    return written


def _deps_lists(text: str, path: Path) -> list[tuple[str, object]]:
    """(stage or foreach group, its deps as ruamel's CommentedSeq, which knows each item's
    line) for every entry of dvc.yaml's ``stages`` with deps; refuses deps it cannot edit by
    line (a flow list ``[a, b]``, two deps on one line)."""
    from ruamel.yaml import YAML

    doc = YAML().load(text)
    out = []
    for name, body in doc["stages"].items():
        spec = body.get("do", body)
        if "deps" not in spec:
            continue
        deps = spec["deps"]
        rows = [deps.lc.item(i)[0] for i in range(len(deps))]
        if deps.fa.flow_style() or len(set(rows)) != len(rows) or not deps:
            raise ValueError(f"{path}: {name}: deps must be a block list, one dep per line, "
                             "for `interact dag write` to rewrite their code lines")
        out.append((name, deps))
    return out


def _plain(dep: str, path: Path) -> str:
    """``dep`` as a plain YAML scalar; refuses one that would need quotes."""
    if yaml.safe_load(f"- {dep}") != [dep]:
        raise ValueError(f"{path}: code dep {dep!r} is not a plain YAML scalar")
    return dep
