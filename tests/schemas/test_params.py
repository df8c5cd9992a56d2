from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
import yaml

from schemas.params import SOURCE_NAMES, ParamsError, load_params
from tests.stages.conftest import interact

REPO = Path(__file__).resolve().parents[2]


def default_params() -> dict:
    return yaml.safe_load((REPO / "params.yaml").read_text())


def test_repo_params_are_valid():
    p = load_params(REPO / "params.yaml")
    assert set(p.sources) == set(SOURCE_NAMES)
    assert p.task == "t2i" and p.executor.workers >= 1


def _with(tmp_path: Path, edit) -> Path:
    raw = default_params()
    edit(raw)
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


BAD = {
    "misspelt key": (lambda p: p["synth"].update(scal=2), r"unknown key 'synth.scal' \(value 2\); allowed keys here: scale, seed"),
    "unknown top key": (lambda p: p.update(sead=1), r"unknown key 'sead'"),
    "wrong type": (lambda p: p["executor"].update(workers="many"), r"'executor.workers' = 'many' is not allowed: .*integer"),
    "out of range": (lambda p: p["synth"].update(scale=0), r"'synth.scale' = 0 is not allowed: .*greater than or equal to 1"),
    "bad choice": (lambda p: p.update(task="h2x"), r"'task' = 'h2x' is not allowed: .*'t2i'"),
    "unknown source": (lambda p: p["sources"].update(grabb={"root": "x"}), r"unknown source 'grabb'; allowed: grab"),
    "source key misspelt": (lambda p: p["sources"]["grab"].update(rot="x"), r"unknown key 'sources.grab.rot'.*allowed keys here: root"),
    "missing section": (lambda p: p.pop("body_models"), r"missing key 'body_models'"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_params_message_names_key_value_and_allowed(tmp_path, case):
    edit, pattern = BAD[case]
    path = _with(tmp_path, edit)
    with pytest.raises(ParamsError, match=pattern):
        load_params(path)


@pytest.mark.parametrize("case", ["misspelt key", "wrong type", "out of range"])
def test_cli_exits_2_before_any_work(tmp_path, case):
    edit, pattern = BAD[case]
    path = _with(tmp_path, edit)
    res = _cli("params", "check", "-p", str(path))
    assert res.returncode == 2, res.stderr
    assert "error:" in res.stderr and str(path) in res.stderr


def test_not_yaml_and_missing_file(tmp_path):
    bad = tmp_path / "params.yaml"
    bad.write_text("sources: [unclosed\n")
    with pytest.raises(ParamsError, match="not valid YAML"):
        load_params(bad)
    with pytest.raises(ParamsError, match="no params file"):
        load_params(tmp_path / "absent.yaml")


def _cli(*args: str) -> subprocess.CompletedProcess:
    return interact(*args, cwd=REPO)  # the CLI's own app in this process (tests/stages/conftest.py)


CONFLICTS = {
    # guards: min above max gave 0 clips (all rejected as too short), exit 0, silence
    "min above max": (lambda p: p["align"].update(min_clip_frames=500, clip_max_frames=400),
                      "'align.min_clip_frames' = 500 must be at most 'align.clip_max_frames' = 400"),
    # guards: a target above the maximum was silently never reached (cuts are capped at the max)
    "target above max": (lambda p: p["align"].update(clip_target_frames=450, clip_max_frames=400),
                         "'align.clip_target_frames' = 450 must be at most 'align.clip_max_frames' = 400"),
    "min above target": (lambda p: p["align"].update(min_clip_frames=320, clip_target_frames=300),
                         "'align.min_clip_frames' = 320 must be at most 'align.clip_target_frames' = 300"),
    # guards: touch == release divides by zero in the contact indicator (NaN weights)
    "touch at release": (lambda p: p["correct"].update(contact_touch_m=0.1, contact_release_m=0.1),
                         "'correct.contact_touch_m' = 0.1 must be below 'correct.contact_release_m' = 0.1"),
}


@pytest.mark.parametrize("case", sorted(CONFLICTS))
def test_settings_that_must_agree_are_refused_at_load(tmp_path, case):
    """Contradictory settings fail at params load (every stage), naming both keys and values."""
    edit, message = CONFLICTS[case]
    with pytest.raises(ParamsError) as err:
        load_params(_with(tmp_path, edit))
    assert message in str(err.value)


def test_contradictory_clip_settings_stop_a_stage_with_exit_2(tmp_path):
    """Guards: `align` with min_clip_frames above clip_max_frames ran, rejected every clip
    and exited 0; now the stage refuses the params before reading any input."""
    path = _with(tmp_path, CONFLICTS["min above max"][0])
    res = _cli("align", "--source", "grab", "--in", str(tmp_path / "absent"), "--out", str(tmp_path / "out"),
               "-p", str(path))
    assert res.returncode == 2, res.stderr
    assert CONFLICTS["min above max"][1] in res.stderr
    assert not (tmp_path / "out").exists()


def test_key_given_twice_is_refused_naming_key_and_lines(tmp_path):
    """Guards: PyYAML silently kept the last of two `min_clip_frames` lines."""
    lines = (REPO / "params.yaml").read_text().splitlines()
    first = next(i for i, line in enumerate(lines) if line.strip().startswith("min_clip_frames:"))
    lines.insert(first + 1, "  min_clip_frames: 20")
    path = tmp_path / "params.yaml"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ParamsError) as err:
        load_params(path)
    assert f"'align.min_clip_frames' given twice (lines {first + 1} and {first + 2})" in str(err.value)
    res = _cli("params", "check", "-p", str(path))
    assert res.returncode == 2 and "given twice" in res.stderr, res.stderr


def test_same_key_in_different_sections_is_not_a_duplicate(tmp_path):
    raw = default_params()
    assert "seed" in raw and "seed" in raw["synth"]  # top-level seed and synth.seed
    load_params(_with(tmp_path, lambda p: None))


def test_params_check_refuses_bad_source_options(tmp_path):
    """Guards: `params check` said valid while sources.behave.options held a misspelt key
    (only ingest's adapter refused it, later)."""
    path = _with(tmp_path, lambda p: p["sources"]["behave"].update(options={"snap_frame_time": False}))
    res = _cli("params", "check", "-p", str(path))
    assert res.returncode == 2, res.stdout + res.stderr
    assert "sources.behave.options.snap_frame_time" in res.stderr and "allowed: snap_frame_times" in res.stderr
    bad_type = _with(tmp_path, lambda p: p["sources"]["hodome"].update(options={"layout": "smpl"}))
    res = _cli("params", "check", "-p", str(bad_type))
    assert res.returncode == 2 and "sources.hodome.options.layout" in res.stderr, res.stderr


def test_params_check_prints_ok_and_a_summary():
    res = _cli("params", "check", "-p", str(REPO / "params.yaml"))
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith(f"{REPO / 'params.yaml'}: OK")
    p = load_params(REPO / "params.yaml")
    assert f"{p.align.min_clip_frames}..{p.align.clip_max_frames} frames" in res.stdout
    assert all(name in res.stdout for name in p.sources)
