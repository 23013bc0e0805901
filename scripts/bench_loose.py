"""The loose critter (``seq_loose``) beside the tight one (``seq_static``, the same scene): frame time and the
gbuffer's time at 1280×720 in units of C (this run's), the seeds, samples and coverage, and over ``--frames``
frames of geometric TAA against per-frame ground truth: the radiance's MSE floor, the frames to reach it, the final
bias² and noise; the coverage against the reference's alpha (its AOV coverage): one frame's bias² and noise over
the runs (:mod:`comparisons.geometry`), and the coverage TAA resolved (:mod:`realtime.frame.taa_coverage`), its
floor, the frames to reach it and its final bias² and noise. Writes the last TAA frame of each
(``radiance_<scene>.png``) beside the JSON.

    python scripts/bench_loose.py [--frames 32] [--runs 2] [--scale 0.25] [--spp 32] [--out out/loose] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

SCENES = ("seq_static", "seq_loose")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=32)
    ap.add_argument("--runs", type=int, default=2)
    ap.add_argument("--scale", type=float, default=0.25)
    ap.add_argument("--spp", type=int, default=32)
    ap.add_argument("--timed", type=int, default=5)
    ap.add_argument("--out", type=Path, default=Path("out/loose"))
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from bench_common import synced_ms

    from claybench.jobs import Job, SequenceJob, TruthJob
    from claybench.pipeline import cached_reference
    from claybench.sequence import SCORES, sequence
    from comparisons.geometry import decompositions
    from offline import ReferenceSettings
    from realtime import FrameSettings, render_frames
    from realtime.frame.driver import run_frame
    from realtime.frames import build_points
    from realtime.scatter_rate import c_milliseconds
    from realtime.splat import SplatScene
    from shared_scene import builtin
    from shared_scene.imageio import write_png

    console = Console(width=200)
    c_ms = c_milliseconds()
    reference = ReferenceSettings(spp=args.spp, seeds=2, mesh_factor=1.0, scale=args.scale)
    rows = []
    for name in SCENES:
        scene = builtin.get(name)
        full = scene.scaled(1280 / scene.camera.resolution[0])
        points = SplatScene.of(build_points(full))
        settings = FrameSettings()
        run_frame(points, full, settings, 0, 0)
        frame_ms, splat_ms = [], []
        for f in range(args.timed):
            run, ms = synced_ms(run_frame, points, full, settings, 0, f + 1)
            frame_ms.append(ms)
            splat_ms.append(run.timing_ms["splat"])
        stats = run.gbuffer.stats
        out = args.out / name
        job = Job(out_dir=out, overwrite=True, source=name)
        own = SequenceJob(settings=settings, frames=args.frames, runs=args.runs, modes=("geometric",),
                          reference=reference, scale=args.scale)  # fmt: skip
        sequence(scene, job, own)
        summary = json.loads((out / SCORES).read_text())["geometric"]["summary"]
        ref = cached_reference(scene, job, TruthJob(reference)).channels()
        frames = render_frames(scene.scaled(args.scale), settings, runs=4)
        parts = decompositions(frames.channels(), ref)
        write_png(args.out / f"radiance_{name}.png", _last_resolved(out))
        rows.append(
            {
                "scene": name,
                "frame_ms": float(np.median(frame_ms)),
                "frame_C": float(np.median(frame_ms)) / c_ms,
                "gbuffer_ms": float(np.median(splat_ms)),
                "gbuffer_C": float(np.median(splat_ms)) / c_ms,
                "C_ms": c_ms,
                "seeds": stats.get("seeds_seen"),
                "samples": stats.get("samples"),
                "covered_pixels": stats["covered_pixels"],
                **{k: summary[k] for k in ("floor", "frames_to_floor", "final_mse", "final_bias2", "final_noise")},
                "coverage_bias2": parts["coverage"].bias2,
                "coverage_noise": parts["coverage"].noise,
                **{
                    f"taa_{k}": summary[k]
                    for k in (
                        "coverage_floor",
                        "coverage_frames_to_floor",
                        "coverage_final_bias2",
                        "coverage_final_noise",
                    )
                },  # fmt: skip
            }
        )
    table = Table(title=f"loose against tight (C = {c_ms:.1f} ms, this run)")
    cols = [("scene", "{}"), ("frame_C", "{:.2f}"), ("gbuffer_C", "{:.2f}"), ("seeds", "{}"), ("samples", "{}"),
            ("floor", "{:.4g}"), ("frames_to_floor", "{}"), ("final_bias2", "{:.3g}"), ("final_noise", "{:.3g}"),
            ("coverage_bias2", "{:.3g}"), ("coverage_noise", "{:.3g}"), ("taa_coverage_floor", "{:.3g}"),
            ("taa_coverage_frames_to_floor", "{}"), ("taa_coverage_final_bias2", "{:.3g}"),
            ("taa_coverage_final_noise", "{:.3g}")]  # fmt: skip
    for key, _ in cols:
        table.add_column(key.replace("_", " "), justify="right")
    for row in rows:
        table.add_row(*("-" if row[k] is None else f.format(row[k]) for k, f in cols))
    console.print(table)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


def _last_resolved(out: Path) -> np.ndarray:
    """The last frame's TAA output of run 0 of the sequence written to ``out`` (display sRGB, for the README)."""
    from shared_scene.imageio import linear_to_srgb, read_exr

    last = sorted((out / "geometric" / "run_0").glob("frame_*.exr"))[-1]
    planes = read_exr(last)
    return linear_to_srgb(np.stack([planes[c] for c in "RGB"], -1))


if __name__ == "__main__":
    sys.exit(main())
