"""What the CLI shows: rich tables (shared with the benchmark scripts) and :class:`Listener`, which prints the
pipeline's events (:mod:`claybench.events`) and draws its progress bars."""

from __future__ import annotations

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.rule import Rule
from rich.table import Table

from shared_scene.summary import model_summary

from . import events

EVAL_COLUMNS = (
    ("Model", "{}"),
    ("ElementCount", "{:,}"),
    ("BlockCount", "{:,}"),
    ("BlockEvalCount", "{:,}"),
    ("VoxelCount", "{:,}"),
    ("EvaluatorTime", "{:.3f} s"),
    ("ClusterCount", "{:,}"),
    ("BrickCount", "{:,}"),
    ("TimePerPrimPerBlock", "{:.2e} s"),
    ("CullingEfficiency", "{:.2%}"),
)


def eval_table(rows: list[dict], title: str = "evaluator", extra: tuple[tuple[str, str], ...] = ()) -> Table:
    """The seed's evaluator columns (plus ``extra``), one row per model; missing values print as '-'."""
    columns = EVAL_COLUMNS + extra
    table = Table(title=title)
    for name, _ in columns:
        table.add_column(name, justify="left" if name == "Model" else "right")
    for row in rows:
        table.add_row(*(fmt.format(row[name]) if row.get(name) is not None else "-" for name, fmt in columns))
    return table


def models_table(scene) -> Table:
    """Per model: edits, operations, voxel size, grid and voxels."""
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
    return table


def scene_table(scene, summary: dict) -> Table:
    """Instances, camera, lights, environment and fog of :func:`shared_scene.summary.scene_summary`."""
    table = Table(title="scene", show_header=False)
    cam = summary["camera"]
    table.add_row("instances", f"{len(scene.instances)} ({sum(i['moving'] for i in summary['instances'])} moving)")
    table.add_row("camera", f"{cam['type']}, fov_y {cam['fov_y']}°, {cam['resolution'][0]}×{cam['resolution'][1]}")
    table.add_row("lights", ", ".join(summary["lights"]) or "none")
    table.add_row("environment", summary["environment"])
    table.add_row("fog", "none" if scene.fog is None else f"σs {scene.fog.sigma_s} /m, σa {scene.fog.sigma_a} /m")
    return table


def builtins_table(rows: list[dict]) -> Table:
    """The rows of :func:`shared_scene.summary.builtin_summary`."""
    table = Table(title="built-in scenes")
    for col in ("name", "edits", "models", "instances", "description"):
        table.add_column(col, justify="right" if col in ("edits", "instances") else "left")
    for r in rows:
        models = ", ".join(f"{m['name']} ({m['edit_count']:,})" for m in r["models"])
        table.add_row(r["name"], f"{r['edit_count']:,}", models, str(r["instances"]), r["description"])
    return table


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


def mesh_table(meshes: dict, mesh_factor: float) -> Table:
    """Each ground-truth mesh's size and its measured error against the exact field; normals area-weighted, the faces
    at sharp edges apart."""
    title = f"ground-truth meshes at {mesh_factor:g}x: error vs the exact field (mesh voxels; degrees, by area)"
    table = Table(title=title)
    columns = ("model", "vertices", "faces", "|f| vertex max", "|f| centroid mean", "|f| centroid p99")
    for col in (*columns, "normal mean", "normal p99", "edge faces", "edge normal mean", "edge normal p99"):
        table.add_column(col, justify="left" if col == "model" else "right")
    for name, mm in meshes.items():
        e = mm.error
        stats = (
            ("-",) * 8
            if e is None
            else (
                f"{e.vertex_max:.2g}",
                f"{e.centroid_mean:.3f}",
                f"{e.centroid_p99:.3f}",
                f"{e.normal_mean_deg:.2f}°",
                f"{e.normal_p99_deg:.1f}°",
                f"{e.edge_faces:,}",
                "-" if e.edge_normal_mean_deg is None else f"{e.edge_normal_mean_deg:.2f}°",
                "-" if e.edge_normal_p99_deg is None else f"{e.edge_normal_p99_deg:.1f}°",
            )
        )
        table.add_row(name, f"{len(mm.mesh.vertices):,}", f"{len(mm.mesh.faces):,}", *stats)
    return table


def scores_table(scores) -> Table:
    """The geometry scores' means over the runs."""
    g = scores.geometry["mean"]
    table = Table(title=f"geometry against the reference AOVs (mean of {scores.geometry['runs']} run(s))")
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
    return table


def geometry_paths_table(rows: list[dict]) -> Table:
    """The geometry paths side by side (comparisons.geometry_paths), C the in-run reference."""
    from comparisons.geometry_paths import COLUMNS

    table = Table(title=f"geometry paths against one reference (C = {rows[0]['C_ms']:.1f} ms, this run)")
    for _, heading, _ in COLUMNS:
        table.add_column(heading, justify="right")
    for row in rows:
        table.add_row(*("-" if row[k] is None else (f.format(row[k]) if f else str(row[k])) for k, _, f in COLUMNS))
    return table


def shadows_table(scores) -> Table:
    """Each shadowed light's visibility against the exact field's (comparisons.shadows)."""
    table = Table(title="shadow maps against exact visibility (covered pixels of every run)")
    for col in ("light", "pixels", "disagree %", "leak %", "over %", "bias %"):
        table.add_column(col, justify="left" if col == "light" else "right")
    for light, s in scores.shadows.items():
        table.add_row(light, f"{s['pixels']:,}", *(f"{100 * s[k]:.2f}" for k in ("disagree", "leak", "over", "bias")))
    return table


def duration(seconds: float) -> str:
    """Seconds, minutes or hours, whichever reads best."""
    if seconds < 120:
        return f"{seconds:.0f} s"
    return f"{seconds / 60:.0f} min" if seconds < 7200 else f"{seconds / 3600:.1f} h"


def radiance_table(scores) -> Table:
    """Each light layer against its reference stage, the radiance against the full and the modelled reference
    (run 0; bias² and noise over the runs), and each one's verdict (comparisons.verdict)."""
    from comparisons.report import radiance_rows  # here: importing comparisons selects the backend
    from comparisons.verdict import verdict_words

    table = Table(title="radiance against the reference stages (pixels both cover)")
    columns = ("stage", "relMSE", "SMAPE", "PSNR dB", "FLIP HDR", "dE2000", "bias²", "noise", "pass %", "verdict")
    for col in columns:
        table.add_column(col, justify="left" if col in ("stage", "verdict") else "right")
    for stage, s in radiance_rows(scores.radiance, scores.modelled).items():
        d, v = s.get("decomposition", {}), s["verdict"]
        values = (s["rel_mse"], s["smape"], s["psnr"], s["flip_hdr"], s["delta_e2000"], d.get("bias2"), d.get("noise"))
        passing = "-" if v["passing_fraction"] is None else f"{100 * v['passing_fraction']:.2f}"
        verdict = verdict_words(v) or v["reason"]
        table.add_row(stage, *("-" if x is None else f"{x:.3g}" for x in values), passing, verdict)
    return table


def modelled_line(scores) -> str:
    """What the modelled reference sums and what it leaves out."""
    m = scores.modelled
    line = (
        f"modelled reference: {' + '.join(m['stages'])}; it leaves out {m['unmodelled_share']:.1f} % of the "
        "reference's radiance (light the frame does not model)"
    )
    if m["unmatched"]:
        line += f"; the frame's {', '.join(m['unmatched'])} has no reference stage and is not summed"
    return line


def frame_line(event: events.FramesRendered) -> str:
    """What a frame drew and how long it took."""
    meta, st = event.frames.meta, event.frames.runs[0].stats
    w, h = meta["resolution"]
    if "visible_bricks" in st:  # the brick engine (realtime.bricks)
        drawn = (
            f"{st['visible_bricks']:,} of {st['brick_pairs']:,} (instance, brick) pairs drawn, "
            f"{st['pixels_marched']:,} pixels marched, {st['hits']:,} hits"
        )
    else:
        drawn = (
            f"{st['visible_groups']:,} of {st['group_pairs']:,} (instance, group) pairs and "
            f"{st['visible_clusters']:,} of their {st['cluster_pairs']:,} clusters drawn, {st['splats']:,} splats kept"
        )
    if "seeds_seen" in st:  # loose models (realtime.loose)
        drawn += f", {st['seeds_seen']:,} loose seeds in view, {st['kept']:,} of their {st['samples']:,} samples kept"
    return (
        f"frame {meta['frame']} (seed {meta['seeds'][0]}) at {w}x{h}: {drawn}, "
        f"{st['covered_pixels'] / (w * h):.1%} of pixels covered; {event.run_ms:.1f} ms a run "
        f"(first call, with kernel compilation, {event.first_ms:.0f} ms); {stage_ms(meta['timing_ms'])}"
    )


def stage_ms(timing: list[dict[str, float]]) -> str:
    """Each stage's mean milliseconds over the runs."""
    stages = ", ".join(f"{name} {np.mean([run[name] for run in timing]):.1f}" for name in timing[0])
    return f"per stage (ms, mean of {len(timing)} runs): {stages}"


def reference_line(reference) -> str:
    """How long a reference set took, its counts and each stage's measured noise floor."""
    s, (w, h) = reference.settings, reference.resolution
    floors = ", ".join(
        f"{stage} {f['floor']:.3g} ({f['radiance']:.3g})" for stage, f in reference.noise_floors().items()
    )
    return (
        f"meshes in {reference.timing['meshes_s']:.1f} s (cached ones are read back); {w}x{h}, {s.seeds} seeds x "
        f"(radiance {s.spp} spp, one-bounce stages {s.one_bounce_spp} spp) in {reference.timing['render_s']:.1f} s; "
        f"noise floors (rms standard error of the mean; the radiance's on the same pixels): {floors}"
    )


def plan_lines(p) -> list[str]:
    """A reference's plan (:class:`offline.pilot.RenderPlan`): its counts, its time and each stage's expected noise
    floor beside the radiance's."""
    s, how = p.settings, "chosen by the pilot" if p.chosen else "given"
    floors = ", ".join(f"{stage} {f.stage:.3g} ({f.radiance:.3g})" for stage, f in p.floors.items())
    return [
        f"plan: {s.seeds} seeds x (radiance {s.spp} spp in {p.passes} passes, one-bounce stages {s.one_bounce_spp} "
        f"spp, {how}) over {p.pixels:,} pixels, about {duration(p.seconds)} (radiance {p.radiance_rate:.3g}, "
        f"one-bounce {p.one_bounce_rate:.3g} samples/s measured on a 1-spp pilot)",
        f"expected noise floors (rms standard error of the mean; the radiance's on the same pixels): {floors}",
    ]


def sequence_line(mode: str, scores) -> str:
    """One TAA mode's scores over time: final MSE and noise, the floor and when it is reached, flicker, ghosting,
    and where scored the resolved coverage's floor, final bias² and noise."""
    from comparisons.temporal import NO_DISOCCLUSION  # here: importing comparisons selects the backend

    row = scores.summary()
    reached = "never reached" if row["frames_to_floor"] is None else f"reached at frame {row['frames_to_floor']}"
    ghosting = f"{row['mean_ghosting']:.4g}" if scores.disoccluded else NO_DISOCCLUSION
    line = (
        f"{mode:>10}: final MSE {row['final_mse']:.4g} (noise {row['final_noise']:.3g}), floor {row['floor']:.4g} "
        f"{reached}, flicker {row['mean_flicker']:.4g}, ghosting {ghosting}"
    )
    if scores.coverage is not None:
        at = row["coverage_frames_to_floor"]
        when = "never reached" if at is None else f"reached at frame {at}"
        line += (
            f"; coverage: floor {row['coverage_floor']:.4g} {when}, final bias² {row['coverage_final_bias2']:.4g}, "
            f"noise {row['coverage_final_noise']:.3g}"
        )
    if scores.modelled is None:
        return line
    return (
        f"{line}; against the modelled reference ({' + '.join(scores.modelled_stages)}): floor "
        f"{row['modelled_floor']:.4g}, final bias² {row['modelled_final_bias2']:.4g}; it leaves out "
        f"{row['unmodelled_share']:.1f} % of the reference"
    )


def trial_line(label: str, record, objective: str) -> str:
    """A trial's errors, the one ``objective`` minimises first, and its cost."""
    m = record.metrics
    both = {"modelled": m["relmse_modelled"], "full": m["relmse"]}
    first, second = ("modelled", "full") if objective == "modelled" else ("full", "modelled")
    errors = f"{both[first]:.4g} against the {first} reference (minimised), {both[second]:.4g} against the {second}"
    return f"{label} (trial {record.number}): relMSE {errors}; {m['ms']:.1f} ms"


def tune_lines(result) -> list[str]:
    """Each host's Pareto front, the defaults' trial (when it ran) and the recommendation within the budget."""
    trials = len(result.trials)
    lines = [f"Pareto front on {host}: {len(front)} of {trials} trials" for host, front in result.pareto.items()]
    if result.baseline is not None:
        lines.append(trial_line("defaults", result.baseline, result.objective))
    if result.recommended is None:
        return [*lines, f"no trial fits {result.budget_ms:g} ms per frame: nothing recommended"]
    return [*lines, trial_line("recommended", result.recommended, result.objective)]


class Listener:
    """Prints the pipeline's events on ``out`` and draws their progress on ``err`` (a bar per task, cleared when
    the next event prints)."""

    def __init__(self, out: Console, err: Console):
        self.out, self.err = out, err
        self.progress: Progress | None = None
        self.tasks: dict = {}

    def __call__(self, event) -> None:
        if isinstance(event, events.Progressed):
            self.advance(event.task, event.done, event.total)
            return
        self.clear()
        for line in self.render(event):
            self.out.print(line)

    def render(self, event) -> list:
        """What an event prints (tables or lines)."""
        if isinstance(event, events.Section):
            return [Rule(event.title)]
        if isinstance(event, events.ModelsListed):
            return [models_table(event.scene)]
        if isinstance(event, events.SlicesWritten):
            e = event
            return [f"{e.model}: {e.count} slices in {e.seconds:.2f} s, wrote {e.folder}/slice_{e.model}_*.png"]
        if isinstance(event, events.EvaluatorRows):
            return [eval_table(event.rows, title=event.title)]
        if isinstance(event, events.PointsBuilt):
            return [points_table(event.models, event.seconds)]
        if isinstance(event, events.FramesRendered):
            return [frame_line(event)]
        if isinstance(event, events.ReferenceRendered):
            ref = event.reference
            return [mesh_table(ref.meshes, ref.settings.mesh_factor), reference_line(ref)]
        if isinstance(event, events.ReferencePlanned):
            return plan_lines(event.plan)
        if isinstance(event, events.ReferenceCached):
            return [f"cached reference: {event.folder}"]
        if isinstance(event, events.Scored):
            tables = [scores_table(event.scores)] + ([radiance_table(event.scores)] if event.scores.radiance else [])
            tables += [modelled_line(event.scores)] if event.scores.modelled else []
            tables += [shadows_table(event.scores)] if event.scores.shadows else []
            return [*tables, f"[dim]{event.scores.note}[/]"]
        if isinstance(event, events.SequenceScored):
            return [sequence_line(mode, scores) for mode, scores in event.scores.items()]
        if isinstance(event, events.GeometryCompared):
            return [geometry_paths_table(event.rows), event.verdict]
        if isinstance(event, events.Tuned):
            return tune_lines(event.result)
        if isinstance(event, events.Wrote):
            return [f"wrote {path}" for path in event.paths]
        raise TypeError(f"no way to show {type(event).__name__}")

    def advance(self, task: str, done: int, total: int) -> None:
        """Show ``task`` at ``done`` of ``total``."""
        if self.progress is None:
            columns = (TextColumn("{task.description}"), BarColumn(), TimeElapsedColumn(), TextColumn("eta"))
            quiet = not self.err.is_terminal  # no bars in logs and pipes
            self.progress = Progress(*columns, TimeRemainingColumn(), console=self.err, transient=True, disable=quiet)
            self.progress.start()
        if task not in self.tasks:
            self.tasks[task] = self.progress.add_task(task, total=total)
        self.progress.update(self.tasks[task], completed=done, total=total)

    def clear(self) -> None:
        """Take the progress bars off the screen."""
        if self.progress is not None:
            self.progress.stop()
            self.progress, self.tasks = None, {}
