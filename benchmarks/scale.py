"""Wall time and peak memory of every stage of the SYNTHETIC fixture build at several synth
scales (clips per source x 1, 4, 16), with the local executor.

Each scale is a fresh project in a temporary folder (params.yaml: the checkout's, with its
folders moved there, ``synth.scale`` set, the chosen sources and executor); the stages run
in DAG order as DVC runs them, one `python -m stages.cli <stage>` process each (synth-bodies,
synth-sources, per source ingest / resample / align, hand-limits, per source markers /
correct / augment / filter / annotate / split, release). Per stage: wall seconds, and peak
memory as the largest sum of proportional set sizes (PSS) over the stage process and its
workers (sampled every 0.1 s; a peak shorter than that can be missed); at the end the
largest resident set of any one process (getrusage of the finished children). A per-source stage's figures are summed (time) and
maxed (memory) over the sources. Prints a table per scale and writes JSON (--json).

    python benchmarks/scale.py                         # all sources, scales 1 4 16
    python benchmarks/scale.py --scales 1 --sources grab behave
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import psutil
import yaml

REPO = Path(__file__).resolve().parents[1]
PER_SOURCE_FIRST = ("ingest", "resample", "align")
PER_SOURCE_THEN = ("markers", "correct", "augment", "filter", "annotate", "split")
SAMPLE_S = 0.1


def project_params(folder: Path, scale: int, sources: list[str], kind: str, workers: int) -> Path:
    """The checkout's params.yaml with every folder inside ``folder``, ``synth.scale`` =
    ``scale``, only ``sources`` enabled, executor ``kind`` with ``workers``."""
    params = yaml.safe_load((REPO / "params.yaml").read_text())
    unknown = sorted(set(sources) - set(params["sources"]))
    if unknown:
        raise SystemExit(f"--sources {unknown}: not sources of {REPO / 'params.yaml'} ({sorted(params['sources'])})")
    missing = [s for s in params["hand_limits"]["sources"] if s not in sources]
    if missing:
        raise SystemExit(f"--sources must include {missing}: hand_limits.sources estimates the correct stage's "
                         "hand limits from them")
    params["data_dir"] = str(folder / "data")
    params["synth"].update(scale=scale, bodies_dir=str(folder / "bodies"), sources_dir=str(folder / "sources"))
    params["body_models"]["root"] = str(folder / "bodies")
    params["markers"]["cache_dir"] = str(folder / "cache")
    params["hand_limits"]["out"] = params["correct"]["hand_limits"] = str(folder / "data" / "hand_limits.json")
    params["sources"] = {s: {"root": str(folder / "sources" / s)} for s in sources}
    params["executor"].update(kind=kind, workers=workers, progress=False)
    path = folder / "params.yaml"
    path.write_text(yaml.safe_dump(params, sort_keys=False))
    return path


def steps(sources: list[str]) -> list[tuple[str, str | None]]:
    """(stage, source or None) in the DAG's order."""
    out: list[tuple[str, str | None]] = [("synth-bodies", None), ("synth-sources", None)]
    out += [(stage, s) for s in sources for stage in PER_SOURCE_FIRST]
    out.append(("hand-limits", None))
    out += [(stage, s) for s in sources for stage in PER_SOURCE_THEN]
    out.append(("release", None))
    return out


def tree_pss(proc: psutil.Process) -> int:
    """Bytes of memory of ``proc`` and all its descendants now, as their proportional set
    sizes (a page that forked workers share with the stage process is counted once, where
    their resident sets would count it in every one)."""
    total = 0
    for p in [proc, *proc.children(recursive=True)]:
        try:
            total += p.memory_full_info().pss
        except psutil.Error:  # ended between the listing and the reading
            pass
    return total


def run_stage(stage: str, source: str | None, params: Path, cwd: Path, log) -> dict:
    """Run one stage; its wall seconds and peak memory (`tree_pss`, MB). Stops the
    benchmark on a failed stage (its log names the reason)."""
    cmd = [sys.executable, "-m", "stages.cli", stage, *(["--source", source] if source else []), "-p", str(params)]
    env = {**os.environ, "PYTHONPATH": f"{REPO}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    started = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=log, stderr=subprocess.STDOUT)
    handle = psutil.Process(proc.pid)
    peak = 0
    while proc.poll() is None:
        try:
            peak = max(peak, tree_pss(handle))
        except psutil.NoSuchProcess:
            break
        time.sleep(SAMPLE_S)
    proc.wait()
    seconds = time.perf_counter() - started
    if proc.returncode != 0:
        raise SystemExit(f"{stage} {source or ''}: exit {proc.returncode}; see {log.name}")
    return {"stage": stage, "source": source, "seconds": seconds, "peak_pss_mb": peak / 2**20}


def run_scale(scale: int, sources: list[str], kind: str, workers: int, root: Path) -> dict:
    folder = root / f"scale-{scale}"
    folder.mkdir(parents=True)
    params = project_params(folder, scale, sources, kind, workers)
    runs = []
    with (folder / "stages.log").open("w") as log:
        for stage, source in steps(sources):
            runs.append(run_stage(stage, source, params, folder, log))
            r = runs[-1]
            print(f"  scale {scale} {stage:14s} {source or '':9s} {r['seconds']:8.1f} s {r['peak_pss_mb']:8.0f} MB",
                  flush=True)
    clips = sum(json.loads(p.read_text()).get("clips", 0) for p in (folder / "metrics" / "correct").glob("*.json"))
    per_stage: dict[str, dict] = defaultdict(lambda: {"seconds": 0.0, "peak_pss_mb": 0.0})
    for r in runs:
        s = per_stage[r["stage"]]
        s["seconds"] += r["seconds"]
        s["peak_pss_mb"] = max(s["peak_pss_mb"], r["peak_pss_mb"])
    return {"scale": scale, "captured_clips": clips, "runs": runs, "per_stage": dict(per_stage),
            "total_seconds": sum(r["seconds"] for r in runs)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scales", type=int, nargs="+", default=[1, 4, 16])
    ap.add_argument("--sources", nargs="+", default=None, help="default: every source of params.yaml")
    ap.add_argument("--kind", default="process", choices=["serial", "process"], help="the local executor")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--json", type=Path, default=None, help="write the figures here")
    ap.add_argument("--keep", type=Path, default=None, help="build here (kept) instead of a temporary folder")
    args = ap.parse_args()
    sources = args.sources or list(yaml.safe_load((REPO / "params.yaml").read_text())["sources"])
    print(f"SYNTHETIC fixture build, sources {', '.join(sources)}, executor {args.kind} x {args.workers}, "
          f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}")
    results = []
    with tempfile.TemporaryDirectory(prefix="interact-scale-") as tmp:
        root = args.keep or Path(tmp)
        for scale in args.scales:
            results.append(run_scale(scale, sources, args.kind, args.workers, root))
    largest_child_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024  # Linux: KiB
    print()
    header = "stage".ljust(14) + "".join(f"  x{r['scale']:<3d} s      MB" for r in results)
    print(header)
    for stage in dict.fromkeys(r["stage"] for res in results for r in res["runs"]):
        cells = "".join(f"  {res['per_stage'][stage]['seconds']:7.1f} {res['per_stage'][stage]['peak_pss_mb']:7.0f}"
                        for res in results)
        print(stage.ljust(14) + cells)
    print("total".ljust(14) + "".join(f"  {res['total_seconds']:7.1f}        " for res in results))
    print("clips (correct)".ljust(14) + "".join(f"  {res['captured_clips']:7d}        " for res in results))
    print(f"largest single stage or worker process: {largest_child_mb:.0f} MB (getrusage of the children)")
    if args.json:
        args.json.write_text(json.dumps({"sources": sources, "executor": args.kind, "workers": args.workers,
                                         "results": results, "largest_process_mb": largest_child_mb}, indent=2))


if __name__ == "__main__":
    main()
