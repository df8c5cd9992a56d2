from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import pyarrow as pa
import pytest

from pipeline.split.assign import (
    SPLITS,
    Clip,
    as_clips,
    assign_splits,
    group_roots,
    object_key,
    read_official_list,
    split_columns,
    split_counts,
    unit_hash,
    unmatched_held_out,
    unmatched_official,
)
from schemas.split import PAPER_O2H_TEST_OBJECTS, TASKS, TEST_RATIOS

TRAIN_OBJECTS = {"behave": ["backpack", "chairwood", "stool"], "intercap": ["suitcase", "soccer_ball"],
                 "omomo": ["largebox", "mop_top"]}


def make_clips(n_per_object: int = 40, augment_every: int = 4) -> list[Clip]:
    """Captured clips of train and held-out objects per source, plus augmented children
    (and grandchildren) of every ``augment_every``-th captured clip."""
    clips = []
    for source, train in TRAIN_OBJECTS.items():
        for obj in train + list(PAPER_O2H_TEST_OBJECTS[source][:2]):
            for k in range(n_per_object):
                seq_id = f"{source}/Sub{k % 5}_{obj}_{k * 300}"
                clips.append(Clip(seq_id, source, obj))
                if k % augment_every == 0:
                    child = Clip(f"{seq_id}_aug0", source, obj, seq_id)
                    clips += [child, Clip(f"{seq_id}_aug0_aug1", source, obj, child.seq_id)]
    return clips


def by_split(splits: dict[str, str]) -> dict[str, set[str]]:
    return {s: {k for k, v in splits.items() if v == s} for s in SPLITS}


@pytest.mark.parametrize("task", TASKS)
def test_every_clip_in_exactly_one_split(task):
    clips = make_clips()
    splits = assign_splits(clips, task, seed=0, val_ratio=0.05)
    assert set(splits) == {c.seq_id for c in clips}
    assert set(splits.values()) <= set(SPLITS)
    groups = by_split(splits)
    for a in SPLITS:
        for b in SPLITS:
            if a < b:
                assert not groups[a] & groups[b]
    assert "test" in splits.values() and "train" in splits.values()


def test_o2h_held_out_objects_never_in_train():
    clips = make_clips()
    splits = assign_splits(clips, "o2h", seed=3, val_ratio=0.1)
    held = {src: {object_key(o) for o in objs} for src, objs in PAPER_O2H_TEST_OBJECTS.items()}
    for c in clips:
        is_held = object_key(c.object) in held[c.source]
        assert (splits[c.seq_id] == "test") == is_held, c
    counts = split_counts(clips, splits)
    assert all(per["test"] > 0 and per["train"] > 0 for per in counts.values())


def test_o2h_object_names_compared_blind_to_case_and_punctuation():
    clips = [Clip("intercap/a", "intercap", "Tool_Box"), Clip("intercap/b", "intercap", "suitcase")]
    assert assign_splits(clips, "o2h", held_out_objects={"intercap": ["toolbox"]}) == {
        "intercap/a": "test", "intercap/b": "train"}
    assert unmatched_held_out(clips, {"intercap": ["toolbox", "umbrella"], "grab": ["cup"]}) == {"intercap": ["umbrella"]}


def test_o2h_augmented_clip_of_a_held_out_object_takes_its_group_to_test():
    clips = [Clip("behave/p", "behave", "stool"), Clip("behave/p_aug", "behave", "yogaball", "behave/p")]
    assert set(assign_splits(clips, "o2h").values()) == {"test"}


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("official", [None, ["Sub1_stool_300"]])
def test_splits_unchanged_when_one_more_clip_is_added(task, official):
    clips = make_clips()
    before = assign_splits(clips, task, seed=7, val_ratio=0.1, official_test=official)
    extra = [Clip("behave/Sub9_stool_99999", "behave", "stool"),
             Clip("behave/Sub9_stool_99999_aug0", "behave", "stool", "behave/Sub9_stool_99999")]
    for more in ([extra[0]], extra, [extra[1]]):  # a captured clip, with its child, a child alone
        after = assign_splits(clips + more, task, seed=7, val_ratio=0.1, official_test=official)
        assert {k: after[k] for k in before} == before


@pytest.mark.parametrize("task", TASKS)
def test_augmented_clips_follow_their_parent(task):
    clips = make_clips()
    splits = assign_splits(clips, task, seed=1, val_ratio=0.1)
    children = [c for c in clips if c.parent_id]
    assert children
    for c in children:
        assert splits[c.seq_id] == splits[c.parent_id], c


def test_augmented_clip_whose_parent_is_absent_goes_where_the_parent_would():
    clips = make_clips()
    full = assign_splits(clips, "t2i", seed=2)
    orphans = [c for c in clips if c.parent_id and c.parent_id.count("_aug") == 0]
    alone = assign_splits(orphans, "t2i", seed=2)
    assert all(alone[c.seq_id] == full[c.parent_id] for c in orphans)


@pytest.mark.parametrize("task", ["t2i", "h2o", "p2f"])
def test_random_test_share_per_source_matches_the_ratio(task):
    n = 2000
    clips = [Clip(f"{src}/clip_{i}", src, "box") for src in ("grab", "behave") for i in range(n)]
    counts = split_counts(clips, assign_splits(clips, task, seed=0))
    p = TEST_RATIOS[task]
    for per in counts.values():
        assert abs(per["test"] - n * p) <= 4 * math.sqrt(n * p * (1 - p)), (task, per)
        assert per["val"] == 0


def test_a2i_uses_the_t2i_split_and_seeds_matter():
    clips = make_clips()
    assert assign_splits(clips, "a2i", seed=5) == assign_splits(clips, "t2i", seed=5)
    assert assign_splits(clips, "t2i", seed=5) != assign_splits(clips, "t2i", seed=6)
    assert assign_splits(clips, "t2i", seed=5) != assign_splits(clips, "h2o", seed=5)


def test_ratios_param_overrides_the_paper():
    clips = make_clips()
    assert set(assign_splits(clips, "t2i", ratios={"t2i": 0.0}).values()) == {"train"}
    assert set(assign_splits(clips, "p2f", ratios={"p2f": 1.0}).values()) == {"test"}


def test_official_list_honoured_by_native_name_or_seq_id():
    clips = make_clips()
    captured = [c for c in clips if not c.parent_id]
    listed = [captured[0].native_name, captured[5].seq_id, "Date99_Sub99_nothing_0"]
    splits = assign_splits(clips, "t2i", official_test=listed)
    roots = group_roots(clips)
    test_roots = {captured[0].seq_id, captured[5].seq_id}
    for c in clips:
        assert splits[c.seq_id] == ("test" if roots[c.seq_id] in test_roots else "train"), c
    assert unmatched_official(clips, listed) == ["Date99_Sub99_nothing_0"]


@pytest.mark.real
def test_published_interact_test_list(real_dir: Path):
    path = real_dir / "interact" / "test_seq.txt"
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    names = read_official_list(path)
    assert len(names) == len(set(names))
    # Clips named as the published list names them, and as many that it does not.
    clips = [Clip(f"behave/{n}", "behave", n.split("_")[2]) for n in names if n.startswith("Date")]
    clips += [Clip(f"behave/{c.native_name}_x", "behave", c.object) for c in clips]
    splits = assign_splits(clips, "t2i", official_test=names)
    assert all(splits[c.seq_id] == ("train" if c.seq_id.endswith("_x") else "test") for c in clips)
    print(f"\ntest_seq.txt: {len(names)} names; {sum(1 for v in splits.values() if v == 'test')} of "
          f"{len(clips)} BEHAVE-style clips matched")


def test_clips_from_tables_and_tuples():
    table = pa.table({"seq_id": ["s/a", "s/b"], "source": ["s", "s"], "object": ["x", "y"], "parent_id": [None, "s/a"]})
    assert as_clips(table) == [Clip("s/a", "s", "x"), Clip("s/b", "s", "y", "s/a")]
    assert as_clips([("s/a", "s", "x"), ("s/b", "s", "y", "")]) == [Clip("s/a", "s", "x"), Clip("s/b", "s", "y")]
    assert assign_splits(table, "t2i") == assign_splits(as_clips(table), "t2i")


@pytest.mark.parametrize(("clips", "match"), [
    ([("s/a", "s", "x"), ("s/a", "s", "y")], "appears twice"),
    ([("s/a", "s", "x", "s/b"), ("s/b", "s", "x", "s/a")], "cycle"),
    ([("s/a", "s")], "expected"),
    ([{"seq_id": "s/a", "object": "x"}], "source"),
])
def test_bad_clip_tables_are_named(clips, match):
    with pytest.raises(ValueError, match=match):
        assign_splits(clips, "t2i")


def test_bad_task_and_ratios_are_named():
    with pytest.raises(ValueError, match="imitation"):
        assign_splits([], "imitation")
    with pytest.raises(ValueError, match="test \\+ val"):
        assign_splits([], "t2i", val_ratio=0.95)


def test_unit_hash_is_uniform_and_stable():
    n = 4000
    u = [unit_hash(0, "t2i", f"c{i}") for i in range(n)]
    assert all(0.0 <= x < 1.0 for x in u)
    deciles = Counter(int(x * 10) for x in u)
    assert all(abs(deciles[d] - n / 10) < 4 * math.sqrt(n * 0.1 * 0.9) for d in range(10))
    assert unit_hash(0, "t2i", "c1") == u[1]


def test_official_parent_filtered_out_still_takes_its_augmentations_to_test():
    # the listed captured clip was filtered out; only its augmented child is left
    clips = [Clip("behave/Date01_Sub01_box_0_x0", "behave", "box", "behave/Date01_Sub01_box_0"),
             Clip("behave/Date01_Sub01_box_300", "behave", "box")]
    got = assign_splits(clips, "t2i", official_test=["Date01_Sub01_box_0"], ratios={"t2i": 0.0})
    assert got == {"behave/Date01_Sub01_box_0_x0": "test", "behave/Date01_Sub01_box_300": "train"}


def test_split_columns_hold_every_task():
    clips = make_clips(n_per_object=3)
    cols = split_columns(clips, seed=1)
    assert set(cols) == {c.seq_id for c in clips}
    for task in TASKS:
        assert {sid: c[f"split_{task}"] for sid, c in cols.items()} == assign_splits(clips, task, seed=1)


def test_official_list_matches_the_official_clip_name():
    """InterAct's test_seq.txt names clips as the official release does (official_name, e.g.
    InterCap 'Sub01_Object02_Seg_1_skateboard_380'); our seq_id may differ."""
    ours = Clip("intercap/Sub01_Object02_Seg_1_skateboard_c2", "intercap", "skateboard",
                official_name="Sub01_Object02_Seg_1_skateboard_380")
    other = Clip("intercap/Sub01_Object02_Seg_2_skateboard_c0", "intercap", "skateboard",
                 official_name="Sub01_Object02_Seg_2_skateboard_0")
    listed = ["Sub01_Object02_Seg_1_skateboard_380"]
    splits = assign_splits([ours, other], "t2i", official_test=listed)
    assert splits == {ours.seq_id: "test", other.seq_id: "train"}
    assert unmatched_official([ours, other], listed) == []
    rows = [{"seq_id": ours.seq_id, "source": "intercap", "object": "skateboard",
             "official_name": ours.official_name}]
    assert as_clips(rows)[0].official_name == ours.official_name
