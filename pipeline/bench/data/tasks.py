"""What one sample of each kinematic task is: how many frames, cut from where in a clip.

The text tasks (t2i, a2i) take each clip once from its first frame, cropped or padded to
300 frames (10 s at 30 fps).
o2h and h2o take overlapping 120-frame windows (OMOMO's window), p2f 35-frame windows of
10 past and 25 future frames (InterDiff's BEHAVE setting) every 25 frames, so that every
frame after a clip's first 10 is a future frame of exactly one window.
"""

from __future__ import annotations

from dataclasses import dataclass

from schemas.split import TASKS


@dataclass(frozen=True)
class TaskSpec:
    length: int  # frames per sample (padded with a mask where the clip is shorter)
    stride: int | None = None  # frames between window starts; None: one sample per clip from frame 0
    past: int = 0  # leading frames that are the condition (p2f)
    pad: bool = True  # a clip shorter than `length` gives one padded sample; False: none

    def __post_init__(self):
        if self.length < 1 or (self.stride is not None and self.stride < 1) or not 0 <= self.past < self.length:
            raise ValueError(f"task sample spec {self}: expected length >= 1, stride >= 1 or None, "
                             f"0 <= past < length")


TASK_SPECS: dict[str, TaskSpec] = {
    "t2i": TaskSpec(length=300),
    "a2i": TaskSpec(length=300),
    "o2h": TaskSpec(length=120, stride=60),
    "h2o": TaskSpec(length=120, stride=60),
    "p2f": TaskSpec(length=35, stride=25, past=10, pad=False),
}
assert set(TASK_SPECS) == set(TASKS)


def sample_windows(n_frames: int, spec: TaskSpec) -> list[tuple[int, int]]:
    """(start, valid frames) of the samples a clip of ``n_frames`` gives.

    Windows of ``spec.length`` every ``spec.stride`` frames, plus one ending at the clip's
    last frame when the stride does not land there (so no tail is lost); a shorter clip
    gives one sample of all its frames when ``spec.pad``, else none.
    """
    if n_frames <= 0:
        return []
    if spec.stride is None or n_frames <= spec.length:
        if n_frames < spec.length and not spec.pad:
            return []
        return [(0, min(n_frames, spec.length))]
    last = n_frames - spec.length
    starts = list(range(0, last + 1, spec.stride))
    if starts[-1] != last:
        starts.append(last)
    return [(s, spec.length) for s in starts]
