"""The sweeps of :mod:`tuning.sweeps` as an appendix to the comparison (:class:`comparisons.io.Appendix`): their rows
under ``sweeps`` in ``scores.json`` ({setting: rows}, each row its ``value`` and the scores of
:func:`tuning.sweeps.sweep_row` or :func:`tuning.sweeps.light_sweeps`), and a section per setting in
``report.html``: each metric plotted against the setting's values, then the rows as a table.
"""

from __future__ import annotations

from comparisons.html import png_figure, table
from comparisons.io import Appendix
from comparisons.plots import figure, figure_png
from comparisons.score import json_values

SWEEP_METRICS = (
    ("holes", "holes (fraction)"),
    ("extra", "extra (fraction)"),
    ("depth_voxels", "depth error, mean |ΔZ| (voxels)"),
    ("normal_degrees", "normal error, mean (degrees)"),
    ("albedo_delta_e2000", "albedo ΔE2000, mean"),
    ("splats", "kept splats"),
    ("bias2", "bias² (stage, mean over pixels)"),
    ("noise", "noise, variance per run (mean over pixels)"),
    ("sky_bias2", "sky light bias² (direct.environment)"),
    ("sky_noise", "sky light noise (direct.environment)"),
    ("ms", "stage time (ms, median)"),
)


def sweeps_appendix(sweeps: dict) -> Appendix:
    """The appendix of ``sweeps`` ({setting: rows}; empty when nothing was swept): module docstring."""
    rows = json_values(sweeps)
    return Appendix("sweeps", rows, [(f"Sweep: {setting}", _sweep(setting, r)) for setting, r in rows.items()])


def sweep_plot(rows: list[dict], setting: str, metrics: list[tuple[str, str]], title: str) -> bytes:
    """One line per metric (key, label) of ``rows`` (dicts with ``value`` and the metrics) against ``setting``."""
    plt, fig = figure(640, 360)
    ax = fig.add_axes((0.1, 0.14, 0.62, 0.74))
    xs = [r["value"] for r in rows]
    for key, label in metrics:
        ax.plot(xs, [r[key] for r in rows], marker="o", label=label)
    ax.set_xlabel(setting)
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)
    return figure_png(plt, fig)


def _sweep(setting: str, rows: list[dict]) -> str:
    metrics = [(key, label) for key, label in SWEEP_METRICS if key in rows[0]]
    figures = "".join(png_figure(sweep_plot(rows, setting, [(key, label)], label), label) for key, label in metrics)
    cols = [("value", setting, "{}")] + [(k, label, "{:.4g}") for k, label in metrics]
    return f"<div class='row'>{figures}</div>" + table(rows, cols)
