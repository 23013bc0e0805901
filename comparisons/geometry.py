"""Geometry scores: realtime gbuffers against the ground truth's AOVs (same channel names, :mod:`realtime.gbuffer`).

The reference AOVs average jittered rays over each pixel, so its coverage is a fraction. A pixel is *covered* there
when every ray hit (coverage = 1), *empty* when none did (coverage = 0), and an *edge* pixel otherwise; edge pixels
count in neither holes nor extras. Per run:

- holes: covered reference pixels the run leaves empty, as a fraction of the covered reference pixels;
- extra: empty reference pixels the run covers, as a fraction of the pixels the run covers;
- depth error: ``|Z_rt - Z_gt|`` in voxels of the instance drawn there (its model's level-0 voxel × its scale),
  over pixels covered in both; also its signed mean;
- normal error: the angle between the run's normal and the reference's (renormalised) normal, degrees;
- albedo error: ``max over channels |a_rt - a_gt|`` (linear) and ΔE2000 of the two albedos as sRGB display colours.

Over the runs, :func:`comparisons.decompose.decompose` splits coverage (a 0/1 image per run against the reference's
fraction), depth and albedo into bias and noise, with the reference AOVs' own variance subtracted.
"""

from __future__ import annotations

import numpy as np

from realtime.gbuffer import NO_ID
from shared_scene.imageio import linear_to_srgb

from .decompose import Decomposition, decompose
from .metrics import delta_e2000_map


def vec(channels: dict[str, np.ndarray], prefix: str, names: str) -> np.ndarray:
    """The (H, W, 3) image of channels ``prefix.X …`` (or ``prefix.R …``)."""
    return np.stack([np.asarray(channels[f"{prefix}.{c}"], dtype=np.float64) for c in names], -1)


def reference_masks(reference: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(covered, empty) pixels of the reference (module docstring)."""
    coverage = np.asarray(reference["coverage"])
    return coverage >= 1.0 - 1e-6, coverage <= 1e-6


def both_covered(run: dict[str, np.ndarray], reference: dict[str, np.ndarray]) -> np.ndarray:
    """(H, W) bool: the pixels the reference covers and the run draws."""
    return reference_masks(reference)[0] & (np.asarray(run["coverage"]) > 0)


def voxel_image(run: dict[str, np.ndarray], instance_voxel: list[float]) -> np.ndarray:
    """Per pixel, the voxel size of the instance the run drew there (NaN where it drew nothing)."""
    instance = np.asarray(run["instance"]).astype(np.int64)
    table = np.append(np.asarray(instance_voxel, dtype=np.float64), np.nan)
    return table[np.where(instance == NO_ID, len(instance_voxel), instance)]


def error_maps(run: dict, reference: dict, instance_voxel: list[float]) -> dict[str, np.ndarray]:
    """Per-pixel errors of one run (NaN where they are not defined)."""
    covered_ref, empty_ref = reference_masks(reference)
    covered = np.asarray(run["coverage"]) > 0
    both = covered & covered_ref
    depth = np.where(both, (run["Z"] - reference["Z"]) / voxel_image(run, instance_voxel), np.nan)
    n_ref = vec(reference, "N", "XYZ")
    n_ref /= np.maximum(np.linalg.norm(n_ref, axis=-1, keepdims=True), 1e-12)
    cos = np.clip((vec(run, "N", "XYZ") * n_ref).sum(-1), -1.0, 1.0)
    a_rt, a_gt = vec(run, "albedo", "RGB"), vec(reference, "albedo", "RGB")
    coverage = np.zeros(covered.shape)
    coverage[covered_ref & ~covered] = -1.0  # hole
    coverage[empty_ref & covered] = 1.0  # extra
    return {
        "coverage": coverage,
        "depth": depth,
        "normal": np.where(both, np.degrees(np.arccos(cos)), np.nan),
        "albedo": np.where(both, np.abs(a_rt - a_gt).max(-1), np.nan),
        "delta_e": np.where(both, delta_e2000_map(linear_to_srgb(a_rt), linear_to_srgb(a_gt)), np.nan),
    }


def _stats(values: np.ndarray) -> dict:
    v = values[np.isfinite(values)]
    if not v.size:
        return {"mean": None, "median": None, "p95": None, "p99": None, "max": None, "count": 0}
    a = np.abs(v)
    return {
        "mean": float(a.mean()),
        "median": float(np.median(a)),
        "p95": float(np.percentile(a, 95)),
        "p99": float(np.percentile(a, 99)),
        "max": float(a.max()),
        "count": int(v.size),
    }


def score_run(run: dict, reference: dict, instance_voxel: list[float]) -> dict:
    """The module docstring's per-run scores."""
    covered_ref, empty_ref = reference_masks(reference)
    covered = np.asarray(run["coverage"]) > 0
    maps = error_maps(run, reference, instance_voxel)
    depth = maps["depth"]
    return {
        "holes": float((covered_ref & ~covered).sum() / max(covered_ref.sum(), 1)),
        "extra": float((empty_ref & covered).sum() / max(covered.sum(), 1)),
        "depth_voxels": _stats(depth),
        "depth_signed_mean_voxels": float(np.nanmean(depth)) if np.isfinite(depth).any() else None,
        "normal_degrees": _stats(maps["normal"]),
        "albedo_abs": _stats(maps["albedo"]),
        "albedo_delta_e2000": _stats(maps["delta_e"]),
    }


def score_geometry(runs: list[dict], reference: dict, instance_voxel: list[float]) -> dict:
    """Per-run scores and their mean over the runs (module docstring)."""
    per_run = [score_run(r, reference, instance_voxel) for r in runs]
    return {"runs": len(runs), "per_run": per_run, "mean": _mean_scores(per_run)}


def decompositions(runs: list[dict], reference: dict) -> dict[str, Decomposition]:
    """The bias/noise split over ≥ 2 runs of coverage (every pixel), depth (in world units) and albedo (the pixels
    covered in the reference and in every run)."""
    covered_ref, _ = reference_masks(reference)
    all_covered = covered_ref & np.all([np.asarray(r["coverage"]) > 0 for r in runs], axis=0)
    coverage = np.stack([np.asarray(r["coverage"], dtype=np.float64) for r in runs])
    return {
        "coverage": decompose(coverage, reference["coverage"], reference["var.coverage"]),
        "depth": decompose(np.stack([r["Z"] for r in runs]), reference["Z"], reference["var.Z"], all_covered),
        "albedo": decompose(
            np.stack([vec(r, "albedo", "RGB") for r in runs]),
            vec(reference, "albedo", "RGB"),
            vec(reference, "var.albedo", "RGB"),
            all_covered,
        ),
    }


def _mean_scores(per_run: list[dict]) -> dict:
    """Each number averaged over the runs (nested dictionaries alike; None where a run has none)."""
    first = per_run[0]
    out = {}
    for key, value in first.items():
        if isinstance(value, dict):
            out[key] = _mean_scores([r[key] for r in per_run])
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            values = [r[key] for r in per_run if r[key] is not None]
            out[key] = float(np.mean(values)) if values else None
        else:
            out[key] = value
    return out
