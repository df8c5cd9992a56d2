"""The correction never makes the fixture build worse (reads the fixture `dvc repro`'s output).

Marked fixture_build: it reads data/ and metrics/quality/*.json of this checkout as the
built-in SYNTHETIC build leaves them (`dvc repro` with the default params; the
`fixture_build` fixture runs it). Per source with a quality table:

- corrected penetration <= raw, contact ratio >= raw, object jitter <= 1.1 x raw +
  0.05 m/s^2 (the table `dvc metrics show` prints);
- markers and object no farther from the clean truth (synth-sources' truth clips) than the
  raw clips, within ``TRUTH_TOLERANCE`` (the SDF grid's own error near a surface);
- augmented clips against the corrected clips they were made from (the table's
  ``augmented_parents`` row, on the same vertices): penetration at most
  ``AUGMENT_PENETRATION_M`` above, contact ratio at least ``AUGMENT_CONTACT_SHARE`` of theirs.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from pipeline.store import StageReader
from tests.quality.fixture_truth import truth_clips, truth_contact_ratios, truth_errors

REPO = Path(__file__).resolve().parents[2]
PARAMS = yaml.safe_load((REPO / "params.yaml").read_text())
DATA = REPO / PARAMS["data_dir"]
QUALITY = REPO / "metrics" / "quality"
TRUTH_TOLERANCE = 0.0005  # m
TRUTH_CONTACT_SHARE = 0.95  # of the clean truth's contact ratio, where raw's counts its penetration
AUGMENT_PENETRATION_M = 0.005  # m above the parents' (the filter's own bound per clip is 0.01)
AUGMENT_CONTACT_SHARE = 0.8  # of the parents' contact ratio
JITTER_RATIO, JITTER_FLOOR = 1.1, 0.05  # m/s^2

pytestmark = [pytest.mark.fixture_build, pytest.mark.slow, pytest.mark.usefixtures("fixture_build")]

# Known failures of the must-show (issue 12, open), measured on the fixture build; strict:
# a build where one passes fails here until its entry is removed.
KNOWN = {
    # The clean truth is clean now (pipeline/synth/motion_clearance: no body vertex off the
    # hands deeper than 3 mm in any clip). The contact ratio counts penetrating vertices as
    # touching, and IMHD's injected 1 cm sinks the hands into handles 1.2-1.6 cm thick: the
    # back of a sunk hand lies within the 2 cm band, and mending the penetration (raw 7.1 ->
    # 2.2 mm) takes it out of the band. Per clip: tennis 0.0325 -> 0.0273, dumbbell 0.0386 ->
    # 0.0347 (the suitcase clips are kept as captured); the clean truth's on the same frames is
    # 0.0270 / 0.0352, the source's 0.0261 against the corrected 0.0277: raw's figure is the
    # artifact's. The test after the contact-ratio one holds the correction to the truth's
    ("contact_ratio", "imhd"): "mending the injected 1 cm penetration lowers the contact ratio, which counts "
                               "penetrating vertices as touching (measured 0.0306 -> 0.0277)",
}


def _cases(check: str) -> list:
    return [pytest.param(s, marks=pytest.mark.xfail(strict=True, reason=KNOWN[check, s])) if (check, s) in KNOWN
            else s for s in sorted(PARAMS["sources"])]


def _table(source: str) -> dict:
    _require_build(source)
    return json.loads((QUALITY / f"{source}.json").read_text())


def _require_build(source: str) -> None:
    if not (QUALITY / f"{source}.json").is_file():
        pytest.skip(f"no fixture build: {QUALITY / (source + '.json')} is absent (run `dvc repro` first)")
    if not json.loads((QUALITY / f"{source}.json").read_text()).get("synthetic"):
        pytest.skip(f"{source}: the build in data/ is not the SYNTHETIC fixture build")


def _print_table(source: str) -> tuple[dict, dict]:
    t = _table(source)
    raw, corrected = t["raw"], t["corrected"]
    print(f"\n{source}: " + ", ".join(f"{k} {raw[k]:.4g} -> {corrected[k]:.4g}" for k in
                                      ("penetration_m", "contact_ratio", "jitter_object", "jitter_object_rotation",
                                       "jitter_joints")))
    assert corrected["clips"] == raw["clips"] > 0
    return raw, corrected


@pytest.mark.parametrize("source", _cases("penetration"))
def test_correction_never_raises_the_penetration(source):
    raw, corrected = _print_table(source)
    assert corrected["penetration_m"] <= raw["penetration_m"]


@pytest.mark.parametrize("source", _cases("contact_ratio"))
def test_correction_never_lowers_the_contact_ratio(source):
    raw, corrected = _print_table(source)
    assert corrected["contact_ratio"] >= raw["contact_ratio"]


@pytest.mark.parametrize("source", sorted(s for check, s in KNOWN if check == "contact_ratio"))
def test_where_raw_counts_its_penetration_as_contact_the_correction_gives_the_truths(source):
    """The known contact-ratio cases: raw's figure is inflated by the injected penetration
    (a sunk hand's back lies within the band); the corrected figure must come back to the
    clean truth's on the same frames (within TRUTH_CONTACT_SHARE), not stay below it."""
    _require_build(source)
    truth_root = REPO / PARAMS["synth"]["sources_dir"]
    raw_dir = DATA / "markers" / source
    clips = truth_clips(raw_dir, truth_root, REPO / PARAMS["body_models"]["root"], PARAMS["markers"]["sets"])
    truth = truth_contact_ratios(clips, truth_root, source)
    corrected = StageReader(DATA / "correct" / source)
    rows = {sid: corrected.row(sid) for sid in truth}
    frames = [clips[sid].sel.size for sid in truth]

    def mean(values):
        return float(np.average(values, weights=frames))

    figures = {k: mean([rows[sid][f"{k}_contact_ratio"] for sid in truth]) for k in ("before", "after")}
    figures["truth"] = mean([truth[sid] for sid in truth])
    for sid in sorted(truth):
        print(f"  {sid}: raw {rows[sid]['before_contact_ratio']:.4f} corrected {rows[sid]['after_contact_ratio']:.4f} "
              f"truth {truth[sid]:.4f} ({rows[sid]['correct_status']})")
    print(f"{source}: contact ratio raw {figures['before']:.4f}, corrected {figures['after']:.4f}, clean truth "
          f"{figures['truth']:.4f}")
    assert figures["after"] >= TRUTH_CONTACT_SHARE * figures["truth"]


@pytest.mark.parametrize("source", _cases("jitter_object"))
def test_correction_keeps_the_object_jitter(source):
    raw, corrected = _print_table(source)
    assert corrected["jitter_object"] <= JITTER_RATIO * raw["jitter_object"] + JITTER_FLOOR


@functools.cache
def _truth(source: str) -> tuple[float, float, float, float]:
    """Frame-weighted mean distances (m) to the clean truth: markers raw, corrected, object raw, corrected."""
    _require_build(source)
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

    figures = mean(raw, 0), mean(corrected, 0), mean(raw, 1), mean(corrected, 1)
    print(f"  source: markers {figures[0] * 1e3:.2f} -> {figures[1] * 1e3:.2f}, object "
          f"{figures[2] * 1e3:.2f} -> {figures[3] * 1e3:.2f}")
    return figures


@pytest.mark.parametrize("source", _cases("truth_markers"))
def test_corrected_markers_come_no_farther_from_the_clean_truth(source):
    raw, corrected, _, _ = _truth(source)
    assert corrected <= raw + TRUTH_TOLERANCE


@pytest.mark.parametrize("source", _cases("truth_object"))
def test_corrected_object_comes_no_farther_from_the_clean_truth(source):
    _, _, raw, corrected = _truth(source)
    assert corrected <= raw + TRUTH_TOLERANCE


@pytest.mark.parametrize("source", _cases("augmented"))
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
