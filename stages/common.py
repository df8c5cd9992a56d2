"""What every stage command shares: params loading with exit code 2, executor, paths."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import typer
from rich.console import Console

from pipeline.exec import Executor, ExecutorUnavailable, make_executor
from schemas.params import Params, ParamsError, load_params

console = Console(stderr=True, soft_wrap=True)

PARAMS_OPTION = typer.Option(
    Path("params.yaml"), "--params", "-p", help="params.yaml to read (validated before any work)."
)


def params_or_exit(path: Path) -> Params:
    """Load params; on any error print the message and exit with code 2 (bad usage)."""
    try:
        return load_params(path)
    except ParamsError as err:
        console.print(f"[red]error:[/red] {err}", markup=True, highlight=False)
        raise typer.Exit(2) from None


def fail(message: str, code: int = 1) -> None:
    """Stop a stage with a message that says what is wrong and what to do."""
    console.print(f"[red]error:[/red] {message}", highlight=False)
    sys.stderr.flush()
    raise typer.Exit(code)


def executor_from(params: Params) -> Executor:
    ex = params.executor
    try:
        return make_executor(ex.kind, ex.workers, ex.progress, ex.address)
    except ExecutorUnavailable as err:  # e.g. kind ray without ray installed: a set-up error
        fail(str(err))


def stage_dir(params: Params, stage: str, source: str | None = None) -> Path:
    """data/<stage>/<source>/ (or data/<stage>/ for stages without a source)."""
    base = params.data_dir / stage
    return base / source if source else base


def write_metrics(path: Path, report: dict) -> None:
    """A DVC metrics file (JSON, keys sorted: the same figures give the same bytes)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(report, indent=2, sort_keys=True) + "\n")
