"""Benchmark of the point build and the compute splatter, next to raw ``scatter_reduce(Min)`` in the same run.

The model is ``head_1k`` evaluated at ``--resolution`` (512: about 1.8M points at level 0) with all its LOD
levels, seen at 1280×720 from ``--distance`` metres, where a level-0 voxel covers about one pixel. Each footprint
is timed over ``--frames`` frames after one warm-up frame (which pays kernel compilation, reported apart), and
over 5 more with every phase synchronised (``phase_ms``, medians). Raw rates scatter precomputed UInt64 keys with sorted
pixel indices into the same 1280×720 buffer: 5M keys, and as many as the frame's pixel writes.

``splats_per_second`` counts kept splats; ``writes_per_second`` counts the pixel writes they make (a footprint
of side k writes k² pixels). ``splat_ms`` is the whole frame: culling, splatting, gap fill and resolve (the
gbuffer left on the device, as the lit frame reads it); ``splat_over_C`` divides it by C, the raw scatter time of
5M sorted keys in the same run.

    python scripts/bench_splat.py [--resolution 512] [--frames 10] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

CLUSTER_RECORD_BYTES = 4 + 4 + 12 + 12 + 12 + 4 + 4 + 4  # begin, count, box, cone axis and cos, level, voxel
TARGETS = {"splats_per_second / raw_scatter_per_second": 0.7, "bytes_per_point": 8.0, "splat_ms / C": 1.25}


def raw_scatter_rate(count: int, pixels: int, repeats: int = 5) -> float:
    """Keys per second of ``scatter_reduce(Min)`` of ``count`` precomputed keys at sorted pixel indices (best run)."""
    from bench_common import raw_scatter_seconds

    return count / min(raw_scatter_seconds(count, pixels, repeats))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--resolution", type=int, default=512)
    ap.add_argument("--distance", type=float, default=2.8)
    ap.add_argument("--frames", type=int, default=10)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

    import drjit as dr

    from realtime.lod import build_lods
    from realtime.points import CLUSTER_SIZE, build, decode_error
    from realtime.settings import FrameSettings
    from realtime.splat import SplatScene, splat
    from shared_scene import builtin
    from shared_scene.backend import select
    from shared_scene.field import evaluate
    from shared_scene.scene import Camera, Instance, Scene

    console = Console(width=200)
    backend = select().name
    model = builtin.get("head_1k").models[0]
    field, _ = evaluate(model, args.resolution)
    dr.sync_thread()
    start = time.perf_counter()
    cloud, exact = build(field)
    dr.sync_thread()
    build_first = time.perf_counter() - start
    start = time.perf_counter()
    cloud, exact = build(field)
    dr.sync_thread()
    build_time = time.perf_counter() - start
    error = decode_error(cloud, exact)
    start = time.perf_counter()
    lods = build_lods(model, args.resolution)
    dr.sync_thread()
    lod_time = time.perf_counter() - start
    points = SplatScene.of({model.name: lods})
    clusters = sum(c.cluster_total for c in lods.levels)
    cone_cos = np.concatenate([c.cone_cos.numpy() for c in lods.levels])
    fill = lods.point_count / (clusters * CLUSTER_SIZE)
    lo, hi = model.extent()
    centre = tuple(float(v) for v in (lo + hi) / 2)
    cam = Camera(
        position=(centre[0] + 0.3 * args.distance, centre[1] + 0.2 * args.distance, centre[2] + args.distance),
        target=centre,
        fov_y=30.0,
        resolution=(1280, 720),
    )
    scene = Scene(models=(model,), instances=(Instance(model=model.name),), camera=cam)
    pixels = 1280 * 720
    raw5m = raw_scatter_rate(5_000_000, pixels)
    c_ms = 5e6 / raw5m * 1e3  # C: the raw scatter time of 5M sorted keys
    rows = []
    for footprint in (1, 2):
        settings = FrameSettings(footprint=footprint)
        start = time.perf_counter()
        splat(points, scene, settings, seed=0, frame=0)
        first = time.perf_counter() - start
        times = []
        for f in range(args.frames):
            dr.sync_thread()
            start = time.perf_counter()
            gb = splat(points, scene, settings, seed=0, frame=f + 1)
            dr.sync_thread()
            times.append(time.perf_counter() - start)
        profiled = [splat(points, scene, settings, seed=0, frame=f, profile=True).stats["ms"] for f in range(5)]
        phases = {k: float(np.median([p[k] for p in profiled])) for k in profiled[0]}
        st = gb.stats
        splat_ms = float(np.median(times)) * 1e3
        raw_same = raw_scatter_rate(max(st["writes"], 1), pixels)
        splat_phase_s = phases["splat"] / 1e3
        rows.append(
            {
                "backend": backend,
                "footprint": footprint,
                "points": lods.point_count,
                "points_level0": cloud.point_count,
                "clusters": clusters,
                "splats": st["splats"],
                "points_visited": st["points_visited"],
                "visited_points_per_second": st["points_visited"] / splat_phase_s,
                "writes": st["writes"],
                "covered_pixels": st["covered_pixels"],
                "splat_ms": splat_ms,
                "first_frame_ms": first * 1e3,
                "phase_ms": phases,
                "splats_per_second": st["splats"] / splat_phase_s,
                "writes_per_second": st["writes"] / splat_phase_s,
                "frame_points_per_second": lods.point_count / (splat_ms / 1e3),
                "raw_scatter_per_second": raw5m,
                "C_ms": c_ms,
                "splat_over_C": splat_ms / c_ms,
                "raw_scatter_same_count_per_second": raw_same,
                "cluster_fill": fill,
                "cone_half_angle_median_deg": float(np.degrees(np.arccos(np.clip(np.median(cone_cos), -1, 1)))),
                "clusters_without_cone": float(np.mean(cone_cos <= 0)),
                "bytes_per_point": cloud.bytes_per_point,
                "bytes_per_point_with_clusters": cloud.bytes_per_point
                + CLUSTER_RECORD_BYTES * clusters / lods.point_count,
                "point_build_s": build_time,
                "point_build_first_s": build_first,
                "lod_build_s": lod_time,
                "decode_position_max_voxels": error.position_max,
                "decode_position_mean_voxels": error.position_mean,
                "decode_normal_max_deg": error.normal_max_deg,
                "decode_normal_mean_deg": error.normal_mean_deg,
            }
        )

    table = Table(title=f"splatter: head_1k at {args.resolution}, 1280x720, {backend}")
    cols = (
        ("footprint", "{}"),
        ("points", "{:,}"),
        ("points_visited", "{:,}"),
        ("splats", "{:,}"),
        ("writes", "{:,}"),
        ("splat_ms", "{:.1f}"),
        ("first_frame_ms", "{:.0f}"),
        ("splats_per_second", "{:.3g}"),
        ("writes_per_second", "{:.3g}"),
        ("raw_scatter_per_second", "{:.3g}"),
        ("raw_scatter_same_count_per_second", "{:.3g}"),
    )
    for name, _ in cols:
        table.add_column(name, justify="right")
    for row in rows:
        table.add_row(*(fmt.format(row[name]) for name, fmt in cols))
    console.print(table)
    r = rows[0]
    console.print(
        f"points: level 0 {r['points_level0']:,} built in {r['point_build_s']:.2f} s (first call "
        f"{r['point_build_first_s']:.2f} s); all {len(lods.levels)} levels {r['points']:,} in {r['lod_build_s']:.2f} s "
        f"with their evaluations; {r['clusters']:,} clusters ({r['cluster_fill']:.0%} full, cone half-angle "
        f"{r['cone_half_angle_median_deg']:.0f}° median, {r['clusters_without_cone']:.0%} without a cone); "
        f"{r['bytes_per_point']:.0f} bytes per point "
        f"({r['bytes_per_point_with_clusters']:.2f} with cluster records); decode error: position "
        f"{r['decode_position_mean_voxels']:.3f} mean / {r['decode_position_max_voxels']:.3f} max voxels, normal "
        f"{r['decode_normal_mean_deg']:.2f}° mean / {r['decode_normal_max_deg']:.2f}° max"
    )
    for row in rows:
        ratio = row["splats_per_second"] / row["raw_scatter_per_second"]
        writes = row["writes_per_second"] / row["raw_scatter_per_second"]
        verdict = "met" if ratio >= TARGETS["splats_per_second / raw_scatter_per_second"] else "MISSED"
        phases = ", ".join(f"{k} {v:.1f}" for k, v in row["phase_ms"].items())
        frame_verdict = "met" if row["splat_over_C"] <= TARGETS["splat_ms / C"] else "MISSED"
        console.print(
            f"footprint {row['footprint']}: splats/s = {ratio:.0%} of raw (target >= 70%: {verdict}); pixel writes/s "
            f"= {writes:.0%} of raw; whole splat {row['splat_ms']:.1f} ms = {row['splat_over_C']:.2f} C, C = "
            f"{row['C_ms']:.1f} ms (5M sorted keys, this run; target <= 1.25 C: {frame_verdict}); "
            f"phases (ms, synchronised): {phases}"
        )
    verdict = "met" if rows[0]["bytes_per_point"] <= TARGETS["bytes_per_point"] else "MISSED"
    console.print(f"bytes per point {rows[0]['bytes_per_point']:.0f} (target <= 8: {verdict})")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
        console.print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
