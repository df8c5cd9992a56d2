"""Report figures as row columns and back (`pipeline.optim.columns`)."""

from __future__ import annotations

import math

import numpy as np

from pipeline.optim.columns import figure_columns, prefixed


def test_figures_become_columns_and_come_back():
    report = {"steps": np.int64(3), "penetration_m": np.float32(0.25), "gap_m": float("nan"), "converged": True,
              "status": "corrected", "seconds": 1.5, "body_seconds": 0.5, "device": "cpu"}
    columns = figure_columns(report, "correct_")
    assert columns == {"correct_steps": 3, "correct_penetration_m": 0.25, "correct_gap_m": None,
                       "correct_converged": 1.0, "correct_status": "corrected"}
    assert type(columns["correct_steps"]) is int and type(columns["correct_penetration_m"]) is float
    row = {"seq_id": "grab/s1", "after_gap_m": 0.1, **columns}
    back = prefixed(row, "correct_")
    assert set(back) == {"steps", "penetration_m", "gap_m", "converged", "status"}
    assert math.isnan(back["gap_m"]) and back["steps"] == 3 and back["status"] == "corrected"
