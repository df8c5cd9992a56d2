"""A tracked rollout drawn next to its reference: side-view stick figures of the 22 body joints
and the object's centre at a few frames (simulated in colour, reference in grey)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pipeline.sim.skeleton import N_BODY

PARENTS = (-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19)


def rollout_figure(path: Path, simulated: np.ndarray, reference: np.ndarray, title: str, synthetic: bool,
                   panels: int = 6) -> Path:
    """PNG of simulated (K,23,3) vs reference (T,23,3) positions at ``panels`` frames of the
    reference (frames after the episode ended show the reference alone)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    frames = np.linspace(0, len(reference) - 1, panels).round().astype(int)
    fig, axes = plt.subplots(1, panels, figsize=(2.2 * panels, 3.2), sharey=True)
    for ax, t in zip(np.atleast_1d(axes), frames, strict=True):
        centre = reference[t, 0, [0, 2]]
        for pos, colour in ((reference[t], "0.6"), *(((simulated[t], "tab:red"),) if t < len(simulated) else ())):
            for j in range(1, N_BODY):
                p = pos[[j, PARENTS[j]]]
                ax.plot(p[:, 2] - centre[1], p[:, 1], color=colour, lw=1.5)  # side view: z forward, y up
            ax.plot(pos[N_BODY, 2] - centre[1], pos[N_BODY, 1], "s", color=colour, ms=5)
        ax.axhline(0, color="k", lw=0.5)
        ax.set_title(f"frame {t}" + ("" if t < len(simulated) else " (ended)"), fontsize=8)
        ax.set_aspect("equal")
        ax.set_xlim(-1.2, 1.2)
    label = "SYNTHETIC data. " if synthetic else ""
    fig.suptitle(f"{label}{title}: simulated (red) vs reference (grey)", fontsize=9)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
