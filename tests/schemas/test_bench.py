"""The benchmark params sections: the repo's train section loads, and a bad value or an unknown
key is refused naming ``train.<field>``."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from schemas.bench import TrainParams
from schemas.params import ParamsError, load_params

REPO = Path(__file__).resolve().parents[2]


def test_the_repo_train_section_is_the_tiny_preset_with_nothing_overridden():
    train = load_params(REPO / "params.yaml").train
    assert train.preset == "tiny" and not train.one_stage and train.threads == 1
    assert train.steps is None and train.latent is None and train.out == Path("data/generator")
    assert TrainParams() == train


@pytest.mark.parametrize("field, value, message", [
    ("steps", 0, "'train.steps' = 0 is not allowed: Input should be greater than or equal to 1"),
    ("preset", "huge", "'train.preset' = 'huge' is not allowed"),
    ("sample_steps", 1, "'train.sample_steps' = 1 is not allowed"),
    ("device", "tpu", "'train.device' = 'tpu' is not allowed"),
    ("lr", 0.1, "unknown key 'train.lr' (value 0.1); allowed keys here: release, preset, steps, batch_size, "
                "learning_rate"),
])
def test_a_bad_train_param_is_refused_naming_it(tmp_path, field, value, message):
    raw = yaml.safe_load((REPO / "params.yaml").read_text())
    raw["train"][field] = value
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(ParamsError) as err:
        load_params(path)
    assert message in str(err.value)
