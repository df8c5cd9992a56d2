from __future__ import annotations

import pydantic
import pytest

from schemas.optim import AugmentParams, CorrectParams, FilterParams


def test_published_values_are_the_defaults():
    c = CorrectParams()
    assert (c.contact_touch_m, c.contact_release_m) == (0.02, 0.10)  # paper: c_i
    assert (c.body_iterations, c.body_lr, c.body_ramp_iterations) == (100, 0.002, 50)  # reference settings
    assert (c.hand_region_weight, c.ground_weight, c.foot_skate_weight, c.foot_skate_step_m) == (4.0, 0.2, 2.0, 0.008)
    assert c.hand_penetration_weight == 2.0 and 0.001 <= c.hand_lr <= 0.005
    a = AugmentParams()
    assert (a.iterations, a.reg_beta) == (300, 5.0)  # paper
    assert c.device == a.device == "cpu"


@pytest.mark.parametrize("model", [CorrectParams, AugmentParams, FilterParams])
def test_unknown_keys_and_bad_values_fail(model):
    with pytest.raises(pydantic.ValidationError, match="extra"):
        model(no_such_knob=1)
    with pytest.raises(pydantic.ValidationError):
        model(device="tpu") if model is not FilterParams else model(max_jitter_ratio=0.5)


def test_params_yaml_holds_the_defaults_and_names_a_bad_key(tmp_path):
    """The shipped params.yaml sets every knob of the three sections to its default (threads
    aside: one per worker of the two-process pool; correct.hand_limits, the hand-limits
    stage's file, which a library call has not; and correct.per_source, the fixture's OMOMO
    setting); a bad value names its key."""
    import yaml

    from schemas.params import ParamsError, load_params
    from tests.stages.conftest import REPO

    params = load_params(REPO / "params.yaml")
    for section, model in (("correct", CorrectParams), ("augment", AugmentParams), ("filter", FilterParams)):
        shipped, default = getattr(params, section).model_dump(), model().model_dump()
        assert {k for k in shipped if shipped[k] != default[k]} <= {"threads", "hand_limits", "per_source"}, section
    raw = yaml.safe_load((REPO / "params.yaml").read_text())
    raw["augment"]["n_variants"] = -1
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(raw))
    with pytest.raises(ParamsError, match="'augment.n_variants' = -1"):
        load_params(tmp_path / "params.yaml")


def test_per_source_settings_apply_to_their_source_only_and_are_checked():
    c = CorrectParams(per_source={"omomo": {"object_free": True, "object_reconstruction_weight": 1.0}})
    omomo, grab = c.for_source("omomo"), c.for_source("grab")
    assert (omomo.object_free, omomo.object_reconstruction_weight, omomo.per_source) == (True, 1.0, {})
    assert grab is c and not grab.object_free
    assert omomo.body_iterations == c.body_iterations  # the rest as the section sets it
    with pytest.raises(pydantic.ValidationError, match=r"per_source.omomo: objet_free: Extra inputs"):
        CorrectParams(per_source={"omomo": {"objet_free": True}})
    with pytest.raises(pydantic.ValidationError, match=r"per_source.imhd: body_lr: Input should be greater than 0"):
        CorrectParams(per_source={"imhd": {"body_lr": -1}})
    with pytest.raises(pydantic.ValidationError, match="cannot be nested"):
        CorrectParams(per_source={"imhd": {"per_source": {}}})
