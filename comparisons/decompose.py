"""Bias and noise of a stochastic approximation, from K independent runs and a reference with its own noise.

Runs X_k (k = 1..K, K ≥ 2) of the same frame with different seeds; a reference R with the per-pixel variance of its
mean, σ_R² (:mod:`offline.render`). Per pixel and channel:

- mean ``x̄ = Σ X_k / K``; bias image ``b̂ = x̄ - R``;
- noise: the unbiased variance across seeds ``s² = Σ (X_k - x̄)² / (K - 1)``;
- measured MSE of one run against the reference, averaged over the runs: ``Σ (X_k - R)² / K``. It splits exactly
  into ``b̂² + (K - 1)/K · s²`` (an identity, tested), the "MSE = bias² + variance" of the data;
- the reference's own noise inflates both: ``E[b̂²] = b² + σ²/K + σ_R²`` and ``E[measured MSE] = b² + σ² + σ_R²``,
  for true bias b and run variance σ². So ``bias² = b̂² - s²/K - σ_R²`` is the unbiased estimate of the squared
  bias, and ``mse = bias² + s²`` that of a run's MSE against the exact image: the reference's noise floor is
  subtracted, not reported as error.

Image-level figures average the per-pixel ones over the counted pixels. The squared bias is "below the noise" when
its estimate is smaller than :data:`SIGNIFICANCE` standard errors of that estimate (the spread of the per-pixel
estimates over the counted pixels, divided by √count): bias that small cannot be told from the noise of the
runs and of the reference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SIGNIFICANCE = 2.0


@dataclass(frozen=True)
class Decomposition:
    bias: np.ndarray  # (H, W[, C]) x̄ - R
    variance: np.ndarray  # (H, W[, C]) s², unbiased variance across runs
    bias2_map: np.ndarray  # (H, W[, C]) unbiased per-pixel squared bias (may be negative)
    mse_measured: float  # Σ_k mean((X_k - R)²) / K
    bias2_raw: float  # mean(b̂²)
    bias2: float  # mean(b̂² - s²/K - σ_R²), unbiased
    bias2_stderr: float
    noise: float  # mean(s²)
    reference_noise: float  # mean(σ_R²)
    mse: float  # bias2 + noise: a run's MSE against the exact image
    runs: int

    @property
    def bias_below_noise(self) -> bool:
        return self.bias2 < SIGNIFICANCE * self.bias2_stderr

    def as_dict(self) -> dict:
        return {
            "mse_measured": self.mse_measured,
            "bias2_raw": self.bias2_raw,
            "bias2": self.bias2,
            "bias2_stderr": self.bias2_stderr,
            "bias_below_noise": self.bias_below_noise,
            "noise": self.noise,
            "reference_noise": self.reference_noise,
            "mse": self.mse,
            "runs": self.runs,
        }


def decompose(runs: np.ndarray, reference: np.ndarray, reference_variance: np.ndarray, mask=None) -> Decomposition:
    """The module docstring's estimates for runs (K, H, W[, C]) against the reference (H, W[, C]) with the variance
    of its mean; ``mask`` (H, W) selects the counted pixels."""
    x = np.asarray(runs, dtype=np.float64)
    k = len(x)
    if k < 2:
        raise ValueError("runs: at least 2 independent runs are needed to measure noise")
    ref = np.asarray(reference, dtype=np.float64)
    ref_var = np.asarray(reference_variance, dtype=np.float64)
    if x.shape[1:] != ref.shape or ref_var.shape != ref.shape:
        raise ValueError(f"runs {x.shape[1:]}, reference {ref.shape} and its variance {ref_var.shape} differ in shape")
    mean = x.mean(0)
    bias = mean - ref
    variance = x.var(0, ddof=1)
    bias2_map = bias**2 - variance / k - ref_var
    select = np.ones(ref.shape[:2], dtype=bool) if mask is None else np.asarray(mask, dtype=bool)

    def avg(a):
        v = a[select]
        return float(v.mean()) if v.size else float("nan")

    per_pixel = bias2_map[select].ravel()
    stderr = float(per_pixel.std(ddof=1) / np.sqrt(per_pixel.size)) if per_pixel.size > 1 else float("inf")
    bias2, noise = avg(bias2_map), avg(variance)
    return Decomposition(
        bias=bias,
        variance=variance,
        bias2_map=bias2_map,
        mse_measured=avg(((x - ref) ** 2).mean(0)),
        bias2_raw=avg(bias**2),
        bias2=bias2,
        bias2_stderr=stderr,
        noise=noise,
        reference_noise=avg(ref_var),
        mse=bias2 + noise,
        runs=k,
    )
