"""Cut a sequence into clips: at user segment annotations, or evenly; and the name the
official InterAct release gives a clip.

Without annotations a sequence of n frames becomes k equal clips with k the smallest count
that keeps every clip at most ``max_frames`` and the average near ``target_frames``.
With annotations each annotated frame range becomes one clip, whatever its length.

InterAct cuts a sequence at its annotated segments too, and names each piece after the
segment's first frame (see `official_clip_name`), so a clip cut here at the same segment
has InterAct's name and InterAct's per-clip texts and split lists name it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence


def even_cuts(n_frames: int, max_frames: int = 400, target_frames: int = 300) -> list[tuple[int, int]]:
    """[(start, stop)] covering [0, n_frames) with clips <= ``max_frames``, near ``target_frames``."""
    if n_frames <= 0:
        return []
    k = max(math.ceil(n_frames / max_frames), round(n_frames / target_frames), 1)
    bounds = [round(i * n_frames / k) for i in range(k + 1)]
    return [(a, b) for a, b in zip(bounds[:-1], bounds[1:], strict=True) if b > a]


def segment_cuts(segments: list[tuple[int, int]], n_frames: int) -> list[tuple[int, int]]:
    """Annotated [(start, stop)] frame ranges clipped to the sequence, empty ones dropped."""
    out = []
    for start, stop in segments:
        a, b = max(0, int(start)), min(n_frames, int(stop))
        if b > a:
            out.append((a, b))
    return out


def annotated_cuts(segments: Sequence[tuple[float, float, str]], n_frames: int, fps: float
                   ) -> list[tuple[int, int, str]]:
    """[(start, stop, label)] frame ranges of annotated segments [(start s, end s, label)].

    Seconds become frames at ``fps`` (rounded); ranges are clipped to the sequence and
    empty ones dropped; several segments on the same frames (paraphrases) give one cut,
    labelled by the first of them. Sorted by (start, stop).
    """
    out: dict[tuple[int, int], str] = {}
    for start, end, label in segments:
        for cut in segment_cuts([(round(start * fps), round(end * fps))], n_frames):
            out.setdefault(cut, label)
    return [(a, b, out[(a, b)]) for a, b in sorted(out)]


# Sources whose InterAct clips are whole sequences, named as the sequence
# (wzyabcas/InterAct process/process_text_omomo.py moves each sequence as it is).
WHOLE_SEQUENCE_SOURCES = ("omomo",)


def official_clip_name(sequence: str, start: int, source: str = "") -> str:
    """InterAct's name of the clip of ``sequence`` (its native name) that starts at 30 fps
    frame ``start``: ``<sequence>_<start>``.

    From wzyabcas/InterAct ``process/process_text.py``: each annotated segment
    ``text#start#end`` becomes ``sequence_seg_name = sequence_name + '_{}'.format(text_start_frame)``,
    the segment's first frame in the processed 30 fps sequence (CHAIRS indices are
    multiplied by 3 there to reach 30 fps); its published ``test_seq.txt`` names clips so
    (``Date07_Sub08_backpack_hand_812``, ``Sub01_Object02_Seg_1_skateboard_380``). The
    suffix is that start frame, not a running index. OMOMO clips keep the sequence's name
    (`WHOLE_SEQUENCE_SOURCES`).
    """
    if source in WHOLE_SEQUENCE_SOURCES:
        return sequence
    return f"{sequence}_{int(start)}"
