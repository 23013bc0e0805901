"""``comparisons.score``: a realtime output folder against a ground-truth folder → scores, error images, report.

Inputs: a folder from ``claybench frame`` (``gbuffer_<k>.exr`` per run, ``frame.json``) and one from ``claybench gt``
(``reference.exr``, ``reference.json``) of the same scene and camera. The realtime frame has no lighting yet, so
what exists is scored: the gbuffer against the reference AOVs (:mod:`comparisons.geometry`), and the albedo image
with the image metrics (:mod:`comparisons.metrics`) over the pixels both cover. The report says so.

``scores.json`` (format ``claybench-scores``, version 1), a stable schema:

- ``realtime``: the frame.json document; ``reference``: the reference.json document;
- ``lighting``: false while the realtime frame carries no radiance, with ``note`` saying what was scored instead;
- ``geometry``: ``runs``; ``per_run`` and ``mean``, each with ``holes`` and ``extra`` (fractions),
  ``depth_voxels``, ``normal_degrees``, ``albedo_abs`` and ``albedo_delta_e2000`` (each ``mean``, ``median``,
  ``p95``, ``p99``, ``max``, ``count``, of absolute values), ``depth_signed_mean_voxels``; with ≥ 2 runs
  ``decomposition`` of ``coverage``, ``depth`` (metres²) and ``albedo``, each as :class:`Decomposition`.as_dict;
- ``albedo_image``: ``mse``, ``rel_mse`` with ``rel_mse_epsilon``, ``smape`` with ``smape_epsilon``, ``psnr``,
  ``flip_ldr``, ``delta_e2000``, over ``pixels`` pixels (run 0, sRGB display values for PSNR, FLIP and ΔE);
- ``crop``: ``[y0, y1, x0, x1]`` when the scores cover a crop, else null;
- ``sweeps``: lists of rows (``setting``, ``value``, and the mean geometry scores flattened), when given.

Outputs: ``scores.json``, ``report.html``, the heatmaps ``error_depth.png``, ``error_normal.png``,
``error_albedo.png`` and ``error_coverage.png``, and ``errors.exr`` (run 0: ``depth_voxels``, ``normal_degrees``,
``albedo_abs``, ``albedo_delta_e2000``, ``coverage`` = -1 hole / +1 extra; with ≥ 2 runs ``albedo.bias.R`` …,
``albedo.noise.R`` …, ``coverage.bias``, ``coverage.noise``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from realtime.gbuffer import read_runs
from shared_scene.errors import ClaybenchError
from shared_scene.files import atomic_write, refuse_existing
from shared_scene.imageio import linear_to_srgb, write_exr

from . import metrics, plots, report
from .geometry import decompositions, error_maps, reference_masks, score_geometry, vec

FORMAT = "claybench-scores"
HEATMAPS = {  # error map → (file, title, unit, colour-bar top (None: the 99th percentile), colour map)
    "depth": ("error_depth.png", "depth error |ΔZ|", "voxels", None, "magma"),
    "normal": ("error_normal.png", "normal error", "degrees", None, "magma"),
    "delta_e": ("error_albedo.png", "albedo ΔE2000", "ΔE2000", None, "magma"),
    "coverage": ("error_coverage.png", "coverage: -1 hole, +1 extra", "", 1.0, "coolwarm"),
}
OUTPUTS = ("scores.json", "report.html", "errors.exr", *(v[0] for v in HEATMAPS.values()))
NOTE = (
    "The realtime frame has no lighting yet: this report scores what exists, the gbuffer (coverage, depth, normals, "
    "albedo) against the ground truth's AOVs, and the albedo image with the image metrics."
)


def albedo_image_scores(run: dict, reference: dict) -> dict:
    """Image metrics of run 0's albedo against the reference's, over the pixels both cover."""
    covered_ref, _ = reference_masks(reference)
    mask = covered_ref & (np.asarray(run["coverage"]) > 0)
    a_rt, a_gt = vec(run, "albedo", "RGB"), vec(reference, "albedo", "RGB")
    d_rt, d_gt = linear_to_srgb(a_rt), linear_to_srgb(a_gt)
    return {
        "pixels": int(mask.sum()),
        "mse": metrics.mse(a_rt, a_gt, mask),
        "rel_mse": metrics.rel_mse(a_rt, a_gt, mask),
        "rel_mse_epsilon": metrics.REL_MSE_EPSILON,
        "smape": metrics.smape(a_rt, a_gt, mask),
        "smape_epsilon": metrics.SMAPE_EPSILON,
        "psnr": metrics.psnr(d_rt, d_gt, mask),
        "flip_ldr": metrics.flip(d_rt, d_gt, hdr=False, mask=mask),
        "delta_e2000": metrics.delta_e2000(d_rt, d_gt, mask),
    }


def check_same_view(frame: dict, ref_meta: dict, realtime_dir: Path, reference_dir: Path) -> None:
    if list(frame.get("resolution", [])) != list(ref_meta.get("resolution", [])):
        raise ClaybenchError(
            f"{realtime_dir}/frame.json: resolution: {frame.get('resolution')} differs from "
            f"{reference_dir}/reference.json's {ref_meta.get('resolution')}; render both from the same camera"
        )


def compare(
    realtime_dir: Path, reference_dir: Path, sweeps: dict | None = None, box: tuple[int, int, int, int] | None = None
) -> tuple[dict, dict]:
    """(scores, per-pixel images) of the realtime folder against the reference folder (module docstring), over the
    crop ``box`` (y0, y1, x0, x1) when given."""
    from offline.reference import read_reference

    runs, frame = read_runs(realtime_dir)
    reference, ref_meta = read_reference(reference_dir)
    check_same_view(frame, ref_meta, Path(realtime_dir), Path(reference_dir))
    if box is not None:
        h, w = reference["coverage"].shape
        y0, y1, x0, x1 = box
        if not (0 <= y0 < y1 <= h and 0 <= x0 < x1 <= w):
            raise ClaybenchError(f"crop: {box} is not inside the {w}x{h} image (y0 < y1 <= {h}, x0 < x1 <= {w})")
        runs = [{k: metrics.crop(v, box) for k, v in r.items()} for r in runs]
        reference = {k: metrics.crop(v, box) for k, v in reference.items()}
    voxel = frame["instance_voxel"]
    scores = {
        "format": FORMAT,
        "version": 1,
        "realtime": frame,
        "reference": ref_meta,
        "lighting": False,
        "note": NOTE,
        "geometry": score_geometry(runs, reference, voxel),
        "albedo_image": albedo_image_scores(runs[0], reference),
        "crop": list(box) if box is not None else None,
        "sweeps": sweeps or {},
    }
    images = {"run": runs[0], "reference": reference, "errors": error_maps(runs[0], reference, voxel)}
    if len(runs) >= 2:
        parts = decompositions(runs, reference)
        scores["geometry"]["decomposition"] = {k: d.as_dict() for k, d in parts.items()}
        images["decomposition"] = parts
    return scores, images


def error_channels(images: dict) -> dict[str, np.ndarray]:
    """The planes of ``errors.exr`` (module docstring)."""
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


def write_outputs(scores: dict, images: dict, out_dir: Path, overwrite: bool = False) -> list[Path]:
    """``scores.json``, ``report.html``, ``errors.exr`` and the heatmap PNGs; refuses to replace files unless asked."""
    out_dir = Path(out_dir)
    targets = [out_dir / name for name in OUTPUTS]
    refuse_existing(targets, overwrite)
    clean = _finite(json.loads(json.dumps(scores, default=_plain)))
    heatmaps = error_heatmaps(images)
    atomic_write(targets[0], lambda tmp: tmp.write_text(json.dumps(clean, indent=1) + "\n"))
    atomic_write(targets[1], lambda tmp: tmp.write_text(report.render(clean, images, heatmaps), encoding="utf-8"))
    write_exr(targets[2], {k: np.nan_to_num(v, nan=0.0) for k, v in error_channels(images).items()})
    for name, title, *_ in HEATMAPS.values():
        atomic_write(out_dir / name, lambda tmp, data=heatmaps[title]: tmp.write_bytes(data))
    return targets


def _plain(value):
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON: {type(value).__name__}")


def _finite(value):
    """JSON has no inf or NaN: they become null (documented in the schema as 'none')."""
    if isinstance(value, float) and not np.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    return value
