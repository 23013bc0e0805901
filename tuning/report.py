"""A tune's outputs: ``pareto.json``, ``recommended.json`` and ``tune_report.html``.

- ``pareto.json``: the budget, the objective (``modelled`` or ``radiance``, :data:`tuning.objective.OBJECTIVES`) and
  the modelled reference (``modelled``: the stages it sums, the share of the full reference it leaves out), the
  space, every completed trial (values and metrics, both errors) and the Pareto set of each host;
- ``recommended.json``: the recommended settings as a settings file (:meth:`Settings.write`) that ``frame``,
  ``sequence`` and ``score`` take with ``--settings``, with the trial and its metrics, the budget, the ``objective``
  and the ``modelled`` reference beside them; absent when no trial fits the budget;
- ``tune_report.html``: the Pareto plot (the objective's relMSE against ms per frame, every trial, the front, the
  budget line and the recommendation), bias² (against both references) and noise apart along the front, each
  parameter's effect (the objective's relMSE against its value, over every trial) and the recommended settings
  beside the defaults, each with its relMSE against the modelled and against the full reference.
"""

from __future__ import annotations

import html
import json
from pathlib import Path

from comparisons.html import page, png_figure, table
from comparisons.plots import figure, figure_png
from shared_scene.files import atomic_write

from .search import TrialRecord, TuneResult

PARETO, RECOMMENDED, REPORT = "pareto.json", "recommended.json", "tune_report.html"
OUTPUTS = (PARETO, RECOMMENDED, REPORT)


def write_outputs(result: TuneResult, out_dir: Path) -> list[Path]:
    """The tune's files in ``out_dir`` (module docstring); returns the paths written."""
    out_dir = Path(out_dir)
    document = {
        "budget_ms": result.budget_ms,
        "objective": result.objective,
        "modelled": result.modelled,
        "space": result.space.as_dict(),
        "trials": [r.as_dict() for r in result.trials],
        "pareto": {host: [r.as_dict() for r in front] for host, front in result.pareto.items()},
        "recommended": None if result.recommended is None else result.recommended.number,
    }
    text = json.dumps(document, indent=1) + "\n"
    atomic_write(out_dir / PARETO, lambda tmp: tmp.write_text(text))
    written = [out_dir / PARETO]
    settings = result.recommended_settings()
    if settings is not None:
        extra = {
            "trial": result.recommended.as_dict(), "budget_ms": result.budget_ms, "objective": result.objective,
            "modelled": result.modelled,
        }  # fmt: skip
        settings.write(out_dir / RECOMMENDED, extra)
        written.append(out_dir / RECOMMENDED)
    page_text = page("claybench: a tune of the frame's settings", _sections(result), document)
    atomic_write(out_dir / REPORT, lambda tmp: tmp.write_text(page_text, encoding="utf-8"))
    return [*written, out_dir / REPORT]


ERRORS = {"relmse_modelled": "relMSE (modelled)", "relmse": "relMSE (full)"}  # the two objectives' headings


def _sections(result: TuneResult) -> list[tuple[str, str]]:
    modelled = result.modelled
    share = modelled["unmodelled_share"]
    what = (
        f"<p>{len(result.trials)} trials. Each rendered the sequence with its settings and scored the TAA output "
        "after the warm-up against per-frame ground truth: relMSE against the modelled reference, the sum of the "
        f"reference stages the frame's stages can write ({html.escape(' + '.join(modelled['stages']))}), and "
        f"against the full reference, which holds {'-' if share is None else f'{share:.1f}'} % more light (what "
        f"the frame does not model); HDR-FLIP, bias² and noise over the runs, ghosting and flicker. The objective "
        f"minimised is <b>{result.objective}</b>: {ERRORS[result.error]}. Its time is the median milliseconds per "
        f"frame after the warm-up, measured where it ran. The budget is {result.budget_ms:g} ms. Timings are "
        "compared only between trials of one host.</p>"
    )
    figures = png_figure(pareto_plot(result), f"{ERRORS[result.error]} against ms per frame: the front and the budget")
    figures += png_figure(parts_plot(result), "bias² (modelled and full) and noise along the front")
    effects = png_figure(effects_plot(result), f"{ERRORS[result.error]} against each parameter, every trial")
    return [
        ("What was tuned", what),
        ("The Pareto front", f"<div class='row'>{figures}</div>"),
        ("Recommended beside the defaults", _comparison(result)),
        ("Each parameter's effect", effects),
    ]


def _comparison(result: TuneResult) -> str:
    rows = []
    for label, record in (("defaults", result.baseline), ("recommended", result.recommended)):
        if record is not None:
            rows.append({"label": label, "trial": record.number, **record.values, **record.metrics})
    if result.recommended is None:
        return "<p>No trial fits the budget: nothing is recommended.</p>" + table(rows, _columns(result))
    return table(rows, _columns(result))


def _columns(result: TuneResult) -> list[tuple[str, str, str]]:
    columns = [("label", "", ""), ("trial", "trial", "{}")]
    columns += [(p.name, p.name, "{}" if p.kind != "float" else "{:.3g}") for p in result.space.parameters]
    metrics = (*ERRORS.items(), ("flip", "FLIP"), ("bias2_modelled", "bias² (modelled)"), ("bias2", "bias² (full)"))
    metrics += (("noise", "noise"), ("ms", "ms"))
    return columns + [(key, heading, "{:.4g}") for key, heading in metrics] + [("host", "host", "")]


def _front(result: TuneResult) -> list[TrialRecord]:
    return max(result.pareto.values(), key=len) if result.pareto else []


def _against_ms(draw, ylabel: str | None = None) -> bytes:
    """A PNG of ``draw(ax)``'s curves against ms per frame, on a log y axis."""
    plt, fig = figure(640, 400)
    ax = fig.add_axes((0.17, 0.13, 0.79, 0.8))
    draw(ax)
    ax.set_xlabel("ms per frame")
    if ylabel:
        ax.set_ylabel(ylabel)
    ax.set_yscale("log")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return figure_png(plt, fig)


def pareto_plot(result: TuneResult) -> bytes:
    """Every trial (grey), the front of the busiest host, the budget line and the recommendation, as PNG."""

    def draw(ax):
        error = result.error
        ax.scatter([r.metrics["ms"] for r in result.trials], [r.metrics[error] for r in result.trials],
                   color="0.7", s=14, label="trials")  # fmt: skip
        ordered = sorted(_front(result), key=lambda r: r.metrics["ms"])
        ax.plot([r.metrics["ms"] for r in ordered], [r.metrics[error] for r in ordered], "o-", label="Pareto front")
        ax.axvline(result.budget_ms, linestyle="--", color="k", linewidth=1, label="budget")
        for label, record, marker in (("defaults", result.baseline, "s"), ("recommended", result.recommended, "*")):
            if record is not None:
                ax.plot(record.metrics["ms"], record.metrics[error], marker, markersize=12, label=label)

    return _against_ms(draw, ERRORS[result.error])


def parts_plot(result: TuneResult) -> bytes:
    """bias² (against the modelled and the full reference) and noise of the front's trials against their ms, as
    PNG."""

    def draw(ax):
        ordered = sorted(_front(result), key=lambda r: r.metrics["ms"])
        for key, label in (("bias2_modelled", "bias² (modelled)"), ("bias2", "bias² (full)"), ("noise", "noise")):
            ax.plot(
                [r.metrics["ms"] for r in ordered], [max(r.metrics[key], 1e-12) for r in ordered], "o-", label=label
            )

    return _against_ms(draw)


def effects_plot(result: TuneResult) -> bytes:
    """One panel per parameter: every trial's error (the objective's) against the parameter's value (choices at
    their index)."""
    params = result.space.parameters
    cols = min(4, len(params))
    rows = -(-len(params) // cols)
    plt, fig = figure(240 * cols, 200 * rows)
    for i, p in enumerate(params):
        ax = fig.add_subplot(rows, cols, i + 1)
        values = [r.values[p.name] for r in result.trials]
        errors = [r.metrics[result.error] for r in result.trials]
        if p.kind == "choice":
            ax.scatter([list(p.choices).index(v) for v in values], errors, s=10)
            ax.set_xticks(range(len(p.choices)), [str(c) for c in p.choices], fontsize=7)
        else:
            ax.scatter(values, errors, s=10)
            if p.log:
                ax.set_xscale("log")
        ax.set_title(p.name, fontsize=9)
        ax.set_yscale("log")
        ax.tick_params(labelsize=7)
    fig.tight_layout()
    return figure_png(plt, fig)
