"""Figures and ``sequence_report.html`` for the scores over time of :mod:`comparisons.temporal`.

The report is one self-contained page of :mod:`comparisons.html`: the scores per mode (one :class:`TemporalScores` per
TAA mode or settings; against the full reference and, where given, the modelled one), the plots over the frames
inlined as PNG, and the sequence's MP4 inlined when it is under :data:`VIDEO_EMBED_BYTES`, else linked by its path
relative to the page. Files are written under a temporary name and renamed (:mod:`shared_scene.files`); existing ones
are replaced only when asked.
"""

from __future__ import annotations

import base64
import html
import os
from pathlib import Path
from urllib.parse import quote

import numpy as np

from shared_scene.files import atomic_write, check_targets

from .html import page, png_figure, table
from .plots import figure, figure_png
from .temporal import NO_DISOCCLUSION, TemporalScores

REPORT = "sequence_report.html"
VIDEO_EMBED_BYTES = 20 * 2**20

COLUMNS = [
    ("mode", "mode", ""),
    ("runs", "runs", "{}"),
    ("frames", "frames", "{}"),
    ("final_noise", "final noise", "{:.4g}"),
    ("final_bias2", "final bias²", "{:.4g}"),
    ("floor", "MSE floor", "{:.4g}"),
    ("frames_to_floor", "frames to floor", "{}"),
    ("modelled_final_bias2", "final bias² (modelled)", "{:.4g}"),
    ("modelled_floor", "MSE floor (modelled)", "{:.4g}"),
    ("unmodelled_share", "unmodelled %", "{:.1f}"),
    ("mean_ghosting", "mean ghosting (MSE)", "{:.4g}"),
    ("disoccluded_pixels", "disoccluded px / frame", "{:.1f}"),
    ("mean_flicker", "mean flicker", "{:.4g}"),
    ("mean_trail", "mean trail error", "{:.4g}"),
    ("blur", "blur (converged)", "{:.4g}"),
    ("coverage_final_bias2", "coverage final bias²", "{:.4g}"),
    ("coverage_final_noise", "coverage final noise", "{:.4g}"),
    ("coverage_frames_to_floor", "coverage frames to floor", "{}"),
]


COVERAGE_DEFINITION = (
    " Coverage: the same of the gbuffer's coverage resolved by the same TAA (1 covered, 0 empty) against the "
    "reference's fraction of each pixel's rays that a surface stops, over the pixels either covers: the bias and "
    "noise that stochastic transparency and the jittered silhouettes leave after TAA."
)


class Note(str):
    """A table cell's words in a column of numbers: every number format leaves them as they are."""

    def __format__(self, spec: str) -> str:
        return str(self)


def plot_over_frames(
    curves: dict[str, np.ndarray],
    ylabel: str,
    path: Path,
    log: bool = True,
    floors: dict[str, float] | None = None,
    start: int = 0,
    overwrite: bool = False,
    empty: str | None = None,
) -> Path:
    """A PNG at ``path`` of each labelled curve against the frame index (its first value at frame ``start``: 1 for
    flicker), on a log axis by default (values ≤ 0 are then not drawn), with a dashed horizontal line per entry of
    ``floors``, in the colour of the curve of the same label (grey for another label); ``empty`` written across the
    axes when no curve has a finite value. Returns ``path``."""
    path = Path(path)
    check_targets([path], overwrite)
    plt, fig = figure(720, 400)
    ax = fig.add_axes((0.1, 0.13, 0.62, 0.78))
    colours = {}
    for label, curve in curves.items():
        values = np.asarray(curve, dtype=np.float64)
        (line,) = ax.plot(np.arange(start, start + len(values)), values, label=label)
        colours[label] = line.get_color()
    for label, value in (floors or {}).items():
        ax.axhline(value, linestyle="--", linewidth=1, color=colours.get(label, "grey"), label=f"{label} floor")
    nothing = not any(np.isfinite(np.asarray(c, dtype=np.float64)).any() for c in curves.values())
    if log:
        ax.set_yscale("log")
    if empty is not None and nothing:
        ax.text(0.5, 0.5, empty, transform=ax.transAxes, ha="center", va="center", color="grey")
        frames = max((len(c) for c in curves.values()), default=2)
        ax.set_xlim(start, start + max(frames - 1, 1))
        ax.set_yticks([])
        ax.set_yticks([], minor=True)
    ax.set_xlabel("frame")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)
    data = figure_png(plt, fig)
    atomic_write(path, lambda tmp: tmp.write_bytes(data))
    return path


def video_html(video: Path, out_dir: Path) -> str:
    """A looping ``<video>`` of the MP4: inlined as base64 under :data:`VIDEO_EMBED_BYTES`, else its path relative to
    ``out_dir`` (where the page lives)."""
    video = Path(video)
    if video.stat().st_size < VIDEO_EMBED_BYTES:
        return _video_tag("data:video/mp4;base64," + base64.b64encode(video.read_bytes()).decode("ascii"))
    src = quote(Path(os.path.relpath(video, out_dir)).as_posix())
    note = f"<p class='note'>Linked, not inlined (over {VIDEO_EMBED_BYTES >> 20} MiB): {html.escape(src)}</p>"
    return note + _video_tag(src)


def _video_tag(src: str) -> str:
    return f'<video controls loop><source src="{html.escape(src)}" type="video/mp4"></video>'


def scores_table(scores: dict[str, TemporalScores]) -> str:
    """One row per mode: :data:`COLUMNS` of :meth:`TemporalScores.summary`; a floor never reached says 'never', and
    the ghosting of a sequence without a disoccluded pixel :data:`~comparisons.temporal.NO_DISOCCLUSION`."""
    rows = []
    for mode, s in scores.items():
        row = {"mode": mode, "runs": s.runs, "frames": len(s.mse), **s.summary()}
        row["frames_to_floor"] = "never" if row["frames_to_floor"] is None else row["frames_to_floor"]
        if s.coverage is not None and row["coverage_frames_to_floor"] is None:
            row["coverage_frames_to_floor"] = "never"
        if s.ghosting is not None and not s.disoccluded:
            row["mean_ghosting"] = Note(NO_DISOCCLUSION)
        rows.append(row)
    return table(rows, COLUMNS)


def definitions(scores: dict[str, TemporalScores]) -> str:
    """What each column means, with the first mode's floor settings."""
    first = next(iter(scores.values()))
    coverage = COVERAGE_DEFINITION if first.coverage is not None else ""
    return (
        "<p>Per frame, across the runs: noise = mean per-pixel variance across the runs; bias² = (mean − reference)² "
        "− noise/K − reference noise; MSE = bias² + noise (a run's error against the exact image). The floor is the "
        f"mean MSE of the last {first.tail} frames (no floor yet if the MSE still falls there); frames to floor: the "
        f"first frame from which the MSE stays at or below (1 + {first.within:g}) × the floor. Flicker: mean "
        "|ΔI − ΔR| between consecutive frames. Ghosting: the MSE over the disoccluded pixels, weighted by their count. "
        "Trail error: mean max(0, |I − R| − |raw − R|), the error the history adds over the raw frame. Blur: "
        "1 − E_hf(mean of runs) / E_hf(reference), E_hf the energy of luminance less its 3 × 3 box blur, over the last "
        f"frames (0 as sharp, &gt; 0 blurrier, &lt; 0 noisier).{_modelled(first)}{coverage} The exposure "
        "slider has no effect on this page.</p>"
    )


def _modelled(first: TemporalScores) -> str:
    """What the (modelled) columns mean, where the scores have them."""
    if first.modelled is None:
        return ""
    return (
        " (modelled): the same against the modelled reference, the sum of the reference stages the frames carry "
        f"({html.escape(' + '.join(first.modelled_stages))}), so that the light the frame does not model is not "
        "counted as its error; unmodelled %: what the modelled reference leaves out of the full one, in % of its "
        "mean, averaged over the frames."
    )


def write_sequence_report(
    out_dir: Path,
    scores: dict[str, TemporalScores],
    plots: dict[str, Path],
    video: Path | None,
    overwrite: bool = False,
) -> Path:
    """``out_dir/sequence_report.html``: the definitions, :func:`scores_table`, the plots (caption → PNG file, inlined)
    and the video (:func:`video_html`); the scores travel along as JSON (:meth:`TemporalScores.to_json` per mode).
    Refuses to replace the page unless ``overwrite``. Returns its path."""
    if not scores:
        raise ValueError("scores: no sequence to report")
    out_dir = Path(out_dir)
    target = out_dir / REPORT
    check_targets([target], overwrite)
    figures = "".join(png_figure(Path(p).read_bytes(), caption) for caption, p in plots.items())
    sections = [("What was scored", definitions(scores)), ("Scores per mode", scores_table(scores))]
    sections.append(("Over the frames", f"<div class='row'>{figures}</div>"))
    if video is not None:
        sections.append(("Video", video_html(video, out_dir)))
    text = page("claybench: a sequence over time", sections, {m: s.to_json() for m, s in scores.items()})
    atomic_write(target, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    return target
