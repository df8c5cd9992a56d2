"""77-marker extraction speed for SMPL-X on the CPU, next to smplx's full forward pass.

Uses the toolkit's SYNTHETIC SMPL-X model (same vertex/joint counts as the real one;
written to a temporary folder). The synthetic model has no pose correctives; real models
do, so the marker path is also timed with stand-in correctives (random posedirs of the
real shape). Marker path and full pass are timed alternately in the same run (best of
``--repeats`` each), so the ratio holds on a loaded machine too. Also timed: as many
single-threaded processes as ``--threads`` at once, the way the stage's process pool runs
clips (intra-op threading of small tensor ops suffers most when the cores are shared).
Goal: >= 50,000 frames/s and >= 100x the full pass (issue 5).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import tempfile
import time
from pathlib import Path

import torch

from pipeline.body.marker_sets import load_marker_set
from pipeline.body.models import body_layer
from pipeline.body.skinning import SubsetSkinner
from pipeline.synth.bodies import write_body_models


def _best_rates(fns: dict[str, tuple], repeats: int) -> dict[str, float]:
    """Frames/s of each ``name: (fn, n_frames)``, best of ``repeats``, runs interleaved."""
    best = dict.fromkeys(fns, float("inf"))
    for fn, _ in fns.values():
        fn()  # warm-up
    for _ in range(repeats):
        for name, (fn, _) in fns.items():
            t = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t)
    return {name: n / best[name] for name, (_, n) in fns.items()}


def _setup(root: Path, n: int, correctives: bool = False):
    layer = body_layer(root, "smplx", "neutral", num_betas=10)
    skinner = SubsetSkinner(layer, load_marker_set("synthetic_smplx", root).ids)
    g = torch.Generator().manual_seed(0)
    if correctives:  # stand-in correctives of the real model's shape
        skinner.posedirs = torch.randn(skinner.posedirs.shape, generator=g) * 1e-3
        skinner.has_correctives = True
    pose = torch.randn(n, 55, 3, generator=g) * 0.3
    betas = torch.randn(10, generator=g)
    transl = torch.randn(n, 3, generator=g)
    return layer, skinner, pose, betas, transl


def _worker(args) -> float:
    """One single-threaded process (as the stage's process pool runs clips): best seconds."""
    root, n, repeats, barrier = args
    torch.set_num_threads(1)
    _, skinner, pose, betas, transl = _setup(Path(root), n)
    best = float("inf")
    with torch.no_grad():
        skinner(betas, pose, transl)
        for _ in range(repeats):
            barrier.wait()
            t = time.perf_counter()
            skinner(betas, pose, transl)
            best = min(best, time.perf_counter() - t)
    return best


def _process_rate(root: Path, processes: int, n: int, repeats: int) -> float:
    """Frames/s of ``processes`` single-threaded processes skinning at the same time."""
    ctx = mp.get_context("spawn")
    with ctx.Manager() as manager:
        barrier = manager.Barrier(processes)
        with ctx.Pool(processes) as pool:
            best = pool.map(_worker, [(str(root), n, repeats, barrier)] * processes)
    return processes * n / max(best)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=30000, help="frames per marker batch")
    ap.add_argument("--full-frames", type=int, default=512, help="frames per smplx full pass")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    root = Path(tempfile.mkdtemp(prefix="interact-bench-bodies-"))
    write_body_models(root)
    n = args.frames
    layer, skinner, pose, betas, transl = _setup(root, n)
    corrected = _setup(root, n, correctives=True)[1]
    m = args.full_frames
    z = torch.zeros(m, 3)
    kw = dict(betas=betas.expand(m, -1), global_orient=pose[:m, 0], body_pose=pose[:m, 1:22].reshape(m, -1),
              jaw_pose=z, leye_pose=z, reye_pose=z, left_hand_pose=pose[:m, 25:40].reshape(m, -1),
              right_hand_pose=pose[:m, 40:55].reshape(m, -1), transl=transl[:m], expression=torch.zeros(m, 10))
    with torch.no_grad():
        rates = _best_rates({
            "markers": (lambda: skinner(betas, pose, transl), n),
            "markers+correctives": (lambda: corrected(betas, pose, transl), n),
            "full": (lambda: layer(**kw), m),
        }, args.repeats)

    processes = _process_rate(root, args.threads, n, args.repeats)
    full = rates["full"]
    print(f"SYNTHETIC SMPL-X model, {args.threads} CPU threads, torch {torch.__version__}, "
          f"{n} frames per marker call")
    print(f"77-marker extraction               {rates['markers']:>10,.0f} frames/s  "
          f"{rates['markers'] / full:>6.0f}x full pass  (goal >= 50,000 and >= 100x)")
    print(f"77-marker extraction, correctives  {rates['markers+correctives']:>10,.0f} frames/s  "
          f"{rates['markers+correctives'] / full:>6.0f}x full pass  (real models have correctives)")
    print(f"77-marker extraction, {args.threads} processes x 1 thread (the stage's pool) "
          f"{processes:>10,.0f} frames/s  {processes / full:>6.0f}x full pass")
    print(f"smplx full forward pass            {full:>10,.0f} frames/s")


if __name__ == "__main__":
    main()
