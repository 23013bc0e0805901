"""A stage's verdict, as Mitsuba's render tests give one (``src/render/tests/test_renders.py``: a per-pixel z-test of
the rendering against the reference and its variance, Šidák-corrected at α = 0.01, passed when 99.75 % of the pixels
pass), with the realtime side's noise measured across its K runs rather than known.

Per covered pixel and channel, for runs X_k (k = 1..K ≥ 2) with mean x̄ and unbiased variance s², and a reference
R with the variance of its mean σ_R² estimated over S ≥ 2 seeds (:mod:`offline.render`):

    t = (x̄ − R) / √(s²/K + σ_R²),   ν = (s²/K + σ_R²)² / ((s²/K)² / (K − 1) + σ_R⁴ / (S − 1)).

Both variances are estimates from few samples, so under "no bias" t is not normal: it follows Student's t with the
Welch–Satterthwaite degrees of freedom ν (Welch's test of two means with unequal variances; ν lies between
min(K, S) − 1 and K + S − 2). The two-sided p-value is ``P(|T_ν| ≥ |t|)`` (:func:`comparisons.student.t_two_sided`).
Where both variances are 0 (nothing random on either side), the value passes when x̄ and R agree to the float32
rounding of the planes they come from (:data:`ROUNDING` of the larger), and fails otherwise.

Each channel of each covered pixel is one test: M = C · N tests for N covered pixels of C channels (3 for a light
stage, 1 for AO). A value passes when p > α' = 1 − (1 − α)^(1/M), Šidák's per-test level for a family-wise α =
:data:`ALPHA` over the M tests (Mitsuba corrects over the N pixels and tests each channel, so its family-wise level is
up to 3α; here every test made is counted). The stage is *within noise* when at least :data:`REQUIRED` of its M values
pass.

Only values whose |t| exceeds the normal quantile of α' are evaluated exactly: Student's t has heavier tails than the
normal at every ν (P(|Z| ≤ c·S) ≤ P(|Z| ≤ c) for S = √(χ²_ν/ν), by the concavity of 2Φ(cs) − 1 and E[S] ≤ 1), so every
other value has p > α' and passes.

Power (the normal limit, ν → ∞): at N = 10⁴ pixels (M = 3·10⁴), α' ≈ 3.4·10⁻⁷ and a value fails beyond |t| ≈ 5.10.
A bias of 3 standard errors fails a value with probability P(|Z + 3| > 5.10) ≈ 1.8 %, so it fails the stage (an
expected 0.25 % of its values failing) only where it covers at least 0.25 / 1.8 ≈ 14 % of the pixels; a bias of 5
standard errors fails 46 % of its values, and a stage where it covers 0.54 %. With few degrees of freedom the test is
far weaker (Monte Carlo of the non-central t, 10⁷ values, same N): at ν = 3 (K = 4 runs, a reference much less noisy)
a value fails beyond |t| ≈ 187, and a 3-standard-error bias fails 0.0008 % of the values it covers; at ν = 15
(K = 16) beyond 8.6, and 0.08 %: neither can fail a stage, whatever it covers; at ν = 63 (K = 64) beyond 5.7, and
0.82 %: a patch of 30 % of the pixels. "Within noise" is the absence of evidence of bias at that power, not
evidence of its absence.
"""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np

from .student import t_two_sided

ALPHA = 0.01  # family-wise significance level, as Mitsuba's render tests
REQUIRED = 0.9975  # the fraction of values that must pass, as Mitsuba's render tests
ROUNDING = 4.0 * float(np.finfo(np.float32).eps)  # relative agreement of two noiseless float32 values
DISTRIBUTION = "Student's t, Welch–Satterthwaite degrees of freedom"


def sidak(alpha: float, tests: int) -> float:
    """Šidák's per-test level ``1 − (1 − α)^(1/M)`` for a family-wise ``alpha`` over ``tests`` = M tests."""
    return -math.expm1(math.log1p(-alpha) / tests)


def normal_quantile(level: float) -> float:
    """The z with ``P(|Z| ≥ z) = level`` for a standard normal Z: ``−Φ⁻¹(level / 2)``."""
    return -NormalDist().inv_cdf(0.5 * level)


def verdict(runs, reference, reference_variance, reference_seeds: int, mask=None) -> dict:
    """The verdict (module docstring) of runs (K, H, W[, C]) against the reference (H, W[, C]) with the variance of
    its mean over ``reference_seeds`` seeds, over the pixels of ``mask`` (H, W; all without one): ``within_noise``,
    ``passing_fraction``, ``alpha``, ``threshold`` (α'), ``tests`` (M), ``runs``, ``reference_seeds`` and
    ``distribution``; ``within_noise`` and ``passing_fraction`` None, with the ``reason``, below 2 runs or 2 seeds or
    without a covered pixel."""
    x = np.asarray(runs, dtype=np.float64)
    k = len(x)
    out = {"alpha": ALPHA, "required": REQUIRED, "runs": k, "reference_seeds": reference_seeds}
    select = np.ones(x.shape[1:3], dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    reason = None
    if k < 2:
        reason = "needs at least 2 realtime runs: the realtime noise is measured across them"
    elif reference_seeds < 2:
        reason = "needs a reference of at least 2 seeds: its noise is measured across them"
    elif not select.any():
        reason = "no pixel is covered by both"
    if reason is not None:
        return {**out, "within_noise": None, "passing_fraction": None, "reason": reason}
    values = x[:, select].reshape(k, -1)
    ref = np.asarray(reference, dtype=np.float64)[select].ravel()
    ref_var = np.asarray(reference_variance, dtype=np.float64)[select].ravel()
    mean, run_var = values.mean(0), values.var(0, ddof=1) / k
    difference, se2 = mean - ref, run_var + ref_var
    tests = difference.size
    threshold = sidak(ALPHA, tests)
    noiseless = se2 <= 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(noiseless, 0.0, difference / np.sqrt(se2))
        dof = se2**2 / (run_var**2 / (k - 1) + ref_var**2 / (reference_seeds - 1))
    p = np.ones(tests)
    candidates = np.abs(t) > normal_quantile(threshold)
    p[candidates] = t_two_sided(t[candidates], dof[candidates])
    agree = np.abs(difference) <= ROUNDING * np.maximum(np.abs(mean), np.abs(ref))
    passing = np.where(noiseless, agree, p > threshold)
    fraction = float(passing.mean())
    return {
        **out,
        "within_noise": fraction >= REQUIRED,
        "passing_fraction": fraction,
        "threshold": threshold,
        "tests": tests,
        "distribution": DISTRIBUTION,
    }


def verdict_words(v: dict | None) -> str | None:
    """A verdict in the tables' words: 'within noise', 'beyond noise', or None where there is none."""
    if not v or v.get("within_noise") is None:
        return None
    return "within noise" if v["within_noise"] else "beyond noise"
