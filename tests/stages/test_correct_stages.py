"""correct@S -> augment@S -> filter@S through the real CLI on a SYNTHETIC fixture build.

One source (GRAB: SMPL-X with per-subject templates), artifacts on, the published
pipeline up to markers (copied from the checkout's fixture build, `fixture_build`), then the three stages with few iterations (set below): the test is
about the wiring, counts, columns and metrics; the optimisation's own figures at the
published iterations are asserted in tests/optim.
"""

from __future__ import annotations

import json
import math
import shutil
import time

import numpy as np
import pytest
import torch
import yaml

from pipeline.dag.code_deps import pipeline_entries
from pipeline.quality.posed import POSE_KEYS
from pipeline.store import StageReader
from tests.stages.conftest import REPO, interact, write_params

SOURCE = "grab"
N_VARIANTS = 2
FAST = {"correct": {"body_iterations": 10, "hand_iterations": 10, "threads": 1},
        "augment": {"iterations": 40, "n_variants": N_VARIANTS, "threads": 1}}
# With 40 iterations the re-alignment is not converged (tests/optim asserts the default's
# figures); the contacts must still follow the object: their distance to it changes by a
# small fraction of the offset (an unaligned human would see changes of about the offset).
CONTACT_CHANGE_SHARE = 0.25
TABLE = ("penetration_m", "contact_ratio", "jitter_joints", "foot_sliding_m", "clips")

pytestmark = pytest.mark.slow


def _run(*args, cwd):
    started = time.perf_counter()
    res = interact(*args, cwd=cwd)
    assert res.returncode == 0, f"{args}: {res.stderr[-3000:]}"
    print(f"{' '.join(args[:3])}: {time.perf_counter() - started:.1f} s")
    return res


def _params(folder, **sections):
    """params.yaml of the temporary project: one SYNTHETIC source, artifacts on, ``sections``
    updated; the hand limits in the project's data folder."""
    limits = str(folder / "data" / "hand_limits" / "hand_limits.json")
    path = write_params(folder, **{"synth.artifacts": True, "executor.kind": "serial", "hand_limits.out": limits,
                                   "correct.hand_limits": limits},
                        sources={SOURCE: {"root": str(folder / "sources" / SOURCE)}})
    return _variant(path, path.name, **sections)


def _variant(base, name, **sections):
    """A copy of the params file ``base`` (as ``name`` beside it) with ``sections`` updated."""
    params = yaml.safe_load(base.read_text())
    for section, values in sections.items():
        params[section].update(values)
    path = base.parent / name
    path.write_text(yaml.safe_dump(params))
    return path


@pytest.fixture(scope="module")
def optim_build(tmp_path_factory, fixture_build):
    """The checkout's fixture build's align and markers shards (copied), hand-limits,
    correct, augment and filter run here with few iterations, plus a planted bad
    augmentation run beside it."""
    folder = tmp_path_factory.mktemp("optim-build")
    params = _params(folder, **FAST)
    built = yaml.safe_load((fixture_build / "params.yaml").read_text())
    for stage in ("align", "markers"):
        shutil.copytree(fixture_build / built["data_dir"] / stage / SOURCE, folder / "data" / stage / SOURCE)
    params = _variant(params, params.name, body_models={"root": str(fixture_build / built["body_models"]["root"])},
                      markers={"sets": built["markers"]["sets"]})
    for step in [("hand-limits",), ("correct", "--source", SOURCE), ("augment", "--source", SOURCE),
                 ("filter", "--source", SOURCE)]:
        _run(*step, "-p", str(params), cwd=folder)
    # planted: offsets far beyond what the arms reach, few iterations
    planted = _variant(params, "planted.yaml", augment={"iterations": 1, "n_variants": 1, "horizontal_range_m": 2.0,
                                                        "vertical_range_m": 0.3})
    diverging = _variant(params, "diverging.yaml", correct={"body_lr": 1e4, "body_iterations": 5, "device": "cuda"})
    res = _run("correct", "--source", SOURCE, "--out", str(folder / "diverged"), "--metrics",
               str(folder / "diverged.json"), "-p", str(diverging), cwd=folder)
    (folder / "diverged.log").write_text(res.stderr)
    data = folder / "data"
    _run("augment", "--source", SOURCE, "--in", str(data / "correct" / SOURCE), "--out", str(folder / "planted-aug"),
         "--metrics", str(folder / "planted-aug.json"), "-p", str(planted), cwd=folder)
    _run("filter", "--source", SOURCE, "--in", str(folder / "planted-aug"), "--out", str(folder / "planted-filter"),
         "--metrics", str(folder / "planted-filter.json"), "--quality", str(folder / "planted-quality.json"),
         "-p", str(planted), cwd=folder)
    return folder


@pytest.fixture
def build(optim_build):
    return optim_build


def _stage(build, stage) -> StageReader:
    return StageReader(build / "data" / stage / SOURCE)


def _all_finite(reader: StageReader) -> bool:
    return all(np.isfinite(reader.frames(sid, [name])[name]).all()
               for sid in reader.seq_ids for name in reader.array_names)


def test_counts_reconcile_and_nothing_is_nan(build):
    markers, correct, augment, kept = (_stage(build, s) for s in ("markers", "correct", "augment", "filter"))
    for reader in (correct, augment, kept):
        assert _all_finite(reader)
    captured = [s for s in augment.seq_ids if augment.row(s)["origin"] == "mocap"]
    for reader, out in ((correct, len(correct.seq_ids)), (augment, len(captured)), (kept, len(kept.seq_ids))):
        m = reader.manifest()
        assert m.n_input == out + m.n_rejected, m
    assert correct.manifest().n_input == len(markers.seq_ids)
    assert sorted(captured) == sorted(correct.seq_ids)
    assert len(augment.seq_ids) == (1 + N_VARIANTS) * len(captured)
    assert kept.manifest().n_input == len(augment.seq_ids)
    rejects = kept.rejects().to_pylist()
    assert all(r["stage"] == "filter" and r["reason"] for r in rejects)
    assert sorted(kept.seq_ids + [r["item"] for r in rejects]) == sorted(augment.seq_ids)


def test_corrected_rows_carry_status_quality_and_recomputed_markers(build, tmp_path):
    markers, correct = _stage(build, "markers"), _stage(build, "correct")
    rows = correct.index.to_pylist()
    print(f"\n{SOURCE}: correct_status {[r['correct_status'] for r in rows]}")
    for r in rows:
        assert r["origin"] == "mocap" and r["parent_id"] is None
        assert r["correct_status"] in ("corrected", "no_contact", "diverged", "kept")
        assert (r["correct_diverged"] != "") == (r["correct_status"] == "diverged")
        assert (r["correct_kept"] != "") == (r["correct_status"] == "kept")
        if r["correct_status"] == "kept":  # the captured clip, its figures unchanged
            assert r["after_penetration_m"] == r["before_penetration_m"]
        else:
            assert r["after_penetration_m"] <= r["before_penetration_m"]  # correct.keep_if_worse
        assert all(isinstance(r[f"{w}_{k}"], float) for w in ("before", "after") for k in TABLE[:-1])
        print(f"  {r['seq_id']}: penetration {r['before_penetration_m']:.4f} -> {r['after_penetration_m']:.4f} m, "
              f"contact ratio {r['before_contact_ratio']:.4f} -> {r['after_contact_ratio']:.4f}, jitter "
              f"{r['before_jitter_joints']:.2f} -> {r['after_jitter_joints']:.2f} m/s^2")
    corrected = [r["seq_id"] for r in rows if r["correct_status"] == "corrected"]
    assert corrected, "no clip of the fixture was corrected"
    sid = corrected[0]
    moved = np.abs(correct.frames(sid, ["body/body_pose"])["body/body_pose"]
                   - markers.frames(sid, ["body/body_pose"])["body/body_pose"]).max()
    assert moved > 0
    # the markers stage run on the corrected poses gives the correct stage's derived arrays
    params = build / "params.yaml"
    _run("markers", "--source", SOURCE, "--in", str(build / "data" / "correct" / SOURCE), "--out", str(tmp_path / "m"),
         "--metrics", str(tmp_path / "m.json"), "-p", str(params), cwd=build)
    again = StageReader(tmp_path / "m")
    derived = [n for n in correct.array_names if n in ("markers", "joints") or n.startswith("features/")]
    assert "markers" in derived and len(derived) > 3
    for name in derived:  # to float precision: torch's thread count may differ between the two runs
        assert np.allclose(again.frames(sid, [name])[name], correct.frames(sid, [name])[name], atol=1e-5), name
    assert not np.array_equal(markers.frames(sid, ["markers"])["markers"], correct.frames(sid, ["markers"])["markers"])


def test_augmented_clips_inherit_from_their_parent_and_keep_its_contacts(build):
    augment = _stage(build, "augment")
    rows = {r["seq_id"]: r for r in augment.index.to_pylist()}
    children = [r for r in rows.values() if r["origin"] == "augmented"]
    for child in children:
        parent = rows[child["parent_id"]]
        assert parent["origin"] == "mocap"
        assert child["seq_id"] == f"{parent['seq_id']}_x{int(child['augment_variant'])}"
        for key in ("text", "sequence", "clip_start", "subject", "object", "n_frames", "body_model"):
            assert child[key] == parent[key], key
        assert child["before_penetration_m"] is None  # the parent's correction figures are not inherited
        assert child["correct_status"] == parent["correct_status"]  # ... but how it was corrected is
    offsets = {r["seq_id"]: r["augment_offset_m"] for r in children}
    assert len(set(offsets.values())) == len(offsets)  # seeded per (seed, seq_id, k): all differ
    aligned = [r for r in children if r["augment_status"] == "augmented"]
    assert aligned, [r["augment_status"] for r in children]
    print()
    for r in aligned:
        print(f"  {r['seq_id']}: offset {r['augment_offset_m'] * 100:.1f} cm, contact-vertex distance change mean "
              f"{r['augment_contact_distance_change_m'] * 1000:.2f} / p95 "
              f"{r['augment_contact_distance_change_p95_m'] * 1000:.2f} mm, body moved "
              f"{r['augment_body_change_m'] * 1000:.1f} mm, align error {r['augment_align_error']:.4f}")
        assert r["augment_contact_distance_change_m"] < CONTACT_CHANGE_SHARE * r["augment_offset_m"]
        assert r["augment_body_change_m"] > 0
        sid = r["seq_id"]
        moved = augment.frames(sid, ["object/translation"])["object/translation"] \
            - augment.frames(r["parent_id"], ["object/translation"])["object/translation"]
        assert np.allclose(moved, [r["augment_offset_x_m"], r["augment_offset_y_m"], r["augment_offset_z_m"]],
                           atol=1e-5)


def test_the_filter_rejects_a_planted_bad_augmentation_with_its_figure(build):
    planted = StageReader(build / "planted-aug")
    bound = yaml.safe_load((build / "params.yaml").read_text())["filter"]["max_displacement_m"]
    far = {r["seq_id"]: r["augment_offset_m"] for r in planted.index.to_pylist()
           if r["origin"] == "augmented" and r["augment_offset_m"] > bound}
    assert far, "the planted run drew no offset beyond the bound"
    rejects = {r["item"]: r["reason"] for r in StageReader(build / "planted-filter").rejects().to_pylist()}
    print()
    for sid, offset in far.items():
        print(f"  planted {sid}: offset {offset:.3f} m -> {rejects.get(sid)}")
        assert sid in rejects
        assert "offset_m=" in rejects[sid] or "failed alignment" in rejects[sid] or "penetration" in rejects[sid]
    assert not set(rejects) & {s for s in planted.seq_ids if planted.row(s)["origin"] == "mocap"}


def test_metrics_files_hold_the_table(build):
    table = json.loads((build / "metrics" / "quality" / f"{SOURCE}.json").read_text())
    assert table["synthetic"] is True and table["source"] == SOURCE
    print()
    for group in ("raw", "corrected", "augmented"):
        assert set(TABLE) <= set(table[group]), group
        print(f"  {group:9s} " + "  ".join(f"{k} {table[group][k]:.4g}" for k in TABLE))
    n_captured = len(_stage(build, "correct").seq_ids)
    assert table["raw"]["clips"] == table["corrected"]["clips"] == n_captured
    kept = _stage(build, "filter")
    assert table["augmented"]["clips"] == sum(kept.row(s)["origin"] == "augmented" for s in kept.seq_ids)
    assert table["augmented_parents"]["clips"] == table["augmented"]["clips"]
    assert "jitter_object_rotation" in table["raw"]
    assert all(math.isfinite(table[g][k]) for g in ("raw", "corrected") for k in TABLE)
    for stage in ("correct", "augment", "filter"):
        doc = json.loads((build / "metrics" / stage / f"{SOURCE}.json").read_text())
        assert doc["synthetic"] is True and doc["source"] == SOURCE
    stages = pipeline_entries(REPO)
    assert {"metrics/quality/${key}.json": {"cache": False}} in stages["filter"]["do"]["metrics"]


def test_a_diverged_correction_keeps_its_input_and_says_why(build):
    markers, diverged = _stage(build, "markers"), StageReader(build / "diverged")
    rows = diverged.index.to_pylist()
    print()
    for r in rows:
        print(f"  {r['seq_id']}: {r['correct_status']} ({r['correct_diverged']})")
    touching = [r for r in rows if r["correct_status"] != "no_contact"]
    assert touching and all(r["correct_status"] == "diverged" and r["correct_diverged"] for r in touching)
    assert _all_finite(diverged)
    for r in rows:
        sid = r["seq_id"]
        for name in markers.array_names:
            a, b = diverged.frames(sid, [name])[name], markers.frames(sid, [name])[name]
            assert np.array_equal(a, b) if name in POSE_KEYS else np.allclose(a, b, atol=1e-5), name
    assert json.loads((build / "diverged.json").read_text())["diverged"] == len(touching)
    if not torch.cuda.is_available():  # that run asked for cuda
        assert "device cuda asked for, but torch sees no GPU: running on the CPU" in (build / "diverged.log").read_text()


def test_a_dropped_capture_takes_its_augmented_clips_with_it(build, tmp_path):
    # filter.captured with a penetration bound between the captured clips' figures: those above
    # it go, and each augmented clip goes with its parent, naming it. (A bound every clip
    # exceeds would reject everything, and a stage that keeps nothing writes nothing, exit 1.)
    augment = _stage(build, "augment")
    pens = sorted(p for s in augment.seq_ids if augment.row(s)["origin"] == "mocap"
                  for p in [augment.row(s).get("after_penetration_m")] if p is not None and p == p)
    assert len(pens) >= 2 and pens[0] < pens[-1], pens
    bound = (pens[0] + pens[-1]) / 2
    strict = _variant(build / "params.yaml", "strict.yaml", filter={"captured": True, "max_penetration_m": bound})
    _run("filter", "--source", SOURCE, "--in", str(build / "data" / "augment" / SOURCE), "--out",
         str(tmp_path / "out"), "--metrics", str(tmp_path / "m.json"), "--quality", str(tmp_path / "q.json"),
         "-p", str(strict), cwd=build)
    out = StageReader(tmp_path / "out")
    rejects = {r["item"]: r["reason"] for r in out.rejects().to_pylist()}
    captured = [s for s in augment.seq_ids if augment.row(s)["origin"] == "mocap"]
    dropped = [s for s in captured if s in rejects]
    assert dropped, f"no captured clip exceeded a {bound} m penetration bound"
    for sid in augment.seq_ids:
        parent = augment.row(sid)["parent_id"]
        if parent in dropped:
            assert sid in rejects and rejects[sid].startswith(f"parent {parent} rejected: "), rejects.get(sid)
    assert len(out.seq_ids) + len(rejects) == len(augment.seq_ids)


def test_hand_limits_come_from_the_aligned_grab_clips(build):
    """The hand step's prior is estimated by the hand-limits stage, not shipped with the code."""
    from pipeline.optim.hand_limits import hand_limits_from_stages, load_hand_limits

    params = yaml.safe_load((build / "params.yaml").read_text())
    limits = load_hand_limits(params["correct"]["hand_limits"])
    again = hand_limits_from_stages([build / "data" / "align" / SOURCE])
    assert limits.source.startswith("SYNTHETIC") and str(build / "data" / "align" / SOURCE) in limits.source
    assert np.allclose(limits.lower, again.lower, atol=1e-5) and limits.n_frames == again.n_frames
    rows = _stage(build, "correct").index.to_pylist()
    assert all(r["correct_hand_prior"] == limits.source for r in rows if r["correct_status"] == "corrected")
    res = interact("hand-limits", "--out", str(build / "nope.json"), "-p",
                   str(_variant(build / "params.yaml", "no-grab.yaml", hand_limits={"sources": ["imhd"]})), cwd=build)
    assert res.returncode == 1 and "hand_limits.sources names ['imhd']" in res.stderr
    res = interact("correct", "--source", SOURCE, "--out", str(build / "no-limits"), "-p",
                   str(_variant(build / "params.yaml", "no-limits.yaml",
                                correct={"hand_limits": str(build / "nope.json")})), cwd=build)
    assert res.returncode == 1 and "nope.json does not exist" in res.stderr


def test_the_dag_runs_hand_limits_from_every_listed_source_before_correct():
    stages = pipeline_entries(REPO)
    params = yaml.safe_load((REPO / "params.yaml").read_text())
    block = stages["hand-limits"]
    aligned = sorted(d for d in block["deps"] if d.startswith("data/align/"))
    assert aligned == sorted(f"data/align/{s}" for s in params["hand_limits"]["sources"])
    assert block["outs"] == ["${hand_limits.out}"] and params["hand_limits"]["out"] == params["correct"]["hand_limits"]
    assert "${correct.hand_limits}" in stages["correct"]["do"]["deps"]
    assert "hand_limits" in block["params"]


def test_the_filter_refuses_a_displacement_bound_it_can_never_reach(build, tmp_path):
    """filter.max_displacement_m once sat above every offset augment could draw (0.25 m
    against at most 0.15 m): the rule could never fire."""
    dead = _variant(build / "params.yaml", "dead.yaml", filter={"max_displacement_m": 0.25})
    res = interact("filter", "--source", SOURCE, "--out", str(tmp_path / "out"), "--metrics", str(tmp_path / "m.json"),
                   "--quality", str(tmp_path / "q.json"), "-p", str(dead), cwd=build)
    assert res.returncode == 2 and "can never fire" in res.stderr and "0.1500" in res.stderr
