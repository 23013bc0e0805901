"""Radiance scores: each light layer of the realtime frame against the reference stage of the same name.

Stages: ``radiance`` (the frame, ``R G B``) against the full path-traced reference, each ``direct.<light>``
against the reference's stage of that name (that emitter alone, one bounce: each light, and the environment), and
``fog`` against the single-scattered fog. Over the pixels both cover, for run 0: MSE, relMSE (ε stated), SMAPE
(ε stated) and HDR-FLIP on linear radiance; PSNR, LDR-FLIP and ΔE2000 on the display image (sRGB of radiance
clipped to [0, 1]); over ≥ 2 runs the bias/noise split with the reference's own variance subtracted
(:func:`comparisons.decompose.decompose`); and each stage's verdict, within its noise or not
(:mod:`comparisons.verdict`). The radiance is scored a second time, against the modelled reference, the sum of the
reference stages of the frame's light layers (:mod:`comparisons.modelled`), with the share of the full reference it
leaves out.
"""

from __future__ import annotations

import numpy as np

from shared_scene.imageio import stage_image, stage_names
from shared_scene.layers import RADIANCE

from . import metrics
from .decompose import decompose
from .geometry import both_covered
from .modelled import light_layers, modelled_reference, unmodelled_share
from .verdict import verdict


def image_scores(test: np.ndarray, ref: np.ndarray, mask: np.ndarray) -> dict:
    """:func:`comparisons.metrics.image_metrics`, HDR-FLIP on the linear radiance, and both images' mean over
    ``mask``."""
    return {
        **metrics.image_metrics(test, ref, mask),
        "flip_hdr": metrics.flip(test, ref, hdr=True, mask=mask),
        "mean": [float(v) for v in test[mask].mean(0)] if mask.any() else None,
        "reference_mean": [float(v) for v in ref[mask].mean(0)] if mask.any() else None,
    }


def stage_scores(images: np.ndarray, ref: np.ndarray, ref_var: np.ndarray, seeds: int, mask: np.ndarray):
    """The scores of one stage's images over the runs (K, H, W, 3) against ``ref`` with the variance of its mean
    ``ref_var`` over ``seeds`` seeds: :func:`image_scores` of run 0, the ``verdict`` (:mod:`comparisons.verdict`),
    and with ≥ 2 runs the ``decomposition``; with that :class:`Decomposition` (None below 2 runs)."""
    scores = image_scores(images[0], ref, mask)
    scores["verdict"] = verdict(images, ref, ref_var, seeds, mask)
    if len(images) < 2:
        return scores, None
    parts = decompose(images, ref, ref_var, mask)
    return {**scores, "decomposition": parts.as_dict()}, parts


def score_radiance(runs: list[dict], reference: dict, seeds: int, maps: dict | None = None) -> dict:
    """{stage: scores} for every light layer of the runs that the reference (its planes, over ``seeds`` seeds) has
    (module docstring, :func:`stage_scores`); with ≥ 2 runs and ``maps`` given, ``maps[stage]`` gets each stage's
    :class:`Decomposition`."""
    mask = both_covered(runs[0], reference)
    out = {}
    for stage in sorted(stage_names(runs[0]), key=lambda name: (name != RADIANCE, name)):
        ref, ref_var = stage_image(reference, stage), stage_image(reference, stage, variance=True)
        if ref is None or ref_var is None:
            continue
        images = np.stack([stage_image(r, stage).astype(np.float64) for r in runs])
        out[stage], parts = stage_scores(images, ref.astype(np.float64), ref_var, seeds, mask)
        if maps is not None and parts is not None:
            maps[stage] = parts
    return out


def score_modelled(runs: list[dict], reference: dict, seeds: int) -> dict:
    """The radiance of the runs against the modelled reference of their light layers (:mod:`comparisons.modelled`),
    over the pixels both cover: ``stages`` and ``unmatched``, ``unmodelled_share`` (%) and ``radiance``, the
    :func:`stage_scores` against it; {} when the runs carry no light layer the reference has."""
    modelled = modelled_reference(light_layers(stage_names(runs[0])), reference)
    if not modelled.stages:
        return {}
    mask = both_covered(runs[0], reference)
    images = np.stack([stage_image(r, RADIANCE).astype(np.float64) for r in runs])
    full = stage_image(reference, RADIANCE)
    return {
        **modelled.describe(),
        "unmodelled_share": unmodelled_share(full, modelled.mean, mask),
        "radiance": stage_scores(images, modelled.mean, modelled.variance, seeds, mask)[0],
    }
