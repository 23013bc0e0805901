"""The imperfect shadow maps' error against exact visibility, per sample count and way of filling holes, and the
atlas's time.

Scene: ``head_1k`` under a sun, 4 spots and 2 point lights (:func:`bench_common.lights_scene`) at ``--width``. Per
setting (``ism_holes`` × ``ism_points``, at ``ism_resolution`` 128, and 256 at the default count): ``--runs`` runs
(seeds, so each draws its own subsets), scored by :func:`comparisons.shadows.shadow_scores` against the exact field
(traced once: the gbuffers do not depend on the maps), averaged over the perspective maps (the spots) and over the
dual paraboloids (the point lights), beside
the sun's cascades (dense, 512²: the floor the scoring itself sets at this resolution, the main view's points and
the exact march's lift disagreeing on the head's finest relief); and the
median of ``shadow.ism`` (the atlas: sampling, splatting, hole filling) over the runs, in ms and in units of C (the
in-run reference of :mod:`bench_common`, 5M sorted keys into 1280×720).

    python scripts/bench_ism.py [--width 320] [--runs 3] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

POINTS = (4096, 16384, 65536, 262144)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

    from bench_common import c_milliseconds, lights_scene

    from comparisons.shadows import exact_lit, shadow_scores
    from realtime import FrameSettings, build_points, render_frames
    from realtime.frame.ism import PROJECTIONS as ISM_PROJECTIONS
    from realtime.splat import SplatScene
    from shared_scene.backend import select
    from shared_scene.lights import ShadowProjection

    c_ms = c_milliseconds()
    scene = lights_scene()
    scene = scene.scaled(args.width / scene.camera.resolution[0])
    points = SplatScene.of(build_points(scene))
    kinds = {k: str(light.shadow) for k, light in enumerate(scene.lights) if light.shadow in ISM_PROJECTIONS}
    sun = next(k for k, light in enumerate(scene.lights) if light.shadow == ShadowProjection.CASCADES)
    default = FrameSettings()
    configs = [(h, n, 128) for h in ("pull_push", "enlarge") for n in POINTS]
    configs += [(h, default.ism_points, 256) for h in ("pull_push", "enlarge")]
    render_frames(scene, default, points=points)  # compile
    exact, rows = None, []
    for holes, count, res in configs:
        settings = default.replace(ism_holes=holes, ism_points=count, ism_resolution=res)
        frames = render_frames(scene, settings, runs=args.runs, points=points)
        exact = exact or exact_lit(frames, scene)
        scores = shadow_scores(frames, scene, exact)
        row = {"holes": holes, "ism_points": count, "ism_resolution": res}
        row["sun"] = {key: scores[f"light_{sun}"][key] for key in ("leak", "over", "disagree")}
        for kind in ISM_PROJECTIONS:
            s = [scores[f"light_{k}"] for k, t in kinds.items() if t == kind]
            row[kind] = {key: float(np.mean([x[key] for x in s])) for key in ("leak", "over", "disagree")}
        row["ism_ms"] = float(np.median([t["shadow.ism"] for t in frames.meta["timing_ms"]]))
        rows.append(row)
    title = (f"imperfect shadow maps, head_1k at {scene.camera.resolution[0]}x{scene.camera.resolution[1]}, "
             f"{len(kinds)} lights ({select().name}); C = {c_ms:.1f} ms")  # fmt: skip
    table = Table(title=title)
    groups = (*ISM_PROJECTIONS, "sun")
    columns = [f"{k} {m} %" for k in groups for m in ("leak", "over")]
    for col in ("holes", "points", "R", *columns, "ms", "in C"):
        table.add_column(col, justify="left" if col == "holes" else "right")
    for r in rows:
        table.add_row(
            r["holes"], f"{r['ism_points']:,}", str(r["ism_resolution"]),
            *(f"{100 * r[k][m]:.2f}" for k in groups for m in ("leak", "over")),
            f"{r['ism_ms']:.1f}", f"{r['ism_ms'] / c_ms:.2f}",
        )  # fmt: skip
    Console(width=160).print(table)
    if args.json:
        args.json.write_text(json.dumps({"c_ms": c_ms, "rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
