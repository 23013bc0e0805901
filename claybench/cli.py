"""The ``claybench`` command line: parse (:mod:`claybench.arguments`), call the pipeline (:mod:`claybench.pipeline`),
print (:mod:`claybench.console`). Errors exit with code 2, no traceback."""

from __future__ import annotations

import functools
import json
import sys
import warnings
from pathlib import Path

import typer
from rich.console import Console

from shared_scene import ClaybenchError, Scene, builtin, save
from shared_scene.backend import BackendUnavailable
from shared_scene.files import atomic_write, check_targets
from shared_scene.summary import builtin_summary, scene_summary

from . import arguments as a
from .console import Listener, builtins_table, eval_table, models_table, scene_table

app = typer.Typer(add_completion=False, no_args_is_help=True, help=__doc__)
# Tables are wide: outside a terminal (pipes, CI logs) print them at 160 columns rather than rich's 80.
out = Console(width=None if sys.stdout.isatty() else 160)
err = Console(stderr=True)
listen = Listener(out, err)

DEBUG = {"on": False}  # --debug: let a bug's traceback through


@app.callback()
def options(debug: bool = typer.Option(False, "--debug", help="Show the traceback of an internal error.")):
    """claybench: Dreams-style realtime SDF rendering in Dr.Jit, scored against Mitsuba 3 ground truth."""
    DEBUG["on"] = debug


def show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    err.print(f"[yellow]warning:[/] {message}", markup=True, highlight=False, soft_wrap=True)


def reports_errors(command):
    """The one error boundary: claybench's own errors and the system's (a file that cannot be read or written) are one
    message on stderr and exit code 2; anything else is a bug, one line and exit code 1 (its traceback with
    ``--debug``). Warnings print on one line."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            with warnings.catch_warnings():
                warnings.showwarning = show_warning
                return command(*args, **kwargs)
        except (ClaybenchError, BackendUnavailable, OSError) as exc:
            listen.clear()
            message = f"{exc.filename}: {exc.strerror}" if isinstance(exc, OSError) and exc.filename else str(exc)
            err.print(f"[bold red]error:[/] {message}", markup=True, highlight=False, soft_wrap=True)
            raise typer.Exit(2) from None
        except Exception as exc:
            listen.clear()
            if DEBUG["on"]:
                raise
            err.print(
                f"[bold red]internal error[/] (a bug in claybench): {type(exc).__name__}: {exc}; "
                "run again with --debug for the traceback",
                markup=True, highlight=False, soft_wrap=True,
            )  # fmt: skip
            raise typer.Exit(1) from None

    return wrapper


def command(title: str | None = None, /, **params):
    """A command of the app (named ``title``, else after the function) over ``params``
    (:func:`claybench.arguments.takes`), inside the error boundary."""
    return lambda function: app.command(title)(reports_errors(a.takes(**params)(function)))


def report(path: Path, label: str = "report") -> None:
    out.print(f"[bold]{label}:[/] {Path(path).resolve()}")


@command(file=a.FILE)
def validate(o: a.Options) -> None:
    """Check a scene file (and its sidecars) against the format, and that the ground truth can render it; exit code
    2 names the file and field."""
    from offline.support import require_supported

    scene, folder = a.open_scene(o.file)
    require_supported(scene, folder, o.file)
    counts = f"{len(scene.models)} models, {scene.edit_count():,} edits, {len(scene.instances)} instances"
    out.print(f"{o.file}: valid ({counts})")


@command(file=a.FILE, json_=a.JSON)
def info(o: a.Options) -> None:
    """Summarize a scene: models, instances, camera, lights, environment, fog."""
    scene, _ = a.open_scene(o.file)
    summary = scene_summary(scene)
    if o.json_:
        print(json.dumps(summary, indent=1))
        return
    out.print(models_table(scene))
    out.print(scene_table(scene, summary))


@command()
def schema(o: a.Options) -> None:
    """Print the JSON Schema of the scene format (for editor completion)."""
    print(json.dumps(Scene.model_json_schema(), indent=1))


@command(json_=a.JSON)
def scenes(o: a.Options) -> None:
    """List the built-in scenes with their sizes."""
    rows = []
    for i, name in enumerate(builtin.names()):
        if not o.json_:
            listen.advance("building built-in scenes", i, len(builtin.names()))
        rows.append(builtin_summary(name))
    listen.clear()
    if o.json_:
        print(json.dumps(rows, indent=1))
        return
    out.print(builtins_table(rows))


@command(name=a.BUILTIN, out_json=a.OUT_JSON, overwrite=a.OVERWRITE)
def export(o: a.Options) -> None:
    """Write a built-in scene as an editable scene file (large edit lists in .npz sidecars beside it)."""
    if o.name not in builtin.BUILTINS:
        raise ClaybenchError(f"{o.name}: not a built-in scene ({', '.join(builtin.names())})")
    written = save(builtin.get(o.name), o.out_json, overwrite=o.overwrite)
    out.print("wrote " + ", ".join(str(p) for p in written))


@command(out_dir=a.out("out/demo"), overwrite=a.OVERWRITE)
def demo(o: a.Options) -> None:
    """The main jobs: on the default scene, PNG slices of its field, the evaluator, the realtime gbuffer, a small
    ground-truth preview (1/4 size, half-resolution meshes, 2 seeds x 16 spp) and the report against it; a short
    converging sequence scored frame by frame; a small tune with its Pareto. Prints each report's path."""
    from .demo import demo as run

    for path in run(a.job(o, listen)):
        report(path)


@command(
    "eval", file=a.FILE, model=a.MODEL, resolution=a.RESOLUTION, json_path=a.JSON_PATH,
    memory_limit=a.LIMITS["memory_limit"], overwrite=a.OVERWRITE,
)  # fmt: skip
def eval_(o: a.Options) -> None:
    """Run the hierarchical evaluator and print the seed's stats table."""
    from . import pipeline

    scene, _ = a.open_scene(o.file)
    if o.model is not None and o.model not in {m.name for m in scene.models}:
        raise ClaybenchError(f"{o.file}: no model {o.model!r} (models: {', '.join(m.name for m in scene.models)})")
    if o.json_path is not None:
        check_targets([o.json_path], o.overwrite)
    names = [o.model] if o.model else None
    rows = pipeline.evaluator_rows(scene, a.job(o, listen), names=names, resolution=o.resolution)
    listen.clear()
    out.print(eval_table(rows, title=f"evaluator: {o.file}"))
    if o.json_path is not None:
        atomic_write(o.json_path, lambda tmp: tmp.write_text(json.dumps(rows, indent=1) + "\n"))
        out.print(f"wrote {o.json_path}")


@command(
    file=a.FILE, spp=a.SPP, one_bounce_spp=a.ONE_BOUNCE_SPP, seeds=a.SEEDS, out_dir=a.out("out/gt"),
    max_depth=a.MAX_DEPTH, ao_distance=a.AO_DISTANCE,
    mesh_factor=a.MESH_FACTOR, scale=a.SCALE, frame_index=a.INSTANT, frame_dt=a.FRAME_DT, scheduler=a.SCHEDULER,
    **a.LIMITS, overwrite=a.OVERWRITE,
)  # fmt: skip
def gt(o: a.Options) -> None:
    """Render Mitsuba ground truth: radiance, AO and AOVs with per-pixel variance, as EXR plus PNG previews."""
    from offline import ReferenceSettings
    from shared_scene.executors import executor

    from . import pipeline
    from .jobs import TruthJob

    scene, folder = a.open_scene(o.file)
    settings = ReferenceSettings(
        spp=o.spp, one_bounce_spp=o.one_bounce_spp, seeds=o.seeds, max_depth=o.max_depth,
        ao_distance=o.ao_distance, mesh_factor=o.mesh_factor, scale=o.scale, time=o.frame_index * o.frame_dt,
    )  # fmt: skip
    runner = None if o.scheduler is None else executor(o.scheduler)
    try:
        pipeline.ground_truth(scene, a.job(o, listen, folder), TruthJob(settings=settings, executor=runner))
    finally:
        if runner is not None:
            runner.close()


@command(
    file=a.FILE, out_dir=a.out("out/frame"), seed=a.SEED, runs=a.runs(1, 1, "Independent runs (seeds) of the frame."),
    frame_index=a.FRAME_INDEX, **a.FRAME_FLAGS, scale=a.SCALE, settings_file=a.SETTINGS_FILE, set_=a.SET,
    memory_limit=a.LIMITS["memory_limit"], overwrite=a.OVERWRITE,
)  # fmt: skip
def frame(o: a.Options) -> None:
    """Build the LOD point clouds, splat and light the frame once per run, and write the gbuffers and light layers
    (EXR per run, PNG previews, frame.json)."""
    from . import pipeline
    from .jobs import FrameJob, frame_settings

    scene, folder = a.open_scene(o.file)
    settings = frame_settings(o.settings_file, o.given(*a.FRAME_FLAGS), o.set_ or [])
    own = FrameJob(settings=settings, runs=o.runs, seed=o.seed, frame=o.frame_index)
    pipeline.realtime_frames(scene.scaled(o.scale), a.job(o, listen, folder), own)


@command(
    realtime_dir=a.REALTIME_DIR, reference_dir=a.REFERENCE_DIR, out_dir=a.out("out/compare"), crop=a.CROP,
    overwrite=a.OVERWRITE,
)  # fmt: skip
def compare(o: a.Options) -> None:
    """Score a realtime frame against its ground truth: scores.json, report.html, errors.exr and heatmap PNGs."""
    from comparisons import ScoreSettings
    from offline.io import read_reference
    from realtime.io import read_frames

    from . import pipeline

    frames, reference = read_frames(o.realtime_dir), read_reference(o.reference_dir)
    pipeline.compare(frames, reference, a.job(o, listen), ScoreSettings(crop=a.parse_crop(o.crop)))


@command(
    file=a.FILE, out_dir=a.out("out/score"), runs=a.runs(4, 2, "Independent realtime runs (seeds)."), **a.TRUTH,
    sweep=a.SWEEP, crop=a.CROP, settings_file=a.SETTINGS_FILE, set_=a.SET, **a.LIMITS, overwrite=a.OVERWRITE,
)  # fmt: skip
def score(o: a.Options) -> None:
    """Realtime, then ground truth (cached), then compare, end to end; with the setting sweeps."""
    from comparisons import ScoreSettings

    from . import pipeline
    from .jobs import ScoreJob, frame_settings

    scene, folder = a.open_scene(o.file)
    own = ScoreJob(
        reference=a.reference_settings(o), frame=frame_settings(o.settings_file, assignments=o.set_ or []),
        scoring=ScoreSettings(crop=a.parse_crop(o.crop)), runs=o.runs, sweep=o.sweep,
    )  # fmt: skip
    pipeline.score_scene(scene, a.job(o, listen, folder), own)


@command(
    "compare-geometry", file=a.FILE, out_dir=a.out("out/geometry"),
    runs=a.runs(4, 2, "Independent realtime runs (seeds)."), **a.TRUTH, crop=a.CROP, settings_file=a.SETTINGS_FILE,
    set_=a.SET, **a.LIMITS, overwrite=a.OVERWRITE,
)  # fmt: skip
def compare_geometry(o: a.Options) -> None:
    """Both geometry paths, the point splatter and the brick engine, scored against one (cached) ground truth and
    timed: each path's report, and one table side by side (geometry_paths.html, geometry_paths.json)."""
    from comparisons import ScoreSettings

    from . import pipeline
    from .jobs import ScoreJob, frame_settings

    scene, folder = a.open_scene(o.file)
    own = ScoreJob(
        reference=a.reference_settings(o), frame=frame_settings(o.settings_file, assignments=o.set_ or []),
        scoring=ScoreSettings(crop=a.parse_crop(o.crop)), runs=o.runs, sweep=False,
    )  # fmt: skip
    report(pipeline.compare_geometry(scene, a.job(o, listen, folder), own))


@command(
    file=a.FILE, frames=a.SEQUENCE_FRAMES, out_dir=a.out("out/sequence"),
    runs=a.runs(1, 1, "Independent runs (seeds), each with its own history."), seed=a.SEED, modes=a.MODES,
    reference=a.REFERENCE, **a.TRUTH, settings_file=a.SETTINGS_FILE, set_=a.SET, **a.LIMITS, overwrite=a.OVERWRITE,
)  # fmt: skip
def sequence(o: a.Options) -> None:
    """Render frames 0 .. N-1 with TAA (one folder per mode: an EXR per run and frame, preview.mp4, sequence.json);
    with --reference, score them over time against per-frame ground truth (sequence_report.html)."""
    from comparisons.temporal_report import REPORT as SEQUENCE_REPORT

    from .jobs import SequenceJob, frame_settings
    from .sequence import sequence as render

    scene, folder = a.open_scene(o.file)
    own = SequenceJob(
        settings=frame_settings(o.settings_file, assignments=o.set_ or []), frames=o.frames, runs=o.runs,
        seed=o.seed, modes=a.parse_modes(o.modes), reference=a.reference_settings(o) if o.reference else None,
        scale=o.scale,
    )  # fmt: skip
    if render(scene, a.job(o, listen, folder), own):
        report(o.out_dir / SEQUENCE_REPORT)


@command(
    file=a.FILE, budget_ms=a.BUDGET_MS, out_dir=a.out("out/tune"), trials=a.TRIALS, space_file=a.SPACE_FILE,
    scheduler=a.SCHEDULER, processes=a.PROCESSES, sampler=a.SAMPLER, objective=a.OBJECTIVE, frames=a.TUNE_FRAMES,
    warmup=a.WARMUP,
    runs=a.runs(2, 2, "Runs (seeds) of each trial: bias and noise apart."), spp=a.SPP.at(16),
    one_bounce_spp=a.ONE_BOUNCE_SPP, seeds=a.SEEDS.at(2), mesh_factor=a.MESH_FACTOR.at(1.0), scale=a.SCALE.at(0.25),
    **a.LIMITS, overwrite=a.OVERWRITE,
)  # fmt: skip
def tune(o: a.Options) -> None:
    """Search the frame settings for the Pareto of error against ms per frame, and recommend the best within the
    budget (pareto.json, recommended.json for --settings, tune_report.html). Run again to resume."""
    from tuning.report import RECOMMENDED, REPORT
    from tuning.space import DEFAULT_SPACE, read_space

    from .jobs import TuneJob
    from .tune import tune_scene

    own = TuneJob(
        budget_ms=o.budget_ms, trials=o.trials, frames=o.frames, warmup=o.warmup, runs=o.runs,
        reference=a.reference_settings(o), scheduler=o.scheduler, processes=o.processes, sampler=o.sampler,
        objective=o.objective, space=DEFAULT_SPACE if o.space_file is None else read_space(o.space_file),
    )  # fmt: skip
    scene, folder = a.open_scene(o.file)
    result = tune_scene(scene, a.job(o, listen, folder), own)
    if result.recommended is not None:
        report(o.out_dir / RECOMMENDED, "settings")
    report(o.out_dir / REPORT)


main = app  # the console script (pyproject.toml)

if __name__ == "__main__":
    app()
