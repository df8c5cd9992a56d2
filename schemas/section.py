"""The base of every params.yaml section: one strictness for all of them.

Unknown or misspelt keys are refused (``extra="forbid"``) and defaults are validated like
given values, so a default that breaks a rule fails at load time, not in a stage.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_default=True)
