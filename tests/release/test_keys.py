import pytest

from pipeline.release.keys import release_keys


def test_a_name_of_one_source_stays_and_a_shared_one_is_qualified():
    keys = release_keys({"imhd": ["chair", "golf"], "intercap": ["chair", "umbrella"]})
    assert keys == {("imhd", "chair"): "imhd.chair", ("intercap", "chair"): "intercap.chair",
                    ("imhd", "golf"): "golf", ("intercap", "umbrella"): "umbrella"}


def test_a_qualified_key_that_collides_with_a_plain_name_is_refused():
    with pytest.raises(ValueError, match="imhd.chair"):
        release_keys({"imhd": ["chair"], "intercap": ["chair"], "grab": ["imhd.chair"]})
