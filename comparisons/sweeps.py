"""Sweeps of the splatter's settings: each setting of :data:`SWEEPS` varied alone from the defaults, every value
splatted :data:`SWEEP_RUNS` times (seeds 100, 101, …) and its geometry scored against the reference AOVs
(:mod:`comparisons.geometry`), so a report shows how LOD bias, keep rate and jitter move holes, extra pixels and the
depth, normal and albedo errors, next to the number of splats they cost.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from realtime.gbuffer import channels
from realtime.runs import instance_voxels, render_runs
from realtime.splat import SplatScene, SplatSettings
from shared_scene.scene import Scene

from .geometry import score_geometry
from .metrics import crop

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
    scene: Scene, points: SplatScene, reference: dict, box=None, on_step: Callable[[], None] | None = None
) -> dict:
    """{setting: rows} of ``scene``'s points against the reference's AOV planes (cropped to ``box`` like the
    runs); ``on_step`` after each value."""
    reference = {k: crop(v, box) for k, v in reference.items()}
    voxel = instance_voxels(scene, points)
    out = {}
    for setting, values in SWEEPS.items():
        rows = []
        for value in values:
            settings = dataclasses.replace(SplatSettings(), **{setting: value})
            gbuffers = render_runs(points, scene, settings, SWEEP_SEED, SWEEP_RUNS, 0)
            runs = [{k: crop(v, box) for k, v in channels(gb).items()} for gb in gbuffers]
            splats = float(np.mean([gb.stats["splats"] for gb in gbuffers]))
            rows.append(sweep_row(value, score_geometry(runs, reference, voxel), splats))
            if on_step is not None:
                on_step()
        out[setting] = rows
    return out


def step_count() -> int:
    return sum(len(v) for v in SWEEPS.values())
