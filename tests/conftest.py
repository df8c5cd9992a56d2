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


@pytest.fixture(scope="session")
def body_models_root(tmp_path_factory) -> Path:
    """The toolkit's SYNTHETIC SMPL-H / SMPL-X models, written once per test session."""
    from pipeline.synth.bodies import write_body_models

    root = tmp_path_factory.mktemp("synthetic-body-models")
    write_body_models(root)
    return root
