"""Bad input to the task datasets: a message naming the folder, the task and the split."""

from __future__ import annotations

import json
import shutil

import pytest

from pipeline.bench.data import TaskSpec, task_dataset
from pipeline.bench.data.release import open_release
from pipeline.store.tables import SchemaVersionError


def test_a_missing_release_names_folder_task_and_split(tmp_path):
    missing = tmp_path / "release" / "InterAct"
    with pytest.raises(FileNotFoundError, match=rf"{missing} \(task 'o2h', split 'train'\): no release folder"):
        task_dataset("o2h", missing, "train")


def test_an_empty_split_names_folder_task_and_split(release):
    # no SYNTHETIC clip is in the h2o validation split
    with pytest.raises(ValueError, match=rf"{release} \(task 'h2o', split 'val'\): the split is empty "
                                         r"\(column 'split_h2o'.*'val': 0"):
        task_dataset("h2o", release, "val")


def test_a_stage_folder_that_is_not_a_release_is_refused(release):
    split_shard = release.parent.parent / "split" / "grab"
    with pytest.raises(ValueError, match="names stage 'split'; the benchmark reads released shards only"):
        open_release(split_shard, "t2i", "train")


def test_a_release_of_an_earlier_manifest_schema_says_to_rebuild_it(release, tmp_path):
    """A release built before its manifest named the marker sets (schema 1.x)."""
    old = tmp_path / "InterAct"
    shutil.copytree(release, old)
    manifest = json.loads((old / "manifest.json").read_text())
    del manifest["marker_sets"]
    (old / "manifest.json").write_text(json.dumps({**manifest, "release_schema_version": "1.0"}))
    with pytest.raises(SchemaVersionError, match=rf"{old / 'manifest.json'}: a release manifest of schema 1.0; "
                                                 r"this toolkit reads 2\.0\. Rebuild it with `dvc repro release`"):
        open_release(old, "t2i", "train")
    (old / "manifest.json").write_text(json.dumps(manifest))  # the current version, a field missing
    with pytest.raises(ValueError, match=rf"{old / 'manifest.json'}: not a valid ReleaseManifest \(marker_sets: Field required\)"):
        open_release(old, "t2i", "train")


@pytest.mark.parametrize(("task", "split"), [("imitation", "train"), ("t2i", "validation")])
def test_an_unknown_task_or_split_is_refused(release, task, split):
    with pytest.raises(ValueError, match=rf"\(task '{task}', split '{split}'\)"):
        task_dataset(task, release, split)



def test_a_split_no_clip_of_which_the_task_can_use_says_why(release):
    long = TaskSpec(length=1000, stride=100, past=10, pad=False)
    with pytest.raises(ValueError, match=r"\(task 'p2f', split 'test'\): none of its 3 clips can be used: "
                                         r"\['140 frames, shorter than a sample \(1000\)'"):
        task_dataset("p2f", release, "test", spec=long)
