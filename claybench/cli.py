"""The ``claybench`` command line. It only wires the packages together; errors exit with code 2, no traceback."""

from __future__ import annotations

import functools
import json
import sys
import time
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.console import Console
from rich.progress import Progress
from rich.table import Table

from shared_scene import ClaybenchError, Scene, builtin, load, save
from shared_scene.backend import BackendUnavailable
from shared_scene.files import atomic_write, refuse_existing
from shared_scene.summary import model_summary, scene_summary

from .tables import eval_table

app = typer.Typer(add_completion=False, no_args_is_help=True, help=__doc__)
# Tables are wide: outside a terminal (pipes, CI logs) print them at 160 columns rather than rich's 80.
out = Console(width=None if sys.stdout.isatty() else 160)
err = Console(stderr=True)

FileArg = Annotated[str, typer.Argument(help="A scene file, or the name of a built-in scene (see `claybench scenes`).")]
JsonFlag = Annotated[bool, typer.Option("--json", help="Print JSON for scripts instead of tables.")]
Overwrite = Annotated[bool, typer.Option("--overwrite", help="Replace existing output files.")]


def reports_errors(command):
    """Turn claybench's own errors into one message on stderr and exit code 2."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except (ClaybenchError, BackendUnavailable) as exc:
            err.print(f"[bold red]error:[/] {exc}", markup=True, highlight=False, soft_wrap=True)
            raise typer.Exit(2) from None

    return wrapper


def open_scene(arg: str) -> Scene:
    """A scene file path, or a built-in scene's name when no such file exists."""
    if not Path(arg).exists() and arg in builtin.BUILTINS:
        return builtin.get(arg)
    if not Path(arg).exists() and not arg.endswith(".json"):
        raise ClaybenchError(f"{arg}: no such file, and not a built-in scene ({', '.join(builtin.names())})")
    return load(arg)


def _print_models(scene: Scene) -> None:
    table = Table(title="models")
    for col in ("model", "edits", "add/sub/paint", "voxel size", "grid", "voxels"):
        table.add_column(col, justify="left" if col == "model" else "right")
    for m in scene.models:
        s = model_summary(m)
        ops = s["operations"]
        table.add_row(
            s["name"],
            f"{s['edit_count']:,}",
            f"{ops.get('add', 0)}/{ops.get('subtract', 0)}/{ops.get('paint', 0)}",
            f"{s['voxel_size']:.4g} m",
            "×".join(map(str, s["grid"])),
            f"{s['voxel_count']:,}",
        )
    out.print(table)


@app.command()
@reports_errors
def validate(file: FileArg) -> None:
    """Check a scene file (and its sidecars) against the format; exit code 2 names the file and field."""
    scene = open_scene(file)
    out.print(
        f"{file}: valid ({len(scene.models)} models, {scene.edit_count():,} edits, {len(scene.instances)} instances)"
    )


@app.command()
@reports_errors
def info(file: FileArg, json_: JsonFlag = False) -> None:
    """Summarize a scene: models, instances, camera, lights, environment, fog."""
    scene = open_scene(file)
    summary = scene_summary(scene)
    if json_:
        print(json.dumps(summary, indent=1))
        return
    _print_models(scene)
    table = Table(title="scene", show_header=False)
    cam = summary["camera"]
    table.add_row("instances", f"{len(scene.instances)} ({sum(i['moving'] for i in summary['instances'])} moving)")
    table.add_row("camera", f"{cam['type']}, fov_y {cam['fov_y']}°, {cam['resolution'][0]}×{cam['resolution'][1]}")
    table.add_row("lights", ", ".join(summary["lights"]) or "none")
    table.add_row("environment", summary["environment"])
    table.add_row("fog", "none" if scene.fog is None else f"σs {scene.fog.sigma_s} /m, σa {scene.fog.sigma_a} /m")
    out.print(table)


@app.command()
def schema() -> None:
    """Print the JSON Schema of the scene format (for editor completion)."""
    print(json.dumps(Scene.model_json_schema(), indent=1))


@app.command()
@reports_errors
def scenes(json_: JsonFlag = False) -> None:
    """List the built-in scenes with their sizes."""
    rows = []
    with Progress(console=err, transient=True, disable=json_) as progress:
        task = progress.add_task("building built-in scenes", total=len(builtin.names()))
        for name in builtin.names():
            scene = builtin.get(name)
            rows.append(
                {
                    "name": name,
                    "description": builtin.BUILTINS[name].description,
                    "edit_count": scene.edit_count(),
                    "models": [{"name": m.name, "edit_count": len(m.edits)} for m in scene.models],
                    "instances": len(scene.instances),
                }
            )
            progress.advance(task)
    if json_:
        print(json.dumps(rows, indent=1))
        return
    table = Table(title="built-in scenes")
    for col in ("name", "edits", "models", "instances", "description"):
        table.add_column(col, justify="right" if col in ("edits", "instances") else "left")
    for r in rows:
        models = ", ".join(f"{m['name']} ({m['edit_count']:,})" for m in r["models"])
        table.add_row(r["name"], f"{r['edit_count']:,}", models, str(r["instances"]), r["description"])
    out.print(table)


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
def demo(
    out_dir: Annotated[Path, typer.Option("--out", help="Output folder.")] = Path("out/demo"),
    overwrite: Overwrite = False,
) -> None:
    """The main job on the default scene: validate, summarize, write PNG slices of its field, run the evaluator,
    splat the realtime gbuffer, render a small ground-truth preview (1/4 size, half-resolution meshes, 2 seeds x
    16 spp), and end with the report of realtime against that preview."""
    from shared_scene.field import EditTable
    from shared_scene.imageio import write_png
    from shared_scene.slices import PLANES, field_slice, slice_image

    scene = builtin.get("default")
    out.rule("claybench demo: the default scene")
    _print_models(scene)

    def target(model, plane):
        return out_dir / f"slice_{model.name}_{plane}.png"

    from comparisons.score import OUTPUTS as COMPARE_OUTPUTS
    from offline.reference import OUTPUTS as GT_OUTPUTS
    from realtime.gbuffer import outputs as frame_outputs
    from realtime.splat import SplatSettings

    slices = [target(m, plane) for m in scene.models for plane in PLANES]
    later = [out_dir / "frame" / n for n in frame_outputs(1)] + [out_dir / "gt" / n for n in GT_OUTPUTS]
    later += [out_dir / "report" / "realtime" / n for n in frame_outputs(2)]
    later += [out_dir / "report" / n for n in COMPARE_OUTPUTS]
    refuse_existing(slices + later, overwrite)
    with Progress(console=err, transient=True) as progress:
        task = progress.add_task("field slices", total=len(scene.models) * len(PLANES))
        for model in scene.models:
            start = time.perf_counter()
            table = EditTable.of(model.edits)
            for plane in PLANES:
                write_png(target(model, plane), slice_image(field_slice(table, model, plane), model.voxel_pitch()))
                progress.advance(task)
            out.print(
                f"{model.name}: {len(PLANES)} slices in {time.perf_counter() - start:.2f} s, "
                f"wrote {target(model, 'xy').parent}/slice_{model.name}_*.png"
            )
    out.print(eval_table(evaluator_rows(scene, None, None), title="evaluator: default scene"))
    out.rule("realtime gbuffer (claybench frame default)")
    points = realtime_frame(scene, out_dir / "frame", SplatSettings(), 0, 1, 0, overwrite)
    out.rule("ground-truth preview (claybench gt default for the full reference)")
    ground_truth(scene, "default", Path.cwd(), out_dir / "gt", 16, 2, 8, 0.5, 0.5, 0.25, overwrite)
    out.rule("report: realtime against the ground-truth preview (claybench score default for the full one)")
    preview = scene.scaled(0.25)
    rt_dir, report_dir = out_dir / "report" / "realtime", out_dir / "report"
    realtime_frame(preview, rt_dir, SplatSettings(), 0, 2, 0, overwrite, points)
    report = compare_step(preview, points, rt_dir, out_dir / "gt", report_dir, True, None, overwrite)
    out.print(f"[bold]report:[/] {report.resolve()}")


@app.command("eval")
@reports_errors
def eval_(
    file: FileArg,
    model: Annotated[str | None, typer.Option(help="Model name (default: every model).")] = None,
    resolution: Annotated[int | None, typer.Option(min=8, max=4096, help="Voxels along the longest side.")] = None,
    json_path: Annotated[Path | None, typer.Option("--json", help="Also write the rows as JSON here.")] = None,
    overwrite: Overwrite = False,
) -> None:
    """Run the hierarchical evaluator and print the seed's stats table."""
    scene = open_scene(file)
    if model is not None and model not in {m.name for m in scene.models}:
        raise ClaybenchError(f"{file}: no model {model!r} (models: {', '.join(m.name for m in scene.models)})")
    if json_path is not None:
        refuse_existing([json_path], overwrite)
    rows = evaluator_rows(scene, [model] if model else None, resolution)
    out.print(eval_table(rows, title=f"evaluator: {file}"))
    if json_path is not None:
        atomic_write(json_path, lambda tmp: tmp.write_text(json.dumps(rows, indent=1) + "\n"))
        out.print(f"wrote {json_path}")


def evaluator_rows(scene: Scene, names: list[str] | None, resolution: int | None) -> list[dict]:
    """Evaluate the named models (all by default) and build their points, with a progress bar; one stats row per
    model."""
    from realtime.points import build
    from shared_scene.field import evaluate

    models = [m for m in scene.models if names is None or m.name in names]
    rows = []
    with Progress(console=err, transient=True) as progress:
        task = progress.add_task("evaluating", total=len(models))
        for m in models:
            progress.update(task, description=f"evaluating {m.name} ({len(m.edits):,} edits)")
            field, stats = evaluate(m, resolution)
            cloud, _ = build(field)
            stats.ClusterCount, stats.BrickCount = cloud.cluster_total, cloud.brick_count
            rows.append({"Model": m.name, **stats.row()})
            progress.advance(task)
    return rows


@app.command()
@reports_errors
def gt(
    file: FileArg,
    spp: Annotated[int, typer.Option(min=1, help="Samples per pixel of each seed.")] = 64,
    seeds: Annotated[int, typer.Option(min=2, help="Independent seeds (>= 2): the reference's own variance.")] = 4,
    out_dir: Annotated[Path, typer.Option("--out", help="Output folder.")] = Path("out/gt"),
    max_depth: Annotated[int, typer.Option(min=1, help="Path-tracing depth.")] = 8,
    ao_distance: Annotated[float, typer.Option(min=0.0, help="Ambient-occlusion ray length (m).")] = 0.5,
    mesh_factor: Annotated[
        float, typer.Option(min=0.125, max=8.0, help="Mesh resolution as a multiple of each model's own.")
    ] = 2.0,
    scale: Annotated[float, typer.Option(min=0.01, max=4.0, help="Image size as a multiple of the camera's.")] = 1.0,
    overwrite: Overwrite = False,
) -> None:
    """Render Mitsuba ground truth: radiance, AO and AOVs with per-pixel variance, as EXR plus PNG previews."""
    scene = open_scene(file)
    folder = Path(file).parent if Path(file).exists() else Path.cwd()
    ground_truth(scene, file, folder, out_dir, spp, seeds, max_depth, ao_distance, mesh_factor, scale, overwrite)


def ground_truth(
    scene: Scene,
    source: str,
    folder: Path,
    out_dir: Path,
    spp: int,
    seeds: int,
    max_depth: int,
    ao_distance: float,
    mesh_factor: float,
    scale: float,
    overwrite: bool,
) -> None:
    """Mesh, render and write the reference set of ``scene`` (named ``source`` in errors), printing what it did."""
    from rich.progress import BarColumn, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from offline.reference import OUTPUTS, render_reference, stages, write_reference
    from offline.render import model_mesh
    from offline.support import require_supported

    refuse_existing([out_dir / name for name in OUTPUTS], overwrite)
    require_supported(scene, folder, source)
    scene = scene.scaled(scale)
    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        TimeElapsedColumn(),
        TextColumn("eta"),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=err, transient=True) as progress:
        meshing = progress.add_task("meshing", total=len(scene.models))
        meshes = {}
        start = time.perf_counter()
        for m in scene.models:
            progress.update(meshing, description=f"meshing {m.name}")
            meshes[m.name] = model_mesh(m, factor=mesh_factor)
            progress.advance(meshing)
        mesh_time = time.perf_counter() - start
        plan = stages(scene, folder, max_depth)
        task = progress.add_task(f"rendering {len(plan)} stages x {seeds} seeds x {spp} spp", total=len(plan))
        start = time.perf_counter()
        ref = render_reference(
            scene, folder, spp, seeds, ao_distance, max_depth, meshes, on_stage=lambda name: progress.advance(task)
        )
        elapsed = time.perf_counter() - start
    meta = {
        "scene": source,
        "resolution": list(scene.camera.resolution),
        "max_depth": max_depth,
        "mesh_factor": mesh_factor,
        "scale": scale,
    }
    written = write_reference(ref, out_dir, meta, overwrite)
    out.print(mesh_table(meshes, mesh_factor))
    noise = float(np.sqrt(ref.radiance.variance.mean()))
    w, h = scene.camera.resolution
    out.print(
        f"meshes in {mesh_time:.1f} s (cached ones are read back); {w}x{h}, {seeds} seeds x {spp} spp in "
        f"{elapsed:.1f} s; radiance noise floor (rms std of the mean) {noise:.3g}"
    )
    for path in written:
        out.print(f"wrote {path}")


def mesh_table(meshes: dict, mesh_factor: float) -> Table:
    """Each ground-truth mesh's size and its measured error against the exact field."""
    table = Table(title=f"ground-truth meshes at {mesh_factor:g}x: error vs the exact field (mesh voxels, degrees)")
    for col in (
        "model",
        "vertices",
        "faces",
        "|f| vertex max",
        "|f| centroid mean",
        "|f| centroid p99",
        "normal mean",
        "normal p99",
    ):
        table.add_column(col, justify="left" if col == "model" else "right")
    for name, mm in meshes.items():
        e = mm.error
        stats = (
            ("-",) * 5
            if e is None
            else (
                f"{e.vertex_max:.2g}",
                f"{e.centroid_mean:.3f}",
                f"{e.centroid_p99:.3f}",
                f"{e.normal_mean_deg:.2f}°",
                f"{e.normal_p99_deg:.1f}°",
            )
        )
        table.add_row(name, f"{len(mm.mesh.vertices):,}", f"{len(mm.mesh.faces):,}", *stats)
    return table


@app.command()
@reports_errors
def frame(
    file: FileArg,
    out_dir: Annotated[Path, typer.Option("--out", help="Output folder.")] = Path("out/frame"),
    seed: Annotated[int, typer.Option(min=0, help="Seed of the first run; run k uses seed + k.")] = 0,
    runs: Annotated[int, typer.Option(min=1, max=64, help="Independent runs (seeds) of the frame.")] = 1,
    frame_index: Annotated[int, typer.Option("--frame", min=0, help="Frame index (jitter, motion).")] = 0,
    lod_bias: Annotated[float, typer.Option(help="Added to the continuous LOD: > 0 draws coarser levels.")] = 0.0,
    keep: Annotated[float, typer.Option(min=0.01, help="Multiplies the russian-roulette keep rate.")] = 1.0,
    footprint: Annotated[int, typer.Option(min=1, max=4, help="Splat side in pixels.")] = 2,
    jitter: Annotated[bool, typer.Option(help="Per-frame sub-pixel jitter.")] = True,
    scale: Annotated[float, typer.Option(min=0.01, max=4.0, help="Image size as a multiple of the camera's.")] = 1.0,
    overwrite: Overwrite = False,
) -> None:
    """Build the LOD point clouds, splat the frame once per run, and write the gbuffers (EXR per run, PNG previews,
    frame.json)."""
    from realtime.splat import SplatSettings

    scene = open_scene(file)
    scene = scene.scaled(scale)
    settings = SplatSettings(lod_bias=lod_bias, keep=keep, footprint=footprint, jitter=jitter)
    realtime_frame(scene, out_dir, settings, seed, runs, frame_index, overwrite)


def realtime_frame(
    scene: Scene, out_dir: Path, settings, seed: int, runs: int, frame_index: int, overwrite: bool, points=None
):
    """Runs and gbuffers of ``scene``, with the tables of what was built and how long it took; the points are
    built (and their table printed) unless ``points``, a ``SplatScene`` of the same models, is given. Returns the
    points, for the next frame of the same models."""
    from realtime.gbuffer import outputs, write_runs
    from realtime.runs import frame_meta, render_runs

    refuse_existing([out_dir / name for name in outputs(runs)], overwrite)
    if points is None:
        points = scene_points(scene)
    start = time.perf_counter()
    render_runs(points, scene, settings, seed, 1, frame_index)
    first = time.perf_counter() - start
    start = time.perf_counter()
    gbuffers = render_runs(points, scene, settings, seed, runs, frame_index)
    again = (time.perf_counter() - start) / runs
    st = gbuffers[0].stats
    w, h = scene.camera.resolution
    out.print(
        f"frame {frame_index} (seed {seed}) at {w}x{h}: {st['visible_groups']:,} of {st['group_pairs']:,} "
        f"(instance, group) pairs and {st['visible_clusters']:,} of their {st['cluster_pairs']:,} clusters drawn, "
        f"{st['splats']:,} splats kept, {st['covered_pixels'] / (w * h):.1%} of pixels covered; splat + resolve "
        f"{again * 1e3:.1f} ms a run (first call, with kernel compilation, {first * 1e3:.0f} ms)"
    )
    meta = frame_meta(scene, points, settings, seed, runs, frame_index)
    for path in write_runs(gbuffers, out_dir, meta, overwrite):
        out.print(f"wrote {path}")
    return points


def scene_points(scene: Scene):
    """Every model's LOD point clouds as one ``SplatScene``, with a progress bar and the table of the levels."""
    import drjit as dr

    from realtime.runs import build_points
    from realtime.splat import SplatScene

    with Progress(console=err, transient=True) as progress:
        progress.add_task("building points", total=None)
        start = time.perf_counter()
        models = build_points(scene)
        dr.sync_thread()
        elapsed = time.perf_counter() - start
    out.print(points_table(models, elapsed))
    return SplatScene.of(models)


def points_table(models: dict, seconds: float) -> Table:
    """Per model and LOD level: resolution, points, clusters, bricks and cluster fill."""
    table = Table(title=f"point clouds (one per LOD level, each evaluated anew), built in {seconds:.2f} s")
    for col in ("model", "level", "resolution", "points", "clusters", "bricks", "fill"):
        table.add_column(col, justify="left" if col == "model" else "right")
    for name, mp in models.items():
        for level, (res, cloud) in enumerate(zip(mp.resolutions, mp.levels, strict=True)):
            fill = cloud.point_count / max(1, 256 * cloud.cluster_total)
            row = (name, str(level), str(res), f"{cloud.point_count:,}", f"{cloud.cluster_total:,}")
            table.add_row(*row, f"{cloud.brick_count:,}", f"{fill:.0%}")
    return table


CropOption = Annotated[str | None, typer.Option(help="Score only the pixels of this crop: y0,y1,x0,x1.")]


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
def compare(
    realtime_dir: Annotated[Path, typer.Argument(help="A folder written by `claybench frame`.")],
    reference_dir: Annotated[Path, typer.Argument(help="A folder written by `claybench gt`.")],
    out_dir: Annotated[Path, typer.Option("--out", help="Output folder.")] = Path("out/compare"),
    crop: CropOption = None,
    overwrite: Overwrite = False,
) -> None:
    """Score a realtime frame against its ground truth: scores.json, report.html, errors.exr and heatmap PNGs."""
    from comparisons.score import OUTPUTS, write_outputs
    from comparisons.score import compare as run_compare

    refuse_existing([out_dir / name for name in OUTPUTS], overwrite)
    scores, images = run_compare(realtime_dir, reference_dir, box=parse_crop(crop))
    print_scores(scores)
    for path in write_outputs(scores, images, out_dir, overwrite):
        out.print(f"wrote {path}")


def print_scores(scores: dict) -> None:
    g = scores["geometry"]["mean"]
    table = Table(title=f"geometry against the reference AOVs (mean of {scores['geometry']['runs']} run(s))")
    for col in ("score", "mean", "median", "p95", "unit"):
        table.add_column(col, justify="left" if col in ("score", "unit") else "right")
    table.add_row("holes", f"{100 * g['holes']:.3f}", "", "", "% of covered reference pixels")
    table.add_row("extra", f"{100 * g['extra']:.3f}", "", "", "% of covered realtime pixels")
    for key, label, unit in (
        ("depth_voxels", "depth |dZ|", "voxels"),
        ("normal_degrees", "normal", "degrees"),
        ("albedo_delta_e2000", "albedo dE2000", ""),
    ):
        s = g[key]
        fmt = [("-" if s[k] is None else f"{s[k]:.3g}") for k in ("mean", "median", "p95")]
        table.add_row(label, *fmt, unit)
    out.print(table)
    out.print(f"[dim]{scores['note']}[/]")


@app.command()
@reports_errors
def score(
    file: FileArg,
    out_dir: Annotated[Path, typer.Option("--out", help="Output folder.")] = Path("out/score"),
    runs: Annotated[int, typer.Option(min=2, max=64, help="Independent realtime runs (seeds).")] = 4,
    spp: Annotated[int, typer.Option(min=1, help="Ground truth: samples per pixel of each seed.")] = 64,
    seeds: Annotated[int, typer.Option(min=2, help="Ground truth: independent seeds.")] = 4,
    mesh_factor: Annotated[float, typer.Option(min=0.125, max=8.0, help="Ground-truth mesh resolution.")] = 2.0,
    scale: Annotated[float, typer.Option(min=0.01, max=4.0, help="Image size as a multiple of the camera's.")] = 1.0,
    sweep: Annotated[bool, typer.Option(help="Also sweep LOD bias, keep rate and jitter.")] = True,
    crop: CropOption = None,
    overwrite: Overwrite = False,
) -> None:
    """Realtime, then ground truth (cached), then compare, end to end; with the splatter setting sweeps."""
    scene = open_scene(file)
    folder = Path(file).parent if Path(file).exists() else Path.cwd()
    box = parse_crop(crop)
    score_scene(scene, file, folder, out_dir, runs, spp, seeds, mesh_factor, scale, sweep, box, overwrite)


def score_scene(scene, source, folder, out_dir, runs, spp, seeds, mesh_factor, scale, sweep, box, overwrite) -> Path:
    """The body of ``claybench score``; returns the report's path."""
    from comparisons.score import OUTPUTS
    from offline.reference_cache import is_cached, reference_dir, reference_key
    from realtime.gbuffer import outputs as frame_outputs
    from realtime.splat import SplatSettings

    refuse_existing([out_dir / n for n in OUTPUTS] + [out_dir / "realtime" / n for n in frame_outputs(runs)], overwrite)
    scene = scene.scaled(scale)
    out.rule("realtime")
    points = realtime_frame(scene, out_dir / "realtime", SplatSettings(), 0, runs, 0, overwrite)
    out.rule("ground truth")
    settings = {"spp": spp, "seeds": seeds, "max_depth": 8, "ao_distance": 0.5, "mesh_factor": mesh_factor}
    ref_dir = reference_dir(reference_key(scene, folder, settings))
    if is_cached(ref_dir):
        out.print(f"cached reference: {ref_dir}")
    else:
        ground_truth(scene, source, folder, ref_dir, spp, seeds, 8, 0.5, mesh_factor, 1.0, True)
    out.rule("compare")
    return compare_step(scene, points, out_dir / "realtime", ref_dir, out_dir, sweep, box, overwrite)


def compare_step(scene: Scene, points, realtime_dir: Path, ref_dir: Path, out_dir: Path, sweep: bool, box, overwrite):
    """Compare (with the sweeps of ``scene``'s ``points`` when asked), print the scores, write the outputs; returns
    the report's path."""
    from comparisons.score import compare as run_compare
    from comparisons.score import write_outputs

    scores, images = run_compare(realtime_dir, ref_dir, box=box)
    if sweep:
        scores["sweeps"] = splat_sweeps(scene, points, ref_dir, box)
    print_scores(scores)
    written = write_outputs(scores, images, out_dir, overwrite)
    for path in written:
        out.print(f"wrote {path}")
    return written[1]


def splat_sweeps(scene: Scene, points, ref_dir: Path, box=None) -> dict:
    """:func:`comparisons.sweeps.splat_sweeps` against the reference folder, with a progress bar."""
    from comparisons import sweeps
    from offline.reference import read_reference

    reference, _ = read_reference(ref_dir)
    with Progress(console=err, transient=True) as progress:
        task = progress.add_task("sweeping splatter settings", total=sweeps.step_count())
        return sweeps.splat_sweeps(scene, points, reference, box, on_step=lambda: progress.advance(task))


def main() -> None:
    app()


if __name__ == "__main__":
    sys.exit(main())
