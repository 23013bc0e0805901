"""A comparison on disk: ``scores.json`` (:meth:`Scores.to_json`), ``report.html`` (:mod:`comparisons.report`),
``errors.exr`` and the error heatmap PNGs (channels in :mod:`comparisons.score`); with the :class:`Appendix` of each
section a layer above adds, which comparisons writes without knowing what it holds."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from shared_scene.files import atomic_write, check_targets
from shared_scene.imageio import write_exr

from . import plots, report
from .score import Scores, json_values

HEATMAPS = {  # error map → (file, title, unit, colour-bar top (None: the 99th percentile), colour map)
    "depth": ("error_depth.png", "depth error |ΔZ|", "voxels", None, "magma"),
    "normal": ("error_normal.png", "normal error", "degrees", None, "magma"),
    "delta_e": ("error_albedo.png", "albedo ΔE2000", "ΔE2000", None, "magma"),
    "coverage": ("error_coverage.png", "coverage: -1 hole, +1 extra", "", 1.0, "coolwarm"),
}
OUTPUTS = ("scores.json", "report.html", "errors.exr", *(v[0] for v in HEATMAPS.values()))


@dataclass(frozen=True)
class Appendix:
    """A section that a layer above adds to a comparison: ``value`` under ``key`` in ``scores.json``, after the
    scores' own keys (as :func:`comparisons.score.json_values`), and ``sections``, (heading, inner HTML) of
    :mod:`comparisons.html`, at the end of ``report.html``."""

    key: str
    value: object
    sections: Sequence[tuple[str, str]] = ()


def error_channels(images: dict) -> dict[str, np.ndarray]:
    """The planes of ``errors.exr`` (:mod:`comparisons.score`)."""
    e = images["errors"]
    out = {
        "depth_voxels": e["depth"],
        "normal_degrees": e["normal"],
        "albedo_abs": e["albedo"],
        "albedo_delta_e2000": e["delta_e"],
        "coverage": e["coverage"],
    }
    if "decomposition" in images:
        albedo, coverage = images["decomposition"]["albedo"], images["decomposition"]["coverage"]
        out.update({f"albedo.bias.{c}": albedo.bias[..., i] for i, c in enumerate("RGB")})
        out.update({f"albedo.noise.{c}": albedo.variance[..., i] for i, c in enumerate("RGB")})
        out.update({"coverage.bias": coverage.bias, "coverage.noise": coverage.variance})
    return out


def error_heatmaps(images: dict) -> dict[str, bytes]:
    """PNG heatmaps, with colour bars, of run 0's error maps (:data:`HEATMAPS`), by title."""
    e = images["errors"]
    return {
        title: plots.heatmap(e[key], title, unit, top, cmap) for key, (_, title, unit, top, cmap) in HEATMAPS.items()
    }


def write_scores(
    scores: Scores, out_dir: Path, overwrite: bool = False, appendices: Sequence[Appendix] = ()
) -> list[Path]:
    """Every output (module docstring), the ``appendices`` in their order; refuses to replace files unless asked, and
    an appendix whose key the scores already hold. Returns :data:`OUTPUTS`' paths."""
    out_dir = Path(out_dir)
    targets = [out_dir / name for name in OUTPUTS]
    check_targets(targets, overwrite)
    doc = scores.to_json()
    for appendix in appendices:
        if appendix.key in doc:
            raise ValueError(f"appendix {appendix.key!r}: scores.json already has that key")
        doc[appendix.key] = json_values(appendix.value)
    heatmaps = error_heatmaps(scores.images)
    atomic_write(targets[0], lambda tmp: tmp.write_text(json.dumps(doc, indent=1) + "\n"))
    page = report.render(doc, scores.images, heatmaps, [s for a in appendices for s in a.sections])
    atomic_write(targets[1], lambda tmp: tmp.write_text(page, encoding="utf-8"))
    write_exr(targets[2], {k: np.nan_to_num(v, nan=0.0) for k, v in error_channels(scores.images).items()})
    for name, title, *_ in HEATMAPS.values():
        atomic_write(out_dir / name, lambda tmp, data=heatmaps[title]: tmp.write_bytes(data))
    return targets
