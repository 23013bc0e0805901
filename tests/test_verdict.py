"""The verdict per stage (comparisons.verdict) on images of known noise and bias, and the Student t tail it rests on
(comparisons.student) against closed forms and a numerical integral."""

from __future__ import annotations

import math

import numpy as np
import pytest

from comparisons.student import incomplete_beta, t_two_sided
from comparisons.verdict import ALPHA, REQUIRED, normal_quantile, sidak, verdict

T = np.array([0.0, 0.1, 0.5, 1.0, 2.0, 5.0, 10.0, 100.0])


def test_the_t_tail_matches_its_closed_forms_for_one_two_and_three_degrees_of_freedom():
    """P(|T_ν| ≥ t): ν = 1 (Cauchy) 1 − (2/π) atan t; ν = 2, 1 − t / √(2 + t²); ν = 3, 1 − (2/π)(θ + sin θ cos θ)
    with θ = atan(t / √3); to 1e-10 relative (the closed forms cancel beyond that in the far tail)."""
    theta = np.arctan(T / np.sqrt(3.0))
    closed = {
        1: 1 - 2 / np.pi * np.arctan(T),
        2: 1 - T / np.sqrt(2 + T**2),
        3: 1 - 2 / np.pi * (theta + np.sin(theta) * np.cos(theta)),
    }
    for nu, expected in closed.items():
        np.testing.assert_allclose(t_two_sided(T, nu), expected, rtol=1e-10, err_msg=f"ν = {nu}")
        np.testing.assert_allclose(t_two_sided(-T, nu), expected, rtol=1e-10)  # two-sided: |t|
    assert t_two_sided(np.inf, 4.0) == 0.0 and t_two_sided(0.0, 4.0) == 1.0


@pytest.mark.parametrize("nu", [1.7, 7.3, 55.5])
def test_the_t_tail_at_a_fractional_degree_of_freedom_is_the_integral_of_its_density(nu):
    """Welch's ν is not whole: the tail against 2 ∫_t^∞ f_ν, the density Γ((ν+1)/2) / (√(νπ) Γ(ν/2))
    (1 + x²/ν)^-(ν+1)/2 integrated by Simpson's rule on x = t + u/(1 − u) over u in [0, 1)."""
    log_norm = math.lgamma((nu + 1) / 2) - math.lgamma(nu / 2) - 0.5 * math.log(nu * math.pi)
    for t in (0.3, 2.5, 6.0):
        u = np.linspace(0.0, 1.0, 200_001)[:-1]
        x, dx = t + u / (1 - u), 1 / (1 - u) ** 2
        f = np.exp(log_norm - (nu + 1) / 2 * np.log1p(x * x / nu)) * dx
        h = u[1] - u[0]
        simpson = h / 3 * (f[0] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum() + f[-1])
        assert t_two_sided(t, nu) == pytest.approx(2 * simpson, rel=1e-6), (nu, t)


def test_the_incomplete_beta_keeps_its_symmetry_and_ends():
    """I_x(a, b) = 1 − I_{1−x}(b, a), I_0 = 0, I_1 = 1, and I_x(1, 1) = x, across the branch of its continued
    fraction."""
    x = np.linspace(0.0, 1.0, 41)
    for a, b in ((0.5, 3.0), (2.0, 0.5), (30.0, 0.5)):
        np.testing.assert_allclose(incomplete_beta(x, a, b), 1 - incomplete_beta(1 - x, b, a), atol=1e-13)
    np.testing.assert_allclose(incomplete_beta(x, 1.0, 1.0), x, atol=1e-14)


def test_the_t_tail_is_heavier_than_the_normal_at_every_degree_of_freedom():
    """What lets the verdict evaluate only the values beyond the normal quantile: P(|T_ν| ≥ t) ≥ erfc(t / √2)."""
    t = np.linspace(0.0, 12.0, 97)
    normal = np.array([math.erfc(v / math.sqrt(2)) for v in t])
    for nu in (1.0, 2.5, 10.0, 126.0, 5000.0):
        assert (t_two_sided(t, nu) >= normal * (1 - 1e-12)).all(), nu


def test_sidak_and_the_normal_quantile():
    assert sidak(0.01, 1) == pytest.approx(0.01) and 1 - (1 - sidak(0.01, 1000)) ** 1000 == pytest.approx(0.01)
    for level in (0.05, 1e-4, 8.2e-7, 1e-12):
        assert math.erfc(normal_quantile(level) / math.sqrt(2)) == pytest.approx(level, rel=1e-9)


K = S = 64  # runs and reference seeds: ν ≈ 126 where the two noises are equal
H = W = 64  # N = 4096 pixels, M = 12288 tests: α' ≈ 8.2e-7, a value fails beyond |t| ≈ 5.19
SIGMA = 0.08  # a run's noise; the reference's mean is as noisy as the runs' mean: σ_R = σ / √K
SE = math.sqrt(2) * SIGMA / math.sqrt(K)  # of x̄ − R


def images(seed: int, reference_scale: float = 1.0):
    """Runs (K, H, W, 3) = truth + N(0, σ²), and a reference: the mean of S seeds of truth + N(0, S σ_R²) with the
    variance of that mean estimated from them, its noise scaled by ``reference_scale`` after the estimate (its
    claimed variance then is wrong by that factor squared)."""
    r = np.random.default_rng(seed)
    truth = r.uniform(0.2, 0.8, (H, W, 3))
    runs = truth + r.normal(0.0, SIGMA, (K, H, W, 3))
    seeds = truth + r.normal(0.0, SIGMA / math.sqrt(K) * math.sqrt(S), (S, H, W, 3))
    reference = seeds.mean(0)
    return runs, truth + reference_scale * (reference - truth), seeds.var(0, ddof=1) / S


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_noise_of_the_claimed_variance_is_within_noise_and_a_three_standard_error_bias_is_not(seed):
    """Reference + noise of the variance both sides state: within noise (no value fails). The same runs with a bias
    of 3 standard errors of x̄ − R over half the pixels: at ν ≈ 126 a 3-s.e. shift fails a value with probability
    ≈ 1.9 % (non-central t, 10⁷ draws), so the stage fails (0.25 % of its values) once the patch covers ≥ 13 % of
    the pixels; half of them fail it with a margin of four. A quarter of the patch's bias, 0.75 s.e., passes."""
    runs, reference, variance = images(seed)
    clean = verdict(runs, reference, variance, S)
    assert clean["within_noise"] is True and clean["passing_fraction"] == 1.0
    assert clean["tests"] == H * W * 3 and clean["threshold"] == pytest.approx(sidak(ALPHA, H * W * 3))
    biased = runs.copy()
    biased[:, : H // 2] += 3 * SE
    caught = verdict(biased, reference, variance, S)
    assert caught["within_noise"] is False and caught["passing_fraction"] < 1 - 2 * (1 - REQUIRED)
    slight = runs.copy()
    slight[:, : H // 2] += 0.75 * SE
    assert verdict(slight, reference, variance, S)["within_noise"] is True


def test_the_verdict_uses_the_stated_variances():
    """No bias, but a reference three times noisier than its variance says: |t| ~ √5 times a Student t, about 1.8 %
    of the values beyond 5.19, and the stage fails; the same reference with its variance stated nine times larger
    passes. Only the pixels of the mask are tested."""
    runs, reference, variance = images(4, reference_scale=3.0)
    assert verdict(runs, reference, variance, S)["within_noise"] is False
    assert verdict(runs, reference, 9.0 * variance, S)["within_noise"] is True
    mask = np.zeros((H, W), dtype=bool)
    mask[:8, :8] = True
    assert verdict(runs, reference, variance, S, mask)["tests"] == 8 * 8 * 3


def test_noiseless_values_pass_when_equal_and_fail_when_not():
    """Runs identical to the reference with nothing random on either side pass; a deterministic difference of 1e-4
    fails every value it touches, a float32 rounding of it does not."""
    reference = np.full((H, W, 3), 0.5)
    zeros = np.zeros_like(reference)
    same = np.broadcast_to(reference, (4, H, W, 3))
    assert verdict(same, reference, zeros, S)["passing_fraction"] == 1.0
    rounded = np.broadcast_to(np.float32(0.5) + np.float32(0.5) * np.finfo(np.float32).eps, (4, H, W, 3))
    assert verdict(rounded, reference, zeros, S)["passing_fraction"] == 1.0
    shifted = same + 1e-4 * (np.arange(W) < W // 8)[None, None, :, None]
    assert verdict(shifted, reference, zeros, S)["passing_fraction"] == pytest.approx(7 / 8)


def test_one_run_gets_no_verdict_and_says_why():
    runs, reference, variance = images(5)
    one = verdict(runs[:1], reference, variance, S)
    assert one["within_noise"] is None and one["passing_fraction"] is None and "2 realtime runs" in one["reason"]
    assert "2 seeds" in verdict(runs, reference, variance, 1)["reason"]
