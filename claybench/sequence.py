"""``claybench sequence``: a moving scene rendered frame by frame with TAA, in one or several TAA modes, written to
disk (:mod:`realtime.sequence_io`), and with ground truth per frame scored over time (:mod:`comparisons.temporal`).

Each mode renders the same runs (seeds) of the same frames into ``<out>/<mode>/``; with a reference, every frame is
scored against the ground truth of its instant (cached per instant: a scene that does not move needs one), the
disoccluded trails (:mod:`comparisons.disocclusion`) scored apart, and ``<out>/sequence_report.html`` compares the
modes: error against frame index, flicker and ghosting, the MP4 of the first mode embedded.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from comparisons.disocclusion import trail_masks
from comparisons.temporal import TemporalScores, temporal_scores
from comparisons.temporal_report import REPORT, plot_over_frames, write_sequence_report
from offline import ReferenceSettings
from realtime import FrameSettings
from realtime.sequence import render_sequence
from realtime.sequence_io import FORMAT, META, PREVIEW, frame_record, outputs, preview_image, sequence_meta, write_frame
from shared_scene import ClaybenchError, Scene
from shared_scene.field.sizing import require_memory
from shared_scene.files import atomic_write, check_targets, write_document
from shared_scene.identity import identity_over_time
from shared_scene.video import write_mp4

from .events import Listener, Progressed, Section, Wrote, ignore
from .pipeline import Limits, cached_reference

SCORES = "sequence_scores.json"
PLOTS = {"mse": "error_over_frames.png", "flicker": "flicker_over_frames.png", "ghosting": "ghosting_over_frames.png"}


@dataclass(frozen=True)
class ModeRun:
    """What one mode's sequence keeps for scoring: the runs' TAA radiance and their frames alone (K, F, H, W, 3),
    and run 0's instance ids (F, H, W) and motion vectors (F, H, W, 2)."""

    resolved: np.ndarray
    raw: np.ndarray
    instance: np.ndarray
    motion: np.ndarray


def sequence_targets(out_dir: Path, modes: list[str], frames: int, runs: int, reference: bool) -> list[Path]:
    """Every file :func:`sequence` writes."""
    out = [out_dir / m / name for m in modes for name in outputs(frames, runs)]
    if reference:
        out += [out_dir / SCORES, out_dir / REPORT] + [out_dir / name for name in PLOTS.values()]
    return out


def sequence(
    scene: Scene,
    out_dir: Path,
    settings: FrameSettings = FrameSettings(),
    frames: int = 32,
    runs: int = 1,
    seed: int = 0,
    modes: list[str] | None = None,
    reference: ReferenceSettings | None = None,
    folder: Path = Path("."),
    source: str = "scene",
    overwrite: bool = False,
    limits: Limits = Limits(),
    listen: Listener = ignore,
) -> dict[str, TemporalScores]:
    """Render ``frames`` frames × ``runs`` runs of ``scene`` in each TAA mode of ``modes`` (default: the settings'
    own) into ``out_dir/<mode>``; with ``reference`` settings, score them against the per-frame ground truth at
    ``reference.scale`` (which also scales the realtime frames) and write the report. Returns the scores per mode
    (empty without a reference)."""
    out_dir, modes = Path(out_dir), modes or [settings.taa]
    check_targets(sequence_targets(out_dir, modes, frames, runs, reference is not None), overwrite)
    view = scene.scaled(reference.scale) if reference is not None else scene
    if reference is not None:
        if not settings.lighting:
            raise ClaybenchError("FrameSettings.lighting: the scores need the lit radiance; it is off")
        w, h = view.camera.resolution
        held = len(modes) * (2 * runs + 1) * frames * w * h * 3 * 4  # TAA output and frames alone, float32, scored
        require_memory("scoring the sequence", held, limits.memory_bytes, "fewer frames, runs or modes, or --scale")
    kept = {}
    for mode in modes:
        listen(Section(f"sequence: {frames} frames x {runs} runs, TAA {mode}"))
        kept[mode] = _render_mode(
            view, out_dir / mode, settings.replace(taa=mode), frames, runs, seed, folder, listen, reference is not None
        )
    if reference is None:
        return {}
    listen(Section("ground truth per frame"))
    truth = frame_references(scene, reference, frames, settings.frame_dt, folder, source, limits, listen)
    mean = np.stack([r.radiance.mean for r in truth])
    variance = np.stack([r.radiance.variance for r in truth])
    scores = {}
    for mode, run in kept.items():
        mask = trail_masks(run.instance, run.motion)
        scores[mode] = temporal_scores(run.resolved, mean, mask, run.raw, variance, label=mode)
    written = _write_scores(scores, out_dir, out_dir / modes[0] / PREVIEW, overwrite)
    listen(Wrote(written))
    return scores


def _render_mode(scene, out_dir: Path, settings: FrameSettings, frames, runs, seed, folder, listen, keep) -> ModeRun:
    """One mode's sequence written to ``out_dir``; with ``keep``, what its scores need (else None)."""
    resolved, raw, instance, motion, previews, records = [], [], [], [], [], []
    identity_at = identity_over_time(scene)
    for frame in render_sequence(scene, settings, frames, runs, seed, folder):
        write_frame(frame, out_dir)
        if keep:
            resolved.append([r.get("radiance") for r in frame.resolved])
            raw.append([r.get("radiance") for r in frame.raw])
            instance.append(frame.gbuffers[0].instance)
            motion.append(frame.motion[0])
        previews.append(preview_image(frame))
        records.append(frame_record(identity_at, frame))
        listen(Progressed(f"TAA {settings.taa}", frame.index + 1, frames))
    write_mp4(out_dir / PREVIEW, previews, 1.0 / settings.frame_dt)
    write_document(out_dir / META, FORMAT, sequence_meta(settings, frames, runs, seed, records))
    listen(Wrote([out_dir / PREVIEW, out_dir / META]))
    if not keep:
        return None
    runs_first = (np.stack(images).swapaxes(0, 1) for images in (resolved, raw))  # (K, F, H, W, 3)
    return ModeRun(*runs_first, np.stack(instance), np.stack(motion))


def frame_references(
    scene, reference: ReferenceSettings, frames, frame_dt, folder, source, limits, listen, executor=None
) -> list:
    """The cached ground truth of each frame's instant (of instant 0 for every frame of a scene that does not
    move), each rendered with its seeds on the ``executor``'s workers when given."""
    out, held = [], {}
    for f in range(frames):
        t = f * frame_dt if scene.animated else 0.0
        if t not in held:
            at = dataclasses.replace(reference, time=t)
            held[t] = cached_reference(scene, at, folder, source, limits, listen, executor)
        out.append(held[t])
        listen(Progressed("ground truth per frame", f + 1, frames))
    return out


def _write_scores(scores: dict[str, TemporalScores], out_dir: Path, video: Path, overwrite: bool) -> list[Path]:
    """The scores as JSON, the plots against frame index, and the report."""
    plots = {
        "MSE against the ground truth": plot_over_frames(
            {m: s.mse for m, s in scores.items()}, "MSE", out_dir / PLOTS["mse"], floors={m: s.floor for m, s in
            scores.items()}, overwrite=overwrite,
        ),
        "flicker |ΔI − ΔR|": plot_over_frames(
            {m: s.flicker for m, s in scores.items()}, "flicker", out_dir / PLOTS["flicker"], start=1,
            overwrite=overwrite,
        ),
        "ghosting: MSE in the disoccluded trails": plot_over_frames(
            {m: s.ghosting["mse"] for m, s in scores.items()}, "MSE", out_dir / PLOTS["ghosting"],
            overwrite=overwrite,
        ),
    }  # fmt: skip
    text = json.dumps({m: s.to_json() for m, s in scores.items()}, indent=1) + "\n"
    atomic_write(out_dir / SCORES, lambda tmp: tmp.write_text(text))
    report = write_sequence_report(out_dir, scores, plots, video, overwrite)
    return [out_dir / SCORES, *plots.values(), report]
