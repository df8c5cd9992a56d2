"""`sources.<name>.format: interact`: `interact ingest` reads a source from the official
InterAct processed layout (files as the official processing writes them, from
tests/sources/test_interact_layout.py) instead of its native release."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from tests.sources.test_interact_layout import _official_human, _write_sequence
from tests.stages.conftest import interact, write_params


@pytest.mark.slow
def test_ingest_reads_the_official_layout_when_params_say_so(body_models_root, tmp_path):
    rng = np.random.default_rng(0)
    root = tmp_path / "official" / "behave"
    for seq in ("Sub01_box_lift_0", "Sub02_box_lift_1"):
        _write_sequence(root, seq, _official_human("behave", rng), "box", rng)
    # the native adapter finds no BEHAVE release there; the layout adapter reads both sequences
    native = write_params(tmp_path, **{"body_models.root": str(body_models_root)})
    text = native.read_text().replace(str(tmp_path / "sources" / "behave"), str(root))
    native.write_text(text)
    res = interact("ingest", "--source", "behave", "--params", str(native), cwd=tmp_path)
    assert res.returncode != 0

    doc = yaml.safe_load(native.read_text())
    doc["sources"]["behave"]["format"] = "interact"
    native.write_text(yaml.safe_dump(doc))
    out = tmp_path / "data" / "ingest" / "behave"
    res = interact("ingest", "--source", "behave", "--params", str(native), cwd=tmp_path)
    assert res.returncode == 0, res.stderr + res.stdout
    index = pq.read_table(out / "sequences.parquet").to_pylist()
    assert sorted(r["seq_id"] for r in index) == ["behave/Sub01_box_lift_0", "behave/Sub02_box_lift_1"], index
    assert all(r["text"] == ["a person lifts the box"] for r in index)  # the official caption, attached
    assert all(r["source_action"] == "Lift" for r in index)  # action.txt's label, annotate's action
    assert all(r["n_frames"] == 6 and r["object"] == "box" for r in index)

    doc["sources"]["behave"]["format"] = "official"
    native.write_text(yaml.safe_dump(doc))
    res = interact("params", "check", "--params", str(native), cwd=tmp_path)
    assert res.returncode == 2 and "format" in res.stdout + res.stderr
