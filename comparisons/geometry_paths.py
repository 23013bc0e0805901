"""The two geometry paths side by side (``claybench compare-geometry``): per path (:data:`realtime.settings.
GEOMETRIES`: the point splatter and the brick engine), the same scene scored against the same reference — the gbuffer
against the reference's AOVs (:mod:`comparisons.geometry`: holes, extra pixels, depth error in voxels, normal
error), the radiance against the full and the modelled reference (relMSE, FLIP) — and the median milliseconds of
its runs' geometry stage (the ``splat`` timer: whichever path drew the gbuffer) and of their whole frame, each also
in units of C, the raw scatter of :mod:`realtime.scatter_rate` measured in the same run.

"Closer to the truth" compares the radiance's relMSE against the modelled reference (what both paths light is the
same; only the geometry differs); "faster" compares the geometry stage.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from realtime.frame import SPLAT
from shared_scene.files import atomic_write, check_targets
from shared_scene.layers import RADIANCE

from . import html
from .score import Scores, json_values

OUTPUTS = ("geometry_paths.json", "geometry_paths.html")
COLUMNS = [
    ("path", "path", ""),
    ("holes_percent", "holes %", "{:.3f}"),
    ("extra_percent", "extra %", "{:.3f}"),
    ("depth_median_voxels", "|ΔZ| median (voxels)", "{:.3f}"),
    ("depth_p95_voxels", "|ΔZ| p95 (voxels)", "{:.2f}"),
    ("normal_median_degrees", "normal median (°)", "{:.2f}"),
    ("rel_mse", "relMSE", "{:.4g}"),
    ("rel_mse_modelled", "relMSE (modelled)", "{:.4g}"),
    ("flip_ldr", "FLIP (LDR)", "{:.4f}"),
    ("geometry_ms", "geometry ms", "{:.1f}"),
    ("geometry_C", "geometry C", "{:.2f}"),
    ("frame_ms", "frame ms", "{:.1f}"),
    ("frame_C", "frame C", "{:.2f}"),
]


def path_row(path: str, scores: Scores, timing: list[dict[str, float]], c_ms: float) -> dict:
    """One path's row (module docstring) from its scores and its runs' timers."""
    g = scores.geometry["mean"]
    radiance = scores.radiance.get(RADIANCE, {})
    modelled = scores.modelled.get("radiance", {}) if scores.modelled else {}
    geometry_ms = float(np.median([t[SPLAT] for t in timing]))
    frame_ms = float(np.median([sum(t.values()) for t in timing]))
    return {
        "path": path,
        "holes_percent": 100.0 * g["holes"],
        "extra_percent": 100.0 * g["extra"],
        "depth_median_voxels": g["depth_voxels"]["median"],
        "depth_p95_voxels": g["depth_voxels"]["p95"],
        "normal_median_degrees": g["normal_degrees"]["median"],
        "rel_mse": radiance.get("rel_mse"),
        "rel_mse_modelled": modelled.get("rel_mse"),
        "flip_ldr": radiance.get("flip_ldr"),
        "geometry_ms": geometry_ms,
        "geometry_C": geometry_ms / c_ms,
        "frame_ms": frame_ms,
        "frame_C": frame_ms / c_ms,
        "C_ms": c_ms,
        "runs": scores.geometry["runs"],
    }


def verdict(rows: list[dict]) -> str:
    """Which path is closer to the truth and which is faster, and by how much (module docstring)."""
    key = "rel_mse_modelled" if all(r["rel_mse_modelled"] is not None for r in rows) else "rel_mse"
    parts = []
    if all(r[key] is not None for r in rows):
        best, other = sorted(rows, key=lambda r: r[key])
        ratio = other[key] / best[key] if best[key] > 0 else float("inf")
        parts.append(
            f"{best['path']} is closer to the truth ({key} {best[key]:.4g} against {other[key]:.4g}, {ratio:.2f}×)"
        )
    fast, slow = sorted(rows, key=lambda r: r["geometry_ms"])
    parts.append(
        f"{fast['path']} draws its gbuffer faster ({fast['geometry_C']:.2f} C against {slow['geometry_C']:.2f} C, "
        f"{slow['geometry_ms'] / fast['geometry_ms']:.2f}×; C = {fast['C_ms']:.1f} ms in this run)"
    )
    return "; ".join(parts) + "."


def write(rows: list[dict], scene: str, out_dir: Path, overwrite: bool = False) -> list[Path]:
    """``geometry_paths.json`` (the rows and the verdict) and ``geometry_paths.html`` (one table, one section, each
    path's own report linked); returns their paths."""
    targets = [Path(out_dir) / name for name in OUTPUTS]
    check_targets(targets, overwrite)
    doc = {"scene": scene, "rows": rows, "verdict": verdict(rows)}
    atomic_write(targets[0], lambda tmp: tmp.write_text(json.dumps(json_values(doc), indent=1) + "\n"))
    links = " ".join(f'<a href="{r["path"]}/report.html">{r["path"]}</a>' for r in rows)
    inner = html.table(rows, COLUMNS) + f"<p>{verdict(rows)}</p><p>each path's own report: {links}</p>"
    page = html.page(
        f"geometry paths: {scene}", [("the splatter and the bricks, one reference", inner)], json_values(doc)
    )
    atomic_write(targets[1], lambda tmp: tmp.write_text(page, encoding="utf-8"))
    return targets
