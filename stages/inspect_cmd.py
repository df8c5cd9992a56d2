"""`interact inspect`: summarise any stage output folder (index, arrays, rejects)."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from pipeline.store import StageReader, StageRefused
from stages.common import fail


def inspect(
    path: Path = typer.Argument(..., help="A stage output folder, e.g. data/ingest/grab."),
    rows: int = typer.Option(5, help="How many index rows to print."),
) -> None:
    """Print a stage folder's manifest, frame arrays, first index rows and rejects."""
    if not path.exists():
        fail(f"{path}: no such folder; give a stage output folder, e.g. data/ingest/<source> "
             f"(a stage writes data/<stage>/<source>/)", 2)
    try:
        reader = StageReader(path)
        m = reader.manifest()
    except (OSError, ValueError, StageRefused) as err:  # not a stage output, or a damaged one
        fail(f"{path}: not a readable stage output folder: {err}")
    out = Console()
    out.print(f"[bold]{path}[/bold]  stage={m.stage} source={m.source} schema={m.schema_version}"
              f"{'  SYNTHETIC' if m.synthetic else ''}")
    out.print(f"sequences {m.n_sequences}, frames {m.n_frames}, rejected {m.n_rejected}, "
              f"objects {len(m.objects)}")
    arrays = Table("frame array", "shape", "dtype")
    for name, info in m.frame_arrays.items():
        arrays.add_row(name, str(tuple(info.shape)), info.dtype)
    out.print(arrays)
    index = Table(*reader.index.column_names)
    for row in reader.index.slice(0, rows).to_pylist():
        index.add_row(*(str(v) for v in row.values()))
    out.print(index)
    for row in reader.rejects().to_pylist()[:rows]:
        out.print(f"rejected {row['item']}: {row['reason']}")
