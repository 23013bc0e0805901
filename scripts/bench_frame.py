"""Benchmark of the lit realtime frame, stage by stage, in milliseconds and in units of C measured in the same run.

C is the median time of ``scatter_reduce(Min)`` of 5M sorted UInt64 keys into a 1280×720 buffer (machines of one
kind differ several-fold on the same Dr.Jit work; ratios to C travel between them). Scenes, at 1280×720: the
default scene, and ``head_1k`` under a sun, 4 spots and 2 point lights. Per scene: the point build once (kernel
compilation included), one warm-up frame (reported apart: compilation), then ``--frames`` frames, each stage
synchronised before and after (:mod:`realtime.stage_times`, as ``frame.json`` records them), medians. Stages:
``splat`` (culling, splatting, gap fill, resolve), ``surface`` (the gbuffer's covered pixels uploaded to the
device), ``shadow.light_<i>`` (a sun's cascades, each splatted by the frame's splatter), ``shadow.ism`` (the atlas of
every spot's and point light's imperfect shadow maps), ``shadow.lookup_<i>`` (each light's visibility from its
maps, left on the device), ``shading`` (deferred direct light of every light), ``ao.voxels`` (the voxel cascades),
``ao`` (the AO rays), ``environment`` (the sky's light by the split sum, and the sky behind empty pixels),
``fog.sky_probes`` and ``fog`` (the fog's single scattering of every light and of the sky) and ``shadow.planes``
(the visibility brought back as images for the EXR and the scores: an output a realtime frame would not make,
counted all the same). TAA is not built yet.

    python scripts/bench_frame.py [--frames 5] [--json PATH]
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

FRAME_TARGET_C = 12.0  # the whole lit frame, shadows included, on 2 CPU cores


def bench_scene(name: str, scene, frames: int) -> dict:
    import drjit as dr

    from realtime import FrameSettings, build_points, render_frames
    from realtime.splat import SplatScene

    scene = scene.scaled(1280 / scene.camera.resolution[0])
    dr.sync_thread()
    start = time.perf_counter()
    points = SplatScene.of(build_points(scene))
    dr.sync_thread()
    build_ms = (time.perf_counter() - start) * 1e3
    settings = FrameSettings()

    def stages(frame: int) -> dict[str, float]:
        return render_frames(scene, settings, frame=frame, points=points).meta["timing_ms"][0]

    first = stages(0)
    runs = [stages(f) for f in range(1, frames + 1)]
    medians = {k: float(np.median([r[k] for r in runs])) for k in runs[0]}
    return {
        "scene": name,
        "resolution": list(scene.camera.resolution),
        "lights": [light.type for light in scene.lights],
        "points": points.point_total,
        "build_ms": build_ms,
        "first_frame_ms": first,
        "median_ms": medians,
        "frame_ms": sum(medians.values()),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

    from bench_common import lights_scene, raw_scatter_seconds

    from shared_scene import builtin
    from shared_scene.backend import select

    c_ms = float(np.median(raw_scatter_seconds(5_000_000, 1280 * 720, repeats=7))) * 1e3
    rows = [bench_scene("default", builtin.get("default"), args.frames)]
    rows.append(bench_scene("head_1k, sun + 4 spots + 2 points", lights_scene(), args.frames))
    table = Table(title=f"lit frame at 1280x720 ({select().name}); C = {c_ms:.1f} ms (5M sorted scatter_reduce(Min))")
    for col in ("scene", "lights", "points", "stage", "median ms", "in C", "first call ms"):
        table.add_column(col, justify="left" if col in ("scene", "stage") else "right")
    for r in rows:
        for stage, ms in [*r["median_ms"].items(), ("frame", r["frame_ms"])]:
            first = r["first_frame_ms"].get(stage)
            table.add_row(
                r["scene"], str(len(r["lights"])), f"{r['points']:,}", stage, f"{ms:.1f}", f"{ms / c_ms:.2f}",
                "-" if first is None else f"{first:.0f}",
            )  # fmt: skip
    Console(width=160).print(table)
    print(f"target: the whole lit frame, shadows included, <= {FRAME_TARGET_C:g} C")
    if args.json:
        args.json.write_text(json.dumps({"c_ms": c_ms, "target_c": FRAME_TARGET_C, "scenes": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
