"""What every stage command shares: params loading with exit code 2, executor, paths, the
output-folder check and --force, the store's refusals as exit 1, the closing counts line,
the note when a stage asks for a GPU that torch does not see."""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import NoReturn

import typer
from rich.console import Console
from rich.markup import escape

from pipeline.exec import Executor, ExecutorUnavailable, make_executor
from pipeline.store import OutputDirError, StageReader, StageRefused, check_output_dir
from schemas.params import Params, ParamsError, load_params

console = Console(stderr=True, soft_wrap=True)
_clock = {"started": time.perf_counter()}


def start_clock() -> None:
    """Time the stage from here: the CLI calls it before it imports the stage's module, so the
    seconds `print_counts` gives include the imports (a stage under DVC is one process)."""
    _clock["started"] = time.perf_counter()


def elapsed() -> str:
    """``[<seconds> s]`` since `start_clock`: the end of a stage's last line."""
    return f"[{time.perf_counter() - _clock['started']:.1f} s]"

PARAMS_OPTION = typer.Option(
    Path("params.yaml"), "--params", "-p", help="params.yaml to read (validated before any work)."
)

FORCE_OPTION = typer.Option(
    False, "--force",
    help="Replace an output folder that another stage or source of this toolkit wrote (its manifest.json "
         "says so). Never replaces a folder of other files, nor a file.",
)


def params_or_exit(path: Path) -> Params:
    """Load params; on any error print the message and exit with code 2 (bad usage)."""
    try:
        return load_params(path)
    except ParamsError as err:
        console.print(f"[red]error:[/red] {err}", markup=True, highlight=False)
        raise typer.Exit(2) from None


def fail(message: str, code: int = 1) -> NoReturn:
    """Stop a stage with a message that says what is wrong and what to do."""
    # escaped: messages quote paths and commands (`pip install -e '.[ray]'`), not markup
    console.print(f"[red]error:[/red] {escape(message)}", highlight=False)
    sys.stderr.flush()
    raise typer.Exit(code)


def executor_from(params: Params, device: str = "cpu") -> Executor:
    """The executor of params.executor; on Ray each task asks for a GPU when the stage's
    ``device`` is cuda."""
    ex = params.executor
    threads = max(params.correct.threads or 1, params.augment.threads or 1)  # torch threads per worker
    try:
        return make_executor(ex.kind, ex.workers, ex.progress, ex.address, ex.start_method, threads,
                             gpus_per_task=1.0 if device == "cuda" else 0.0)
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


def check_output(out: Path, stage: str, source: str = "", inputs: Iterable[Path] = (), force: bool = False) -> None:
    """Stop the stage before any work when it may not replace ``out`` (see
    `pipeline.store.output`): exit 1 naming the folder and what to do."""
    try:
        check_output_dir(out, stage, source, inputs=inputs, force=force)
    except OutputDirError as err:
        fail(str(err))


def stage_dirs(params: Params, stage: str, previous: str, source: str, in_dir: Path | None,
               out_dir: Path | None) -> tuple[Path, Path]:
    """(input folder, output folder): --in / --out or data/<previous|stage>/<source>."""
    return Path(in_dir or stage_dir(params, previous, source)), Path(out_dir or stage_dir(params, stage, source))


def open_output(params: Params, stage: str, previous: str, source: str, in_dir: Path | None, out_dir: Path | None,
                force: bool = False) -> tuple[Path, Path]:
    """(input folder, output folder) as `stage_dirs` gives them; stops the stage before any
    work on an output it may not replace (the input is read later, by the stage's loop)."""
    src, out = stage_dirs(params, stage, previous, source, in_dir, out_dir)
    check_output(out, stage, source, inputs=[src], force=force)
    return src, out


def open_input(params: Params, stage: str, previous: str, source: str, in_dir: Path | None, out_dir: Path | None,
               force: bool = False) -> tuple[StageReader, Path, Path]:
    """(reader of the input, input folder, output folder): --in / --out or data/<previous|stage>/<source>;
    stops the stage before any work on an input of another source or an output it may not replace."""
    src, out = stage_dirs(params, stage, previous, source, in_dir, out_dir)
    try:
        reader = StageReader(src, source=source)
    except (FileNotFoundError, StageRefused) as err:
        fail(str(err))
    check_output(out, stage, source, inputs=[src], force=force)
    return reader, src, out


@contextmanager
def refusals(*also: type[Exception]) -> Iterator[None]:
    """The store's refusals (output folder, input source, nothing written, damaged shard), and
    the exceptions ``also`` names, as exit 1 with their message."""
    try:
        yield
    except (StageRefused, *also) as err:
        fail(str(err))


def print_counts(counts, out: Path | None = None, detail: str = "") -> None:
    """The line every stage ends with: ``<stage> <source>: N in, K out, R rejected -> <out>
    (<detail>) [<seconds> s]``, the seconds since `start_clock` (`elapsed`; .ci/run sums them per stage).

    ``counts``: a `StageWriter` or a `StageManifest` (stage, source, n_input, n_sequences,
    n_rejected); ``out`` defaults to the writer's folder; ``detail`` is the stage's own figures.
    """
    out = out if out is not None else counts.out_dir
    tail = f" ({detail})" if detail else ""
    console.print(f"{counts.stage} {counts.source}: {counts.n_input} in, {counts.n_sequences} out, "
                  f"{counts.n_rejected} rejected -> {out}{tail} {elapsed()}", highlight=False)


def note_device(stage: str, device: str) -> None:
    """Say so when ``device`` is cuda but torch sees no GPU (the stage then runs on the CPU)."""
    import torch  # here: the stages that never name a device do without it

    if device == "cuda" and not torch.cuda.is_available():
        console.print(f"{stage}: device cuda asked for, but torch sees no GPU: running on the CPU", highlight=False)
