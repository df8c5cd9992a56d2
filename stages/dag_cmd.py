"""`interact dag check|write`: the code deps of the dvc.yaml files (dvc.yaml, dag/*/dvc.yaml)
against what each stage's command imports."""

from __future__ import annotations

from pathlib import Path

import typer

from pipeline.dag.code_deps import check_stages, write_code_deps
from stages.common import console, fail

app = typer.Typer(help="Check or regenerate the code deps of the dvc.yaml files (dvc.yaml, dag/*/dvc.yaml) from the imports.",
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
