"""AO scores: the realtime frame's ``AO`` plane against the reference's ``AO`` (the unoccluded fraction of
cosine-distributed rays within the same distance, :mod:`offline.aov`), over the pixels both cover.

For run 0: MSE, the mean absolute error and both images' means; the verdict, within its noise or not
(:mod:`comparisons.verdict`, one channel); over ≥ 2 runs the bias/noise split with the reference's own variance
subtracted (:func:`comparisons.decompose.decompose`). AO is scored only when both sides
used the same AO distance (``frame.json`` ``settings.ao_distance``, ``reference.json`` ``ao_distance``); otherwise
:func:`score_ao` says why it did not.
"""

from __future__ import annotations

import numpy as np

from shared_scene.layers import AO

from . import metrics
from .decompose import decompose
from .geometry import both_covered
from .verdict import verdict


def ao_mismatch(frame_meta: dict, reference_meta: dict) -> str | None:
    """Why the AO planes cannot be compared (the distances differ), or None."""
    ours = frame_meta.get("settings", {}).get("ao_distance")
    theirs = reference_meta.get("ao_distance")
    if ours is None or theirs is None or abs(ours - theirs) > 1e-9 * max(1.0, abs(theirs)):
        return f"AO not scored: the realtime AO distance {ours} differs from the reference's {theirs}"
    return None


def score_ao(runs: list[dict], reference: dict, seeds: int, maps: dict | None = None) -> dict:
    """The AO scores (module docstring) of the runs that carry an ``AO`` plane against the reference's planes over
    ``seeds`` seeds, {} otherwise; with ≥ 2 runs and ``maps`` given, ``maps["AO"]`` gets the :class:`Decomposition`."""
    if AO not in runs[0] or f"var.{AO}" not in reference:
        return {}
    mask = both_covered(runs[0], reference)
    images = np.stack([np.asarray(r[AO], dtype=np.float64) for r in runs])
    ref = np.asarray(reference[AO], dtype=np.float64)
    out = {
        "pixels": int(mask.sum()),
        "mse": metrics.mse(images[0], ref, mask),
        "mean_abs": float(np.abs(images[0] - ref)[mask].mean()) if mask.any() else float("nan"),
        "mean": float(images[0][mask].mean()) if mask.any() else None,
        "reference_mean": float(ref[mask].mean()) if mask.any() else None,
        "verdict": verdict(images, ref, reference[f"var.{AO}"], seeds, mask),
    }
    if len(runs) >= 2:
        parts = decompose(images, ref, reference[f"var.{AO}"], mask)
        out["decomposition"] = parts.as_dict()
        if maps is not None:
            maps[AO] = parts
    return out
