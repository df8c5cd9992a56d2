"""77-marker extraction speed for SMPL-X on the CPU, next to smplx's full forward pass.

Uses the toolkit's SYNTHETIC SMPL-X model (same vertex/joint counts as the real one;
written to a temporary folder). Goal: >= 50,000 frames/s and >= 100x the full pass.
Also SDF lookups per second next to trimesh's exact signed distance (benchmarks/sdf.py
has the full SDF benchmark).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import torch

from pipeline.body.marker_sets import load_marker_set
from pipeline.body.models import body_layer
from pipeline.body.skinning import SubsetSkinner
from pipeline.synth.bodies import write_body_models


def _rate(fn, n_frames: int, repeats: int) -> float:
    fn()  # warm-up
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return n_frames / best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--frames", type=int, default=30000, help="frames per marker batch")
    ap.add_argument("--full-frames", type=int, default=512, help="frames per smplx full pass")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    root = Path(tempfile.mkdtemp(prefix="interact-bench-bodies-"))
    write_body_models(root)
    layer = body_layer(root, "smplx", "neutral", num_betas=10)
    skinner = SubsetSkinner(layer, load_marker_set("synthetic_smplx").ids)
    g = torch.Generator().manual_seed(0)
    n = args.frames
    pose = torch.randn(n, 55, 3, generator=g) * 0.3
    betas = torch.randn(10, generator=g)
    transl = torch.randn(n, 3, generator=g)

    with torch.no_grad():
        marker_rate = _rate(lambda: skinner(betas, pose, transl), n, args.repeats)
        m = args.full_frames
        z = torch.zeros(m, 3)
        kw = dict(betas=betas.expand(m, -1), global_orient=pose[:m, 0], body_pose=pose[:m, 1:22].reshape(m, -1),
                  jaw_pose=z, leye_pose=z, reye_pose=z, left_hand_pose=pose[:m, 25:40].reshape(m, -1),
                  right_hand_pose=pose[:m, 40:55].reshape(m, -1), transl=transl[:m],
                  expression=torch.zeros(m, 10))
        full_rate = _rate(lambda: layer(**kw), m, args.repeats)

    print(f"SYNTHETIC SMPL-X model, {args.threads} CPU threads, torch {torch.__version__}")
    print(f"77-marker extraction     {marker_rate:>10,.0f} frames/s  (goal >= 50,000)")
    print(f"smplx full forward pass  {full_rate:>10,.0f} frames/s")
    print(f"speed-up                 {marker_rate / full_rate:>10.0f}x  (goal >= 100x)")


if __name__ == "__main__":
    main()
