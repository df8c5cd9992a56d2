"""`interact dag check|write`: the code deps of the dvc.yaml files (dvc.yaml, dag/*/dvc.yaml)
against what each stage's command imports; `interact dag compare`: two builds' lock files,
out by out (determinism)."""

from __future__ import annotations

from pathlib import Path

import typer

from pipeline.dag.code_deps import check_stages, write_code_deps
from pipeline.dag.locks import compare_builds
from stages.common import console, fail

app = typer.Typer(help="Check or regenerate the code deps of the dvc.yaml files (dvc.yaml, dag/*/dvc.yaml) from the "
                  "imports; compare two builds' outputs.",
                  no_args_is_help=True)

ROOT_OPTION = typer.Option(Path("."), "--root", help="Project root (holds dvc.yaml and the packages).")


@app.command("check")
def check(root: Path = ROOT_OPTION) -> None:
    """Exit 1 naming every stage whose deps miss a project file its command imports."""
    stages = check_stages(root)
    bad = [s for s in stages if s.missing]
    for s in bad:
        console.print(f"{s.name} ({s.dvcfile}): deps miss {', '.join(s.missing)}", highlight=False)
    if bad:
        fail(f"{len(bad)} of {len(stages)} stages of the dvc.yaml files in {root} run code their deps do not "
             "list (a change there would leave stale outputs); run `interact dag write` to regenerate")
    console.print(f"dvc.yaml files: the deps of all {len(stages)} stages cover the code they run")


@app.command("write")
def write(root: Path = ROOT_OPTION) -> None:
    """Rewrite the code deps (pipeline/, stages/, schemas/) of every stage from the imports."""
    written = write_code_deps(root)
    console.print(f"dvc.yaml files: code deps of {len(written)} entries regenerated; review with git diff")


@app.command("compare")
def compare(
    other: Path = typer.Argument(..., help="Another clone of the project, built (its dvc.lock files)."),
    root: Path = ROOT_OPTION,
    allow: list[str] = typer.Option([], "--allow", help="A stage (`train`, or a group: `correct` for every "
                                    "correct@<source>) whose outputs may differ, e.g. GPU training; repeatable."),
) -> None:
    """Exit 1 naming every stage whose outputs hash differently in the two builds' lock files
    (dvc.lock, dag/*/dvc.lock), or that one build has and the other lacks. Two clean `dvc repro`
    runs of one commit, in two clones, must agree on every data stage."""
    try:
        result = compare_builds(root, other)
    except ValueError as err:
        fail(str(err))
    if not result.same and not result.differ:
        fail(f"no stage outputs in common between {root} and {other}: are both built (`dvc repro`)?")

    def allowed(stage: str) -> bool:
        return stage in allow or stage.split("@")[0] in allow

    n_stages = len(result.stages(result.same + [a for a, _ in result.differ]))
    console.print(f"{len(result.same)} of {len(result.same) + len(result.differ)} outputs of {n_stages} stages "
                  f"hash the same in {root} and {other}", highlight=False)
    for a, b in result.differ:
        why = "from the same inputs" if a.stage in result.from_same_inputs else "(its inputs differ too)"
        note = " [allowed]" if allowed(a.stage) else ""
        console.print(f"  differs: {a.stage} {a.path} {why}: {a.hash} vs {b.hash}{note}", highlight=False)
    for side, entries in (("only in " + str(root), result.only_first), ("only in " + str(other), result.only_second)):
        for e in entries:
            console.print(f"  {side}: {e.stage} {e.path}", highlight=False)
    bad = sorted({s for s in result.differing_stages() if not allowed(s)}
                 | {e.stage for e in result.only_first + result.only_second if not allowed(e.stage)})
    if bad:
        fail(f"{len(bad)} stages differ between the two builds: {', '.join(bad)}")
    console.print("the two builds agree" + (f" (allowed to differ: {', '.join(allow)})" if allow else ""),
                  highlight=False)
