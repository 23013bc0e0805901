"""The pipeline: the stages composed into what a user runs, over values, with the reference cache.

Each function takes a :class:`shared_scene.Scene` and the stage settings (:class:`realtime.FrameSettings`,
:class:`offline.ReferenceSettings`, :class:`comparisons.ScoreSettings`), writes its outputs (never over existing
files without ``overwrite``; every target is checked before any work starts) and returns what it made. It reports
what it does through ``listen(event)``, one of the records of :mod:`claybench.events`, so that only the CLI knows how
to show it (:mod:`claybench.console`); the default listener ignores everything.
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import drjit as dr

from comparisons import ScoreSettings, score
from comparisons.io import OUTPUTS as SCORE_OUTPUTS
from comparisons.io import write_scores
from comparisons.shadows import shadow_scores
from offline import ReferenceSet, ReferenceSettings, render_reference
from offline.io import OUTPUTS as REFERENCE_OUTPUTS
from offline.io import is_complete, read_reference, write_reference
from offline.reference_cache import reference_folder
from offline.support import require_supported
from realtime import Frames, FrameSettings, build_points, render_frames
from realtime.io import outputs as frame_outputs
from realtime.io import write_frames
from realtime.points import build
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


@dataclass(frozen=True)
class Limits:
    """What a job may cost before it is refused: hours of ground-truth rendering (estimated from a pilot pass) and
    bytes of memory (None: the memory available now)."""

    max_hours: float | None = 8.0
    memory_bytes: int | None = None


def _progress(listen: Listener):
    return lambda task, done, total: listen(Progressed(task, done, total))


def scene_points(scene: Scene, listen: Listener = ignore, memory_limit: int | None = None) -> SplatScene:
    """Every model's LOD point clouds, packed for the splatter; refused first when their estimated memory exceeds
    ``memory_limit`` (default: the memory available)."""
    blocks = sum(estimated_blocks(m, round(m.sampled_resolution())) for m in scene.models)
    require_memory(
        "building the point clouds", blocks * POINTS_BYTES_PER_BLOCK, memory_limit, "lower the models' resolution"
    )
    listen(Progressed("building points", 0, 1))
    start = time.perf_counter()
    models = build_points(scene)
    dr.sync_thread()
    listen(Progressed("building points", 1, 1))
    listen(PointsBuilt(models, time.perf_counter() - start))
    return SplatScene.of(models)


def realtime_frames(
    scene: Scene,
    out_dir: Path,
    settings: FrameSettings = FrameSettings(),
    runs: int = 1,
    seed: int = 0,
    frame: int = 0,
    points: SplatScene | None = None,
    overwrite: bool = False,
    limits: Limits = Limits(),
    listen: Listener = ignore,
    folder: Path = Path("."),
) -> tuple[Frames, SplatScene]:
    """``runs`` runs of ``frame`` written to ``out_dir`` (:mod:`realtime.io`), timed: a first call (kernel
    compilation included), then the runs. The points are built unless given; returns them for the next frame.
    ``folder`` holds the scene's sidecars (an environment map)."""
    check_targets([Path(out_dir) / name for name in frame_outputs(runs)], overwrite)
    if points is None:
        points = scene_points(scene.at(frame * settings.frame_dt), listen, limits.memory_bytes)
    start = time.perf_counter()
    render_frames(scene, settings, 1, seed, frame, points, folder)
    first = time.perf_counter() - start
    start = time.perf_counter()
    frames = render_frames(scene, settings, runs, seed, frame, points, folder)
    again = (time.perf_counter() - start) / runs
    listen(FramesRendered(frames, first * 1e3, again * 1e3))
    listen(Wrote(write_frames(frames, out_dir, overwrite)))
    return frames, points


def ground_truth(
    scene: Scene,
    out_dir: Path,
    settings: ReferenceSettings = ReferenceSettings(),
    folder: Path = Path("."),
    source: str = "scene",
    overwrite: bool = False,
    limits: Limits = Limits(),
    listen: Listener = ignore,
    executor=None,
) -> ReferenceSet:
    """The reference set of ``scene`` (``source`` names it in errors, ``folder`` holds its sidecars), written to
    ``out_dir`` (:mod:`offline.io`), which becomes its ``source``; refused before its first pass beyond ``limits``;
    its seeds spread over the ``executor``'s workers when given (:class:`shared_scene.executors.Executor`)."""
    check_targets([Path(out_dir) / name for name in REFERENCE_OUTPUTS], overwrite)
    reference = render_reference(
        scene, settings, folder, source, _progress(listen), lambda plan: listen(ReferencePlanned(plan)),
        limits.max_hours, limits.memory_bytes, executor,
    )  # fmt: skip
    written = write_reference(reference, out_dir, overwrite)
    reference = dataclasses.replace(reference, source=str(out_dir))
    listen(ReferenceRendered(reference))
    listen(Wrote(written))
    return reference


def cached_reference(
    scene: Scene,
    settings: ReferenceSettings = ReferenceSettings(),
    folder: Path = Path("."),
    source: str = "scene",
    limits: Limits = Limits(),
    listen: Listener = ignore,
    executor=None,
) -> ReferenceSet:
    """The reference set of ``scene`` under ``settings`` from the cache (:mod:`offline.reference_cache`), rendered
    into it first when absent or damaged (a warning says so), its seeds on the ``executor``'s workers when given."""
    require_supported(scene.at(settings.time), folder, source)
    cached = reference_folder(scene, settings, folder)
    if is_complete(cached):
        try:
            reference = read_reference(cached)
        except ClaybenchError as exc:
            warnings.warn(f"damaged cache entry: {exc}; rendering it again", ClaybenchWarning, stacklevel=2)
        else:
            listen(ReferenceCached(cached))
            return reference
    return ground_truth(
        scene, cached, settings, folder, source, overwrite=True, limits=limits, listen=listen, executor=executor
    )


def compare(
    frames: Frames,
    reference: ReferenceSet,
    out_dir: Path,
    settings: ScoreSettings = ScoreSettings(),
    sweep: tuple[Scene, SplatScene] | None = None,
    overwrite: bool = False,
    listen: Listener = ignore,
    scene: Scene | None = None,
) -> Path:
    """Score ``frames`` against ``reference`` and write the outputs (:mod:`comparisons.io`), with the splatter
    sweeps of ``sweep`` = (scene, points) and the shadow scores against the exact field of ``scene`` (the frames'
    own, :mod:`comparisons.shadows`) when given; returns the report's path."""
    check_targets([Path(out_dir) / name for name in SCORE_OUTPUTS], overwrite)
    scores = score(frames, reference, settings)
    if scene is not None:
        scores = dataclasses.replace(scores, shadows=shadow_scores(frames, scene))
    sweeps = {} if sweep is None else frame_sweeps(*sweep, reference, settings, _progress(listen))
    listen(Scored(scores))
    written = write_scores(scores, out_dir, overwrite, [sweeps_appendix(sweeps)])
    listen(Wrote(written))
    return written[1]


def score_scene(
    scene: Scene,
    out_dir: Path,
    runs: int = 4,
    reference: ReferenceSettings = ReferenceSettings(),
    frame: FrameSettings = FrameSettings(),
    scoring: ScoreSettings = ScoreSettings(),
    sweep: bool = True,
    folder: Path = Path("."),
    source: str = "scene",
    overwrite: bool = False,
    limits: Limits = Limits(),
    listen: Listener = ignore,
) -> Path:
    """End to end: ``runs`` realtime runs at ``reference.scale`` × the camera's resolution (their AO rays reaching
    the reference's AO distance), the cached ground truth, the comparison (with the sweeps when ``sweep``); returns
    the report's path."""
    out_dir = Path(out_dir)
    targets = [out_dir / n for n in SCORE_OUTPUTS] + [out_dir / "realtime" / n for n in frame_outputs(runs)]
    check_targets(targets, overwrite)
    view = scene.scaled(reference.scale)
    listen(Section("realtime"))
    frame = frame.replace(ao_distance=reference.ao_distance)
    frames, points = realtime_frames(
        view, out_dir / "realtime", frame, runs, overwrite=overwrite, limits=limits, listen=listen, folder=folder
    )
    listen(Section("ground truth"))
    ref = cached_reference(scene, reference, folder, source, limits, listen)
    listen(Section("compare"))
    return compare(frames, ref, out_dir, scoring, (view, points) if sweep else None, overwrite, listen, scene=view)


def evaluator_rows(
    scene: Scene,
    names: list[str] | None = None,
    resolution: int | None = None,
    limits: Limits = Limits(),
    listen: Listener = ignore,
) -> list[dict]:
    """Evaluate the named models (all by default) and build their points: one row of the seed's stats per model;
    each refused first when its estimated memory exceeds ``limits``."""
    models = [m for m in scene.models if names is None or m.name in names]
    models = [m if resolution is None else m.at_resolution(resolution) for m in models]
    rows = []
    for i, m in enumerate(models):
        blocks = estimated_blocks(m, round(m.sampled_resolution()))
        what = f"evaluating model {m.name!r}"
        require_memory(what, blocks * POINTS_BYTES_PER_BLOCK, limits.memory_bytes, "lower --resolution")
        listen(Progressed("evaluating", i, len(models)))
        field, stats = evaluate(m)
        cloud, _ = build(field)
        stats.ClusterCount, stats.BrickCount = cloud.cluster_total, cloud.brick_count
        rows.append({"Model": m.name, **stats.row()})
    listen(Progressed("evaluating", len(models), len(models)))
    return rows


def slice_targets(scene: Scene, out_dir: Path) -> list[Path]:
    return [Path(out_dir) / f"slice_{m.name}_{plane}.png" for m in scene.models for plane in PLANES]


def field_slices(scene: Scene, out_dir: Path, listen: Listener = ignore) -> None:
    """PNG slices of every model's field through its centre, one per plane of :data:`shared_scene.slices.PLANES`."""
    done = 0
    for model in scene.models:
        start = time.perf_counter()
        table = EditTable.of(model.edits)
        for plane in PLANES:
            listen(Progressed("field slices", done, len(scene.models) * len(PLANES)))
            target = Path(out_dir) / f"slice_{model.name}_{plane}.png"
            write_png(target, slice_image(field_slice(table, model, plane), model.voxel_pitch()))
            done += 1
        listen(Progressed("field slices", done, len(scene.models) * len(PLANES)))
        listen(SlicesWritten(model.name, len(PLANES), time.perf_counter() - start, Path(out_dir)))
