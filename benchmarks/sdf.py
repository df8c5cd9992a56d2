"""SDF query throughput: sdf_lookup on a grid next to trimesh's exact signed distance.

Both are measured in the same run on a ~5,000-face torus about 1 m across (a SYNTHETIC
mesh made by trimesh.creation), with query points spread over its bounds plus 10 cm.
Goal: >= 5 M points/s for sdf_lookup on CPU. Run: python benchmarks/sdf.py
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
import trimesh

from pipeline.geometry.sdf import DEFAULT_SPACING, SDFGrid, mesh_signed_distance, sdf_lookup


def best_rate(run, n_points: int, repeats: int) -> float:
    """Points per second of the fastest of ``repeats`` calls of run()."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return n_points / best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--points", type=int, default=2_000_000, help="points per sdf_lookup call")
    parser.add_argument(
        "--trimesh-points", type=int, default=2_000, help="points for trimesh (slow)"
    )
    parser.add_argument(
        "--threads", type=int, default=None, help="torch CPU threads (default: torch's)"
    )
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)

    mesh = trimesh.creation.torus(
        major_radius=0.35, minor_radius=0.15, major_sections=100, minor_sections=25
    )
    start = time.perf_counter()
    grid = SDFGrid.from_mesh(mesh.vertices, mesh.faces, name="benchmark_torus")
    build_s = time.perf_counter() - start
    print(f"mesh: torus, {len(mesh.faces)} faces, extent {np.ptp(mesh.bounds, axis=0).round(3)} m")
    print(f"grid: {grid.values.shape} nodes at {DEFAULT_SPACING} m, built in {build_s:.2f} s")
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads")

    rng = np.random.default_rng(0)
    low, high = mesh.bounds
    points = rng.uniform(low - 0.1, high + 0.1, size=(args.points, 3))

    for dtype in (torch.float32, torch.float64):
        query = torch.tensor(points, dtype=dtype)
        values = torch.as_tensor(grid.values, dtype=dtype)

        def lookup(q=query, v=values):
            return sdf_lookup(v, grid.origin, grid.spacing, q)

        with torch.no_grad():
            rate = best_rate(lookup, args.points, 3)
        print(f"sdf_lookup {str(dtype):13s} forward:            {rate / 1e6:8.2f} M points/s")
        query.requires_grad_()
        rate = best_rate(lambda: lookup().sum().backward(), args.points, 3)
        print(f"sdf_lookup {str(dtype):13s} forward + backward: {rate / 1e6:8.2f} M points/s")

    n_igl = min(200_000, args.points)
    rate = best_rate(
        lambda: mesh_signed_distance(mesh.vertices, mesh.faces, points[:n_igl]), n_igl, 1
    )
    print(
        "libigl exact (AABB distance + fast winding number, grid build path): "
        f"{rate / 1e6:8.3f} M points/s"
    )
    few = points[: args.trimesh_points]
    rate = best_rate(lambda: trimesh.proximity.signed_distance(mesh, few), len(few), 1)
    print(
        f"trimesh.proximity.signed_distance (exact):                          {rate:10.0f} points/s"
    )


if __name__ == "__main__":
    main()
