from __future__ import annotations

from pipeline.text.records import Invalid, TextAnnotation, clip_action
from schemas.annotate import ACTION_LABELS


def test_clip_action_is_the_most_frequent_valid_label():
    rows = [TextAnnotation("a", action="Hold"), TextAnnotation("b", action="Carry"), TextAnnotation("c", action="Hold"),
            TextAnnotation("d", invalid=[Invalid("action", "label 'Dance' is not one of [...]", "Dance")])]
    assert clip_action(rows, ACTION_LABELS) == "Hold"
    # A tie goes to the label listed first.
    assert clip_action(rows[:2], ACTION_LABELS) == "Carry"
    assert clip_action(rows[3:], ACTION_LABELS) is None


def test_row_is_plain_data():
    row = TextAnnotation("t", ["r"], "s", "Sit", "offline:x", [Invalid("action", "why", "ans")]).to_row()
    assert row["invalid"] == [{"field": "action", "reason": "why", "answer": "ans"}]
    assert row["rephrased"] == ["r"] and row["backend"] == "offline:x"
