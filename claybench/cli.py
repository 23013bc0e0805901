"""The ``claybench`` command line: parse, call the pipeline (:mod:`claybench.pipeline`), print
(:mod:`claybench.console`). Errors exit with code 2, no traceback."""

from __future__ import annotations

import functools
import json
import sys
import warnings
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from shared_scene import ClaybenchError, Scene, builtin, load, save
from shared_scene.backend import BackendUnavailable
from shared_scene.files import atomic_write, check_targets
from shared_scene.summary import builtin_summary, scene_summary

from .console import Listener, builtins_table, eval_table, models_table, scene_table

app = typer.Typer(add_completion=False, no_args_is_help=True, help=__doc__)
# Tables are wide: outside a terminal (pipes, CI logs) print them at 160 columns rather than rich's 80.
out = Console(width=None if sys.stdout.isatty() else 160)
err = Console(stderr=True)
listen = Listener(out, err)

FileArg = Annotated[str, typer.Argument(help="A scene file, or the name of a built-in scene (see `claybench scenes`).")]
JsonFlag = Annotated[bool, typer.Option("--json", help="Print JSON for scripts instead of tables.")]
Overwrite = Annotated[bool, typer.Option("--overwrite", help="Replace existing output files.")]
OutDir = functools.partial(typer.Option, "--out", help="Output folder.")
Scale = Annotated[float, typer.Option(min=0.01, max=4.0, help="Image size as a multiple of the camera's.")]
Spp = Annotated[int, typer.Option(min=1, help="Ground truth: samples per pixel of each seed.")]
Seeds = Annotated[int, typer.Option(min=2, help="Ground truth: independent seeds (>= 2), its own variance.")]
MeshFactor = Annotated[
    float, typer.Option(min=0.125, max=8.0, help="Ground-truth mesh resolution as a multiple of each model's own.")
]
MaxHours = Annotated[
    float, typer.Option(min=0.0, help="Refuse a ground truth estimated (from a pilot pass) to take longer.")
]
MemoryLimit = Annotated[
    float | None, typer.Option(min=0.0, help="GiB a job may use (default: the memory available now).")
]
CropOption = Annotated[str | None, typer.Option(help="Score only the pixels of this crop: y0,y1,x0,x1.")]
SettingsFile = Annotated[
    Path | None,
    typer.Option("--settings", help="A FrameSettings file (recommended.json from `claybench tune`) as the base."),
]
SetOption = Annotated[
    list[str] | None,
    typer.Option("--set", help="A frame setting NAME=VALUE (any FrameSettings field, e.g. ao_rays=4); repeatable."),
]


SchedulerOption = Annotated[
    str | None, typer.Option(help="A Dask scheduler tcp://HOST:PORT, or 'local' for a LocalCluster on this machine.")
]
FrameDt = Annotated[float, typer.Option(min=1e-6, help="Seconds per frame (FrameSettings.frame_dt).")]
TAA_MODES = ("off", "clamp", "variance", "geometric")

DEBUG = {"on": False}  # --debug: let a bug's traceback through


@app.callback()
def options(debug: Annotated[bool, typer.Option("--debug", help="Show the traceback of an internal error.")] = False):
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


def open_scene(arg: str) -> tuple[Scene, Path]:
    """A scene file path, or a built-in scene's name when no such file exists; with the folder of its sidecars."""
    if not Path(arg).exists() and arg in builtin.BUILTINS:
        return builtin.get(arg), Path.cwd()
    if not Path(arg).exists() and not arg.endswith(".json"):
        raise ClaybenchError(f"{arg}: no such file, and not a built-in scene ({', '.join(builtin.names())})")
    return load(arg), Path(arg).parent


def gib(value: float | None) -> int | None:
    """``--memory-limit`` in bytes."""
    return None if value is None else int(value * 2**30)


def parse_crop(text: str | None) -> tuple[int, int, int, int] | None:
    if text is None:
        return None
    try:
        box = tuple(int(v) for v in text.split(","))
    except ValueError:
        box = ()
    if len(box) != 4:
        raise ClaybenchError(f"crop: {text!r} is not four integers y0,y1,x0,x1")
    return box


@app.command()
@reports_errors
def validate(file: FileArg) -> None:
    """Check a scene file (and its sidecars) against the format, and that the ground truth can render it; exit code
    2 names the file and field."""
    from offline.support import require_supported

    scene, folder = open_scene(file)
    require_supported(scene, folder, file)
    out.print(
        f"{file}: valid ({len(scene.models)} models, {scene.edit_count():,} edits, {len(scene.instances)} instances)"
    )


@app.command()
@reports_errors
def info(file: FileArg, json_: JsonFlag = False) -> None:
    """Summarize a scene: models, instances, camera, lights, environment, fog."""
    scene, _ = open_scene(file)
    summary = scene_summary(scene)
    if json_:
        print(json.dumps(summary, indent=1))
        return
    out.print(models_table(scene))
    out.print(scene_table(scene, summary))


@app.command()
def schema() -> None:
    """Print the JSON Schema of the scene format (for editor completion)."""
    print(json.dumps(Scene.model_json_schema(), indent=1))


@app.command()
@reports_errors
def scenes(json_: JsonFlag = False) -> None:
    """List the built-in scenes with their sizes."""
    rows = []
    for i, name in enumerate(builtin.names()):
        if not json_:
            listen.advance("building built-in scenes", i, len(builtin.names()))
        rows.append(builtin_summary(name))
    listen.clear()
    if json_:
        print(json.dumps(rows, indent=1))
        return
    out.print(builtins_table(rows))


@app.command()
@reports_errors
def export(
    name: Annotated[str, typer.Argument(help="A built-in scene's name.")],
    out_json: Annotated[Path, typer.Argument(metavar="OUT.json", help="Scene file to write; sidecars go beside it.")],
    overwrite: Overwrite = False,
) -> None:
    """Write a built-in scene as an editable scene file (large edit lists in .npz sidecars beside it)."""
    if name not in builtin.BUILTINS:
        raise ClaybenchError(f"{name}: not a built-in scene ({', '.join(builtin.names())})")
    written = save(builtin.get(name), out_json, overwrite=overwrite)
    out.print("wrote " + ", ".join(str(p) for p in written))


@app.command()
@reports_errors
def demo(out_dir: Annotated[Path, OutDir()] = Path("out/demo"), overwrite: Overwrite = False) -> None:
    """The main jobs: on the default scene, PNG slices of its field, the evaluator, the realtime gbuffer, a small
    ground-truth preview (1/4 size, half-resolution meshes, 2 seeds x 16 spp) and the report against it; a short
    converging sequence scored frame by frame; a small tune with its Pareto. Prints each report's path."""
    from .demo import demo as run

    for report in run(out_dir, overwrite, listen):
        out.print(f"[bold]report:[/] {report.resolve()}")


@app.command("eval")
@reports_errors
def eval_(
    file: FileArg,
    model: Annotated[str | None, typer.Option(help="Model name (default: every model).")] = None,
    resolution: Annotated[int | None, typer.Option(min=8, help="Voxels along the longest side.")] = None,
    json_path: Annotated[Path | None, typer.Option("--json", help="Also write the rows as JSON here.")] = None,
    memory_limit: MemoryLimit = None,
    overwrite: Overwrite = False,
) -> None:
    """Run the hierarchical evaluator and print the seed's stats table."""
    from . import pipeline

    scene, _ = open_scene(file)
    if model is not None and model not in {m.name for m in scene.models}:
        raise ClaybenchError(f"{file}: no model {model!r} (models: {', '.join(m.name for m in scene.models)})")
    if json_path is not None:
        check_targets([json_path], overwrite)
    limits = pipeline.Limits(memory_bytes=gib(memory_limit))
    rows = pipeline.evaluator_rows(scene, [model] if model else None, resolution, limits, listen)
    listen.clear()
    out.print(eval_table(rows, title=f"evaluator: {file}"))
    if json_path is not None:
        atomic_write(json_path, lambda tmp: tmp.write_text(json.dumps(rows, indent=1) + "\n"))
        out.print(f"wrote {json_path}")


@app.command()
@reports_errors
def gt(
    file: FileArg,
    spp: Spp = 64,
    seeds: Seeds = 4,
    out_dir: Annotated[Path, OutDir()] = Path("out/gt"),
    max_depth: Annotated[int, typer.Option(min=1, help="Path-tracing depth.")] = 8,
    ao_distance: Annotated[float, typer.Option(min=0.0, help="Ambient-occlusion ray length (m).")] = 0.5,
    mesh_factor: MeshFactor = 2.0,
    scale: Scale = 1.0,
    frame_index: Annotated[
        int, typer.Option("--frame", min=0, help="Render the instant of this frame (camera path, motion, edits).")
    ] = 0,
    frame_dt: FrameDt = 1.0 / 30.0,
    scheduler: SchedulerOption = None,
    max_hours: MaxHours = 8.0,
    memory_limit: MemoryLimit = None,
    overwrite: Overwrite = False,
) -> None:
    """Render Mitsuba ground truth: radiance, AO and AOVs with per-pixel variance, as EXR plus PNG previews."""
    from offline import ReferenceSettings
    from shared_scene.executors import executor

    from . import pipeline

    scene, folder = open_scene(file)
    time = frame_index * frame_dt
    settings = ReferenceSettings(spp, seeds, max_depth, ao_distance, mesh_factor, scale, time)
    limits = pipeline.Limits(max_hours, gib(memory_limit))
    runner = None if scheduler is None else executor(scheduler)
    try:
        pipeline.ground_truth(scene, out_dir, settings, folder, file, overwrite, limits, listen, runner)
    finally:
        if runner is not None:
            runner.close()


@app.command()
@reports_errors
def frame(
    file: FileArg,
    out_dir: Annotated[Path, OutDir()] = Path("out/frame"),
    seed: Annotated[int, typer.Option(min=0, help="Seed of the first run; run k uses seed + k.")] = 0,
    runs: Annotated[int, typer.Option(min=1, max=64, help="Independent runs (seeds) of the frame.")] = 1,
    frame_index: Annotated[int, typer.Option("--frame", min=0, help="Frame index (jitter, motion).")] = 0,
    lod_bias: Annotated[float, typer.Option(help="Added to the continuous LOD: > 0 draws coarser levels.")] = 0.0,
    keep: Annotated[float, typer.Option(min=0.01, help="Multiplies the russian-roulette keep rate.")] = 1.0,
    footprint: Annotated[int, typer.Option(min=1, max=4, help="Splat side in pixels.")] = 2,
    jitter: Annotated[bool, typer.Option(help="Per-frame sub-pixel jitter.")] = True,
    scale: Scale = 1.0,
    settings_file: SettingsFile = None,
    set_: SetOption = None,
    memory_limit: MemoryLimit = None,
    overwrite: Overwrite = False,
) -> None:
    """Build the LOD point clouds, splat and light the frame once per run, and write the gbuffers and light layers
    (EXR per run, PNG previews, frame.json)."""
    from . import pipeline

    scene, folder = open_scene(file)
    given = {"lod_bias": lod_bias, "keep": keep, "footprint": footprint, "jitter": jitter}
    defaults = {"lod_bias": 0.0, "keep": 1.0, "footprint": 2, "jitter": True}
    base = frame_settings(settings_file, [])
    settings = base.replace(**{k: v for k, v in given.items() if v != defaults[k]}).assigned(set_ or [])
    limits = pipeline.Limits(memory_bytes=gib(memory_limit))
    view = scene.scaled(scale)
    pipeline.realtime_frames(view, out_dir, settings, runs, seed, frame_index, None, overwrite, limits, listen, folder)


@app.command()
@reports_errors
def compare(
    realtime_dir: Annotated[Path, typer.Argument(help="A folder written by `claybench frame`.")],
    reference_dir: Annotated[Path, typer.Argument(help="A folder written by `claybench gt`.")],
    out_dir: Annotated[Path, OutDir()] = Path("out/compare"),
    crop: CropOption = None,
    overwrite: Overwrite = False,
) -> None:
    """Score a realtime frame against its ground truth: scores.json, report.html, errors.exr and heatmap PNGs."""
    from comparisons import ScoreSettings
    from offline.io import read_reference
    from realtime.io import read_frames

    from . import pipeline

    settings = ScoreSettings(crop=parse_crop(crop))
    frames, reference = read_frames(realtime_dir), read_reference(reference_dir)
    pipeline.compare(frames, reference, out_dir, settings, overwrite=overwrite, listen=listen)


@app.command()
@reports_errors
def score(
    file: FileArg,
    out_dir: Annotated[Path, OutDir()] = Path("out/score"),
    runs: Annotated[int, typer.Option(min=2, max=64, help="Independent realtime runs (seeds).")] = 4,
    spp: Spp = 64,
    seeds: Seeds = 4,
    mesh_factor: MeshFactor = 2.0,
    scale: Scale = 1.0,
    sweep: Annotated[
        bool, typer.Option(help="Also sweep the splatter's settings and the light estimators' sample counts.")
    ] = True,
    crop: CropOption = None,
    settings_file: SettingsFile = None,
    set_: SetOption = None,
    max_hours: MaxHours = 8.0,
    memory_limit: MemoryLimit = None,
    overwrite: Overwrite = False,
) -> None:
    """Realtime, then ground truth (cached), then compare, end to end; with the setting sweeps."""
    from comparisons import ScoreSettings
    from offline import ReferenceSettings

    from . import pipeline

    scene, folder = open_scene(file)
    reference = ReferenceSettings(spp=spp, seeds=seeds, mesh_factor=mesh_factor, scale=scale)
    frame = frame_settings(settings_file, set_)
    scoring = ScoreSettings(crop=parse_crop(crop))
    limits = pipeline.Limits(max_hours, gib(memory_limit))
    pipeline.score_scene(
        scene, out_dir, runs, reference, frame, scoring=scoring, sweep=sweep, folder=folder, source=file,
        overwrite=overwrite, limits=limits, listen=listen,
    )  # fmt: skip


@app.command()
@reports_errors
def sequence(
    file: FileArg,
    frames: Annotated[int, typer.Option(min=1, max=4096, help="Frames to render, from frame 0.")] = 32,
    out_dir: Annotated[Path, OutDir()] = Path("out/sequence"),
    runs: Annotated[int, typer.Option(min=1, max=64, help="Independent runs (seeds), each with its own history.")] = 1,
    seed: Annotated[int, typer.Option(min=0, help="Seed of the first run; run k uses seed + k.")] = 0,
    modes: Annotated[
        str | None,
        typer.Option(
            help="TAA modes to render and compare, comma-separated (off, clamp, variance, geometric, or all)."
        ),
    ] = None,
    reference: Annotated[
        bool, typer.Option("--reference", help="Score every frame against its ground truth (cached per instant).")
    ] = False,
    spp: Spp = 64,
    seeds: Seeds = 4,
    mesh_factor: MeshFactor = 2.0,
    scale: Scale = 1.0,
    settings_file: SettingsFile = None,
    set_: SetOption = None,
    max_hours: MaxHours = 8.0,
    memory_limit: MemoryLimit = None,
    overwrite: Overwrite = False,
) -> None:
    """Render frames 0 .. N-1 with TAA (one folder per mode: an EXR per run and frame, preview.mp4, sequence.json);
    with --reference, score them over time against per-frame ground truth (sequence_report.html)."""
    from comparisons.temporal_report import REPORT
    from offline import ReferenceSettings

    from . import pipeline
    from .sequence import sequence as render

    scene, folder = open_scene(file)
    settings = frame_settings(settings_file, set_)
    chosen = parse_modes(modes) if modes else [settings.taa]
    truth = ReferenceSettings(spp=spp, seeds=seeds, mesh_factor=mesh_factor, scale=scale) if reference else None
    if truth is None:
        scene = scene.scaled(scale)
    else:
        settings = settings.replace(ao_distance=truth.ao_distance)
    limits = pipeline.Limits(max_hours, gib(memory_limit))
    scores = render(
        scene, out_dir, settings, frames, runs, seed, chosen, truth, folder, file, overwrite, limits, listen
    )
    listen.clear()
    for mode, s in scores.items():
        row = s.summary()
        out.print(
            f"{mode:>10}: final MSE {row['final_mse']:.4g} (noise {row['final_noise']:.3g}), floor {row['floor']:.4g} "
            f"reached at frame {row['frames_to_floor']}, flicker {row['mean_flicker']:.4g}, "
            f"ghosting {row['mean_ghosting']:.4g}"
        )
    if scores:
        out.print(f"[bold]report:[/] {(out_dir / REPORT).resolve()}")


@app.command()
@reports_errors
def tune(
    file: FileArg,
    budget_ms: Annotated[float, typer.Option(min=0.0, help="Frame budget: the recommendation's ms per frame at most.")],
    out_dir: Annotated[Path, OutDir()] = Path("out/tune"),
    trials: Annotated[
        int, typer.Option(min=1, max=100_000, help="Trials to complete (a resumed tune counts its own).")
    ] = 24,
    space_file: Annotated[Path | None, typer.Option("--space", help="A search space, TOML or JSON.")] = None,
    scheduler: SchedulerOption = None,
    processes: Annotated[int, typer.Option(min=0, max=64, help="Local worker processes (0: this process).")] = 0,
    sampler: Annotated[str, typer.Option(help="nsga2, tpe or grid.")] = "nsga2",
    frames: Annotated[int, typer.Option(min=2, max=1024, help="Frames of each trial's sequence.")] = 12,
    warmup: Annotated[int, typer.Option(min=0, help="Frames before scoring starts.")] = 4,
    runs: Annotated[int, typer.Option(min=2, max=64, help="Runs (seeds) of each trial: bias and noise apart.")] = 2,
    spp: Spp = 16,
    seeds: Seeds = 2,
    mesh_factor: MeshFactor = 1.0,
    scale: Scale = 0.25,
    max_hours: MaxHours = 8.0,
    memory_limit: MemoryLimit = None,
    overwrite: Overwrite = False,
) -> None:
    """Search the frame settings for the Pareto of error against ms per frame, and recommend the best within the
    budget (pareto.json, recommended.json for --settings, tune_report.html). Run again to resume."""
    from offline import ReferenceSettings
    from tuning.report import RECOMMENDED, REPORT
    from tuning.search import SAMPLERS
    from tuning.space import DEFAULT_SPACE, read_space

    from . import pipeline
    from .tune import tune_scene

    if sampler not in SAMPLERS:
        raise ClaybenchError(f"--sampler: must be one of {', '.join(SAMPLERS)}, not {sampler!r}")
    if warmup >= frames:
        raise ClaybenchError(f"--warmup: {warmup} leaves none of the {frames} frames to score")
    scene, folder = open_scene(file)
    space = DEFAULT_SPACE if space_file is None else read_space(space_file)
    reference = ReferenceSettings(spp=spp, seeds=seeds, mesh_factor=mesh_factor, scale=scale)
    limits = pipeline.Limits(max_hours, gib(memory_limit))
    result = tune_scene(
        scene, out_dir, budget_ms, trials, space, frames, warmup, runs, reference, scheduler, processes, sampler,
        folder, file, overwrite, limits, listen,
    )  # fmt: skip
    listen.clear()
    for host, front in result.pareto.items():
        out.print(f"Pareto front on {host}: {len(front)} of {len(result.trials)} trials")
    if result.recommended is None:
        out.print(f"no trial fits {budget_ms:g} ms per frame: nothing recommended")
    else:
        m = result.recommended.metrics
        out.print(f"recommended (trial {result.recommended.number}): relMSE {m['relmse']:.4g}, {m['ms']:.1f} ms")
        out.print(f"[bold]settings:[/] {(out_dir / RECOMMENDED).resolve()}")
    out.print(f"[bold]report:[/] {(out_dir / REPORT).resolve()}")


def frame_settings(path: Path | None, assignments: list[str] | None):
    """The frame settings of a command: the ``--settings`` file (or the defaults), then each ``--set``."""
    from realtime import FrameSettings

    base = FrameSettings() if path is None else FrameSettings.read(path)
    return base.assigned(assignments or [])


def parse_modes(text: str) -> list[str]:
    """``all`` or a comma-separated list of TAA modes, each checked."""
    if text.strip() == "all":
        return list(TAA_MODES)
    chosen = [m.strip() for m in text.split(",") if m.strip()]
    unknown = [m for m in chosen if m not in TAA_MODES]
    if unknown or not chosen:
        raise ClaybenchError(f"--modes: {', '.join(unknown) or text!r} is not a TAA mode ({', '.join(TAA_MODES)}, all)")
    return list(dict.fromkeys(chosen))


def main() -> None:
    app()


if __name__ == "__main__":
    sys.exit(main())
