"""``report.html``: a comparison's page (:mod:`comparisons.html`), of the scores.json document of
:mod:`comparisons.score`.

Sections: what was compared; the score tables (with radiance: each stage's, the radiance against the modelled
reference beside it and what that leaves out, each with its verdict); with radiance, a viewer
(:func:`comparisons.html.viewer`) over realtime and reference; realtime and reference side by side: radiance drawn on
canvases under the exposure slider, display images (albedo, normals) as PNG; the error heatmaps; then the sections of
the appendices a layer above adds (:class:`comparisons.io.Appendix`).
"""

from __future__ import annotations

import html
import json
from collections.abc import Sequence

import numpy as np

from shared_scene.imageio import linear_to_srgb, stage_image, stage_names
from shared_scene.layers import AO, RADIANCE

from .geometry import vec
from .html import image_png, linear_canvas, page, png_figure, table, viewer
from .plots import heatmap
from .verdict import verdict_words

VIEWER_PAIRS = 4  # realtime/reference pairs in the viewer, with the error image nine: one key each


def render(scores: dict, images: dict, heatmaps: dict[str, bytes], appended: Sequence[tuple[str, str]] = ()) -> str:
    """The claybench report of ``scores`` (the scores.json document of :mod:`comparisons.score`), its images and
    its error heatmaps (titled by :data:`comparisons.io.HEATMAPS`), then the ``appended`` (heading, inner HTML)
    sections."""
    sections = [
        ("What was compared", _intro(scores)),
        ("Geometry: gbuffer against the reference AOVs", _geometry(scores["geometry"]["mean"])),
    ]
    if "decomposition" in scores["geometry"]:
        sections.append(("Bias and noise across runs", _decomposition(scores["geometry"]["decomposition"])))
    sections.append(("Albedo image metrics (run 0, pixels both cover)", _albedo(scores["albedo_image"])))
    if scores.get("radiance"):
        sections.append(("Radiance against the reference stages (run 0, pixels both cover)", _radiance(scores)))
    if scores.get("ao"):
        sections.append(("Ambient occlusion against the reference AO (pixels both cover)", _ao(scores["ao"])))
    if scores.get("shadows"):
        sections.append(("Shadow maps against exact visibility (covered pixels of every run)", _shadows(scores)))
    if images.get("stages"):
        sections.append(("Each stage across the runs: realtime, reference, bias and noise", _stage_maps(images)))
    if "R" in images["run"]:
        sections.append(("Viewer: realtime against reference", _viewer(images)))
    sections.append(("Side by side (the exposure slider applies to radiance)", _side_by_side(images)))
    maps = "".join(png_figure(data, title) for title, data in heatmaps.items())
    sections.append(("Error maps (run 0; grey: not defined there)", f"<div class='row'>{maps}</div>"))
    sections.extend(appended)
    return page("claybench: realtime against ground truth", sections, scores)


def _intro(scores: dict) -> str:
    frame, ref = scores["realtime"], scores["reference"]
    return (
        f"<p class='note'>{html.escape(scores['note'])}</p>"
        f"<p>Realtime: frame {frame.get('frame')}, {scores['geometry']['runs']} run(s), seeds {frame.get('seeds')}, "
        f"settings {html.escape(json.dumps(frame.get('settings')))}. Reference: {ref.get('seeds')} seeds × "
        f"{ref.get('spp')} spp (the radiance), × {ref.get('one_bounce_spp', ref.get('spp'))} spp (every other stage, "
        f"AO and the AOVs), meshes at {ref.get('mesh_factor')}× the model resolution. Crop: "
        f"{scores.get('crop') or 'none'}.</p>"
    )


def _geometry(g: dict) -> str:
    rows = [
        {"what": "holes (covered reference pixels left empty)", "value": 100 * g["holes"], "unit": "%"},
        {"what": "extra (covered pixels empty in the reference)", "value": 100 * g["extra"], "unit": "%"},
    ]
    for key, label, unit in (
        ("depth_voxels", "depth error |ΔZ|", "voxels"),
        ("normal_degrees", "normal error", "degrees"),
        ("albedo_abs", "albedo error max |Δ| (linear)", ""),
        ("albedo_delta_e2000", "albedo ΔE2000", ""),
    ):
        s = g[key]
        rows.append({"what": label, "value": s["mean"], **{k: s[k] for k in ("median", "p95", "p99")}, "unit": unit})
    rows.append({"what": "depth error, signed mean", "value": g["depth_signed_mean_voxels"], "unit": "voxels"})
    cols = [("what", "score", ""), ("value", "mean", "{:.4g}"), ("median", "median", "{:.4g}")]
    cols += [("p95", "p95", "{:.4g}"), ("p99", "p99", "{:.4g}"), ("unit", "unit", "")]
    return table(rows, cols)


def _decomposition(parts: dict) -> str:
    rows = [{"image": k, **v} for k, v in parts.items()]
    cols = [("image", "image", ""), ("mse_measured", "MSE measured", "{:.4g}")]
    cols += [("bias2", "bias² (unbiased)", "{:.4g}"), ("bias2_stderr", "± s.e.", "{:.2g}")]
    cols += [("noise", "noise (variance)", "{:.4g}"), ("reference_noise", "reference noise", "{:.4g}")]
    cols += [("mse", "MSE (bias² + noise)", "{:.4g}"), ("bias_below_noise", "bias below the noise", "")]
    text = (
        "<p>Across the runs: bias² = (mean − reference)² − noise/K − reference noise, so the reference's own noise "
        "is subtracted rather than counted as error; 'bias below the noise' means bias² is under two standard "
        "errors.</p>"
    )
    return text + table(rows, cols)


def _albedo(a: dict) -> str:
    row = {**a, "rel_mse_label": f"ε = {a['rel_mse_epsilon']:g}", "smape_label": f"ε = {a['smape_epsilon']:g}"}
    cols = [("pixels", "pixels", "{:,}"), ("mse", "MSE", "{:.4g}"), ("rel_mse", "relMSE", "{:.4g}")]
    cols += [("rel_mse_label", "relMSE ε", ""), ("smape", "SMAPE", "{:.4g}"), ("smape_label", "SMAPE ε", "")]
    cols += [("psnr", "PSNR (dB)", "{:.2f}"), ("flip_ldr", "FLIP (LDR)", "{:.4f}"), ("delta_e2000", "ΔE2000", "{:.3f}")]
    return table([row], cols)


MODELLED_ROW = "radiance (modelled)"  # the radiance against the modelled reference, in the tables


def radiance_rows(radiance: dict, modelled: dict) -> dict[str, dict]:
    """The radiance tables' rows (the report's and the command line's): each stage against its reference, and the
    radiance against the modelled reference (:data:`MODELLED_ROW`) right after the radiance against the full one."""
    rows = {}
    for stage, s in radiance.items():
        rows[stage] = s
        if stage == RADIANCE and modelled:
            rows[MODELLED_ROW] = modelled["radiance"]
    return rows


def verdict_cells(v: dict) -> dict:
    """A verdict's table cells: its words (or why there is none), the passing % and the per-test level α'."""
    passing = v["passing_fraction"]
    return {
        "verdict": verdict_words(v) or v["reason"],
        "passing": None if passing is None else 100 * passing,
        "threshold": v.get("threshold"),
    }


VERDICT_COLUMNS = [
    ("passing", "pass %", "{:.2f}"),
    ("threshold", "α′ (per test)", "{:.2g}"),
    ("verdict", "verdict", ""),
]


def _radiance(scores: dict) -> str:
    rows = [
        {"stage": stage, **s, **s.get("decomposition", {}), **verdict_cells(s["verdict"])}
        for stage, s in radiance_rows(scores["radiance"], scores.get("modelled", {})).items()
    ]
    cols = [("stage", "stage", ""), ("rel_mse", "relMSE", "{:.4g}"), ("smape", "SMAPE", "{:.4g}")]
    cols += [
        ("psnr", "PSNR (dB)", "{:.2f}"),
        ("flip_hdr", "FLIP (HDR)", "{:.4f}"),
        ("flip_ldr", "FLIP (LDR)", "{:.4f}"),
    ]
    cols += [("delta_e2000", "ΔE2000", "{:.3f}"), ("bias2", "bias²", "{:.4g}"), ("noise", "noise", "{:.4g}")]
    return _modelled(scores.get("modelled", {})) + table(rows, cols + VERDICT_COLUMNS) + VERDICT_NOTE


VERDICT_NOTE = (
    "<p>Verdict, as Mitsuba's render tests give one: per covered pixel and channel, t = (mean over the runs − "
    "reference) / √(noise of that mean + the reference's), two-sided p from Student's t with the Welch–Satterthwaite "
    "degrees of freedom; a value passes when p &gt; α′ = 1 − (1 − 0.01)^(1/M) over the M values tested (Šidák), "
    "and the stage is within noise when at least 99.75 % pass. With few runs its power is low: within noise means "
    "no evidence of bias at that power.</p>"
)


def _modelled(m: dict) -> str:
    """What the modelled reference sums and what it leaves out, above the table."""
    if not m:
        return ""
    stages = " + ".join(f"<code>{html.escape(s)}</code>" for s in m["stages"])
    share = "-" if m["unmodelled_share"] is None else f"{m['unmodelled_share']:.1f}"
    text = (
        f"<p>The radiance is scored twice: against the full reference and against the modelled one, {stages}, the "
        f"reference stages the frame carries. The modelled reference leaves out <b>{share} %</b> of the full "
        "reference's radiance over the pixels both cover (light the frame does not model), which the full score "
        "counts as bias and the modelled score does not."
    )
    if m["unmatched"]:
        missing = ", ".join(f"<code>{html.escape(s)}</code>" for s in m["unmatched"])
        text += f" The frame's {missing} has no reference stage: it is not summed."
    return text + "</p>"


def _ao(ao: dict) -> str:
    if "skipped" in ao:
        return f"<p class='note'>{html.escape(ao['skipped'])}</p>"
    row = {**ao, **ao.get("decomposition", {})}
    cols = [
        ("pixels", "pixels", "{:,}"),
        ("mean", "realtime mean", "{:.4f}"),
        ("reference_mean", "reference mean", "{:.4f}"),
    ]
    cols += [("mse", "MSE (run 0)", "{:.4g}"), ("mean_abs", "mean |Δ| (run 0)", "{:.4g}")]
    cols += [("bias2", "bias²", "{:.4g}"), ("bias2_stderr", "± s.e.", "{:.2g}"), ("noise", "noise", "{:.4g}")]
    return table([{**row, **verdict_cells(ao["verdict"])}], cols + VERDICT_COLUMNS)


def _stage_maps(images: dict) -> str:
    """Per scored stage: run 0's image and the reference's (radiance on canvases under the exposure slider, AO as
    grey PNGs), the bias map (mean over the runs − reference, averaged over the channels) and the noise map (the
    variance across the runs, averaged over the channels)."""
    run, ref = images["run"], images["reference"]
    rows = []
    for stage, parts in images["stages"].items():
        if stage == AO:
            grey = [np.repeat(np.clip(np.asarray(p[AO], dtype=np.float64), 0, 1)[..., None], 3, -1) for p in (run, ref)]
            shown = [
                png_figure(image_png(g), f"{side} AO") for g, side in zip(grey, ("realtime", "reference"), strict=True)
            ]
        else:
            shown = [
                linear_canvas(stage_image(p, stage), f"{side} {stage}")
                for p, side in ((run, "realtime"), (ref, "reference"))
            ]
        bias = parts.bias if parts.bias.ndim == 2 else parts.bias.mean(-1)
        noise = parts.variance if parts.variance.ndim == 2 else parts.variance.mean(-1)
        shown.append(png_figure(heatmap(bias, f"{stage}: bias", "mean − reference", cmap="coolwarm"), f"{stage} bias"))
        shown.append(png_figure(heatmap(noise, f"{stage}: noise", "variance across runs"), f"{stage} noise"))
        rows.append(f"<div class='row'>{''.join(shown)}</div>")
    return "".join(rows)


def _shadows(scores: dict) -> str:
    rows = [
        {"light": light, **{k: 100 * v if k != "pixels" else v for k, v in s.items()}}
        for light, s in scores["shadows"].items()
    ]
    cols = [("light", "light", ""), ("pixels", "pixels", "{:,}"), ("disagree", "disagree %", "{:.2f}")]
    cols += [("leak", "leak % (lit, exactly shadowed)", "{:.2f}"), ("over", "over % (shadowed, exactly lit)", "{:.2f}")]
    cols += [("bias", "bias % (leak − over)", "{:.2f}")]
    return table(rows, cols)


def _side_by_side(images: dict) -> str:
    run, ref = images["run"], images["reference"]

    def normals(channels):
        covered = channels["coverage"][..., None] > 0
        return image_png(np.where(covered, 0.5 + 0.5 * vec(channels, "N", "XYZ"), 0.0))

    figures = (
        png_figure(image_png(linear_to_srgb(vec(run, "albedo", "RGB"))), "realtime albedo (run 0)"),
        png_figure(image_png(linear_to_srgb(vec(ref, "albedo", "RGB"))), "reference albedo"),
        png_figure(normals(run), "realtime normal"),
        png_figure(normals(ref), "reference normal"),
        linear_canvas(np.stack([ref[c] for c in "RGB"], -1), "reference radiance"),
    )
    if "R" in run:
        figures = (*figures, linear_canvas(np.stack([run[c] for c in "RGB"], -1), "realtime radiance (run 0)"))
    return f"<div class='row'>{''.join(figures)}</div>"


def _viewer(images: dict) -> str:
    """Run 0's radiance and light layers (as many as nine keys allow) against the reference's stages of the same
    names, then |realtime − reference| of the radiance where both cover."""
    run, ref = images["run"], images["reference"]
    stages = [name for name in stage_names(run) if stage_image(ref, name) is not None][:VIEWER_PAIRS]
    shown = [
        (f"{side} {name}", stage_image(planes, name))
        for name in stages
        for side, planes in (("realtime", run), ("reference", ref))
    ]
    both = ((run["coverage"] > 0) & (ref["coverage"] > 0))[..., None]
    error = np.where(both, np.abs(stage_image(run, RADIANCE) - stage_image(ref, RADIANCE)), 0.0)
    return viewer([*shown, ("|realtime − reference| radiance", error)])
