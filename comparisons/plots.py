"""Figures for the reports, as PNG bytes: per-pixel error heatmaps with a colour bar, and the Agg figures every plot
is drawn on (:func:`figure`, :func:`figure_png`).

Matplotlib runs with the Agg backend (no display needed). Heatmaps show NaN (no value there) in grey.
"""

from __future__ import annotations

import io

import numpy as np


def figure(width_px: int, height_px: int):
    """``(pyplot, figure)``: an Agg figure of the given size in pixels."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    dpi = 100
    return plt, plt.figure(figsize=(width_px / dpi, height_px / dpi), dpi=dpi)


def figure_png(plt, fig) -> bytes:
    """The figure as PNG bytes; closes it."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    plt.close(fig)
    return buffer.getvalue()


def heatmap(values: np.ndarray, title: str, unit: str, vmax: float | None = None, cmap: str = "magma") -> bytes:
    """``values`` (H, W) as a heatmap from 0 (or -vmax for a diverging map) to ``vmax`` (default: the 99th
    percentile of |values|), with a labelled colour bar."""
    v = np.asarray(values, dtype=np.float64)
    finite = np.abs(v[np.isfinite(v)])
    top = vmax if vmax is not None else (float(np.percentile(finite, 99)) if finite.size else 1.0)
    top = top if top > 0 else 1.0
    h, w = v.shape
    plt, fig = figure(min(900, max(400, w + 160)), min(700, max(260, int((w + 160) * h / w * 0.9) + 60)))
    ax = fig.add_axes((0.02, 0.06, 0.78, 0.84))
    colours = plt.get_cmap(cmap).with_extremes(bad="#888888")
    lo = -top if cmap in ("coolwarm", "RdBu_r", "bwr") else 0.0
    image = ax.imshow(np.ma.masked_invalid(v), cmap=colours, vmin=lo, vmax=top, interpolation="nearest")
    ax.set_title(title, fontsize=10)
    ax.set_axis_off()
    bar = fig.colorbar(image, cax=fig.add_axes((0.83, 0.1, 0.03, 0.76)))
    bar.set_label(unit, fontsize=9)
    return figure_png(plt, fig)
