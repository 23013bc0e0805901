"""Benchmark of the brick engine beside the point splatter: head_1k and the default scene at 1280×720.

For each scene and geometry path (the splatter at its defaults, the bricks at ``--brick-pixels`` targets), the
geometry stage alone (``splat`` / ``draw_bricks``, the gbuffer left on the device) timed over ``--frames`` frames
after a warm-up frame (compilation, reported apart), in ms and in units of C (5M sorted ``scatter_reduce(Min)``
in the same run); its gbuffer against exact sphere tracing of the field at a quarter of the resolution (the
depth error in level-0 voxels at the median and the 99th percentile away from edges, the normal error, holes
inside the exact silhouette and pixels outside it, both beyond one pixel of its edge); and the bytes each path
stores (points: 8 B a point; bricks: 625 B a brick).

    python scripts/bench_bricks.py [--frames 5] [--json PATH]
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--brick-pixels", type=float, nargs="+", default=[4.0, 8.0])
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

    import drjit as dr
    from bench_common import c_milliseconds, synced_ms
    from test_splat import depth_edges, grow

    from realtime.bricks.atlas import BRICK_BYTES
    from realtime.frame.driver import draw
    from realtime.frames import build_points
    from realtime.settings import FrameSettings
    from realtime.splat import SplatScene
    from shared_scene import builtin
    from shared_scene.backend import select
    from shared_scene.trace import sphere_trace

    console = Console(width=200)
    backend = select().name
    c_ms = c_milliseconds()
    rows = []
    for name in ("head_1k", "default"):
        scene = builtin.get(name)
        scene = scene.scaled(1280 / scene.camera.resolution[0])
        start = time.perf_counter()
        points = SplatScene.of(build_points(scene, bricks=True))
        dr.sync_thread()
        build_s = time.perf_counter() - start
        small = scene.scaled(0.25)
        exact = sphere_trace(small)
        voxel = min(points.voxel0[i.model] * i.scale for i in scene.instances)
        h_small = small.camera.resolution[1]
        pixel = float(np.median(exact.depth[exact.hit])) * 2 * np.tan(np.radians(small.camera.fov_y) / 2) / h_small
        jump = 4 * max(voxel, pixel)  # a depth step: 4 voxels or 4 pixel footprints, whichever is larger
        paths = [("splat", FrameSettings())] + [
            (f"bricks {p:g} px", FrameSettings(geometry="bricks", brick_pixels=p)) for p in args.brick_pixels
        ]
        for label, settings in paths:
            _, first_ms = synced_ms(draw, points, scene, settings, 0, 0)
            times = []
            for f in range(args.frames):
                gb, ms = synced_ms(draw, points, scene, settings, 0, f + 1)
                times.append(ms)
            stats = dict(gb.stats)
            quarter = draw(points, small, settings.replace(jitter=False), 0, 0)
            edge = grow(~exact.hit, 1) & exact.hit
            holes = int((exact.hit & ~edge & ~quarter.coverage).sum())
            extra = int((quarter.coverage & ~grow(exact.hit, 1)).sum())
            inner = exact.hit & ~grow(depth_edges(exact.depth, exact.hit, jump), 2) & quarter.coverage
            depth_err = np.abs(quarter.depth - exact.depth)[inner] / voxel
            cos = np.clip((quarter.normal * exact.normal).sum(-1), -1, 1)[inner]
            angle = np.degrees(np.arccos(cos))
            bytes_ = points.point_total * 8 if settings.geometry == "splat" else points.bricks.count * BRICK_BYTES
            ms = float(np.median(times))
            rows.append(
                {
                    "backend": backend,
                    "scene": name,
                    "path": label,
                    "ms": ms,
                    "over_C": ms / c_ms,
                    "first_ms": first_ms,
                    "C_ms": c_ms,
                    "build_s": build_s,
                    "depth_err_median_voxels": float(np.median(depth_err)),
                    "depth_err_p99_voxels": float(np.percentile(depth_err, 99)),
                    "normal_err_median_deg": float(np.median(angle)),
                    "normal_err_p95_deg": float(np.percentile(angle, 95)),
                    "holes": holes,
                    "extra_pixels": extra,
                    "exact_pixels": int(exact.hit.sum()),
                    "bytes": int(bytes_),
                    "bytes_per_covered_pixel": bytes_ / max(stats.get("covered_pixels", 1), 1),
                    "stats": {k: v for k, v in stats.items() if k != "ms"},
                }
            )
    table = Table(title=f"geometry paths at 1280x720, {backend}, C = {c_ms:.1f} ms (5M sorted keys, this run)")
    cols = (
        ("scene", "{}"),
        ("path", "{}"),
        ("ms", "{:.1f}"),
        ("over_C", "{:.2f}"),
        ("first_ms", "{:.0f}"),
        ("depth_err_median_voxels", "{:.3f}"),
        ("depth_err_p99_voxels", "{:.2f}"),
        ("normal_err_median_deg", "{:.2f}"),
        ("normal_err_p95_deg", "{:.1f}"),
        ("holes", "{}"),
        ("extra_pixels", "{}"),
        ("bytes", "{:,}"),
        ("bytes_per_covered_pixel", "{:.0f}"),
    )
    for name, _ in cols:
        table.add_column(name.replace("_", " "), justify="right")
    for row in rows:
        table.add_row(*(fmt.format(row[name]) for name, fmt in cols))
    console.print(table)
    for row in rows:
        console.print(f"{row['scene']} {row['path']}: {row['stats']}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
        console.print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
