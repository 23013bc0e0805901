"""Sweeps of the splatter's settings: each setting of :data:`SWEEPS` varied alone from the defaults, every value
splatted :data:`SWEEP_RUNS` times (seeds 100, 101, …) and its geometry scored against the reference AOVs
(:func:`comparisons.geometry.score_geometry`), so a report shows how LOD bias, keep rate and jitter move holes, extra
pixels and the depth, normal and albedo errors, next to the number of splats they cost.
"""

from __future__ import annotations

import numpy as np

from comparisons.geometry import score_geometry
from comparisons.metrics import crop
from comparisons.score import ScoreSettings
from offline.reference import ReferenceSet
from realtime.frames import render_frames
from realtime.settings import FrameSettings
from realtime.splat import SplatScene
from shared_scene.progress import Progress, silent
from shared_scene.scene import Scene

SWEEPS = {
    "lod_bias": [-1.0, -0.5, 0.0, 0.5, 1.0, 2.0],
    "keep": [0.25, 0.5, 1.0, 2.0],
    "jitter": [False, True],
}
SWEEP_RUNS = 2
SWEEP_SEED = 100


def sweep_row(value, geometry: dict, splats: float) -> dict:
    """One sweep row: the setting's value and the mean geometry scores, flattened to numbers."""
    m = geometry["mean"]
    return {
        "value": value,
        "holes": m["holes"],
        "extra": m["extra"],
        "depth_voxels": m["depth_voxels"]["mean"],
        "normal_degrees": m["normal_degrees"]["mean"],
        "albedo_delta_e2000": m["albedo_delta_e2000"]["mean"],
        "splats": splats,
    }


def splat_sweeps(
    scene: Scene,
    points: SplatScene,
    reference: ReferenceSet,
    settings: ScoreSettings = ScoreSettings(),
    on_progress: Progress = silent,
) -> dict:
    """{setting: rows} of ``scene``'s points against the reference's AOV planes, over ``settings.crop`` like the
    comparison; ``on_progress(task, done, total)`` after each value."""
    box = settings.crop
    planes = {k: crop(v, box) for k, v in reference.channels().items()}
    out, done = {}, 0
    for setting, values in SWEEPS.items():
        rows = []
        for value in values:
            frames = render_frames(
                scene, FrameSettings().replace(**{setting: value}), SWEEP_RUNS, SWEEP_SEED, 0, points
            )
            runs = [{k: crop(v, box) for k, v in r.items()} for r in frames.channels()]
            splats = float(np.mean([gb.stats["splats"] for gb in frames.runs]))
            rows.append(sweep_row(value, score_geometry(runs, planes, frames.meta["instance_voxel"]), splats))
            done += 1
            on_progress("sweeping splatter settings", done, step_count())
        out[setting] = rows
    return out


def step_count() -> int:
    return sum(len(v) for v in SWEEPS.values())
