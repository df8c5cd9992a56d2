"""Stage ``ingest@<source>``: read a release as it lies on disk into the data contract."""

from __future__ import annotations

from pathlib import Path

import typer

from pipeline.exec import Outcome
from pipeline.sources import get_adapter
from pipeline.sources.base import SourceError
from pipeline.sources.ingest import ReadTask, read_item, to_contract
from pipeline.store import StageWriter
from stages.common import PARAMS_OPTION, console, executor_from, fail, params_or_exit, stage_dir


def ingest(
    source: str = typer.Option(..., "--source", "-s", help="Which source: grab, behave, ..."),
    in_dir: Path | None = typer.Option(None, "--in", help="Release root (default: sources.<source>.root)."),
    out_dir: Path | None = typer.Option(None, "--out", help="Output (default: data/ingest/<source>)."),
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Read one source's release (native layout) into data/ingest/<source>."""
    params = params_or_exit(params_path)
    if source not in params.sources:
        fail(f"source {source!r} is not enabled in {params_path} (sources: {', '.join(params.sources)})", 2)
    root = in_dir or params.sources[source].root
    out = out_dir or stage_dir(params, "ingest", source)
    if not Path(root).is_dir():
        fail(f"{root}: source root of {source} does not exist; set sources.{source}.root in "
             f"{params_path} to your download (or run `dvc repro synth-sources` for the fixture)")
    options = dict(params.sources[source].options)
    try:
        adapter = get_adapter(source, options)
    except ValueError as err:  # pydantic's ValidationError is a ValueError
        fail(f"{params_path}: sources.{source}.options: {err}", 2)
    try:  # an unreadable index file (e.g. CHAIRS img_name.npy) stops the stage, naming it
        items = adapter.items(Path(root))
    except (SourceError, OSError, ValueError) as err:
        fail(str(err))
    if not items:
        fail(f"{root}: no {source} sequences found; is sources.{source}.root the release's top folder?")
    try:
        objects = adapter.objects(Path(root))
        templates = adapter.subject_templates(Path(root))
    except (SourceError, OSError, ValueError) as err:
        fail(str(err))
    tasks = [ReadTask(source, str(root), item, str(params.body_models.root), tuple(sorted(options.items())))
             for item in items]
    outcomes: list[Outcome] = list(executor_from(params).map(read_item, tasks, f"ingest {source}"))
    with StageWriter(out, "ingest", source, synthetic=params.synthetic) as writer:
        writer.n_input = len(items)
        for outcome in outcomes:
            item = outcome.item.item
            if not outcome.ok:
                err = outcome.error
                if params.on_error == "fail" or not isinstance(err, (SourceError, OSError, ValueError)):
                    raise typer.Exit(_stop(err, outcome))
                writer.reject(item, str(err), file=getattr(err, "path", ""), field=getattr(err, "field", ""))
                continue
            for seq in outcome.value:
                if seq.object not in objects:
                    err = SourceError(seq.file, "object", f"one of the release's objects {sorted(objects)}", seq.object)
                    if params.on_error == "fail":
                        raise typer.Exit(_stop(err, outcome))
                    writer.reject(item, str(err), file=seq.file, field="object")
                    continue
                writer.add_sequence(*to_contract(source, seq, item, adapter.world_to_yup))
        for name, tpl in sorted(objects.items()):
            writer.add_object(name, {"vertices": tpl.vertices.astype("float32"),
                                     "faces": tpl.faces.astype("int64")})
        for subject, v in sorted(templates.items()):
            writer.add_static(f"v_template/{subject}", v.astype("float32"))
    m = out / "manifest.json"
    console.print(f"ingest {source}: {len(items)} items -> {out} ({m.read_text().count(chr(10))} manifest lines)")


def _stop(err: BaseException, outcome: Outcome) -> int:
    console.print(f"[red]error:[/red] {err}", highlight=False)
    if not isinstance(err, (SourceError, OSError, ValueError)):
        console.print(outcome.traceback, highlight=False)
    return 1
