"""dvc.yaml's code deps cover every project file a stage's command runs (design.md: "dvc.yaml
code deps cover every project file a stage's command imports"): a change there must show the
stage as changed in `dvc status`, never leave a stale shard that looks up to date."""

from __future__ import annotations

import shutil
import textwrap
from pathlib import Path

import pytest
from ruamel.yaml import YAML

from pipeline.dag.code_deps import (
    check_stages,
    dvc_files,
    group_code_deps,
    import_closure,
    imported_modules,
    minimal_cover,
    pipeline_entries,
    subcommand_modules,
    write_code_deps,
)

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def repo_stages():
    return check_stages(ROOT)


def test_every_stage_lists_the_code_it_runs(repo_stages):
    bad = {s.name: s.missing for s in repo_stages if s.missing}
    assert not bad, "stages whose dvc.yaml deps miss code they import (run `interact dag write`):\n" + \
        "\n".join(f"  {name}: {', '.join(files)}" for name, files in sorted(bad.items()))
    # every stage command resolves to a module: a cmd the checker cannot read would pass vacuously
    assert all(s.files for s in repo_stages), [s.name for s in repo_stages if not s.files]


def test_known_imports_are_found(repo_stages):
    """The two examples the issue names: slerp for resample, safe_pickle and the shared source
    helpers for ingest; and each ingest stage runs its own adapter only."""
    by_name = {s.name: set(s.files) for s in repo_stages}
    assert "pipeline/geometry/rotations.py" in by_name["resample@grab"]
    assert {"pipeline/sources/common.py", "pipeline/io/safe_pickle.py"} <= by_name["ingest@omomo"]
    assert "pipeline/sources/omomo.py" in by_name["ingest@omomo"]
    assert "pipeline/sources/grab.py" not in by_name["ingest@omomo"]


def _copy_project_dvc(tmp_path: Path) -> Path:
    for path in [*dvc_files(ROOT), ROOT / "params.yaml"]:
        (tmp_path / path.relative_to(ROOT)).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(path, tmp_path / path.relative_to(ROOT))
    shutil.copytree(ROOT / ".dvc", tmp_path / ".dvc", ignore=shutil.ignore_patterns("tmp", "cache"))
    return tmp_path


def test_a_removed_dep_is_named_with_its_stage(tmp_path):
    """On a copy of the dvc.yaml files with one code dep taken out, the check names the stages,
    their file and the missing file."""
    copy = _copy_project_dvc(tmp_path)
    yaml = YAML()
    path = copy / "dag" / "resample" / "dvc.yaml"
    doc = yaml.load(path.read_text())
    deps = doc["stages"]["resample"]["do"]["deps"]
    assert "pipeline/motion/resample.py" in deps
    deps.remove("pipeline/motion/resample.py")
    with path.open("w") as fh:
        yaml.dump(doc, fh)
    stages = {s.name: s for s in check_stages(copy, ROOT)}
    assert "pipeline/motion/resample.py" in stages["resample@grab"].missing, stages["resample@grab"].missing
    assert stages["resample@grab"].dvcfile == "dag/resample/dvc.yaml"
    assert all(not s.missing for n, s in stages.items() if not n.startswith("resample@"))


def test_a_lock_being_written_does_not_break_the_check(tmp_path):
    """`dvc repro` rewrites dvc.lock after every stage; the check reads dvc.yaml alone, so an
    empty or half-written lock beside it (a build running meanwhile) changes nothing."""
    copy = _copy_project_dvc(tmp_path)
    locks = [copy / "dvc.lock", copy / "dag" / "ingest" / "dvc.lock"]
    for lock in locks:
        lock.write_text("")
    names = {s.name for s in check_stages(copy, ROOT)}
    for lock in locks:
        lock.write_text("schema: '2.0'\nstages:\n  ingest@grab:\n    cmd: [")
    assert {s.name for s in check_stages(copy, ROOT)} == names and "ingest@grab" in names


def test_dvc_repro_from_the_root_runs_every_stage_of_every_file(tmp_path):
    """`dvc repro` (and `dvc exp run`) with no target runs the root dvc.yaml's stages and what
    they depend on: every stage of the dag/ files must be upstream of a root stage, or the
    build would silently leave it out. Read by DVC itself from a copy (no locks)."""
    import networkx as nx
    from dvc.repo import Repo

    copy = _copy_project_dvc(tmp_path)
    with Repo(str(copy), config={"core": {"no_scm": True}}) as repo:
        graph = repo.index.graph  # edges: stage -> the stages it depends on
        stages = set(graph.nodes)
        file_of = {s: Path(s.dvcfile.path).relative_to(repo.root_dir).as_posix() for s in stages}
        root = {s for s in stages if file_of[s] == "dvc.yaml"}
        reached = set(root).union(*(nx.descendants(graph, s) for s in root))
        files = set(file_of.values())
    assert len(files) > 1 and root, files  # the per-source stages are in files of their own
    assert not stages - reached, sorted(s.addressing for s in stages - reached)


def test_the_pipeline_entries_span_the_files_and_a_name_is_defined_once(tmp_path):
    entries = pipeline_entries(ROOT)
    assert {"synth-bodies", "release", "train"} <= set(entries)  # the root file's
    assert entries["correct"]["foreach"] == "${sources}" and entries["correct"]["do"]["wdir"] == "../.."
    copy = _copy_project_dvc(tmp_path)
    twice = copy / "dag" / "twice" / "dvc.yaml"
    twice.parent.mkdir()
    twice.write_text("stages:\n  release:\n    cmd: interact release\n")
    with pytest.raises(ValueError, match="twice/dvc.yaml: stage 'release' is defined in another"):
        pipeline_entries(copy)


def _package(tmp_path: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        path = tmp_path / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    return tmp_path


def test_imports_of_every_kind_are_followed(tmp_path):
    root = _package(tmp_path, {
        "pipeline/__init__.py": "",
        "pipeline/a/__init__.py": "from .b import f\n",
        "pipeline/a/b.py": "def f():\n    from pipeline.c import g\n    return g\n",
        "pipeline/a/data/table.json": "{}",
        "pipeline/c.py": "TABLE = {'x': 'pipeline.d.x', 'y': 'pipeline.d.y'}\n",
        "pipeline/d/__init__.py": "",
        "pipeline/d/x.py": "",
        "pipeline/d/y.py": "",
        "pipeline/e/__init__.py": "",
        "pipeline/e/z.py": "",
        "pipeline/unused.py": "",
        "stages/__init__.py": "",
        "stages/s.py": "import importlib\nimport pipeline.a\nm = importlib.import_module(f'pipeline.e.{1}')\n",
    })
    got = {p.relative_to(root).as_posix() for p in import_closure(["stages.s"], root, key="x")}
    assert got == {"pipeline/__init__.py", "pipeline/a/__init__.py", "pipeline/a/b.py",
                   "pipeline/a/data/table.json", "pipeline/c.py", "pipeline/d/__init__.py",
                   "pipeline/d/x.py", "pipeline/e/__init__.py", "pipeline/e/z.py",
                   "stages/__init__.py", "stages/s.py"}
    every_key = {p.relative_to(root).as_posix() for p in import_closure(["stages.s"], root)}
    assert {"pipeline/d/x.py", "pipeline/d/y.py"} <= every_key
    named = imported_modules(root / "pipeline/a/__init__.py", "pipeline.a")
    assert "pipeline.a.b" in named.modules


def test_cover_lists_a_package_folder_where_the_stage_runs_half_of_it(tmp_path):
    root = _package(tmp_path, {"pipeline/__init__.py": "", "pipeline/p/__init__.py": "",
                               "pipeline/p/one.py": "", "pipeline/p/two.py": "", "pipeline/p/three.py": "",
                               "schemas/__init__.py": "", "schemas/a.py": "", "stages/__init__.py": "",
                               "stages/s.py": "", "stages/t.py": ""})
    assert minimal_cover({"pipeline/p/__init__.py", "pipeline/p/one.py"}, root) == ["pipeline/p"]  # 2 of 4
    assert minimal_cover({"pipeline/p/one.py"}, root) == ["pipeline/p/one.py"]  # 1 of 4: listed
    assert minimal_cover({"pipeline/__init__.py"}, root) == ["pipeline/__init__.py"]  # never all of pipeline
    # schemas and stages stand as folders only whole: a stage never depends on another stage's module
    assert minimal_cover({"schemas/__init__.py", "schemas/a.py", "stages/__init__.py", "stages/s.py"}, root) == \
        ["schemas", "stages/__init__.py", "stages/s.py"]


def test_dvc_sees_a_changed_file_under_a_folder_dep_and_not_its_bytecode(tmp_path, monkeypatch):
    """With the project's .dvcignore, real DVC: editing a module under a folder dep shows the
    stage as changed; the __pycache__ Python writes there on import does not."""
    from dvc.repo import Repo

    shutil.copy(ROOT / ".dvcignore", tmp_path / ".dvcignore")
    _package(tmp_path, {"pkg/mod.py": "X = 1\n",
                        "dvc.yaml": """\
                            stages:
                              use:
                                cmd: python -c "open('out.txt', 'w').write('x')"
                                deps: [pkg]
                                outs: [out.txt]
                            """})
    Repo.init(str(tmp_path), no_scm=True)
    monkeypatch.chdir(tmp_path)  # DVC resolves the default target (dvc.yaml) from the working folder
    with Repo(str(tmp_path)) as repo:
        repo.reproduce()
        assert repo.status() == {}
        (tmp_path / "pkg" / "__pycache__").mkdir()
        (tmp_path / "pkg" / "__pycache__" / "mod.cpython-311.pyc").write_bytes(b"bytecode")
        assert repo.status() == {}, "bytecode under a code dep made the stage look changed"
        (tmp_path / "pkg" / "mod.py").write_text("X = 2\n")
        assert "use" in repo.status()


def test_foreach_members_share_a_key_template(repo_stages):
    groups = group_code_deps(repo_stages, ROOT)
    assert "pipeline/sources/${key}.py" in groups["ingest"]
    assert not any(f.startswith("pipeline/sources/grab") for f in groups["ingest"])


def test_subcommands_map_to_their_modules():
    commands = subcommand_modules(ROOT)
    assert commands["ingest"] == "stages.ingest"
    assert commands["markers"] == "stages.markers"
    assert commands["dag"] == "stages.dag_cmd"


def test_write_keeps_comments_and_regenerates_code_deps(tmp_path):
    """`interact dag write` on a small project: the code deps follow the imports (a dep no
    longer imported goes, a new import comes), every other line - data and params deps with
    their inline comments, comments between stages - stays as written, and a code dep that
    stays keeps its comment."""
    root = _package(tmp_path, {
        "pipeline/__init__.py": "",
        "pipeline/new.py": "",
        "pipeline/old.py": "",
        "stages/__init__.py": "",
        "stages/cli.py": "COMMANDS = {'markers': ('stages.markers', 'markers', 'Stages'),\n"
                         "            'report': ('stages.report', 'report', 'Stages')}\n",
        "stages/markers.py": "import pipeline.new\n",
        "stages/report.py": "",
        "params.yaml": "paths:\n  limits: data/limits.json\nmarkers:\n  sets: x\n",
        ".dvc/config": "",
    })
    head = "# the DAG of a small project\nstages:\n  markers:\n    cmd: interact markers\n    deps:\n"
    tail = ("    params:\n      - markers.sets   # which sets\n\n"
            "  # the next stage\n  report:\n    cmd: interact report\n    deps:\n")
    (root / "dvc.yaml").write_text(
        head
        + "      - data/align          # the aligned clips\n"
          "      - pipeline/old.py     # no longer imported\n"
          "      - stages/markers.py   # the stage itself\n"
          "      - ${paths.limits}     # a file named by params\n"
        + tail
        + "      - stages/report.py\n"
          "      - data/markers  # markers' output\n"
          "    outs:\n      - out\n")
    written = write_code_deps(root)
    assert written["markers"] == ["pipeline/__init__.py", "pipeline/new.py", "stages/__init__.py",
                                  "stages/cli.py", "stages/markers.py"]
    assert (root / "dvc.yaml").read_text() == (
        head
        + "      - data/align          # the aligned clips\n"
          "      - ${paths.limits}     # a file named by params\n"
          "      - pipeline/__init__.py\n"
          "      - pipeline/new.py\n"
          "      - stages/__init__.py\n"
          "      - stages/cli.py\n"
          "      - stages/markers.py   # the stage itself\n"
        + tail
        + "      - data/markers  # markers' output\n"
          "      - stages/__init__.py\n"
          "      - stages/cli.py\n"
          "      - stages/report.py\n"
          "    outs:\n      - out\n")
    assert all(not s.missing for s in check_stages(root))


def test_write_refuses_deps_it_cannot_edit_by_line(tmp_path):
    root = _package(tmp_path, {
        "stages/__init__.py": "",
        "stages/cli.py": "COMMANDS = {'report': ('stages.report', 'report', 'Stages')}\n",
        "stages/report.py": "",
        ".dvc/config": "",
        "dvc.yaml": "stages:\n  report:\n    cmd: interact report\n    deps: [data/x, stages/report.py]\n",
    })
    before = (root / "dvc.yaml").read_text()
    with pytest.raises(ValueError, match="report: deps must be a block list"):
        write_code_deps(root)
    assert (root / "dvc.yaml").read_text() == before
