"""Radiance scores: each light layer of the realtime frame against the reference stage of the same name.

Stages: ``radiance`` (the frame, ``R G B``) against the full path-traced reference, each ``direct.<light>``
against the reference's stage of that name (that emitter alone, one bounce: each light, and the environment), and
``fog`` against the single-scattered fog. Over the pixels both cover, for run 0: MSE, relMSE (ε stated), SMAPE
(ε stated) and HDR-FLIP on linear radiance; PSNR, LDR-FLIP and ΔE2000 on the display image (sRGB of radiance
clipped to [0, 1]); over ≥ 2 runs the bias/noise split with the reference's own variance subtracted
(:func:`comparisons.decompose.decompose`).
"""

from __future__ import annotations

import numpy as np

from shared_scene.imageio import stage_image, stage_names
from shared_scene.layers import RADIANCE

from . import metrics
from .decompose import decompose
from .geometry import both_covered


def image_scores(test: np.ndarray, ref: np.ndarray, mask: np.ndarray) -> dict:
    """:func:`comparisons.metrics.image_metrics`, HDR-FLIP on the linear radiance, and both images' mean over
    ``mask``."""
    return {
        **metrics.image_metrics(test, ref, mask),
        "flip_hdr": metrics.flip(test, ref, hdr=True, mask=mask),
        "mean": [float(v) for v in test[mask].mean(0)] if mask.any() else None,
        "reference_mean": [float(v) for v in ref[mask].mean(0)] if mask.any() else None,
    }


def score_radiance(runs: list[dict], reference: dict, maps: dict | None = None) -> dict:
    """{stage: scores} for every light layer of the runs that the reference has (module docstring); with ≥ 2 runs
    and ``maps`` given, ``maps[stage]`` gets each stage's :class:`Decomposition`."""
    mask = both_covered(runs[0], reference)
    out = {}
    for stage in sorted(stage_names(runs[0]), key=lambda name: (name != RADIANCE, name)):
        ref, ref_var = stage_image(reference, stage), stage_image(reference, stage, variance=True)
        if ref is None or ref_var is None:
            continue
        images = [stage_image(r, stage).astype(np.float64) for r in runs]
        scores = image_scores(images[0], ref.astype(np.float64), mask)
        if len(runs) >= 2:
            parts = decompose(np.stack(images), ref, ref_var, mask)
            scores["decomposition"] = parts.as_dict()
            if maps is not None:
                maps[stage] = parts
        out[stage] = scores
    return out
