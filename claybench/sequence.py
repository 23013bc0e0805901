"""``claybench sequence``: a moving scene rendered frame by frame with TAA, in one or several TAA modes, written to
disk (:mod:`realtime.sequence_io`), and with ground truth per frame scored over time (:mod:`comparisons.temporal`),
against the full reference and the modelled one (:mod:`comparisons.modelled`).

Each mode renders the same runs (seeds) of the same frames into ``<out>/<mode>/``; with a reference, every frame is
scored against the ground truth of its instant (cached per instant: a scene that does not move needs one), the
disoccluded trails (:mod:`comparisons.disocclusion`) scored apart, and ``<out>/sequence_report.html`` compares the
modes: error against frame index (against the full and the modelled reference), flicker and ghosting, the MP4 of the
first mode embedded.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from comparisons.modelled import over_frames
from comparisons.pairing import scored_against
from comparisons.recorded import RecordedSequence, SequenceRecorder
from comparisons.temporal import NO_DISOCCLUSION, TemporalScores
from comparisons.temporal_report import REPORT, plot_over_frames, write_sequence_report
from offline.support import require_supported
from realtime.memory import sequence_bytes
from realtime.sequence import render_sequence
from realtime.sequence_io import FORMAT, META, PREVIEW, frame_record, outputs, preview_image, sequence_meta, write_frame
from shared_scene import ClaybenchError, Scene
from shared_scene.files import atomic_write, check_targets, write_document
from shared_scene.identity import identity_over_time
from shared_scene.video import write_mp4

from .events import Progressed, Section, SequenceScored, Wrote
from .jobs import Job, SequenceJob, TruthJob
from .pipeline import frame_references, require_drawing_memory

SCORES = "sequence_scores.json"
PLOTS = {"mse": "error_over_frames.png", "flicker": "flicker_over_frames.png", "ghosting": "ghosting_over_frames.png"}


def sequence_targets(out_dir: Path, own: SequenceJob) -> list[Path]:
    """Every file :func:`sequence` writes."""
    out = [out_dir / m / name for m in own.taa_modes for name in outputs(own.frames, own.runs)]
    if own.reference is not None:
        out += [out_dir / SCORES, out_dir / REPORT] + [out_dir / name for name in PLOTS.values()]
    return out


def sequence(scene: Scene, job: Job, own: SequenceJob) -> dict[str, TemporalScores]:
    """Render ``own.frames`` frames × ``own.runs`` runs of ``scene`` in each TAA mode of ``own`` into
    ``job.out_dir/<mode>``; with ``own.reference``, refused first when the ground truth cannot render the scene, the
    frames scored against the reference (:func:`comparisons.pairing.scored_against`) and against the per-frame
    ground truth, and the report written. Returns the scores per mode (empty without a reference)."""
    out_dir, modes, reference = job.out_dir, own.taa_modes, own.reference
    check_targets(sequence_targets(out_dir, own), job.overwrite)
    view = scene.scaled(own.view_scale)
    settings = own.settings
    w, h = view.camera.resolution
    drawing = sequence_bytes(w * h, own.frames, own.runs)
    if reference is not None:
        if not settings.lighting:
            raise ClaybenchError("FrameSettings.lighting: the scores need the lit radiance; it is off")
        drawing += len(modes) * (2 * own.runs + 1) * own.frames * w * h * 3 * 4  # each mode's images, scored at the end
        require_supported(scene.at(reference.time), job.folder, job.source)
        settings = scored_against(settings, reference).replace(taa_coverage=True)
    what = f"the sequence of {own.frames} frames x {own.runs} runs at {w}x{h}"
    require_drawing_memory(view.at(0.0), drawing, job.limits.memory_bytes, what)
    kept = {}
    for mode in modes:
        job.listen(Section(f"sequence: {own.frames} frames x {own.runs} runs, TAA {mode}"))
        mode_job = dataclasses.replace(own, settings=settings.replace(taa=mode))
        kept[mode] = _render_mode(view, job.into(out_dir / mode), mode_job)
    if reference is None:
        return {}
    job.listen(Section("ground truth per frame"))
    truth = frame_references(scene, job, TruthJob(reference), own.frames, settings.frame_dt)
    mean = np.stack([r.radiance.mean for r in truth])
    variance = np.stack([r.radiance.variance for r in truth])
    planes = [r.channels() for r in truth]
    coverage = np.stack([r.aovs.coverage for r in truth]), np.stack([r.aov_variance.coverage for r in truth])
    scores = {
        mode: recorded.scores(mean, variance, mode, over_frames(recorded.layers, planes), coverage)
        for mode, recorded in kept.items()
    }
    job.listen(Wrote(_write_scores(scores, out_dir, out_dir / modes[0] / PREVIEW, job.overwrite)))
    job.listen(SequenceScored(scores))
    return scores


def _render_mode(scene: Scene, job: Job, own: SequenceJob) -> RecordedSequence | None:
    """One mode's sequence (``own.settings.taa``) written to ``job.out_dir``; with ``own.reference``, what its scores
    need (else None)."""
    settings, frames, out_dir = own.settings, own.frames, job.out_dir
    recorder = SequenceRecorder() if own.reference is not None else None
    previews, records = [], []
    identity_at = identity_over_time(scene)
    for frame in render_sequence(scene, settings, frames, own.runs, own.seed, job.folder):
        write_frame(frame, out_dir)
        if recorder is not None:
            recorder.add(frame)
        previews.append(preview_image(frame))
        records.append(frame_record(identity_at, frame))
        job.listen(Progressed(f"TAA {settings.taa}", frame.index + 1, frames))
    write_mp4(out_dir / PREVIEW, previews, 1.0 / settings.frame_dt)
    write_document(out_dir / META, FORMAT, sequence_meta(settings, frames, own.runs, own.seed, records))
    job.listen(Wrote([out_dir / PREVIEW, out_dir / META]))
    return None if recorder is None else recorder.finish()


def _write_scores(scores: dict[str, TemporalScores], out_dir: Path, video: Path, overwrite: bool) -> list[Path]:
    """The scores as JSON, the plots against frame index, and the report."""
    plots = {
        "MSE against the ground truth (full, and modelled: the stages the frame carries)": plot_over_frames(
            {**{m: s.mse for m, s in scores.items()}, **{f"{m} modelled": s.modelled["mse"] for m, s in
            scores.items()}}, "MSE", out_dir / PLOTS["mse"], floors={m: s.floor for m, s in scores.items()},
            overwrite=overwrite,
        ),
        "flicker |ΔI − ΔR|": plot_over_frames(
            {m: s.flicker for m, s in scores.items()}, "flicker", out_dir / PLOTS["flicker"], start=1,
            overwrite=overwrite,
        ),
        "ghosting: MSE in the disoccluded trails": plot_over_frames(
            {m: s.ghosting["mse"] for m, s in scores.items()}, "MSE", out_dir / PLOTS["ghosting"],
            overwrite=overwrite, empty=NO_DISOCCLUSION,
        ),
    }  # fmt: skip
    text = json.dumps({m: s.to_json() for m, s in scores.items()}, indent=1) + "\n"
    atomic_write(out_dir / SCORES, lambda tmp: tmp.write_text(text))
    report = write_sequence_report(out_dir, scores, plots, video, overwrite)
    return [out_dir / SCORES, *plots.values(), report]
