"""The `interact` command: one subcommand per pipeline stage, plus helpers.

Every stage subcommand reads params.yaml (validated first; exit code 2 when invalid),
takes --source / --in / --out defaulting from params, and runs outside DVC as well.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import typer
from rich.console import Console

from stages.common import PARAMS_OPTION, fail, params_or_exit, start_clock

DATA, SYNTH, BENCH, TOOLS = "Data stages", "Synthetic fixture build", "Benchmarks", "Tools"
# command -> (module, attribute, help panel): a function becomes a command, a typer app a
# group. Read by pipeline/dag/code_deps.py (which module a dvc.yaml command runs) and
# imported lazily: `interact ingest` imports stages.ingest alone, not every stage (a stage
# run starts seconds sooner; `interact --help` still imports them all).
COMMANDS: dict[str, tuple[str, str, str | None]] = {
    "inspect": ("stages.inspect_cmd", "inspect", None),
    "synth-bodies": ("stages.synth", "synth_bodies", SYNTH),
    "synth-sources": ("stages.synth", "synth_sources", SYNTH),
    "synth-preview": ("stages.synth", "synth_preview", SYNTH),
    "ingest": ("stages.ingest", "ingest", DATA),
    "resample": ("stages.resample", "resample", DATA),
    "align": ("stages.align", "align", DATA),
    "markers": ("stages.markers", "app", DATA),
    "hand-limits": ("stages.hand_limits", "hand_limits", DATA),
    "correct": ("stages.correct", "correct", DATA),
    "augment": ("stages.augment", "augment", DATA),
    "filter": ("stages.filter", "filter_stage", DATA),
    "annotate": ("stages.annotate", "annotate", DATA),
    "split": ("stages.split", "split", DATA),
    "release": ("stages.release", "release", DATA),
    "card": ("stages.card", "card", DATA),
    "evaluator": ("stages.evaluator", "evaluator", BENCH),
    "evaluate": ("stages.evaluate", "evaluate", BENCH),
    "train": ("stages.train", "train", BENCH),
    "sample": ("stages.sample", "sample", BENCH),
    "imitate": ("stages.imitate", "imitate", BENCH),
    "export-sim": ("stages.export_sim", "export_sim", BENCH),
    "render": ("stages.render", "render", TOOLS),
    "export": ("stages.export", "app", TOOLS),
    "dag": ("stages.dag_cmd", "app", TOOLS),
}

HELP = ("Build the InterAct / InterAct-X human-object interaction datasets and benchmark "
        "models on them.\n\nThe stages run in order under DVC (`dvc repro`); each one is also "
        "a subcommand here. Start with `interact params check`, then `dvc repro`, then "
        "`interact inspect data/<stage>/<source>`.")

params_app = typer.Typer(help="Validate and show params.yaml.", no_args_is_help=True)


@params_app.command("check")
def params_check(params: Path = PARAMS_OPTION) -> None:
    """Validate params.yaml: every key and value, settings that must agree (e.g.
    align.min_clip_frames <= align.clip_max_frames), keys given twice, and each
    sources.<name>.options against that source's reader. Exit 2 naming each problem."""
    from pipeline.sources import get_adapter  # here: the sources package imports torch

    p = params_or_exit(params)
    errors = []
    for name, source in sorted(p.sources.items()):
        try:  # each adapter validates its own options (the same call ingest makes)
            get_adapter(name, dict(source.options), source.format)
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


def build_app(names=COMMANDS) -> typer.Typer:
    """The `interact` app with the subcommands ``names`` of COMMANDS (importing their
    modules) and `params`."""
    start_clock()
    app = typer.Typer(name="interact", help=HELP, no_args_is_help=True, add_completion=False,
                      pretty_exceptions_enable=False)
    app.add_typer(params_app, name="params")
    for name in names:
        module, attribute, panel = COMMANDS[name]
        target = getattr(importlib.import_module(module), attribute)
        if isinstance(target, typer.Typer):
            app.add_typer(target, name=name, rich_help_panel=panel)
        else:
            app.command(name, rich_help_panel=panel)(target)
    return app


def main(argv: list[str] | None = None) -> None:
    """The `interact` entry point: mounts only the subcommand asked for (all for --help)."""
    args = sys.argv[1:] if argv is None else list(argv)
    build_app([args[0]] if args and args[0] in COMMANDS else COMMANDS)(args, prog_name="interact")


def __getattr__(name: str):
    if name == "app":  # `from stages.cli import app`: every subcommand
        return build_app()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


if __name__ == "__main__":
    main()
