"""The data card: ``index.html`` beside its PNG figures, from the two releases' shards.

The paper's dataset table (Table 1: clips, hours, texts, hand, objects per source, then
InterAct and InterAct-X) counted from the release indexes, action-label and clip-length
histograms, the quality figures raw / corrected / augmented, and a strip of sample clips
rendered from the shards. ``card.json`` holds the same numbers for programs.
"""

from __future__ import annotations

import hashlib
import html
import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from pipeline.release.counts import action_table, table_counts
from pipeline.release.inputs import load_quality
from pipeline.render.clip import View, strip
from pipeline.render.figures import (
    QUALITY_STAGES,
    action_histogram,
    length_histogram,
    quality_figure,
    quality_keys,
    quality_title,
    quality_value,
)
from pipeline.render.scene import clip_geometry
from pipeline.store import StageReader
from pipeline.store.atomic import atomic_dir
from pipeline.store.output import check_output_dir

RELEASES = ("InterAct", "InterAct-X")
COLUMNS = ("clips", "hours", "texts", "hand_motion", "objects")


@dataclass(frozen=True)
class CardConfig:
    seed: int = 0
    samples: int = 8            # sample clips in the thumbnail strip
    strip_frames: int = 3       # frames per sample clip
    thumb_size: int = 160       # pixels, each frame square


def dataset_table(rows: dict[str, list[dict]], manifests: dict[str, dict]) -> list[dict[str, Any]]:
    """Table 1: one row per source (its captured clips in InterAct), then one per release.

    ``rows``: release name -> index rows; ``manifests``: release name -> manifest.json.
    ``hand_motion`` comes from the release manifest (None when it does not say).
    """
    base = rows["InterAct"]
    per_source = (manifests.get("InterAct") or {}).get("per_source") or {}
    sources = list((manifests.get("InterAct") or {}).get("sources") or sorted({r["source"] for r in base}))
    table = []
    for source in sources:
        mine = [r for r in base if r["source"] == source]
        hand = (per_source.get(source) or {}).get("hand_motion")
        table.append({"dataset": source, "kind": "source", **_counts(mine, hand)})
    for name in RELEASES:
        hand = ((manifests.get(name) or {}).get("totals") or {}).get("hand_motion")
        table.append({"dataset": name, "kind": "release", **_counts(rows[name], hand)})
    return table


def _counts(rows: list[dict], hand: bool | None) -> dict[str, Any]:
    c = table_counts(rows, hand_motion=bool(hand))
    c["hand_motion"] = hand
    return c


def sample_ids(rows: list[dict], seed: int, n: int) -> list[str]:
    """``n`` clips to show, the same for the same ids and seed: per source in turn, its
    captured clip with the smallest hash of (seed, seq_id), then its augmented one, then
    the next ones, until ``n`` are chosen."""
    def rank(r: dict) -> str:
        return hashlib.sha256(f"{seed}/{r['seq_id']}".encode()).hexdigest()

    queues: dict[str, list[str]] = {}
    for origin in ("mocap", "augmented"):
        for source in sorted({r["source"] for r in rows}):
            pool = sorted((r for r in rows if r["source"] == source and r.get("origin", "mocap") == origin), key=rank)
            queues.setdefault(f"{origin}/{source}", [r["seq_id"] for r in pool])
    chosen: list[str] = []
    while len(chosen) < n and any(queues.values()):
        for q in queues.values():
            if q and len(chosen) < n:
                chosen.append(q.pop(0))
    return chosen


def write_card(release_dir: str | os.PathLike, quality_dir: str | os.PathLike, out_dir: str | os.PathLike,
               body_models_root: str | os.PathLike, config: CardConfig = CardConfig(),
               progress: Callable[[str], None] | None = None, force: bool = False) -> dict[str, Any]:
    """Build the card in ``out_dir`` (atomically: all of it or nothing); returns card.json's content.

    ``out_dir`` is checked first (`check_output_dir`; ``force`` replaces another stage's output)."""
    check_output_dir(out_dir, "card", inputs=(release_dir, quality_dir), force=force)
    release_dir = Path(release_dir)
    readers = {name: StageReader(release_dir / name) for name in RELEASES}
    manifests = {name: _manifest(release_dir / name) for name in RELEASES}
    rows = {name: [_plain(r) for r in readers[name].index.to_pylist()] for name in RELEASES}
    synthetic = any(bool(m.get("synthetic")) for m in manifests.values()) or any(r.synthetic for r in readers.values())
    sources = list(manifests["InterAct"].get("sources") or sorted({r["source"] for r in rows["InterAct"]}))
    quality, notes = load_quality(quality_dir, sources)
    table = dataset_table(rows, manifests)
    notes += _manifest_mismatches(table, manifests)
    actions = {name: action_table(r) for name, r in rows.items() if all("action" in x for x in r)}
    if len(actions) < len(rows):
        notes.append("some release index rows have no 'action' column; the action histogram leaves them out")
    samples = sample_ids(rows["InterAct-X"], config.seed, config.samples)
    by_id = {r["seq_id"]: r for r in rows["InterAct-X"]}
    with atomic_dir(out_dir, stage="card", inputs=(release_dir, quality_dir), force=force) as tmp:
        figures = {
            "actions": action_histogram(tmp / "actions.png", actions, synthetic).name,
            "lengths": length_histogram(tmp / "lengths.png", _durations(rows), synthetic).name,
            "quality": quality_figure(tmp / "quality.png", quality, synthetic).name,
        }
        thumbs = []
        view = View(width=config.thumb_size, height=config.thumb_size, min_radius=0.9)
        for k, seq_id in enumerate(samples):
            if progress:
                progress(seq_id)
            n = int(by_id[seq_id]["n_frames"])
            frames = np.linspace(0, n - 1, config.strip_frames + 2)[1:-1].round().astype(int)
            geometry = clip_geometry(readers["InterAct-X"], seq_id, body_models_root, frames)
            name = f"clip_{k:02d}.png"
            Image.fromarray(strip(geometry, view)).save(tmp / name, optimize=False)
            thumbs.append({"seq_id": seq_id, "file": name, "frames": frames.tolist(),
                           "origin": by_id[seq_id].get("origin"), "action": by_id[seq_id].get("action"),
                           "text": (by_id[seq_id].get("text") or [""])[0]})
        card = {"synthetic": synthetic, "release": str(release_dir), "table": table, "actions": actions,
                "quality": quality, "samples": thumbs, "figures": figures, "notes": notes,
                "versions": {n: manifests[n].get("dataset_version") for n in RELEASES}}
        (tmp / "card.json").write_text(json.dumps(card, indent=2, sort_keys=True, default=str) + "\n")
        (tmp / "index.html").write_text(card_html(card))
    return card


def _manifest(folder: Path) -> dict:
    path = folder / "manifest.json"
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise ValueError(f"{path}: release manifest not readable ({err})") from err


def _plain(row: dict) -> dict:
    if "duration_s" not in row:
        row["duration_s"] = row["n_frames"] / row["fps"]
    return row


def _durations(rows: dict[str, list[dict]]) -> dict[str, np.ndarray]:
    x = rows["InterAct-X"]
    return {"captured": np.array([r["duration_s"] for r in x if r.get("origin", "mocap") == "mocap"]),
            "augmented": np.array([r["duration_s"] for r in x if r.get("origin") == "augmented"])}


def _manifest_mismatches(table: list[dict], manifests: dict[str, dict]) -> list[str]:
    """Notes where a release manifest's own counts differ from the index (they should not)."""
    notes = []
    for row in table:
        if row["kind"] != "release":
            continue
        totals = (manifests.get(row["dataset"]) or {}).get("totals") or {}
        for key in ("clips", "texts", "objects"):
            if key in totals and totals[key] != row[key]:
                notes.append(f"{row['dataset']} manifest.json totals.{key} = {totals[key]}, "
                             f"but its index counts {row[key]}")
    return notes


def _fmt(key: str, value: Any) -> str:
    if key == "hand_motion":
        return {True: "&#10003;", False: "&#10007;", None: "&ndash;"}[value]
    if key == "hours":
        return f"{value:.2f}" if value >= 1 else f"{value:.4f}"
    return f"{value:,}"


CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:24px auto;max-width:1150px;color:#222}
h1{margin:0 0 4px}h2{margin-top:28px;border-bottom:1px solid #ddd;padding-bottom:4px}
.banner{background:#b00020;color:#fff;font-size:30px;font-weight:800;letter-spacing:2px;text-align:center;padding:14px;margin:12px 0 18px;border-radius:4px}
.banner small{display:block;font-size:14px;font-weight:400;letter-spacing:0}
table{border-collapse:collapse;margin:8px 0}th,td{padding:4px 12px;text-align:right}
th:first-child,td:first-child{text-align:left}thead th{border-top:2px solid #222;border-bottom:1px solid #222}
tr.release td{font-weight:600}tr.release:first-of-type td,tr.first-release td{border-top:1px solid #222}
tbody tr:last-child td{border-bottom:2px solid #222}img.fig{max-width:100%;display:block;margin:6px 0}
.strip{display:flex;flex-wrap:wrap;gap:14px}.clip{width:min(100%,490px);font-size:13px}.clip img{width:100%;border:1px solid #ccc}
td.muted{text-align:left}.note{color:#7a4b00}.muted{color:#666;font-size:13px}
"""


def card_html(card: dict[str, Any]) -> str:
    """The self-contained page (inline style; figures are the PNG files beside it)."""
    e = html.escape
    parts = ["<!DOCTYPE html>", "<html lang='en'><head><meta charset='utf-8'>",
             f"<title>InterAct data card{' (SYNTHETIC)' if card['synthetic'] else ''}</title>",
             f"<style>{CSS}</style></head><body>", "<h1>InterAct / InterAct-X data card</h1>",
             f"<p class='muted'>release {e(card['release'])}; dataset versions "
             f"{e(', '.join(f'{k} {v}' for k, v in card['versions'].items()))}</p>"]
    if card["synthetic"]:
        parts.append("<div class='banner' id='synthetic-banner'>SYNTHETIC DATA<small>built from the toolkit's "
                     "procedural fixtures and synthetic body models; not captured motion, not the InterAct "
                     "dataset</small></div>")
    parts.append("<h2>Dataset</h2><table id='dataset-table'><thead><tr><th>Dataset</th><th>Clip</th><th>Hour</th>"
                 "<th>Text</th><th>Hand</th><th>Object</th></tr></thead><tbody>")
    first = True
    for row in card["table"]:
        cls = row["kind"] + (" first-release" if row["kind"] == "release" and first else "")
        first = first and row["kind"] != "release"
        cells = "".join(f"<td data-key='{k}'>{_fmt(k, row[k])}</td>" for k in COLUMNS)
        parts.append(f"<tr class='{cls}' data-dataset='{e(row['dataset'])}'><td>{e(row['dataset'])}</td>{cells}</tr>")
    parts.append("</tbody></table><p class='muted'>Per source: its captured clips in InterAct. Text counts "
                 "descriptions, rephrasings and simplifications. Hand: some clip moves its hands.</p>")
    f = card["figures"]
    parts.append(f"<h2>Action labels</h2><img class='fig' src='{f['actions']}' alt='action-label histogram'>")
    parts.append(f"<h2>Clip lengths</h2><img class='fig' src='{f['lengths']}' alt='clip-length histogram'>")
    parts.append(f"<h2>Quality</h2><img class='fig' src='{f['quality']}' alt='quality raw, corrected, augmented'>")
    parts.append(_quality_table(card["quality"]))
    parts.append("<h2>Sample clips</h2><div class='strip'>")
    for s in card["samples"]:
        parts.append(f"<div class='clip'><img src='{e(s['file'])}' alt='{e(s['seq_id'])}'><br>"
                     f"<b>{e(s['seq_id'])}</b> [{e(str(s['action']))}, {e(str(s['origin']))}]<br>"
                     f"{e(str(s['text']))}</div>")
    parts.append("</div>")
    if card["notes"]:
        parts.append("<h2>Notes</h2><ul>" + "".join(f"<li class='note'>{e(n)}</li>" for n in card["notes"]) + "</ul>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def _quality_table(quality: dict[str, dict | None]) -> str:
    """Rows (source, stage), one column per figure; a dash where a figure is absent."""
    keys = quality_keys(quality) + ["clips"]
    head = "".join(f"<th>{html.escape(quality_title(k))}</th>" for k in keys)
    out = [f"<table id='quality-table'><thead><tr><th>source</th><th>stage</th>{head}</tr></thead><tbody>"]
    for source, q in quality.items():
        if not q:
            out.append(f"<tr><td>{html.escape(source)}</td><td colspan='{len(keys) + 1}' "
                       "class='muted'>no quality figures (see notes)</td></tr>")
            continue
        for stage in QUALITY_STAGES:
            cells = "".join(_cell(quality_value(q, stage, key)) for key in keys)
            out.append(f"<tr><td>{html.escape(source) if stage == QUALITY_STAGES[0] else ''}</td>"
                       f"<td>{stage}</td>{cells}</tr>")
    return "\n".join(out) + "</tbody></table>"


def _cell(value: float | None) -> str:
    return f"<td>{'&ndash;' if value is None else f'{value:.4g}'}</td>"
