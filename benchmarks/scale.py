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
maxed (memory) over the sources; core-seconds are the user + system time of the stage and
the workers it waited for. Prints a table per scale and writes JSON (--json) after each.

--quick divides the correct / augment optimiser iterations by 10 (a scaling run, labelled
so, not the fixture's timings); --report reads such JSON files and prints the tables and
the projection of the full InterAct-X (paper Table 1) on --cores cores from the per-clip
costs: a full-iteration run at one scale and quick runs at two or more.

    python benchmarks/scale.py                         # all sources, scales 1 4 16
    python benchmarks/scale.py --scales 1 --sources grab behave
    python benchmarks/scale.py --quick --synth-seed 1 --scales 1 4 --sources grab --json quick.json
    python benchmarks/scale.py --synth-seed 1 --scales 1 --sources grab --json full.json
    python benchmarks/scale.py --report quick.json full.json
    python benchmarks/scale.py --report quick.json --by-source   # each source's figures too
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import psutil
import yaml

REPO = Path(__file__).resolve().parents[1]
PER_SOURCE_FIRST = ("ingest", "resample", "align")
PER_SOURCE_THEN = ("markers", "correct", "augment", "filter", "annotate", "split")
SAMPLE_S = 0.1
FIXTURE_ONLY = ("synth-bodies", "synth-sources")  # not part of a build from real downloads
ITERATED = ("correct", "augment")  # the stages whose cost --quick divides
# stages that run item by item on the executor (Ray on a cluster); the others run in one process
PARALLEL = ("ingest", "resample", "align", "markers", "correct", "augment", "filter")
# the full InterAct-X, paper Table 1: 11,350 captured clips in 21.81 h (InterAct), 16,201
# clips in 30.70 h with the augmented ones
PAPER = {"captured_clips": 11_350, "captured_hours": 21.81, "clips": 16_201, "hours": 30.70}


def quick_label(quick: int | None) -> str | None:
    """The label every figure of a ``--quick`` run carries."""
    return f"quick: iterations / {quick}: for scaling, not the fixture's timings" if quick else None


def divide_iterations(params: dict, factor: int) -> None:
    """Divide every optimiser iteration count of the correct and augment stages (and of
    correct's per-source overrides) by ``factor``, at least 1 each, in place."""
    sections = [params["correct"], params["augment"], *params["correct"].get("per_source", {}).values()]
    for section in sections:
        for key, value in section.items():
            if key.endswith("iterations") and isinstance(value, int):
                section[key] = max(1, value // factor)


def project_params(folder: Path, scale: int, sources: list[str], kind: str, workers: int,
                   quick: int | None = None, seed: int | None = None) -> Path:
    """The checkout's params.yaml with every folder inside ``folder``, ``synth.scale`` =
    ``scale``, only ``sources`` enabled, executor ``kind`` with ``workers``; with ``quick``,
    the optimiser iterations divided by it (`divide_iterations`); ``seed``: ``synth.seed``."""
    params = yaml.safe_load((REPO / "params.yaml").read_text())
    if quick:
        divide_iterations(params, quick)
    unknown = sorted(set(sources) - set(params["sources"]))
    if unknown:
        raise SystemExit(f"--sources {unknown}: not sources of {REPO / 'params.yaml'} ({sorted(params['sources'])})")
    missing = [s for s in params["hand_limits"]["sources"] if s not in sources]
    if missing:
        raise SystemExit(f"--sources must include {missing}: hand_limits.sources estimates the correct stage's "
                         "hand limits from them")
    params["data_dir"] = str(folder / "data")
    if seed is not None:
        params["synth"]["seed"] = seed
    params["synth"].update(scale=scale, bodies_dir=str(folder / "bodies"), sources_dir=str(folder / "sources"))
    params["body_models"]["root"] = str(folder / "bodies")
    params["markers"]["cache_dir"] = str(folder / "cache")
    params["hand_limits"]["out"] = params["correct"]["hand_limits"] = str(folder / "data" / "hand_limits.json")
    params["sources"] = {s: {"root": str(folder / "sources" / s)} for s in sources}
    params["executor"].update(kind=kind, workers=workers, progress=False)
    path = folder / "params.yaml"
    path.write_text(yaml.safe_dump(params, sort_keys=False))
    return path


def steps(sources: list[str], until: str | None = None) -> list[tuple[str, str | None]]:
    """(stage, source or None) in the DAG's order; with ``until``, up to that stage's last run."""
    out: list[tuple[str, str | None]] = [("synth-bodies", None), ("synth-sources", None)]
    out += [(stage, s) for s in sources for stage in PER_SOURCE_FIRST]
    out.append(("hand-limits", None))
    out += [(stage, s) for s in sources for stage in PER_SOURCE_THEN]
    out.append(("release", None))
    if until is not None:
        names = [stage for stage, _ in out]
        if until not in names:
            raise SystemExit(f"--until {until!r}: expected one of {', '.join(dict.fromkeys(names))}")
        out = out[: len(names) - names[::-1].index(until)]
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
    cpu_before = resource.getrusage(resource.RUSAGE_CHILDREN)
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
    cpu_after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        log.flush()
        tail = Path(log.name).read_text().splitlines()[-5:]  # the build folder may be removed after this
        raise SystemExit(f"{stage} {source or ''}: exit {proc.returncode}; {log.name} ends:\n" + "\n".join(tail))
    # user + system time of the stage process and every worker it waited for: core-seconds,
    # which other jobs on the cores inflate far less than wall time
    cpu = (cpu_after.ru_utime - cpu_before.ru_utime) + (cpu_after.ru_stime - cpu_before.ru_stime)
    return {"stage": stage, "source": source, "seconds": seconds, "cpu_seconds": cpu, "peak_pss_mb": peak / 2**20}


def run_scale(scale: int, sources: list[str], kind: str, workers: int, root: Path, quick: int | None = None,
              seed: int | None = None, until: str | None = None) -> dict:
    folder = root / f"scale-{scale}"
    folder.mkdir(parents=True)
    params = project_params(folder, scale, sources, kind, workers, quick, seed)
    seed = yaml.safe_load(params.read_text())["synth"]["seed"]
    runs = []
    with (folder / "stages.log").open("w") as log:
        for stage, source in steps(sources, until):
            runs.append(run_stage(stage, source, params, folder, log))
            r = runs[-1]
            print(f"  scale {scale} {stage:14s} {source or '':9s} {r['seconds']:8.1f} s {r['cpu_seconds']:8.1f} cpu s "
                  f"{r['peak_pss_mb']:8.0f} MB", flush=True)
    correct = [json.loads(p.read_text()) for p in sorted((folder / "metrics" / "correct").glob("*.json"))]
    clips = sum(m.get("clips", 0) for m in correct)
    frames = sum(m.get("before", {}).get("frames", 0) for m in correct)
    release = folder / "metrics" / "release.json"
    per_stage: dict[str, dict] = defaultdict(lambda: {"seconds": 0.0, "cpu_seconds": 0.0, "peak_pss_mb": 0.0})
    for r in runs:
        s = per_stage[r["stage"]]
        s["seconds"] += r["seconds"]
        s["cpu_seconds"] += r["cpu_seconds"]
        s["peak_pss_mb"] = max(s["peak_pss_mb"], r["peak_pss_mb"])
    return {"scale": scale, "synth_seed": seed, "quick": quick_label(quick), "captured_clips": clips, "captured_frames": frames,
            "release": json.loads(release.read_text()) if release.is_file() else None, "runs": runs,
            "per_stage": dict(per_stage), "total_seconds": sum(r["seconds"] for r in runs),
            "total_cpu_seconds": sum(r["cpu_seconds"] for r in runs)}


def print_table(results: list[dict]) -> None:
    """Per stage, per scale: wall seconds, core-seconds and peak PSS (MB)."""
    print()
    for label in dict.fromkeys(res["quick"] for res in results):
        if label:
            print(label)
    print("stage".ljust(15) + "".join(f"  x{r['scale']:<3d}  wall s   cpu s      MB" for r in results))
    for stage in dict.fromkeys(r["stage"] for res in results for r in res["runs"]):
        cells = "".join(f"  {res['per_stage'][stage]['seconds']:10.1f} {res['per_stage'][stage]['cpu_seconds']:7.1f} "
                        f"{res['per_stage'][stage]['peak_pss_mb']:7.0f}" for res in results)
        print(stage.ljust(15) + cells)
    print("total".ljust(15) + "".join(f"  {res['total_seconds']:10.1f} {res['total_cpu_seconds']:7.1f}        "
                                      for res in results))
    print("clips (correct)".ljust(15) + "".join(f"  {res['captured_clips']:10d}                " for res in results))
    base = results[0]
    for res in results[1:]:
        print(f"x{res['scale']} / x{base['scale']}: wall {res['total_seconds'] / base['total_seconds']:.2f}, "
              f"core-seconds {res['total_cpu_seconds'] / base['total_cpu_seconds']:.2f}, "
              f"clips {res['captured_clips'] / max(base['captured_clips'], 1):.2f}")


def print_by_source(results: list[dict]) -> None:
    """Per source, per per-source stage: peak PSS (MB) and core-seconds at each scale, and
    the memory change from the smallest scale to the largest (the per-stage table above
    takes the largest over the sources, which can hide one source's growth behind
    another's larger peak)."""
    rows: dict[tuple[str, str], dict[int, dict]] = defaultdict(dict)
    for res in results:
        for r in res["runs"]:
            if r["source"]:
                rows[(r["stage"], r["source"])][res["scale"]] = r
    if not rows:
        return
    scales = [res["scale"] for res in results]
    print("\nper source" + " " * 15 + "".join(f"  x{s:<3d}   cpu s      MB" for s in scales)
          + f"   MB x{scales[-1]} - x{scales[0]}")
    for (stage, source), by_scale in sorted(rows.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        cells = "".join(f"  {by_scale[s]['cpu_seconds']:12.1f} {by_scale[s]['peak_pss_mb']:7.0f}" if s in by_scale
                        else " " * 22 for s in scales)
        growth = (f"  {by_scale[scales[-1]]['peak_pss_mb'] - by_scale[scales[0]]['peak_pss_mb']:+8.0f}"
                  if scales[0] in by_scale and scales[-1] in by_scale else "")
        print(f"{source:9s} {stage:15s}" + cells + growth)


def slope(xs: list[float], ys: list[float]) -> tuple[float, float]:
    """Least-squares line through (xs, ys): (slope, intercept)."""
    x, y = np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)
    if len(x) < 2 or np.ptp(x) == 0:
        return float(y.mean() / x.mean()), 0.0
    a, b = np.polyfit(x, y, 1)
    return float(a), float(b)


def per_clip_costs(full: dict, quick: list[dict]) -> dict[str, dict[str, float]]:
    """Core-seconds per captured clip of every stage of a real build, at full iterations.

    ``naive``: the full-iteration run's core-seconds / its clips (its fixed costs, the
    process start, imports, object assets, counted per clip: an upper bound at scale 1).
    ``marginal``: the slope of core-seconds over clips of the ``quick`` runs (the fixed
    costs fall in the intercept), plus, for the iterated stages, the full run's excess
    over the quick run at the same scale, per clip (the extra iterations cost per clip)."""
    same = [q for q in quick if q["scale"] == full["scale"]]
    out = {}
    for stage, figures in full["per_stage"].items():
        if stage in FIXTURE_ONLY:
            continue
        naive = figures["cpu_seconds"] / full["captured_clips"]
        marginal = naive
        if len(quick) >= 2:
            marginal, _ = slope([q["captured_clips"] for q in quick], [q["per_stage"][stage]["cpu_seconds"] for q in quick])
            if stage in ITERATED and same:
                extra = figures["cpu_seconds"] - same[0]["per_stage"][stage]["cpu_seconds"]
                marginal += extra / full["captured_clips"]
        out[stage] = {"naive": naive, "marginal": max(marginal, 0.0), "resolved": marginal > 0}
    return out


def projection(full: dict, quick: list[dict], cores: int = 64) -> dict:
    """Hours of the full InterAct-X build on ``cores`` cores from the per-clip costs: each
    stage's core-seconds per captured clip x the paper's captured clips x (the paper's
    frames per clip / the fixture's), the PARALLEL stages spread over ``cores``, the others
    on one core each, one stage after the other."""
    fixture_frames_per_clip = full["captured_frames"] / full["captured_clips"]
    paper_frames_per_clip = PAPER["captured_hours"] * 3600 * 30 / PAPER["captured_clips"]
    length = paper_frames_per_clip / fixture_frames_per_clip
    costs = per_clip_costs(full, quick)
    out = {"cores": cores, "paper": PAPER, "fixture_frames_per_clip": fixture_frames_per_clip,
           "paper_frames_per_clip": paper_frames_per_clip, "per_clip_core_seconds": costs}
    for kind in ("naive", "marginal"):
        core_s = {st: c[kind] * PAPER["captured_clips"] * length for st, c in costs.items()}
        wall = {st: v / (cores if st in PARALLEL else 1) for st, v in core_s.items()}
        out[kind] = {"core_hours": sum(core_s.values()) / 3600, "hours": sum(wall.values()) / 3600,
                     "stage_hours": {st: v / 3600 for st, v in wall.items()}}
    return out


def print_projection(p: dict) -> None:
    paper = p["paper"]
    print(f"\nprojection: the full InterAct-X ({paper['captured_clips']:,} captured clips, {paper['captured_hours']} h; "
          f"{paper['clips']:,} clips, {paper['hours']} h with the augmented: paper Table 1) on {p['cores']} cores")
    print(f"  clip length: {p['paper_frames_per_clip']:.0f} frames a captured clip in the paper, "
          f"{p['fixture_frames_per_clip']:.0f} in the fixture: costs scaled by the ratio (cost ~ frames)")
    print("  stages " + ", ".join(s for s in p["per_clip_core_seconds"] if s in PARALLEL)
          + f" spread over the {p['cores']} cores (Ray, no overhead counted); "
          + ", ".join(s for s in p["per_clip_core_seconds"] if s not in PARALLEL) + " on one core each; in sequence")
    print("stage".ljust(15) + "  core-s/clip naive  marginal   hours naive  marginal")
    for stage, c in p["per_clip_core_seconds"].items():
        print(stage.ljust(15) + f"  {c['naive']:17.2f} {c['marginal']:9.2f}   {p['naive']['stage_hours'][stage]:11.2f} "
              f"{p['marginal']['stage_hours'][stage]:9.2f}")
    unresolved = [s for s, c in p["per_clip_core_seconds"].items() if not c["resolved"]]
    if unresolved:
        print(f"  marginal 0: {', '.join(unresolved)}: their core-seconds did not grow with the clips in these runs "
              "(fixed costs, imports, model loading, dominate; the per-clip part is below what they resolve)")
    for kind in ("naive", "marginal"):
        print(f"  {kind}: {p[kind]['core_hours']:,.0f} core-hours, {p[kind]['hours']:.1f} h on {p['cores']} cores")


def report(paths: list[Path], cores: int, by_source: bool = False) -> None:
    """The table of every scale in the JSON files of earlier runs (with ``by_source``, each
    source's too) and, where one of them ran at full iterations, the projection."""
    results = [r for path in paths for r in json.loads(path.read_text())["results"]]
    for label in dict.fromkeys(r["quick"] for r in results):
        same = sorted((r for r in results if r["quick"] == label), key=lambda r: r["scale"])
        print_table(same)
        if by_source:
            print_by_source(same)
    full = [r for r in results if not r["quick"]]
    quick = sorted((r for r in results if r["quick"]), key=lambda r: r["scale"])
    if full:
        print_projection(projection(full[0], quick, cores))
    elif len(quick) >= 2:
        print_quick_projection(quick, cores)


def print_quick_projection(quick: list[dict], cores: int) -> None:
    """The projection from quick runs alone, bounded: correct / augment at the quick
    iterations (a lower bound), and their hours x the quick factor (an upper bound: every
    part of their per-clip cost counted as if it were iterations)."""
    factor = int(re.search(r"iterations / (\d+)", quick[0]["quick"]).group(1))
    p = projection(quick[0], quick, cores)
    print(f"\nno full-iteration run among these: correct / augment at the quick runs' iterations / {factor} "
          "in the projection below (a lower bound for them)")
    print_projection(p)
    for kind in ("naive", "marginal"):
        iterated = sum(h for st, h in p[kind]["stage_hours"].items() if st in ITERATED)
        hours = p[kind]["hours"] + (factor - 1) * iterated
        core_hours = p[kind]["core_hours"] + (factor - 1) * iterated * cores  # the iterated stages are PARALLEL
        print(f"  {kind}, correct / augment x {factor} (upper bound): {core_hours:,.0f} core-hours, "
              f"{hours:.1f} h on {cores} cores")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scales", type=int, nargs="+", default=[1, 4, 16])
    ap.add_argument("--sources", nargs="+", default=None, help="default: every source of params.yaml")
    ap.add_argument("--kind", default="process", choices=["serial", "process"], help="the local executor")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--quick", type=int, nargs="?", const=10, default=None, metavar="FACTOR",
                    help="divide the correct / augment optimiser iterations by FACTOR (10 when given alone): "
                         "for scaling runs, not the fixture's timings")
    ap.add_argument("--synth-seed", type=int, default=None,
                    help="synth.seed of the fixture (default: params.yaml's); the generator refuses some draws "
                         "at scales above 1 (a grab drink clip whose body sinks > 3 mm into the mug)")
    ap.add_argument("--until", default=None, metavar="STAGE",
                    help="stop after this stage (its last source): the stages before it and it alone")
    ap.add_argument("--json", type=Path, default=None, help="write the figures here (after every scale)")
    where = ap.add_mutually_exclusive_group()
    where.add_argument("--keep", type=Path, default=None, help="build here (kept) instead of a temporary folder")
    where.add_argument("--workdir", type=Path, default=None,
                       help="build each scale in a temporary folder under this one, removed once its figures are in")
    ap.add_argument("--report", type=Path, nargs="+", default=None, metavar="JSON",
                    help="run nothing: print the tables of earlier --json files and the projection")
    ap.add_argument("--cores", type=int, default=64, help="cores of the cluster in the projection")
    ap.add_argument("--by-source", action="store_true", help="with --report: each source's figures per stage too")
    args = ap.parse_args()
    if args.report:
        report(args.report, args.cores, args.by_source)
        return
    sources = args.sources or list(yaml.safe_load((REPO / "params.yaml").read_text())["sources"])
    print(f"SYNTHETIC fixture build, sources {', '.join(sources)}, executor {args.kind} x {args.workers}, "
          f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}")
    if args.quick:
        print(quick_label(args.quick))
    results = []
    for scale in args.scales:
        if args.keep:
            results.append(run_scale(scale, sources, args.kind, args.workers, args.keep, args.quick, args.synth_seed,
                                     args.until))
        else:
            if args.workdir:
                args.workdir.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(prefix="interact-scale-", dir=args.workdir) as tmp:
                results.append(run_scale(scale, sources, args.kind, args.workers, Path(tmp), args.quick,
                                         args.synth_seed, args.until))
        largest_child_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024  # Linux: KiB
        if args.json:
            args.json.write_text(json.dumps({"sources": sources, "executor": args.kind, "workers": args.workers,
                                             "quick": quick_label(args.quick), "cores": os.cpu_count(),
                                             "results": results, "largest_process_mb": largest_child_mb},
                                            indent=2))
    print_table(results)
    print_by_source(results)
    print(f"largest single stage or worker process: {largest_child_mb:.0f} MB (getrusage of the children)")


if __name__ == "__main__":
    main()
