"""The two geometry paths on every built-in scene: ``claybench compare-geometry`` of each (the splatter and the
brick engine against one cached reference), one summary row per scene: which path is closer to the truth (the
radiance's relMSE against the modelled reference), which draws its gbuffer faster (in C, this run's), and by how
much, beside each path's holes, extra pixels and depth error.

    python scripts/bench_geometry_paths.py [--scale 0.25] [--spp 16] [--seeds 2] [--runs 2] [--out out/geometry_paths]
        [--scenes tiny default …] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scale", type=float, default=0.25)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--runs", type=int, default=2)
    ap.add_argument("--mesh-factor", type=float, default=0.5)
    ap.add_argument("--out", type=Path, default=Path("out/geometry_paths"))
    ap.add_argument("--scenes", nargs="+")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

    from claybench import pipeline
    from claybench.jobs import Job, ScoreJob
    from offline import ReferenceSettings
    from shared_scene import builtin

    console = Console(width=200)
    names = args.scenes or builtin.names()
    reference = ReferenceSettings(spp=args.spp, seeds=args.seeds, mesh_factor=args.mesh_factor, scale=args.scale)
    summary = []
    for name in names:
        start = time.perf_counter()
        out = args.out / name
        job = Job(out_dir=out, overwrite=True, source=name)
        pipeline.compare_geometry(builtin.get(name), job, ScoreJob(reference=reference, runs=args.runs, sweep=False))
        doc = json.loads((out / "geometry_paths.json").read_text())
        rows = {r["path"]: r for r in doc["rows"]}
        splat, bricks = rows["splat"], rows["bricks"]
        summary.append(
            {
                "scene": name,
                "closer": min(rows.values(), key=lambda r: r["rel_mse_modelled"])["path"],
                "relmse_splat": splat["rel_mse_modelled"],
                "relmse_bricks": bricks["rel_mse_modelled"],
                "faster": min(rows.values(), key=lambda r: r["geometry_ms"])["path"],
                "geometry_C_splat": splat["geometry_C"],
                "geometry_C_bricks": bricks["geometry_C"],
                "frame_C_splat": splat["frame_C"],
                "frame_C_bricks": bricks["frame_C"],
                "extra_splat": splat["extra_percent"],
                "extra_bricks": bricks["extra_percent"],
                "holes_splat": splat["holes_percent"],
                "holes_bricks": bricks["holes_percent"],
                "depth_splat": splat["depth_median_voxels"],
                "depth_bricks": bricks["depth_median_voxels"],
                "C_ms": splat["C_ms"],
                "seconds": time.perf_counter() - start,
            }
        )
    table = Table(
        title=f"geometry paths on the built-in scenes ({args.scale:g}× resolution, {args.spp} spp × {args.seeds})"
    )
    cols = [
        ("scene", "{}"),
        ("closer", "{}"),
        ("relmse_splat", "{:.4g}"),
        ("relmse_bricks", "{:.4g}"),
        ("faster", "{}"),
        ("geometry_C_splat", "{:.2f}"),
        ("geometry_C_bricks", "{:.2f}"),
        ("frame_C_splat", "{:.2f}"),
        ("frame_C_bricks", "{:.2f}"),
        ("extra_splat", "{:.2f}"),
        ("extra_bricks", "{:.2f}"),
        ("holes_splat", "{:.3f}"),
        ("holes_bricks", "{:.3f}"),
        ("depth_splat", "{:.3f}"),
        ("depth_bricks", "{:.3f}"),
        ("C_ms", "{:.1f}"),
    ]
    for key, _ in cols:
        table.add_column(key.replace("_", " "), justify="right")
    for row in summary:
        table.add_row(*("-" if row[k] is None else f.format(row[k]) for k, f in cols))
    console.print(table)
    if args.json:
        args.json.write_text(json.dumps(summary, indent=1) + "\n")
        console.print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
