"""Sweeps of the frame's settings, each varied alone from the defaults, every value rendered :data:`SWEEP_RUNS`
times (:data:`LIGHT_SWEEP_RUNS` for the light estimators, whose bias must be told from their noise; seeds 100,
101, …):

- the splatter's (:data:`SWEEPS`), scored on geometry against the reference AOVs
  (:func:`comparisons.geometry.score_geometry`): how LOD bias, keep rate and jitter move holes, extra pixels and
  the depth, normal and albedo errors, next to the number of splats they cost;
- the stochastic light estimators' (:data:`LIGHT_SWEEPS`: in fog the equi-angular samples per pixel; the AO rays
  per pixel; what the AO rays march, z-buffer and cascades, cascades only, z-buffer only), scored on their stage
  against the reference's (:func:`comparisons.radiance.score_radiance`, :func:`comparisons.ao.score_ao`): bias²
  and noise apart, next to the median milliseconds of the stages they cost, the curves the tuning searches.
"""

from __future__ import annotations

import numpy as np

from comparisons.ao import score_ao
from comparisons.geometry import score_geometry
from comparisons.metrics import crop
from comparisons.pairing import scored_against
from comparisons.radiance import score_radiance
from comparisons.score import ScoreSettings
from offline.reference import ReferenceSet
from realtime.frame import stage_ms
from realtime.frames import render_frames
from realtime.settings import FrameSettings
from realtime.splat import SplatScene
from shared_scene.layers import AO, ENVIRONMENT, FOG, direct
from shared_scene.progress import Progress, silent
from shared_scene.scene import Scene

SWEEPS = {
    "lod_bias": [-1.0, -0.5, 0.0, 0.5, 1.0, 2.0],
    "keep": [0.25, 0.5, 1.0, 2.0],
    "jitter": [False, True],
}
LIGHT_SWEEPS = {  # setting: (the layer it moves, the frame stages whose time it costs, its values)
    "fog_samples": (FOG, (FOG,), [1, 2, 4]),
    "ao_rays": (AO, (AO, direct(ENVIRONMENT)), [1, 2, 4, 8]),
    "ao_trace": (AO, ("ao.voxels", AO), ["both", "cascades", "zbuffer"]),  # cascades on, only, off
}
SWEEP_RUNS = 2
LIGHT_SWEEP_RUNS = 4  # the first run of a value compiles its kernels: its milliseconds are left out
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


def sweep_runs(scene: Scene, points: SplatScene, base: FrameSettings, setting: str, value, box, runs=SWEEP_RUNS):
    """``runs`` frames at ``base`` with ``setting`` = ``value``, and their planes over ``box``."""
    frames = render_frames(scene, base.replace(**{setting: value}), runs, SWEEP_SEED, 0, points)
    return frames, [{k: crop(v, box) for k, v in r.items()} for r in frames.channels()]


def frame_sweeps(
    scene: Scene,
    points: SplatScene,
    reference: ReferenceSet,
    settings: ScoreSettings = ScoreSettings(),
    on_progress: Progress = silent,
) -> dict:
    """{setting: rows} of every sweep, the splatter's and the light estimators', from the default settings (with the
    reference's AO distance) against the reference's planes over ``settings.crop`` like the comparison;
    ``on_progress(task, done, total)`` after each value."""
    box = settings.crop
    planes = {k: crop(v, box) for k, v in reference.channels().items()}
    base = scored_against(FrameSettings(), reference.settings)
    return {
        **splat_sweeps(scene, points, base, planes, box, on_progress),
        **light_sweeps(scene, points, base, planes, reference.settings.seeds, box, on_progress),
    }


def splat_sweeps(scene: Scene, points: SplatScene, base, planes: dict, box, on_progress: Progress) -> dict:
    """{setting: rows} of the :data:`SWEEPS`, each row :func:`sweep_row` of the geometry against ``planes``."""
    out, done = {}, 0
    for setting, values in SWEEPS.items():
        rows = []
        for value in values:
            frames, runs = sweep_runs(scene, points, base, setting, value, box)
            splats = float(np.mean([gb.stats["splats"] for gb in frames.runs]))
            rows.append(sweep_row(value, score_geometry(runs, planes, frames.meta["instance_voxel"]), splats))
            done += 1
            on_progress("sweeping splatter settings", done, step_count())
        out[setting] = rows
    return out


def light_sweeps(scene: Scene, points: SplatScene, base, planes: dict, seeds: int, box, on_progress: Progress) -> dict:
    """{setting: rows} of the :data:`LIGHT_SWEEPS` whose stage ``planes`` (a reference over ``seeds`` seeds) hold,
    each row the value, the stage's bias² and noise (:func:`comparisons.decompose.decompose` over the runs), for the
    AO sweeps the sky light's too (``sky_bias2``, ``sky_noise``: ``direct.environment``), and the median ms of the
    stages it costs over the runs after the first (which compiles)."""
    out = {}
    for setting, (stage, timed, values) in LIGHT_SWEEPS.items():
        if stage not in planes and f"{stage}.R" not in planes:
            continue
        rows = []
        for i, value in enumerate(values):
            frames, runs = sweep_runs(scene, points, base, setting, value, box, LIGHT_SWEEP_RUNS)
            scores = {**score_radiance(runs, planes, seeds), AO: score_ao(runs, planes, seeds)}
            parts = scores[stage]["decomposition"]
            ms = float(np.median([stage_ms(t, timed, scene) for t in frames.meta["timing_ms"][1:]]))
            row = {"value": value, "bias2": parts["bias2"], "noise": parts["noise"], "ms": ms}
            if stage == AO and direct(ENVIRONMENT) in scores:
                sky = scores[direct(ENVIRONMENT)]["decomposition"]
                row.update(sky_bias2=sky["bias2"], sky_noise=sky["noise"])
            rows.append(row)
            on_progress(f"sweeping {setting}", i + 1, len(values))
        out[setting] = rows
    return out


def step_count() -> int:
    return sum(len(v) for v in SWEEPS.values())
