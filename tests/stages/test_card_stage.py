"""`interact card` on a small release written by the test: Table 1 equals the index, the
figures and thumbnails are real PNGs, and the SYNTHETIC banner follows the manifest."""

from __future__ import annotations

import json
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from PIL import Image

from tests.render.conftest import write_stage
from tests.stages.conftest import interact, write_params

ACTIONS = ["Carry", "Lift", "Sit"]


def _release_rows(row: dict, k: int) -> dict:
    seq_id = row["seq_id"]
    augmented = seq_id.endswith("_aug")
    return dict(origin="augmented" if augmented else "mocap",
                parent_id=seq_id.removesuffix("_aug") if augmented else None,
                text=[f"a person walks past the box {k}"] + (["and looks at it"] if k % 2 else []),
                text_rephrased=[f"someone passes a box {k}"], text_simplified=[],
                action=ACTIONS[k % 3], duration_s=row["n_frames"] / row["fps"], object_name="box", subject_name="s1",
                split_t2i="test" if k % 4 == 0 else "train")


def _write_release(folder: Path, synthetic: bool) -> Path:
    captured = [("grab/walk_box_0", 9), ("grab/walk_box_1", 7), ("behave/walk_box_2", 12)]
    augmented = [(sid + "_aug", n) for sid, n in captured[:2]]
    for name, clips in (("InterAct", captured), ("InterAct-X", captured + augmented)):
        out = write_stage(folder / name, clips, synthetic=synthetic, extra=_release_rows)
        manifest = json.loads((out / "manifest.json").read_text())
        manifest.update(name=name, sources=["grab", "behave"], dataset_version="test",
                        totals={"hand_motion": False},
                        per_source={"grab": {"hand_motion": False}, "behave": {"hand_motion": False}})
        (out / "manifest.json").write_text(json.dumps(manifest))
    return folder


@pytest.fixture(scope="module")
def project(tmp_path_factory, body_models_root) -> Path:  # noqa: F811
    folder = tmp_path_factory.mktemp("card")
    (folder / "bodies").symlink_to(body_models_root)
    write_params(folder)
    _write_release(folder / "data" / "release", synthetic=True)
    quality = folder / "metrics" / "quality"
    quality.mkdir(parents=True)
    (quality / "grab.json").write_text(json.dumps({
        stage: {"penetration_m": p, "contact_ratio": 0.1, "jitter_joints": 0.5, "foot_sliding_m": 0.01,
                "clips": 2, "frames": 16}
        for stage, p in (("raw", 0.02), ("corrected", 0.005), ("augmented", 0.006))}))
    return folder


class _Table(HTMLParser):
    """Rows of <table id='dataset-table'>: dataset -> {data-key: text}."""

    def __init__(self):
        super().__init__()
        self.rows, self._in, self._row, self._key = {}, False, None, None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self._in = a.get("id") == "dataset-table"
        elif self._in and tag == "tr" and "data-dataset" in a:
            self._row = self.rows.setdefault(a["data-dataset"], {})
        elif self._in and tag == "td" and self._row is not None:
            self._key = a.get("data-key")

    def handle_data(self, data):
        if self._key:
            self._row[self._key] = self._row.get(self._key, "") + data

    def handle_endtag(self, tag):
        if tag == "td":
            self._key = None
        if tag == "table":
            self._in = False


def _index_counts(index_path: Path, source: str | None) -> dict[str, int]:
    rows = pq.read_table(index_path).to_pylist()
    rows = [r for r in rows if source is None or (r["source"] == source and r["origin"] == "mocap")]
    texts = sum(len([t for t in r[c] if t]) for r in rows for c in ("text", "text_rephrased", "text_simplified"))
    return {"clips": len(rows), "texts": texts, "objects": len({r["object"] for r in rows})}


@pytest.mark.slow
def test_card_table_figures_thumbnails_and_banner(project):
    out = project / "data" / "card"
    res = interact("card", "--samples", "3", "--thumb-size", "48", "-p", str(project / "params.yaml"), cwd=project)
    assert res.returncode == 0, res.stderr[-3000:]
    page = (out / "index.html").read_text()
    parser = _Table()
    parser.feed(page)
    release = project / "data" / "release"
    want = {"grab": _index_counts(release / "InterAct" / "sequences.parquet", "grab"),
            "behave": _index_counts(release / "InterAct" / "sequences.parquet", "behave"),
            "InterAct": _index_counts(release / "InterAct" / "sequences.parquet", None),
            "InterAct-X": _index_counts(release / "InterAct-X" / "sequences.parquet", None)}
    assert set(parser.rows) == set(want)
    for dataset, counts in want.items():
        for key, value in counts.items():
            assert int(parser.rows[dataset][key].replace(",", "")) == value, (dataset, key)
    assert want["InterAct-X"]["clips"] == 5 and want["InterAct"]["clips"] == 3
    hours = float(parser.rows["InterAct-X"]["hours"])
    assert abs(hours - (9 + 7 + 12 + 9 + 7) / 30 / 3600) < 1e-4
    assert "id='synthetic-banner'" in page and "SYNTHETIC DATA" in page
    card = json.loads((out / "card.json").read_text())
    assert len(card["samples"]) == 3 and card["synthetic"] is True
    assert {s["seq_id"].partition("/")[0] for s in card["samples"]} == {"grab", "behave"}
    assert any("behave.json: absent" in n for n in card["notes"])
    assert card["quality"]["grab"]["corrected"]["penetration_m"] == 0.005
    assert "<th>penetration (m)</th>" in page and "<td>0.005</td>" in page and "<td>0.02</td>" in page
    images = [card["figures"][k] for k in ("actions", "lengths", "quality")] + [s["file"] for s in card["samples"]]
    for name in images:
        assert f"src='{name}'" in page
        picture = Image.open(out / name)
        assert picture.format == "PNG" and picture.size[0] > 40
        pixels = np.asarray(picture.convert("RGB"))
        assert pixels.std() > 5, f"{name} is blank"
    assert Image.open(out / card["samples"][0]["file"]).size == (3 * 48, 48)


def test_card_is_deterministic_and_has_no_banner_when_not_synthetic(tmp_path, project):
    from pipeline.render.card import CardConfig, write_card

    release = _write_release(tmp_path / "release", synthetic=False)
    config = CardConfig(samples=1, thumb_size=32)
    a = write_card(release, project / "metrics" / "quality", tmp_path / "a", project / "bodies", config)
    write_card(release, project / "metrics" / "quality", tmp_path / "b", project / "bodies", config)
    page = (tmp_path / "a" / "index.html").read_text()
    assert a["synthetic"] is False and "synthetic-banner" not in page
    for f in sorted(p.name for p in (tmp_path / "a").iterdir()):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes(), f
