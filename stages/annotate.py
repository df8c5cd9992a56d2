"""Stage ``annotate@<source>``: texts per clip, their rephrased and simplified forms, and one
action label per clip, from the configured backend (``annotate.backend``).

Writes data/annotate/<source>/ (the input's shards with the text columns added, see
pipeline/text/clip_columns.py), ``texts.parquet`` there (one row per text) and
``text_rejects.parquet`` (annotation lines that were not used, with file, line and why),
and metrics/annotate/<source>.json.
"""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa
import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from pipeline.exec.stage_loop import StageFailed, copy_with_columns
from pipeline.store import StageRefused
from pipeline.store.tables import REJECT_SCHEMA, read_table
from pipeline.text.annotations import AnnotationIssue
from pipeline.text.attach import (
    clip_texts,
    match_truth,
    read_annotations,
    source_texts,
    synthetic_texts,
    user_texts,
)
from pipeline.text.backends import make_annotator
from pipeline.text.chat import EndpointError
from pipeline.text.clip_columns import annotate_clips, clip_columns, summary, text_rows, text_table
from pipeline.text.records import clip_action
from stages.common import (
    FORCE_OPTION,
    PARAMS_OPTION,
    console,
    fail,
    open_input,
    params_or_exit,
    print_counts,
    write_metrics,
)

TEXTS = "texts.parquet"
TEXT_REJECTS = "text_rejects.parquet"
MAX_PRINTED = 200  # issues printed one by one; all of them are in text_rejects.parquet


def _report_issues(issues: list[AnnotationIssue]) -> None:
    for issue in issues[:MAX_PRINTED]:
        console.print(f"[yellow]annotation line skipped[/yellow] {issue}", highlight=False, markup=True)
    if len(issues) > MAX_PRINTED:
        console.print(f"... and {len(issues) - MAX_PRINTED} more (all in {TEXT_REJECTS})", highlight=False)


def annotate(
    source: str = typer.Option(..., "--source", "-s", help="Which source."),
    in_dir: Path | None = typer.Option(None, "--in", help="Input (default: data/filter/<source>)."),
    out_dir: Path | None = typer.Option(None, "--out", help="Output (default: data/annotate/<source>)."),
    force: bool = FORCE_OPTION,
    metrics: Path | None = typer.Option(None, help="Metrics file (default: metrics/annotate/<source>.json)."),
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Texts per clip (user annotations, source texts, synthetic fixture texts; augmented clips
    take their parent's), rephrased + simplified forms and one action label per clip."""
    params = params_or_exit(params_path)
    cfg = params.annotate
    reader, src, out = open_input(params, "annotate", "filter", source, in_dir, out_dir, force)
    rows = reader.index.to_pylist()
    source_params = params.sources.get(source)

    user, issues, n_lines = {}, [], 0
    if source_params is not None and source_params.annotations is not None:
        try:
            annotations, formats = read_annotations(source_params.annotations)
        except (FileNotFoundError, ValueError) as err:
            fail(f"sources.{source}.annotations: {err}")
        user, unmatched = user_texts(rows, annotations, formats, params.resample.fps)
        issues = annotations.issues + unmatched
        n_lines = annotations.n_lines
    synthetic, truth_actions, truth_note = {}, {}, "params.synthetic is false"
    if params.synthetic:
        truth = params.synth.sources_dir / "truth" / source
        if (truth / "sequences.parquet").is_file() and source_params is not None:
            truth_rows = read_table(truth / "sequences.parquet").to_pylist()
            synthetic = synthetic_texts(rows, truth_rows, source_params.root)
            truth_actions = {sid: t.get("action") for sid, t in match_truth(rows, truth_rows, source_params.root).items()
                             if t.get("action")}
            truth_note = str(truth)
        else:
            truth_note = f"{truth}: no synthetic truth here"
            console.print(f"[yellow]note:[/yellow] {truth_note}; no synthetic texts", highlight=False)
    texts, repeats = clip_texts(rows, user, {r["seq_id"]: source_texts(r) for r in rows}, synthetic)
    _report_issues(issues)

    annotator = make_annotator(cfg)
    console.print(f"annotate {source}: {sum(map(len, texts.values()))} texts of {len(texts)} clips "
                  f"with {annotator.name}", highlight=False)
    bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                   console=console, disable=not params.executor.progress)
    task = bar.add_task(f"annotate {source}", total=None)

    def advance(n: int) -> None:
        if bar.tasks[0].total is None:
            bar.update(task, total=n)
        else:
            bar.advance(task, n)

    try:
        with bar:
            answers = annotate_clips(annotator, texts, {r["seq_id"]: r["object"] for r in rows}, advance)
    except EndpointError as err:
        fail(f"{err} (annotate.llm.base_url; set annotate.llm.fallback_offline: true to annotate offline instead)")
    source_actions = {r["seq_id"]: str(r.get("source_action") or "") for r in rows}
    columns = {sid: clip_columns(texts[sid], answers[sid], cfg.labels, source_actions[sid]) for sid in texts}
    per_text = [row for sid in texts for row in text_rows(sid, texts[sid], answers[sid], cfg.labels)]

    bad_lines = [{"stage": "annotate", "item": f"{i.file}:{i.line}", "reason": i.reason, "file": i.file,
                  "field": "text"} for i in issues]
    tables = {TEXTS: text_table(per_text), TEXT_REJECTS: pa.Table.from_pylist(bad_lines, schema=REJECT_SCHEMA)}
    try:
        writer = copy_with_columns("annotate", source, src, out, columns, params.executor.progress, tables, force)
    except (StageFailed, StageRefused) as err:
        fail(str(err))

    figures = summary(columns, per_text, cfg.labels, source_actions,
                      {sid: clip_action(answers[sid], cfg.labels) for sid in texts})
    report = {"source": source, "synthetic": params.synthetic, "backend": cfg.backend,
              "annotator": annotator.name, **figures, "annotation_lines": n_lines,
              "annotation_lines_skipped": len(issues), "repeated_texts_left_out": repeats,
              "synthetic_truth": truth_note, "rejected": writer.n_rejected,
              # the fixture's generator knows each SYNTHETIC clip's action: how often the clip label matches it
              "synthetic_truth_action_agreement": {
                  "agree": sum(columns[sid]["action"] == a for sid, a in truth_actions.items()),
                  "clips": len(truth_actions)}}
    write_metrics(metrics or Path("metrics") / "annotate" / f"{source}.json", report)
    print_counts(writer, detail=f"{figures['clips_with_text']}/{figures['clips']} clips with text, "
                                f"{figures['texts']} texts, {figures['clips_without_text']} clips without text, "
                                f"{len(issues)} annotation lines skipped")
