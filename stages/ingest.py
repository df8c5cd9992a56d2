"""Stage ``ingest@<source>``: read a release as it lies on disk into the data contract."""

from __future__ import annotations

from pathlib import Path

import typer

from pipeline.body.models import BodyModelError, check_body_models
from pipeline.exec import Outcome
from pipeline.sources import get_adapter
from pipeline.sources.base import SourceError
from pipeline.sources.ingest import (
    FIXTURE_OPTIONS,
    ReadTask,
    fixture_options,
    read_item,
    symlinked_twice,
    to_contract,
)
from pipeline.store import StageWriter
from stages.common import (
    FORCE_OPTION,
    PARAMS_OPTION,
    check_output,
    console,
    executor_from,
    fail,
    params_or_exit,
    print_counts,
    refusals,
    stage_dir,
)


def ingest(
    source: str = typer.Option(..., "--source", "-s", help="Which source: grab, behave, ..."),
    in_dir: Path | None = typer.Option(None, "--in", help="Release root (default: sources.<source>.root)."),
    out_dir: Path | None = typer.Option(None, "--out", help="Output (default: data/ingest/<source>)."),
    force: bool = FORCE_OPTION,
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
    check_output(out, "ingest", source, inputs=[root], force=force)
    try:  # a SYNTHETIC fixture declares its own conventions; params override them
        declared = fixture_options(root)
    except SourceError as err:
        fail(str(err))
    if declared:
        console.print(f"ingest {source}: reading options declared by the fixture ({FIXTURE_OPTIONS}): {declared}")
    options = {**declared, **dict(params.sources[source].options)}
    try:
        adapter = get_adapter(source, options, params.sources[source].format)
    except ValueError as err:  # pydantic's ValidationError is a ValueError
        fail(f"{params_path}: sources.{source}.options: {err}", 2)
    try:  # set-up before any per-item work: without body models every item would be rejected
        check_body_models(params.body_models.root)
    except BodyModelError as err:
        fail(str(err))
    try:  # an unreadable index file (e.g. CHAIRS img_name.npy) stops the stage, naming it
        items = adapter.items(Path(root))
    except (SourceError, OSError, ValueError) as err:
        fail(str(err))
    if not items:
        fail(f"{root}: no {source} sequences found; is sources.{source}.root the release's top folder?")
    failed: dict[str, SourceError] = {}  # unreadable object meshes reject only the sequences using them
    try:
        objects = adapter.objects(Path(root), failed=failed)
        templates = adapter.subject_templates(Path(root))
    except (SourceError, OSError, ValueError) as err:
        fail(str(err))
    for name, err in sorted(failed.items()):
        console.print(f"[yellow]warning:[/yellow] object {name!r} is unreadable; its sequences are rejected: {err}",
                      highlight=False)
    twice = symlinked_twice(Path(root), items)
    for item, kept in sorted(twice.items()):
        console.print(f"[yellow]warning:[/yellow] {Path(root) / item} is {Path(root) / kept} (a symlinked "
                      f"folder): read once, as {kept}", highlight=False)
    tasks = [ReadTask(source, str(root), item, str(params.body_models.root), tuple(sorted(options.items())),
                      params.sources[source].format)
             for item in items if item not in twice]
    outcomes: list[Outcome] = list(executor_from(params).map(read_item, tasks, f"ingest {source}"))
    with refusals(), StageWriter(out, "ingest", source, synthetic=params.synthetic, inputs=[root],
                                 force=force) as writer:
        writer.n_input = len(items)
        for item, kept in sorted(twice.items()):
            writer.reject(item, f"{Path(root) / item} is the same file as {Path(root) / kept} (reached through "
                                f"a symlinked folder); read once, as {kept}", file=str(Path(root) / item), field="file")
        for outcome in outcomes:
            item = outcome.item.item
            if not outcome.ok:
                err = outcome.error
                # a body model missing for one (family, gender) is set-up, not this item's data
                if params.on_error == "fail" or isinstance(err, BodyModelError) \
                        or not isinstance(err, (SourceError, OSError, ValueError)):
                    raise typer.Exit(_stop(err, outcome))
                writer.reject(item, str(err), file=getattr(err, "path", ""), field=getattr(err, "field", ""))
                continue
            for seq in outcome.value:
                if seq.object in failed:
                    err = failed[seq.object]
                    if params.on_error == "fail":
                        raise typer.Exit(_stop(err, outcome))
                    writer.reject(item, f"object {seq.object!r}: {err}", file=err.path, field=err.field)
                    continue
                if seq.object not in objects:
                    err = SourceError(seq.file, "object", f"one of the release's objects {sorted(objects)}", seq.object)
                    if params.on_error == "fail":
                        raise typer.Exit(_stop(err, outcome))
                    writer.reject(item, str(err), file=seq.file, field="object")
                    continue
                writer.add_sequence(*to_contract(source, seq, item, adapter.world_to_yup))
        for name, tpl in sorted(objects.items()):
            writer.add_object(name, {"vertices": tpl.vertices.astype("float32"),
                                     "faces": tpl.faces.astype("int64")}, attrs=tpl.notes)
            if tpl.notes:  # e.g. InterCap: the first-frame mesh a template came from and the segments' spread
                console.print(f"ingest {source}: object {name}: "
                              + ", ".join(f"{k}={v}" for k, v in tpl.notes.items()), highlight=False)
        for subject, v in sorted(templates.items()):
            writer.add_static(f"v_template/{subject}", v.astype("float32"))
    print_counts(writer)


def _stop(err: BaseException, outcome: Outcome) -> int:
    console.print(f"[red]error:[/red] {err}", highlight=False)
    if not isinstance(err, (SourceError, OSError, ValueError)):
        console.print(outcome.traceback, highlight=False)
    return 1
