"""The `interact` command: one subcommand per pipeline stage, plus helpers.

Every stage subcommand reads params.yaml (validated first; exit code 2 when invalid),
takes --source / --in / --out defaulting from params, and runs outside DVC as well.
"""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console

from pipeline.sources import get_adapter
from stages.align import align
from stages.annotate import annotate
from stages.augment import augment
from stages.card import card
from stages.common import PARAMS_OPTION, fail, params_or_exit
from stages.correct import correct
from stages.dag_cmd import app as dag_app
from stages.filter import filter_stage
from stages.hand_limits import hand_limits
from stages.ingest import ingest
from stages.inspect_cmd import inspect
from stages.markers import app as markers_app
from stages.release import release
from stages.render import render
from stages.resample import resample
from stages.split import split
from stages.synth import synth_bodies, synth_preview, synth_sources

app = typer.Typer(
    name="interact",
    help=(
        "Build the InterAct / InterAct-X human-object interaction datasets and benchmark "
        "models on them.\n\nThe stages run in order under DVC (`dvc repro`); each one is also "
        "a subcommand here. Start with `interact params check`, then `dvc repro`, then "
        "`interact inspect data/<stage>/<source>`."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

params_app = typer.Typer(help="Validate and show params.yaml.", no_args_is_help=True)
app.add_typer(params_app, name="params")


@params_app.command("check")
def params_check(params: Path = PARAMS_OPTION) -> None:
    """Validate params.yaml: every key and value, settings that must agree (e.g.
    align.min_clip_frames <= align.clip_max_frames), keys given twice, and each
    sources.<name>.options against that source's reader. Exit 2 naming each problem."""
    p = params_or_exit(params)
    errors = []
    for name, source in sorted(p.sources.items()):
        try:  # each adapter validates its own options (the same call ingest makes)
            get_adapter(name, dict(source.options))
        except ValueError as err:  # pydantic's ValidationError is a ValueError
            errors += [f"{params}: {line}" for line in str(err).splitlines()]
    if errors:
        fail("\n".join(errors), 2)
    ex = p.executor
    Console().print(
        f"{params}: OK\n"
        f"  sources     {', '.join(f'{n} ({s.root})' for n, s in p.sources.items())}\n"
        f"  options     {', '.join(f'{n}: {dict(s.options)}' for n, s in p.sources.items() if s.options) or 'defaults'}\n"
        f"  body_models {p.body_models.root}{' (SYNTHETIC build)' if p.synthetic else ''}\n"
        f"  executor    {ex.kind} x{ex.workers}; on_error {p.on_error}; task {p.task}; seed {p.seed}\n"
        f"  clips       {p.align.min_clip_frames}..{p.align.clip_max_frames} frames (target "
        f"{p.align.clip_target_frames}) at {p.resample.fps:g} fps",
        highlight=False, soft_wrap=True,
    )


@params_app.command("show")
def params_show(params: Path = PARAMS_OPTION) -> None:
    """Print params.yaml with every default filled in, as the stages see it."""
    p = params_or_exit(params)
    Console().print_json(p.model_dump_json())


app.command("inspect")(inspect)
app.command("synth-bodies", rich_help_panel="Synthetic fixture build")(synth_bodies)
app.command("synth-sources", rich_help_panel="Synthetic fixture build")(synth_sources)
app.command("synth-preview", rich_help_panel="Synthetic fixture build")(synth_preview)
app.command("ingest", rich_help_panel="Data stages")(ingest)
app.command("resample", rich_help_panel="Data stages")(resample)
app.command("align", rich_help_panel="Data stages")(align)
app.add_typer(markers_app, name="markers", rich_help_panel="Data stages")
app.command("hand-limits", rich_help_panel="Data stages")(hand_limits)
app.command("correct", rich_help_panel="Data stages")(correct)
app.command("augment", rich_help_panel="Data stages")(augment)
app.command("filter", rich_help_panel="Data stages")(filter_stage)
app.command("annotate", rich_help_panel="Data stages")(annotate)
app.command("split", rich_help_panel="Data stages")(split)
app.command("release", rich_help_panel="Data stages")(release)
app.command("card", rich_help_panel="Data stages")(card)
app.command("render", rich_help_panel="Tools")(render)
app.add_typer(dag_app, name="dag", rich_help_panel="Tools")


if __name__ == "__main__":
    app()
