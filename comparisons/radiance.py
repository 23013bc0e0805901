"""Radiance scores: each light layer of the realtime frame against the reference stage of the same name.

Stages: ``radiance`` (the frame, ``R G B``) against the full path-traced reference, and each ``direct.light_<i>``
against the reference's ``direct.light_<i>`` (that light alone, one bounce). Over the pixels both cover (the realtime
frame draws no environment yet), for run 0: MSE, relMSE (ε stated), SMAPE (ε stated) and HDR-FLIP on linear
radiance; PSNR, LDR-FLIP and ΔE2000 on the display image (sRGB of radiance clipped to [0, 1]); over ≥ 2 runs the
bias/noise split with the reference's own variance subtracted (:func:`comparisons.decompose.decompose`).
"""

from __future__ import annotations

import numpy as np

from . import metrics
from .decompose import decompose
from .geometry import reference_masks


def stage_planes(channels: dict, stage: str, variance: bool = False) -> np.ndarray | None:
    """The (H, W, 3) image of ``stage`` (``radiance``: ``R G B``; else ``<stage>.R …``), or its ``var.`` planes."""
    prefix = "" if stage == "radiance" else f"{stage}."
    names = [f"{prefix}{'var.' if variance else ''}{c}" for c in "RGB"]
    if not all(n in channels for n in names):
        return None
    return np.stack([np.asarray(channels[n], dtype=np.float64) for n in names], -1)


def stages_of(run: dict) -> list[str]:
    """The light layers a run carries: ``radiance`` and its ``direct.<light>`` stages."""
    if not {"R", "G", "B"} <= set(run):
        return []
    return ["radiance"] + sorted(k[: -len(".R")] for k in run if k.startswith("direct.") and k.endswith(".R"))


def image_scores(test: np.ndarray, ref: np.ndarray, mask: np.ndarray) -> dict:
    """:func:`comparisons.metrics.image_metrics`, HDR-FLIP on the linear radiance, and both images' mean over
    ``mask``."""
    return {
        **metrics.image_metrics(test, ref, mask),
        "flip_hdr": metrics.flip(test, ref, hdr=True, mask=mask),
        "mean": [float(v) for v in test[mask].mean(0)] if mask.any() else None,
        "reference_mean": [float(v) for v in ref[mask].mean(0)] if mask.any() else None,
    }


def score_radiance(runs: list[dict], reference: dict) -> dict:
    """{stage: scores} for every light layer of the runs that the reference has (module docstring)."""
    covered_ref, _ = reference_masks(reference)
    mask = covered_ref & (np.asarray(runs[0]["coverage"]) > 0)
    out = {}
    for stage in stages_of(runs[0]):
        ref, ref_var = stage_planes(reference, stage), stage_planes(reference, stage, variance=True)
        if ref is None or ref_var is None:
            continue
        images = [stage_planes(r, stage) for r in runs]
        scores = image_scores(images[0], ref, mask)
        if len(runs) >= 2:
            scores["decomposition"] = decompose(np.stack(images), ref, ref_var, mask).as_dict()
        out[stage] = scores
    return out
