"""The pipeline: the stages composed into what a user runs, over values, with the reference cache.

Each function takes a :class:`shared_scene.Scene`, the :class:`~claybench.jobs.Job` (where the scene came from, where
its outputs go, its limits and listener) and the command's own record (:mod:`claybench.jobs`), writes its outputs
(never over existing files without ``job.overwrite``; every target is checked before any work starts) and returns
what it made. It reports what it does through ``job.listen(event)``, one of the records of :mod:`claybench.events`,
so that only the CLI knows how to show it (:mod:`claybench.console`); the default listener ignores everything.
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from pathlib import Path

import drjit as dr

from comparisons import Scores, ScoreSettings, score
from comparisons.geometry_paths import OUTPUTS as GEOMETRY_OUTPUTS
from comparisons.geometry_paths import path_row, verdict
from comparisons.geometry_paths import write as write_geometry_paths
from comparisons.io import OUTPUTS as SCORE_OUTPUTS
from comparisons.io import write_scores
from comparisons.pairing import scored_against
from comparisons.shadows import shadow_scores
from offline import ReferenceSet, render_reference
from offline.io import OUTPUTS as REFERENCE_OUTPUTS
from offline.io import is_complete, read_reference, write_reference
from offline.reference_cache import reference_folder
from offline.support import require_supported
from realtime import Frames, build_points, render_frames
from realtime.bricks.atlas import BRICK_BYTES
from realtime.io import outputs as frame_outputs
from realtime.io import write_frames
from realtime.memory import frame_bytes
from realtime.points import build
from realtime.scatter_rate import c_milliseconds
from realtime.settings import GEOMETRIES
from realtime.splat import SplatScene
from shared_scene import Scene
from shared_scene.errors import ClaybenchError, ClaybenchWarning
from shared_scene.field import EditTable, evaluate
from shared_scene.field.sizing import POINTS_BYTES_PER_BLOCK, estimated_blocks, require_memory
from shared_scene.files import check_targets
from shared_scene.imageio import write_png
from shared_scene.slices import PLANES, field_slice, slice_image
from tuning.sweep_report import sweeps_appendix
from tuning.sweeps import frame_sweeps

from .events import (
    FramesRendered,
    GeometryCompared,
    Listener,
    PointsBuilt,
    Progressed,
    ReferenceCached,
    ReferencePlanned,
    ReferenceRendered,
    Scored,
    Section,
    SlicesWritten,
    Wrote,
    ignore,
)
from .jobs import FrameJob, Job, ScoreJob, TruthJob


def _progress(listen: Listener):
    return lambda task, done, total: listen(Progressed(task, done, total))


def require_drawing_memory(
    scene: Scene, pixel_bytes: int, memory_limit: int | None, what: str, copies: int = 1, bricks: bool = False
) -> None:
    """Refused (:func:`shared_scene.field.sizing.require_memory`, the estimate in its message) when ``copies`` of
    the point clouds of ``scene``'s models (their band blocks at the models' resolutions, estimated from coarse
    evaluations; one per process that builds them), with ``bricks`` a brick per block too
    (:data:`realtime.bricks.atlas.BRICK_BYTES`), and ``pixel_bytes`` of drawing (:mod:`realtime.memory`) exceed
    ``memory_limit`` (default: the memory available)."""
    blocks = sum(estimated_blocks(m, round(m.sampled_resolution())) for m in scene.models)
    advice = "lower the models' resolution" + (" or the camera's (--scale)" if pixel_bytes else "")
    per_block = POINTS_BYTES_PER_BLOCK + (BRICK_BYTES if bricks else 0)
    require_memory(what, copies * blocks * per_block + pixel_bytes, memory_limit, advice)


def scene_points(
    scene: Scene,
    listen: Listener = ignore,
    memory_limit: int | None = None,
    pixel_bytes: int = 0,
    bricks: bool = False,
) -> SplatScene:
    """Every model's LOD point clouds, packed for the splatter, and with ``bricks`` their bricks
    (:mod:`realtime.bricks`); refused first when their estimated memory and ``pixel_bytes`` of drawing exceed
    ``memory_limit`` (default: the memory available)."""
    w, h = scene.camera.resolution
    what = f"building the point clouds and drawing {w}x{h}" if pixel_bytes else "building the point clouds"
    require_drawing_memory(scene, pixel_bytes, memory_limit, what, bricks=bricks)
    listen(Progressed("building points", 0, 1))
    start = time.perf_counter()
    models = build_points(scene, bricks)
    dr.sync_thread()
    listen(Progressed("building points", 1, 1))
    listen(PointsBuilt(models, time.perf_counter() - start))
    return SplatScene.of(models)


def realtime_frames(
    scene: Scene, job: Job, frame: FrameJob = FrameJob(), points: SplatScene | None = None
) -> tuple[Frames, SplatScene]:
    """``frame.runs`` runs of ``frame.frame`` written to ``job.out_dir`` (:mod:`realtime.io`), timed: a first call
    (kernel compilation included), then the runs. The points are built unless given; returns them for the next
    frame."""
    check_targets(job.targets(frame_outputs(frame.runs)), job.overwrite)
    settings = frame.settings
    if points is None:
        w, h = scene.camera.resolution
        drawing = frame_bytes(w * h, frame.runs)
        instant = scene.at(frame.frame * settings.frame_dt)
        bricks = settings.geometry == "bricks"
        points = scene_points(instant, job.listen, job.limits.memory_bytes, drawing, bricks)
    start = time.perf_counter()
    render_frames(scene, settings, 1, frame.seed, frame.frame, points, job.folder)
    first = time.perf_counter() - start
    start = time.perf_counter()
    frames = render_frames(scene, settings, frame.runs, frame.seed, frame.frame, points, job.folder)
    again = (time.perf_counter() - start) / frame.runs
    job.listen(FramesRendered(frames, first * 1e3, again * 1e3))
    job.listen(Wrote(write_frames(frames, job.out_dir, job.overwrite)))
    return frames, points


def ground_truth(scene: Scene, job: Job, truth: TruthJob = TruthJob()) -> ReferenceSet:
    """The reference set of ``scene`` written to ``job.out_dir`` (:mod:`offline.io`), which becomes its ``source``;
    refused before its first pass beyond ``job.limits``."""
    check_targets(job.targets(REFERENCE_OUTPUTS), job.overwrite)
    listen, limits = job.listen, job.limits
    reference = render_reference(
        scene, truth.settings, job.folder, job.source, _progress(listen),
        lambda plan: listen(ReferencePlanned(plan)), limits.max_hours, limits.memory_bytes, truth.executor,
    )  # fmt: skip
    written = write_reference(reference, job.out_dir, job.overwrite)
    reference = dataclasses.replace(reference, source=str(job.out_dir))
    listen(ReferenceRendered(reference))
    listen(Wrote(written))
    return reference


def cached_reference(scene: Scene, job: Job = Job(), truth: TruthJob = TruthJob()) -> ReferenceSet:
    """The reference set of ``scene`` under ``truth`` from the cache (:mod:`offline.reference_cache`), rendered into
    it first when absent or damaged (a warning says so); ``job.out_dir`` is not used."""
    require_supported(scene.at(truth.settings.time), job.folder, job.source)
    cached = reference_folder(scene, truth.settings, job.folder)
    if is_complete(cached):
        try:
            reference = read_reference(cached)
        except ClaybenchError as exc:
            warnings.warn(f"damaged cache entry: {exc}; rendering it again", ClaybenchWarning, stacklevel=2)
        else:
            job.listen(ReferenceCached(cached))
            return reference
    return ground_truth(scene, job.into(cached, overwrite=True), truth)


def frame_references(scene: Scene, job: Job, truth: TruthJob, frames: int, frame_dt: float) -> list[ReferenceSet]:
    """The cached ground truth (:func:`cached_reference`) of the instant of each of ``frames`` frames ``frame_dt``
    apart (of instant 0 for every frame of a scene that does not move), every instant at the one-bounce count of the
    first (chosen by its pilot where not given), so their noise is alike."""
    out, held, settings = [], {}, truth.settings
    for f in range(frames):
        t = f * frame_dt if scene.animated else 0.0
        if t not in held:
            held[t] = cached_reference(scene, job, dataclasses.replace(truth, settings=settings.replace(time=t)))
            settings = settings.replace(one_bounce_spp=held[t].settings.one_bounce_spp)  # the first's, for all
        out.append(held[t])
        job.listen(Progressed("ground truth per frame", f + 1, frames))
    return out


def compare(
    frames: Frames,
    reference: ReferenceSet,
    job: Job,
    settings: ScoreSettings = ScoreSettings(),
    sweep: tuple[Scene, SplatScene] | None = None,
    scene: Scene | None = None,
) -> Path:
    """Score ``frames`` against ``reference`` and write the outputs to ``job.out_dir`` (:mod:`comparisons.io`), with
    the splatter sweeps of ``sweep`` = (scene, points) and the shadow scores against the exact field of ``scene``
    (the frames' own, :mod:`comparisons.shadows`) when given; returns the report's path."""
    return scored(frames, reference, job, settings, sweep, scene)[1]


def scored(
    frames: Frames,
    reference: ReferenceSet,
    job: Job,
    settings: ScoreSettings = ScoreSettings(),
    sweep: tuple[Scene, SplatScene] | None = None,
    scene: Scene | None = None,
) -> tuple[Scores, Path]:
    """:func:`compare`, returning the scores too."""
    check_targets(job.targets(SCORE_OUTPUTS), job.overwrite)
    scores = score(frames, reference, settings)
    if scene is not None:
        scores = dataclasses.replace(scores, shadows=shadow_scores(frames, scene))
    sweeps = {} if sweep is None else frame_sweeps(*sweep, reference, settings, _progress(job.listen))
    job.listen(Scored(scores))
    written = write_scores(scores, job.out_dir, job.overwrite, [sweeps_appendix(sweeps)])
    job.listen(Wrote(written))
    return scores, written[1]


def score_scene(scene: Scene, job: Job, own: ScoreJob = ScoreJob()) -> Path:
    """End to end: refused first when the ground truth cannot render ``scene`` (:mod:`offline.support`); then
    ``own.runs`` realtime runs at ``own.reference.scale`` × the camera's resolution, scored against the reference
    (:func:`comparisons.pairing.scored_against`), the cached ground truth, the comparison (with the sweeps when
    ``own.sweep``); returns the report's path."""
    realtime = job.into(job.out_dir / "realtime")
    check_targets(job.targets(SCORE_OUTPUTS) + realtime.targets(frame_outputs(own.runs)), job.overwrite)
    require_supported(scene.at(own.reference.time), job.folder, job.source)
    view = scene.scaled(own.reference.scale)
    job.listen(Section("realtime"))
    frame = FrameJob(scored_against(own.frame, own.reference), own.runs)
    frames, points = realtime_frames(view, realtime, frame)
    job.listen(Section("ground truth"))
    reference = cached_reference(scene, job, TruthJob(own.reference))
    job.listen(Section("compare"))
    return compare(frames, reference, job, own.scoring, (view, points) if own.sweep else None, scene=view)


def compare_geometry(scene: Scene, job: Job, own: ScoreJob = ScoreJob()) -> Path:
    """Both geometry paths (:data:`realtime.settings.GEOMETRIES`) on ``scene``, each scored as :func:`score_scene`
    scores one (its realtime frames and scores in ``job.out_dir / path``), from one build of the points and bricks
    and against one cached reference; then the side-by-side table (:mod:`comparisons.geometry_paths`, C measured in
    this run) in ``job.out_dir``; returns its page's path."""
    loose = [m.name for m in scene.models if m.style is not None]
    if loose:
        raise ClaybenchError(
            f"{job.source}: models.style: model {loose[0]!r} is loose, and the brick engine draws surfaces: "
            "compare-geometry compares tight models"
        )
    paths = {g: job.into(job.out_dir / g) for g in GEOMETRIES}
    targets = job.targets(GEOMETRY_OUTPUTS)
    for sub in paths.values():
        targets += sub.targets(SCORE_OUTPUTS) + sub.into(sub.out_dir / "realtime").targets(frame_outputs(own.runs))
    check_targets(targets, job.overwrite)
    require_supported(scene.at(own.reference.time), job.folder, job.source)
    view = scene.scaled(own.reference.scale)
    settings = scored_against(own.frame, own.reference)
    w, h = view.camera.resolution
    points = scene_points(view.at(0.0), job.listen, job.limits.memory_bytes, frame_bytes(w * h, own.runs), True)
    c_ms = c_milliseconds()
    frames = {}
    for geometry, sub in paths.items():
        job.listen(Section(f"realtime: {geometry}"))
        frame = FrameJob(settings.replace(geometry=geometry), own.runs)
        frames[geometry], _ = realtime_frames(view, sub.into(sub.out_dir / "realtime"), frame, points)
    job.listen(Section("ground truth"))
    reference = cached_reference(scene, job, TruthJob(own.reference))
    rows = []
    for geometry, sub in paths.items():
        job.listen(Section(f"compare: {geometry}"))
        scores, _ = scored(frames[geometry], reference, sub, own.scoring, scene=view)
        rows.append(path_row(geometry, scores, frames[geometry].meta["timing_ms"], c_ms))
    job.listen(GeometryCompared(rows, verdict(rows)))
    written = write_geometry_paths(rows, str(job.source), job.out_dir, job.overwrite)
    job.listen(Wrote(written))
    return written[1]


def evaluator_rows(
    scene: Scene, job: Job = Job(), names: list[str] | None = None, resolution: int | None = None
) -> list[dict]:
    """Evaluate the named models (all by default) and build their points: one row of the seed's stats per model;
    each refused first when its estimated memory exceeds ``job.limits``."""
    models = [m for m in scene.models if names is None or m.name in names]
    models = [m if resolution is None else m.at_resolution(resolution) for m in models]
    rows = []
    for i, m in enumerate(models):
        blocks = estimated_blocks(m, round(m.sampled_resolution()))
        what = f"evaluating model {m.name!r}"
        require_memory(what, blocks * POINTS_BYTES_PER_BLOCK, job.limits.memory_bytes, "lower --resolution")
        job.listen(Progressed("evaluating", i, len(models)))
        field, stats = evaluate(m)
        cloud, _ = build(field)
        stats.ClusterCount, stats.BrickCount = cloud.cluster_total, cloud.brick_count
        rows.append({"Model": m.name, **stats.row()})
    job.listen(Progressed("evaluating", len(models), len(models)))
    return rows


def slice_targets(scene: Scene, out_dir: Path) -> list[Path]:
    return [Path(out_dir) / f"slice_{m.name}_{plane}.png" for m in scene.models for plane in PLANES]


def field_slices(scene: Scene, job: Job) -> None:
    """PNG slices of every model's field through its centre, one per plane of :data:`shared_scene.slices.PLANES`,
    into ``job.out_dir``."""
    done, total = 0, len(scene.models) * len(PLANES)
    for model in scene.models:
        start = time.perf_counter()
        table = EditTable.of(model.edits)
        for plane in PLANES:
            job.listen(Progressed("field slices", done, total))
            target = job.out_dir / f"slice_{model.name}_{plane}.png"
            write_png(target, slice_image(field_slice(table, model, plane), model.voxel_pitch()))
            done += 1
        job.listen(Progressed("field slices", done, total))
        job.listen(SlicesWritten(model.name, len(PLANES), time.perf_counter() - start, job.out_dir))
