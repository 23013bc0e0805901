"""Image error metrics, each with its formula; every one takes an optional mask (pixels that count) and crop.

For a test image I and a reference R over the counted pixels and channels:

- ``mse = mean((I - R)²)``
- ``rel_mse = mean((I - R)² / (R² + ε))``, ε = :data:`REL_MSE_EPSILON` (1e-4, as Gharbi et al. 2019 evaluate)
- ``smape = mean(|I - R| / (|I| + |R| + ε))``, ε = :data:`SMAPE_EPSILON`; 0 ≤ smape < 1
- ``psnr = 10 log10(peak² / mse)``, peak 1 (display images in [0, 1])
- FLIP (NVIDIA's ``flip-evaluator``): LDR on sRGB display images in [0, 1], HDR on linear radiance; the mean of the
  per-pixel error map. Its argument errors call ``sys.exit``; :func:`flip` turns them into ``ValueError``.
- ΔE2000 (``colour-science``): sRGB display images → CIE Lab (D65) → CIEDE2000 per pixel, averaged.

Crops are ``(y0, y1, x0, x1)`` half-open pixel ranges applied before the mask.
"""

from __future__ import annotations

import warnings

import numpy as np

from shared_scene.imageio import linear_to_srgb

REL_MSE_EPSILON = 1e-4
SMAPE_EPSILON = 1e-2
FLIP_PPD = 67.0  # FLIP's default viewing condition: a 0.7 m view of a 0.7 m wide, 3840-pixel display


def crop(image: np.ndarray, box: tuple[int, int, int, int] | None) -> np.ndarray:
    """``image[y0:y1, x0:x1]``, or the image itself without a box."""
    if box is None:
        return image
    y0, y1, x0, x1 = box
    return image[y0:y1, x0:x1]


def _pixels(values: np.ndarray, mask: np.ndarray | None, box) -> np.ndarray:
    """The (H, W[, C]) per-pixel values inside the crop and the mask, flattened over pixels and channels."""
    values = crop(np.asarray(values, dtype=np.float64), box)
    if mask is None:
        return values.ravel()
    m = crop(np.asarray(mask, dtype=bool), box)
    return values[m].ravel()


def _mean(values, mask, box) -> float:
    v = _pixels(values, mask, box)
    return float(v.mean()) if v.size else float("nan")


def squared_error(test: np.ndarray, ref: np.ndarray) -> np.ndarray:
    return (np.asarray(test, dtype=np.float64) - np.asarray(ref, dtype=np.float64)) ** 2


def mse(test, ref, mask=None, box=None) -> float:
    return _mean(squared_error(test, ref), mask, box)


def rel_mse_map(test, ref, epsilon: float = REL_MSE_EPSILON) -> np.ndarray:
    return squared_error(test, ref) / (np.asarray(ref, dtype=np.float64) ** 2 + epsilon)


def rel_mse(test, ref, mask=None, box=None, epsilon: float = REL_MSE_EPSILON) -> float:
    return _mean(rel_mse_map(test, ref, epsilon), mask, box)


def smape_map(test, ref, epsilon: float = SMAPE_EPSILON) -> np.ndarray:
    t, r = np.asarray(test, dtype=np.float64), np.asarray(ref, dtype=np.float64)
    return np.abs(t - r) / (np.abs(t) + np.abs(r) + epsilon)


def smape(test, ref, mask=None, box=None, epsilon: float = SMAPE_EPSILON) -> float:
    return _mean(smape_map(test, ref, epsilon), mask, box)


def psnr(test, ref, mask=None, box=None, peak: float = 1.0) -> float:
    """``10 log10(peak² / mse)``; infinite for identical images."""
    e = mse(test, ref, mask, box)
    return float("inf") if e == 0 else float(10.0 * np.log10(peak * peak / e))


def flip_map(test: np.ndarray, ref: np.ndarray, hdr: bool) -> np.ndarray:
    """FLIP's per-pixel error (H, W): LDR for sRGB display images in [0, 1], HDR for linear radiance."""
    import flip_evaluator

    t = np.ascontiguousarray(test, dtype=np.float32)
    r = np.ascontiguousarray(ref, dtype=np.float32)
    if t.shape != r.shape or t.ndim != 3 or t.shape[-1] != 3:
        raise ValueError(f"FLIP compares two (H, W, 3) images, got {t.shape} and {r.shape}")
    if not hdr:
        t, r = np.clip(t, 0.0, 1.0), np.clip(r, 0.0, 1.0)
    try:
        error, _, _ = flip_evaluator.evaluate(
            r, t, "HDR" if hdr else "LDR", inputsRGB=not hdr, applyMagma=False, parameters={"ppd": FLIP_PPD}
        )
    except SystemExit as exc:  # flip-evaluator exits the process on bad arguments
        raise ValueError(f"FLIP refused its arguments (exit {exc.code})") from None
    return np.asarray(error, dtype=np.float64)[..., 0]


def flip(test, ref, hdr: bool, mask=None, box=None) -> float:
    return _mean(flip_map(test, ref, hdr), mask, box)


def _colour():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # colour-science warns that SciPy is absent; ΔE2000 does not need it
        import colour
    return colour


def srgb_to_lab(srgb: np.ndarray) -> np.ndarray:
    """CIELAB (D65) of sRGB display values, clipped to [0, 1]."""
    colour = _colour()
    return colour.XYZ_to_Lab(colour.sRGB_to_XYZ(np.clip(np.asarray(srgb, dtype=np.float64), 0.0, 1.0)))


def delta_e2000_lab(lab_a: np.ndarray, lab_b: np.ndarray) -> np.ndarray:
    """CIEDE2000 (Sharma, Wu and Dalal 2005) between CIELAB colours, along the last axis."""
    return np.asarray(_colour().delta_E(lab_a, lab_b, method="CIE 2000"), dtype=np.float64)


def delta_e2000_map(test_srgb: np.ndarray, ref_srgb: np.ndarray) -> np.ndarray:
    """CIEDE2000 per pixel (H, W) between two sRGB display images in [0, 1]."""
    return delta_e2000_lab(srgb_to_lab(test_srgb), srgb_to_lab(ref_srgb))


def image_metrics(test: np.ndarray, ref: np.ndarray, mask: np.ndarray) -> dict:
    """The scores of two linear (H, W, 3) images over ``mask``: MSE, relMSE and SMAPE (with their ε) on the linear
    values; PSNR, LDR-FLIP and ΔE2000 on the display images (sRGB of the values clipped to [0, 1])."""
    d_test, d_ref = linear_to_srgb(test), linear_to_srgb(ref)
    return {
        "pixels": int(np.asarray(mask).sum()),
        "mse": mse(test, ref, mask),
        "rel_mse": rel_mse(test, ref, mask),
        "rel_mse_epsilon": REL_MSE_EPSILON,
        "smape": smape(test, ref, mask),
        "smape_epsilon": SMAPE_EPSILON,
        "psnr": psnr(d_test, d_ref, mask),
        "flip_ldr": flip(d_test, d_ref, hdr=False, mask=mask),
        "delta_e2000": delta_e2000(d_test, d_ref, mask),
    }


def delta_e2000(test_srgb, ref_srgb, mask=None, box=None) -> float:
    return _mean(delta_e2000_map(test_srgb, ref_srgb), mask, box)
