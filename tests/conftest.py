"""Shared fixtures. Tests build their own data; nothing comes from the network."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_REAL = REPO.parent / "shared" / "real"


@pytest.fixture
def real_dir() -> Path:
    """../shared/real (public samples for tests only); skip when absent, as on a user's machine."""
    if not SHARED_REAL.is_dir():
        pytest.skip("../shared/real is absent (real public samples are not shipped)")
    return SHARED_REAL
