"""The benchmark stages of the fixture `dvc repro` (evaluator, ground-truth) on its SYNTHETIC
release: what they wrote, and the same figures again from a second run with the same seed.

Marked fixture_build: reads data/evaluator and metrics/ of this checkout as the built-in
SYNTHETIC build leaves them. Its clips are synthetic, so these are checks of the machinery
(retrieval above chance, the ground truth scoring itself), not benchmark results.
"""

from __future__ import annotations

import json

import pytest
import torch
import yaml

from tests.stages.conftest import REPO, interact

PARAMS = yaml.safe_load((REPO / "params.yaml").read_text())
EVALUATOR = PARAMS["evaluator"]
OUT, LOG = REPO / EVALUATOR["out"], REPO / EVALUATOR["log_dir"]
GROUND_TRUTH = REPO / "metrics" / "ground_truth" / f"{PARAMS['task']}.json"

pytestmark = [pytest.mark.fixture_build, pytest.mark.slow, pytest.mark.usefixtures("fixture_build")]


def _json(path):
    if not path.is_file():
        pytest.skip(f"no fixture build: {path} is absent (run `dvc repro` first)")
    return json.loads(path.read_text())


def test_the_evaluator_retrieves_above_chance_and_logs_through_dvclive():
    scores, live = _json(OUT / "scores.json"), _json(LOG / "metrics.json")
    print(f"\nevaluator ({scores['preset']}, SYNTHETIC release): R@1 {scores['R@1']:.3f} R@2 {scores['R@2']:.3f} "
          f"R@3 {scores['R@3']:.3f}, chance {scores['chance']:.3f} (batch {scores['batch']}), "
          f"{scores['n_train']} train / {scores['n_test']} test clips")
    assert scores["n_test"] >= 3 and scores["chance"] == 1 / scores["batch"]
    assert scores["R@1"] > scores["chance"]
    assert live["test"] == {k: scores[k] for k in ("R@1", "R@2", "R@3", "chance")}
    loss = (LOG / "plots" / "metrics" / "train" / "loss.tsv").read_text().splitlines()
    assert len(loss) == 1 + EVALUATOR["epochs"] and live["step"] == EVALUATOR["epochs"] - 1


def test_the_ground_truth_row_scores_itself():
    report = _json(GROUND_TRUTH)
    m = report["metrics"]
    print(f"\nground truth of {PARAMS['task']} (SYNTHETIC release): "
          + ", ".join(f"{k} {v:.4g}" for k, v in m.items()))
    if PARAMS["task"] in ("t2i", "a2i"):
        scores = _json(OUT / "scores.json")
        assert abs(m["FID"]) < 1e-3  # the test split against itself
        assert m["R@1"] > scores["chance"] and m["R@1"] <= m["R@2"] <= m["R@3"]
        assert "FID" not in report["not_computed"]


def test_a_second_run_gives_the_same_figures_to_the_last_digit(tmp_path):
    scores = _json(OUT / "scores.json")
    again = interact("evaluator", "--out", str(tmp_path / "evaluator"), "--log-dir", str(tmp_path / "live"),
                     cwd=REPO)
    assert again.returncode == 0, again.stderr[-3000:]
    rerun = json.loads((tmp_path / "evaluator" / "scores.json").read_text())
    assert rerun == scores
    a = torch.load(OUT / "checkpoint.pt", weights_only=True)["state_dict"]
    b = torch.load(tmp_path / "evaluator" / "checkpoint.pt", weights_only=True)["state_dict"]
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    scored = interact("evaluate", "--ground-truth", "--checkpoint", str(tmp_path / "evaluator" / "checkpoint.pt"),
                      "--out", str(tmp_path / "gt.json"), cwd=REPO)
    assert scored.returncode == 0, scored.stderr[-3000:]
    first, second = _json(GROUND_TRUTH), json.loads((tmp_path / "gt.json").read_text())
    assert second["metrics"] == first["metrics"] and second["n_samples"] == first["n_samples"]


def test_imitation_ran_in_the_build_and_mpc_beats_open_loop_pd():
    """The imitate stage of the fixture `dvc repro` (issue: MPC's success rate beats open-loop
    PD on the fixture release). SYNTHETIC clips: a check of the trackers, not a benchmark."""
    doc = _json(REPO / PARAMS["imitate"]["metrics"])
    assert doc["synthetic"] is True
    for variant in ("raw", "corrected"):
        pd, mpc = doc["imitation"][variant]["pd"], doc["imitation"][variant]["mpc"]
        print(f"\nimitate {variant} (SYNTHETIC, {mpc['clips']} clips x {doc['max_frames']} frames): success "
              f"MPC {mpc['success_rate']:.2f} vs PD {pd['success_rate']:.2f}, body error {mpc['body_error_mm']:.0f} "
              f"vs {pd['body_error_mm']:.0f} mm")
        assert mpc["clips"] == pd["clips"] == len(PARAMS["imitate"]["clips"])
        assert mpc["failed"] == pd["failed"] == 0  # every clip's model compiled and was tracked
        assert mpc["success_rate"] > pd["success_rate"]
