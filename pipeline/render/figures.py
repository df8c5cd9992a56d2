"""The data card's charts as PNG files (matplotlib, Agg): actions, clip lengths, quality."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

# quality figures drawn first, in this order; any other numeric key follows, sorted
QUALITY_ORDER = ("penetration_m", "contact_ratio", "hand_object_gap_m", "foot_sliding_m", "foot_sliding",
                 "jitter_joints", "jitter", "jitter_object", "self_penetration_m")
QUALITY_COUNTS = ("clips", "frames")   # not figures: how many clips/frames a figure is over
QUALITY_STAGES = ("raw", "corrected", "augmented")
COLOURS = {"InterAct": "#4a77b4", "InterAct-X": "#e0863a", "raw": "#9a9a9a", "corrected": "#4a77b4",
           "augmented": "#e0863a", "captured": "#4a77b4"}


def _save(fig, path: Path, synthetic: bool) -> Path:
    if synthetic:  # a suptitle: the layout keeps room for it above every panel
        fig.suptitle("SYNTHETIC", x=0.005, ha="left", fontsize=11, color="#b00020", fontweight="bold")
    path.parent.mkdir(parents=True, exist_ok=True)
    # no Software/date metadata: the same inputs give the same bytes
    fig.savefig(path, dpi=90, metadata={"Software": None})
    plt.close(fig)
    return path


def action_histogram(path: Path, counts: dict[str, dict[str, int]], synthetic: bool) -> Path:
    """Bars of clips per action label, one series per release: counts {release: {label: n}}."""
    labels = sorted({a for c in counts.values() for a in c},
                    key=lambda a: (-max(c.get(a, 0) for c in counts.values()), a))
    fig, ax = plt.subplots(figsize=(8, 3.6), layout="constrained")
    width = 0.8 / max(len(counts), 1)
    x = np.arange(len(labels))
    for k, (name, c) in enumerate(counts.items()):
        ax.bar(x + (k - (len(counts) - 1) / 2) * width, [c.get(a, 0) for a in labels], width,
               label=name, color=COLOURS.get(name))
    ax.set_xticks(x, labels, rotation=45, ha="right")
    ax.set_ylabel("clips")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_title("Action labels")
    if labels:
        ax.legend(frameon=False)
    else:
        ax.text(0.5, 0.5, "no action labels in the index", ha="center", transform=ax.transAxes)
    return _save(fig, path, synthetic)


def length_histogram(path: Path, durations: dict[str, np.ndarray], synthetic: bool) -> Path:
    """Stacked histogram of clip lengths in seconds, one series per group: durations {group: (N,)}."""
    fig, ax = plt.subplots(figsize=(8, 3.2), layout="constrained")
    every = np.concatenate([np.asarray(d, float) for d in durations.values()] or [np.zeros(0)])
    top = float(every.max()) if every.size else 1.0
    bins = np.linspace(0.0, top * 1.02 + 1e-9, 21)
    names = [n for n, d in durations.items() if len(d)]
    if names:
        ax.hist([np.asarray(durations[n], float) for n in names], bins=bins, stacked=True,
                label=[f"{n} ({len(durations[n])})" for n in names], color=[COLOURS.get(n) for n in names])
    ax.set_xlabel("clip length (s)")
    ax.set_ylabel("clips")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_title("Clip lengths")
    ax.legend(frameon=False)
    return _save(fig, path, synthetic)


def quality_keys(quality: dict[str, dict | None]) -> list[str]:
    """The figure names in the quality files (numeric keys under raw/corrected/augmented)."""
    found = {k for q in quality.values() if q for stage in QUALITY_STAGES
             for k, v in (q.get(stage) or {}).items() if isinstance(v, int | float) and k not in QUALITY_COUNTS}
    return [k for k in QUALITY_ORDER if k in found] + sorted(found - set(QUALITY_ORDER))


def quality_title(key: str) -> str:
    """``penetration_m`` -> ``penetration (m)``."""
    return key.removesuffix("_m").replace("_", " ") + (" (m)" if key.endswith("_m") else "")


def quality_figure(path: Path, quality: dict[str, dict | None], synthetic: bool) -> Path:
    """Per figure, bars raw / corrected / augmented per source (absent figures left out)."""
    sources = [s for s, q in quality.items() if q]
    keys = quality_keys(quality)
    if not sources or not keys:
        fig, ax = plt.subplots(figsize=(8, 1.4), layout="constrained")
        ax.set_axis_off()
        ax.text(0.5, 0.5, "no quality figures: metrics/quality/<source>.json absent for every source",
                ha="center", va="center", transform=ax.transAxes)
        return _save(fig, path, synthetic)
    cols = min(4, len(keys))
    rows = -(-len(keys) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3 * cols, 2.9 * rows), layout="constrained", squeeze=False)
    x = np.arange(len(sources))
    width = 0.8 / len(QUALITY_STAGES)
    for ax, key in zip(axes.ravel(), keys, strict=False):
        for k, stage in enumerate(QUALITY_STAGES):
            values = [quality_value(quality[s], stage, key) for s in sources]
            ax.bar(x + (k - 1) * width, [np.nan if v is None else v for v in values], width,
                   label=stage, color=COLOURS[stage])
        ax.set_xticks(x, sources, rotation=45, ha="right")
        ax.set_title(quality_title(key), fontsize=10)
    for ax in axes.ravel()[len(keys):]:
        ax.set_axis_off()
    axes[0, 0].legend(frameon=False, fontsize=8)
    return _save(fig, path, synthetic)


def quality_value(figures: dict | None, stage: str, key: str) -> float | None:
    """``figures[stage][key]`` as a float, None when absent or not a number."""
    value = ((figures or {}).get(stage) or {}).get(key)
    return float(value) if isinstance(value, int | float) and np.isfinite(value) else None
