from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from pydantic import ValidationError

from schemas.annotate import ACTION_LABELS, AnnotateParams
from schemas.params import ParamsError, load_params


def test_defaults_are_offline_with_the_paper_labels():
    p = AnnotateParams()
    assert p.backend == "offline" and p.labels == list(ACTION_LABELS)
    assert p.llm.fallback_offline is False and p.llm.api_key_env == "OPENAI_API_KEY"


def test_a_key_where_its_variable_name_belongs_is_rejected_without_echo():
    secret = "sk-live-0123456789abcdef"
    with pytest.raises(ValidationError) as err:
        AnnotateParams(llm={"api_key_env": secret})
    assert "NAME of an environment variable" in str(err.value)
    assert secret not in str(err.value)


@pytest.mark.parametrize("bad", [{"backend": "gpt"}, {"labels": []}, {"labels": ["Hold", "hold"]},
                                 {"llm": {"base_url": "127.0.0.1:8000"}}, {"llm": {"timeout": 0}},
                                 {"llm": {"max_retries": -1}}, {"llm": {"api_keys": "X"}}])
def test_bad_values_rejected(bad):
    with pytest.raises(ValidationError):
        AnnotateParams(**bad)


def test_params_file_sections_and_no_key_echo_through_load_params(tmp_path):
    repo = Path(__file__).resolve().parents[2]
    raw = yaml.safe_load((repo / "params.yaml").read_text())
    p = load_params(repo / "params.yaml")
    assert p.annotate == AnnotateParams() and p.annotate.backend == "offline"  # params.yaml = the defaults
    assert p.split.ratios["h2o"] == 1 / 11 and p.split.official_test is None
    secret = "sk-live-0123456789abcdef"
    raw["annotate"]["llm"]["api_key_env"] = secret
    bad = tmp_path / "params.yaml"
    bad.write_text(yaml.safe_dump(raw))
    with pytest.raises(ParamsError) as err:
        load_params(bad)
    assert "annotate.llm.api_key_env" in str(err.value) and secret not in str(err.value)
