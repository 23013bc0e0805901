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
``ao`` (the AO rays), ``bounce`` (:mod:`realtime.frame.bounce`: the radiance cascades, the gather along the AO
rays and its filter), ``environment`` (the sky's light by the split sum, and the sky behind empty pixels),
``fog.sky_probes`` and ``fog`` (the fog's single scattering of every light and of the sky) and ``shadow.planes``
(the visibility brought back as images for the EXR and the scores: an output a realtime frame would not make,
counted all the same), ``taa`` (:mod:`realtime.frame.taa`: the layers uploaded, the frame's geometry, motion vectors
and history validation, clip and blend, the output read back) and, for a scene with animated edits, ``rebuild``
(the changed models re-evaluated from their previous fields and their points built again, every frame:
:mod:`shared_scene.field.incremental`), with ``rebuild.scratch`` beside it: the same models built from scratch at
the same instants, in the same run. The frames run as a sequence
(:mod:`realtime.sequence`): frame 0 (compilation) and frame 1 (TAA's first use of a history) are reported apart.
The default scene runs in each TAA mode (geometric, clamp, variance); ``seq_lion_mouth`` opens its mouth.

    python scripts/bench_frame.py [--frames 5] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

FRAME_TARGET_C = 12.0  # the whole lit frame, shadows included, on 2 CPU cores
TAA_TARGET_C = 1.0  # TAA: motion vectors, reprojection, validation, clip and blend of the radiance
BOUNCE_TARGET_C = 2.0  # the bounce: radiance cascades, gather and filter
REBUILD_TARGET_C = 5.0  # an animated model's rebuild a frame (seq_lion_mouth)


def bench_scene(name: str, scene, frames: int, settings=None) -> dict:
    """One scene's sequence at 1280×720: frame 0 (compilation, the point build) and frame 1 (TAA's first history,
    compiled) reported apart, the medians of the ``frames`` frames after them."""
    from realtime import FrameSettings
    from realtime.sequence import render_sequence

    scene = scene.scaled(1280 / scene.camera.resolution[0])
    settings = settings or FrameSettings()
    records = [
        (f.timing_ms[0], f.rebuild_ms, f.point_total, f.scene) for f in render_sequence(scene, settings, frames + 2)
    ]
    runs = [r[0] for r in records[2:]]
    medians = {k: float(np.median([r[k] for r in runs])) for k in runs[0]}
    rebuilds = [sum(r[1].values()) for r in records[2:]]
    if any(rebuilds):
        medians["rebuild"] = float(np.median(rebuilds))
        medians["rebuild.scratch"] = float(np.median([_scratch_ms(r[3], r[1]) for r in records[2:]]))
    return {
        "scene": name,
        "taa": settings.taa,
        "resolution": list(scene.camera.resolution),
        "lights": [light.type for light in scene.lights],
        "points": records[0][2],
        "build_ms": sum(records[0][1].values()),
        "first_frame_ms": {**records[0][0], "taa": records[1][0]["taa"]},
        "median_ms": medians,
        "frame_ms": sum(v for k, v in medians.items() if k != "rebuild.scratch"),
    }


def _scratch_ms(scene, rebuilt: dict) -> float:
    """Milliseconds to build the models ``rebuilt`` of ``scene`` from scratch (:func:`realtime.lod.build_lods`)."""
    import time

    import drjit as dr

    from realtime.lod import build_lods

    dr.sync_thread()
    start = time.perf_counter()
    for model in scene.models:
        if model.name in rebuilt:
            build_lods(model)
    dr.sync_thread()
    return 1e3 * (time.perf_counter() - start)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

    from bench_common import c_milliseconds, lights_scene

    from realtime import FrameSettings
    from shared_scene import builtin
    from shared_scene.backend import select

    c_ms = c_milliseconds()
    rows = [bench_scene("default", builtin.get("default"), args.frames)]
    for mode in ("clamp", "variance"):
        rows.append(bench_scene("default", builtin.get("default"), args.frames, FrameSettings(taa=mode)))
    rows.append(bench_scene("head_1k, sun + 4 spots + 2 points", lights_scene(), args.frames))
    rows.append(bench_scene("seq_lion_mouth (animated edits)", builtin.get("seq_lion_mouth"), args.frames))
    table = Table(title=f"lit frame at 1280x720 ({select().name}); C = {c_ms:.1f} ms (5M sorted scatter_reduce(Min))")
    for col in ("scene", "TAA", "lights", "points", "stage", "median ms", "in C", "first call ms"):
        table.add_column(col, justify="left" if col in ("scene", "stage", "TAA") else "right")
    for r in rows:
        for stage, ms in [*r["median_ms"].items(), ("frame", r["frame_ms"])]:  # the frame leaves out rebuild.scratch
            first = r["first_frame_ms"].get(stage)
            table.add_row(
                r["scene"], r["taa"], str(len(r["lights"])), f"{r['points']:,}", stage, f"{ms:.1f}", f"{ms / c_ms:.2f}",
                "-" if first is None else f"{first:.0f}",
            )  # fmt: skip
    Console(width=160).print(table)
    print(
        f"targets: the whole lit frame, shadows included, <= {FRAME_TARGET_C:g} C; TAA <= {TAA_TARGET_C:g} C; "
        f"the bounce <= {BOUNCE_TARGET_C:g} C; seq_lion_mouth's rebuild <= {REBUILD_TARGET_C:g} C"
    )
    if args.json:
        args.json.write_text(
            json.dumps(
                {
                    "c_ms": c_ms,
                    "target_c": FRAME_TARGET_C,
                    "taa_target_c": TAA_TARGET_C,
                    "bounce_target_c": BOUNCE_TARGET_C,
                    "rebuild_target_c": REBUILD_TARGET_C,
                    "scenes": rows,
                },
                indent=1,
            )
            + "\n"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
