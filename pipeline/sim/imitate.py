"""Track clips with each controller and sum the results up as the imitation task's metrics:
success rate, per-frame accuracy and mean errors per data variant (raw, corrected) and tracker."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from pipeline.sim.episode import Episode, OpenLoopPD, run_episode
from pipeline.sim.metrics import ImitationScore, Limits, score
from pipeline.sim.mpc import PredictiveSampling
from pipeline.sim.reference import Reference
from schemas.sim import ImitateParams


def limits_of(params: ImitateParams) -> Limits:
    return Limits(params.body_error_limit, params.object_error_limit, params.body_accuracy, params.object_accuracy)


def track(model: mujoco.MjModel, reference: Reference, controller: str, params: ImitateParams) -> Episode:
    """One episode of ``controller`` (pd | mpc) on ``reference``."""
    limits = limits_of(params)
    if controller == "pd":
        return run_episode(model, reference, OpenLoopPD(reference), limits)
    if controller == "mpc":
        with PredictiveSampling(model, reference, params.mpc) as mpc:
            return run_episode(model, reference, mpc, limits)
    raise ValueError(f"controller {controller!r}: expected pd or mpc")


@dataclass(frozen=True)
class Outcome:
    """One (variant, clip, controller): its score, or why it has none (``failure``: the scene or
    reference could not be built); ``unstable``: why the simulation was stopped as diverged."""

    variant: str
    seq_id: str
    controller: str
    score: ImitationScore | None = None
    unstable: str | None = None
    failure: str | None = None
    seconds: float = 0.0

    def row(self) -> dict:
        """The results row; ``seconds`` (wall time) is left out: the same inputs must give the
        same bytes (`interact dag compare`), and the stage prints it per clip."""
        out = {k: v for k, v in asdict(self).items() if k not in ("score", "seconds")}
        out.update(asdict(self.score) if self.score is not None else {})
        return out


def outcome(variant: str, seq_id: str, controller: str, episode: Episode, reference: Reference,
            params: ImitateParams, seconds: float) -> Outcome:
    s = score(episode.positions, reference.positions, limits_of(params))
    return Outcome(variant, seq_id, controller, s, episode.unstable, None, seconds)


def summary(outcomes: Iterable[Outcome]) -> dict:
    """Metrics per variant and controller over the clips that were simulated: success_rate,
    accuracy, body_error_mm, object_error_mm (means over clips), clips, failed (not simulated),
    unstable; and the same four as a success table ``{variant: {controller: rate}}``."""
    groups: dict[tuple[str, str], list[Outcome]] = {}
    for o in outcomes:
        groups.setdefault((o.variant, o.controller), []).append(o)
    out: dict = {}
    for (variant, controller), items in sorted(groups.items()):
        scored = [o.score for o in items if o.score is not None]
        out.setdefault(variant, {})[controller] = {
            **{key: _mean(scored, key) for key in ("accuracy", "body_error_mm", "object_error_mm")},
            "success_rate": _mean(scored, "success"), "clips": len(scored),
            "failed": sum(o.failure is not None for o in items),
            "unstable": sum(o.unstable is not None for o in items),
        }
    return out


def _mean(scores: list[ImitationScore], key: str) -> float | None:
    return float(np.mean([getattr(s, key) for s in scores])) if scores else None


def success_table(metrics: dict) -> str:
    """The success-rate table (markdown), variants as rows, controllers as columns."""
    controllers = sorted({c for per in metrics.values() for c in per})
    lines = ["| data | " + " | ".join(controllers) + " |", "| --- |" + " --- |" * len(controllers)]
    for variant, per in metrics.items():
        cells = []
        for c in controllers:
            rate = per.get(c, {}).get("success_rate")
            cells.append("-" if rate is None else f"{100 * rate:.1f} % ({per[c]['clips']} clips)")
        lines.append(f"| {variant} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
