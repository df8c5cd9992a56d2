from __future__ import annotations

import pytest

from tests.store.factories import make_sequences


@pytest.fixture
def sequences():
    return make_sequences()
