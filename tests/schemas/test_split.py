from __future__ import annotations

import pytest
from pydantic import ValidationError

from schemas.split import PAPER_O2H_TEST_OBJECTS, TEST_RATIOS, SplitParams


def test_defaults_are_the_papers():
    p = SplitParams()
    assert p.ratios == TEST_RATIOS
    assert p.held_out_objects == {k: list(v) for k, v in PAPER_O2H_TEST_OBJECTS.items()}
    assert p.official_test is None and p.val_ratio == 0.0


@pytest.mark.parametrize("bad", [{"ratios": {"t2i": 1.5}}, {"ratios": {"xyz": 0.1}}, {"val_ratio": 1.0},
                                 {"seed": 3}])
def test_bad_values_rejected(bad):
    with pytest.raises(ValidationError):
        SplitParams(**bad)
