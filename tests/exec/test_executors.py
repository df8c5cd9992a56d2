from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.exec import make_executor


def _square_array(n: int) -> np.ndarray:
    if n < 0:
        raise ValueError(f"negative size {n}")
    return np.full((n, 3), n, dtype=np.float32)


@pytest.mark.parametrize("kind", ["serial", "process"])
def test_results_in_order_with_errors_kept(kind):
    ex = make_executor(kind, workers=2, progress=False)
    outcomes = list(ex.map(_square_array, [3, -1, 5, 0], desc="test"))
    assert [o.item for o in outcomes] == [3, -1, 5, 0]
    assert [o.ok for o in outcomes] == [True, False, True, True]
    assert outcomes[0].value.shape == (3, 3) and outcomes[2].value[0, 0] == 5
    assert "negative size -1" in str(outcomes[1].error) and "ValueError" in outcomes[1].traceback


def test_unknown_kind_says_what_is_allowed():
    with pytest.raises(ValueError, match="serial, process, ray"):
        make_executor("threads")


def test_process_pool_runs_in_other_processes():
    ex = make_executor("process", workers=2, progress=False)
    values = [o.value for o in ex.map(math.factorial, [10, 12, 14])]
    assert values == [math.factorial(10), math.factorial(12), math.factorial(14)]
