"""The correction never makes the fixture build worse (reads the fixture `dvc repro`'s output).

Marked fixture_build: it reads data/ and metrics/quality/*.json of this checkout as the
built-in SYNTHETIC build leaves them (`dvc repro` with the default params), and skips when
they are absent. Per source with a quality table:

- corrected penetration <= raw, contact ratio >= raw, object jitter <= 1.1 x raw +
  0.05 m/s^2 (the table `dvc metrics show` prints);
- markers and object no farther from the clean truth (synth-sources' truth clips) than the
  raw clips, within ``TRUTH_TOLERANCE`` (the SDF grid's own error near a surface);
- augmented clips against the corrected clips they were made from (the table's
  ``augmented_parents`` row, on the same vertices): penetration at most
  ``AUGMENT_PENETRATION_M`` above, contact ratio at least ``AUGMENT_CONTACT_SHARE`` of theirs.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from tests.quality.fixture_truth import truth_clips, truth_errors

REPO = Path(__file__).resolve().parents[2]
PARAMS = yaml.safe_load((REPO / "params.yaml").read_text())
DATA = REPO / PARAMS["data_dir"]
QUALITY = REPO / "metrics" / "quality"
TRUTH_TOLERANCE = 0.0005  # m
AUGMENT_PENETRATION_M = 0.005  # m above the parents' (the filter's own bound per clip is 0.01)
AUGMENT_CONTACT_SHARE = 0.8  # of the parents' contact ratio
JITTER_RATIO, JITTER_FLOOR = 1.1, 0.05  # m/s^2

pytestmark = pytest.mark.fixture_build


def _sources() -> list[str]:
    return sorted(p.stem for p in QUALITY.glob("*.json")) if QUALITY.is_dir() else []


def _table(source: str) -> dict:
    return json.loads((QUALITY / f"{source}.json").read_text())


def _require_build(source: str) -> None:
    if not (QUALITY / f"{source}.json").is_file():
        pytest.skip(f"no fixture build: {QUALITY / (source + '.json')} is absent (run `dvc repro` first)")
    if not _table(source).get("synthetic"):
        pytest.skip(f"{source}: the build in data/ is not the SYNTHETIC fixture build")


@pytest.fixture(params=_sources() or ["(none)"])
def source(request) -> str:
    if request.param == "(none)":
        pytest.skip(f"no fixture build: {QUALITY} holds no quality tables (run `dvc repro` first)")
    _require_build(request.param)
    return request.param


def test_correction_never_makes_the_table_worse(source):
    t = _table(source)
    raw, corrected = t["raw"], t["corrected"]
    print(f"\n{source}: " + ", ".join(f"{k} {raw[k]:.4g} -> {corrected[k]:.4g}" for k in
                                      ("penetration_m", "contact_ratio", "jitter_object", "jitter_object_rotation",
                                       "jitter_joints")))
    assert corrected["clips"] == raw["clips"] > 0
    assert corrected["penetration_m"] <= raw["penetration_m"]
    assert corrected["contact_ratio"] >= raw["contact_ratio"]
    assert corrected["jitter_object"] <= JITTER_RATIO * raw["jitter_object"] + JITTER_FLOOR


def test_correction_comes_no_farther_from_the_clean_truth(source):
    truth_root = Path(PARAMS["synth"]["sources_dir"])
    if not (REPO / truth_root / "truth" / source).is_dir():
        pytest.skip(f"{REPO / truth_root / 'truth' / source}: no clean truth (synth-sources output)")
    raw_dir, corrected_dir = DATA / "markers" / source, DATA / "correct" / source
    clips = truth_clips(raw_dir, REPO / truth_root, REPO / PARAMS["body_models"]["root"], PARAMS["markers"]["sets"])
    assert clips, f"{source}: no clip of {raw_dir} matched its truth clip"
    raw, corrected = truth_errors(raw_dir, clips), truth_errors(corrected_dir, clips)
    frames = {sid: clips[sid].sel.size for sid in raw}
    print(f"\n{source}: off the clean truth, raw -> corrected (mm): markers / object")
    for sid in sorted(raw):
        print(f"  {sid}: {raw[sid][0] * 1e3:.2f} -> {corrected[sid][0] * 1e3:.2f} / "
              f"{raw[sid][1] * 1e3:.2f} -> {corrected[sid][1] * 1e3:.2f}")

    def mean(errors, k):
        return float(np.average([errors[s][k] for s in raw], weights=[frames[s] for s in raw]))

    print(f"  source: markers {mean(raw, 0) * 1e3:.2f} -> {mean(corrected, 0) * 1e3:.2f}, object "
          f"{mean(raw, 1) * 1e3:.2f} -> {mean(corrected, 1) * 1e3:.2f}")
    assert mean(corrected, 0) <= mean(raw, 0) + TRUTH_TOLERANCE
    assert mean(corrected, 1) <= mean(raw, 1) + TRUTH_TOLERANCE


def test_augmented_clips_keep_their_parents_figures(source):
    t = _table(source)
    aug, parents = t["augmented"], t.get("augmented_parents")
    if not aug["clips"]:
        pytest.skip(f"{source}: the filter kept no augmented clip")
    print(f"\n{source}: {aug['clips']} augmented clips: penetration {parents['penetration_m']:.4g} -> "
          f"{aug['penetration_m']:.4g} m, contact ratio {parents['contact_ratio']:.4g} -> {aug['contact_ratio']:.4g}")
    assert parents["clips"] == aug["clips"]
    assert aug["penetration_m"] <= parents["penetration_m"] + AUGMENT_PENETRATION_M
    assert aug["contact_ratio"] >= AUGMENT_CONTACT_SHARE * parents["contact_ratio"]
