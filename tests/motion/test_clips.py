from __future__ import annotations

import numpy as np
import pytest

from pipeline.motion.clips import annotated_cuts, even_cuts, segment_cuts


@pytest.mark.parametrize("n", [1, 50, 299, 400, 401, 900, 1408, 5000])
def test_even_cuts_cover_and_respect_limits(n):
    cuts = even_cuts(n, 400, 300)
    assert cuts[0][0] == 0 and cuts[-1][1] == n
    assert all(b1 == a2 for (_, b1), (a2, _) in zip(cuts, cuts[1:], strict=False))
    lengths = [b - a for a, b in cuts]
    assert max(lengths) <= 400
    if n >= 600:
        assert 250 <= np.mean(lengths) <= 400


def test_segment_cuts_clip_to_sequence():
    assert segment_cuts([(-5, 20), (30, 30), (90, 500)], 100) == [(0, 20), (90, 100)]


def test_annotated_cuts_one_clip_per_range():
    segments = [(1.0, 2.0, "a.csv:1"), (1.0, 2.0, "a.csv:2"), (0.0, 0.5, "a.csv:3"), (3.0, 9.0, "a.csv:4"),
                (4.0, 4.01, "a.csv:5")]
    # paraphrases on the same range give one clip (first line); past the end is clipped
    assert annotated_cuts(segments, 100, 30.0) == [(0, 15, "a.csv:3"), (30, 60, "a.csv:1"), (90, 100, "a.csv:4")]


def test_official_clip_name_is_sequence_and_first_frame():
    """InterAct's process_text.py names a segment's clip ``<sequence>_<start frame>``, as its
    published test_seq.txt lists them; OMOMO's clips are whole sequences under their name."""
    from pipeline.motion.clips import official_clip_name

    assert official_clip_name("Sub01_Object02_Seg_1_skateboard", 380, "intercap") == "Sub01_Object02_Seg_1_skateboard_380"
    assert official_clip_name("Date07_Sub08_backpack_hand", 812, "behave") == "Date07_Sub08_backpack_hand_812"
    assert official_clip_name("sub16_plasticbox_021", 300, "omomo") == "sub16_plasticbox_021"
