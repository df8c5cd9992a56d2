"""Settings that must agree with each other: checked by model validators at load time, so
every stage refuses a contradictory params.yaml before any work (exit 2).

A field validator sees one value; a contradiction needs two (``align.min_clip_frames``
above ``align.clip_max_frames`` keeps no clip at all), so the sections call `at_most`
from a ``model_validator(mode="after")``.
"""

from __future__ import annotations

from pydantic import BaseModel


class SettingsConflict(ValueError):
    """Two settings of one section that contradict each other; the message names both with
    their values (``schemas.params`` prefixes the section's own key)."""

    def __init__(self, low: str, low_value, high: str, high_value, relation: str, why: str):
        self.low, self.high = low, high
        self.values = (low_value, high_value)
        self.relation, self.why = relation, why
        super().__init__(self.describe(""))

    def describe(self, prefix: str) -> str:
        """The message with each key written as ``<prefix>.<key>`` (prefix '' keeps the key)."""
        def name(key: str) -> str:
            return f"'{prefix}.{key}'" if prefix else f"'{key}'"

        return (f"{name(self.low)} = {self.values[0]!r} must be {self.relation} {name(self.high)} = "
                f"{self.values[1]!r}: {self.why}")


def at_most(section: BaseModel, low: str, high: str, why: str, *, strict: bool = False) -> None:
    """`SettingsConflict` unless ``section.low <= section.high`` (``<`` when ``strict``)."""
    a, b = getattr(section, low), getattr(section, high)
    if a > b or (strict and a == b):
        raise SettingsConflict(low, a, high, b, "below" if strict else "at most", why)
