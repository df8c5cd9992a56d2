"""Stage ``split@<source>``: train / val / test membership of every clip for every task.

Rows gain ``split_t2i``, ``split_a2i``, ``split_o2h``, ``split_h2o``, ``split_p2f`` (see
pipeline/split/assign.py: deterministic from the seed and the clip ids, stable when clips
are added, augmented clips in their parent's split). Writes data/split/<source>/ and
metrics/split/<source>.json (counts per task and split, unmatched official names and
held-out objects).
"""

from __future__ import annotations

from pathlib import Path

import typer

from pipeline.exec.stage_loop import copy_with_columns
from pipeline.split.assign import (
    SPLITS,
    as_clips,
    read_official_list,
    split_columns,
    unmatched_held_out,
    unmatched_official,
)
from schemas.split import TASKS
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

MAX_LISTED = 50  # unmatched official names listed in the metrics (all are counted)


def split(
    source: str = typer.Option(..., "--source", "-s", help="Which source."),
    in_dir: Path | None = typer.Option(None, "--in", help="Input (default: data/annotate/<source>)."),
    out_dir: Path | None = typer.Option(None, "--out", help="Output (default: data/split/<source>)."),
    force: bool = FORCE_OPTION,
    metrics: Path | None = typer.Option(None, help="Metrics file (default: metrics/split/<source>.json)."),
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Assign every clip to train / val / test per task (t2i, a2i, o2h, h2o, p2f)."""
    params = params_or_exit(params_path)
    cfg = params.split
    reader, src, out = open_input(params, "split", "annotate", source, in_dir, out_dir, force)
    try:
        clips = as_clips(reader.index.select([c for c in ("seq_id", "source", "object", "parent_id", "official_name")
                                              if c in reader.index.column_names]))
    except ValueError as err:
        fail(f"{src / 'sequences.parquet'}: {err}")
    official = None
    if cfg.official_test is not None:
        try:
            official = read_official_list(cfg.official_test)
        except OSError as err:
            fail(f"split.official_test: {cfg.official_test}: cannot read it ({err.strerror or err}); "
                 "expected a text file of clip names, one a line")
    columns = split_columns(clips, params.seed, cfg.ratios, cfg.held_out_objects, official, cfg.val_ratio)

    held_missing = unmatched_held_out(clips, cfg.held_out_objects)
    for src_name, objs in held_missing.items():
        console.print(f"[yellow]note:[/yellow] o2h held-out objects of {src_name} with no clip here: "
                      f"{', '.join(objs)}", highlight=False)
    official_missing = unmatched_official(clips, official) if official is not None else []
    if official is not None:
        console.print(f"split.official_test: {len(official) - len(official_missing)} of {len(official)} names "
                      f"match a clip of {source}; {len(official_missing)} do not", highlight=False)

    try:
        writer = copy_with_columns("split", source, src, out, columns, params.executor.progress, force=force)
    except Exception as err:  # StageFailed / ContractError: name the stage and stop
        fail(str(err))
    counts = {task: {s: sum(c[f"split_{task}"] == s for c in columns.values()) for s in SPLITS} for task in TASKS}
    captured = {sid for sid, parent in zip(reader.seq_ids, [c.parent_id for c in clips], strict=True)
                if parent is None}
    report = {
        "source": source, "synthetic": params.synthetic, "seed": params.seed, "clips": len(columns),
        "captured_clips": len(captured), "counts": counts,
        "counts_captured": {task: {s: sum(columns[sid][f"split_{task}"] == s for sid in captured) for s in SPLITS}
                            for task in TASKS},
        "official_test": str(cfg.official_test) if cfg.official_test is not None else None,
        "official_matched": None if official is None else len(official) - len(official_missing),
        "official_unmatched": None if official is None else len(official_missing),
        "official_unmatched_names": official_missing[:MAX_LISTED],
        "held_out_objects_without_clips": held_missing, "rejected": writer.n_rejected,
    }
    write_metrics(metrics or Path("metrics") / "split" / f"{source}.json", report)
    summary = ", ".join(f"{t} {counts[t]['train']}/{counts[t]['val']}/{counts[t]['test']}" for t in TASKS)
    print_counts(writer, detail=f"train/val/test {summary}")
