import json

from pipeline.release.inputs import layout_mismatch, load_quality, reference_layout


def test_the_layout_of_the_most_clips_wins_and_a_tie_goes_to_the_first_source():
    a, b = {"markers": (77, 3)}, {"markers": (77, 3), "joints": (52, 3)}
    assert reference_layout({"grab": (a, 3), "omomo": (b, 5)}) == b
    assert reference_layout({"omomo": (b, 2), "grab": (a, 2)}) == a


def test_mismatch_names_missing_extra_and_shape():
    why = layout_mismatch({"markers": (76, 3), "extra": (1,)}, {"markers": (77, 3), "joints": (52, 3)}, "frames")
    assert "missing ['joints']" in why and "extra ['extra']" in why and "(76, 3)" in why and "(77, 3)" in why
    assert layout_mismatch({"a": ()}, {"a": ()}, "frames") is None


def test_quality_figures_are_read_and_absent_or_bad_files_noted(tmp_path):
    (tmp_path / "grab.json").write_text(json.dumps({"raw": {"contact": 0.4}}))
    (tmp_path / "omomo.json").write_text("[1, 2]")
    (tmp_path / "imhd.json").write_text("{not json")
    quality, notes = load_quality(tmp_path, ["grab", "omomo", "imhd", "behave"])
    assert quality == {"grab": {"raw": {"contact": 0.4}}, "omomo": None, "imhd": None, "behave": None}
    assert [n.split(":")[0].rsplit("/", 1)[-1] for n in notes] == ["omomo.json", "imhd.json", "behave.json"]
