"""Image metrics against closed forms, and the bias/noise decomposition on synthetic images of known bias and noise."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from comparisons.decompose import decompose
from comparisons.metrics import (
    REL_MSE_EPSILON,
    SMAPE_EPSILON,
    delta_e2000,
    delta_e2000_map,
    flip,
    flip_map,
    mse,
    psnr,
    rel_mse,
    smape,
)

RNG = np.random.default_rng(11)


README_RELMSE_EPSILON, README_SMAPE_EPSILON = 1e-4, 0.01  # what the README states: pinned here, not imported


def test_pointwise_metrics_are_their_formulas_with_masks_and_crops():
    ref = RNG.uniform(0.1, 1.0, (8, 10, 3))
    test = ref + RNG.normal(0, 0.05, ref.shape)
    d = test - ref
    assert mse(test, ref) == pytest.approx(np.mean(d**2))
    assert rel_mse(test, ref) == pytest.approx(np.mean(d**2 / (ref**2 + README_RELMSE_EPSILON)))
    assert smape(test, ref) == pytest.approx(np.mean(np.abs(d) / (np.abs(test) + np.abs(ref) + README_SMAPE_EPSILON)))
    assert (REL_MSE_EPSILON, SMAPE_EPSILON) == (README_RELMSE_EPSILON, README_SMAPE_EPSILON)
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    assert re.search(r"relMSE\s+\(ε = 1e-4\)", readme) and re.search(r"SMAPE\s+\(ε = 0\.01\)", readme)
    assert psnr(test, ref) == pytest.approx(10 * np.log10(1 / np.mean(d**2)))
    assert psnr(ref, ref) == float("inf")
    mask = np.zeros((8, 10), dtype=bool)
    mask[2:5, 3:7] = True
    assert mse(test, ref, mask=mask) == pytest.approx(np.mean(d[2:5, 3:7] ** 2))
    assert mse(test, ref, box=(1, 6, 2, 9)) == pytest.approx(np.mean(d[1:6, 2:9] ** 2))
    assert mse(test, ref, mask=mask, box=(2, 4, 0, 10)) == pytest.approx(np.mean(d[2:4, 3:7] ** 2))


def _srgb_grey_lightness(v: float) -> float:
    """CIE L* of an sRGB grey v, from the sRGB decoding and L* = 116 f(Y) - 16."""
    y = v / 12.92 if v <= 0.04045 else ((v + 0.055) / 1.055) ** 2.4
    f = y ** (1 / 3) if y > (6 / 29) ** 3 else y / (3 * (6 / 29) ** 2) + 4 / 29
    return 116 * f - 16


def test_delta_e2000_of_greys_is_the_lightness_term():
    """For two neutral greys only ΔL' remains: ΔE00 = ΔL / S_L, S_L = 1 + 0.015 (L̄ - 50)² / √(20 + (L̄ - 50)²)."""
    a, b = 0.4, 0.55
    la, lb = _srgb_grey_lightness(a), _srgb_grey_lightness(b)
    mean = (la + lb) / 2
    s_l = 1 + 0.015 * (mean - 50) ** 2 / np.sqrt(20 + (mean - 50) ** 2)
    test, ref = np.full((2, 3, 3), a), np.full((2, 3, 3), b)
    np.testing.assert_allclose(delta_e2000_map(test, ref), abs(la - lb) / s_l, rtol=1e-3)
    assert delta_e2000(ref, ref) == 0.0


def test_flip_is_zero_for_equal_images_grows_with_error_and_refuses_bad_input():
    ref = RNG.uniform(0.2, 0.8, (24, 32, 3))
    assert flip(ref, ref, hdr=False) == pytest.approx(0.0, abs=1e-6)
    small, large = flip(np.clip(ref + 0.02, 0, 1), ref, hdr=False), flip(np.clip(ref + 0.2, 0, 1), ref, hdr=False)
    assert 0 < small < large <= 1
    assert flip(ref * 4 + 0.5, ref * 4, hdr=True) > 0
    with pytest.raises(ValueError):
        flip_map(ref[..., :2], ref[..., :2], hdr=False)


def test_flip_exiting_the_process_becomes_an_error(monkeypatch):
    """flip-evaluator calls sys.exit on arguments it refuses; the metric raises instead of ending the run."""
    import sys

    import flip_evaluator

    monkeypatch.setattr(flip_evaluator, "evaluate", lambda *a, **k: sys.exit(1))
    ref = RNG.uniform(0.2, 0.8, (8, 8, 3))
    with pytest.raises(ValueError, match="FLIP refused"):
        flip(ref, ref, hdr=True)


def synthetic(bias: float, sigma: float, sigma_ref: float, runs: int, shape=(40, 50, 3)):
    truth = RNG.uniform(0.2, 1.0, shape)
    x = truth + bias + RNG.normal(0, sigma, (runs, *shape))
    ref = truth + RNG.normal(0, sigma_ref, shape)
    return x, ref, np.full(shape, sigma_ref**2)


@pytest.mark.parametrize(("bias", "sigma", "sigma_ref"), [(0.05, 0.1, 0.02), (0.0, 0.2, 0.05), (0.1, 0.01, 0.0)])
def test_decomposition_recovers_known_bias_and_noise(bias, sigma, sigma_ref):
    x, ref, ref_var = synthetic(bias, sigma, sigma_ref, runs=8)
    d = decompose(x, ref, ref_var)
    n = ref.size
    assert d.noise == pytest.approx(sigma**2, rel=4 * np.sqrt(2 / (7 * n)) + 1e-9)
    assert abs(d.bias2 - bias**2) < 4 * d.bias2_stderr + 1e-12
    assert d.reference_noise == pytest.approx(sigma_ref**2)
    assert d.mse == pytest.approx(d.bias2 + d.noise)
    assert d.bias_below_noise == (bias == 0.0)
    # the measured MSE splits exactly into the squared bias image and the spread across runs
    k = len(x)
    assert d.mse_measured == pytest.approx(d.bias2_raw + (k - 1) / k * d.noise, rel=1e-12)
    # and it carries the reference's noise on top of the true MSE, which the unbiased mse leaves out
    expected_measured = bias**2 + sigma**2 + sigma_ref**2
    assert d.mse_measured == pytest.approx(expected_measured, rel=0.05)
    assert d.mse == pytest.approx(bias**2 + sigma**2, rel=0.05, abs=1e-4)


def test_decomposition_needs_two_runs_and_matching_shapes():
    x, ref, ref_var = synthetic(0.0, 0.1, 0.0, runs=2)
    with pytest.raises(ValueError, match="at least 2"):
        decompose(x[:1], ref, ref_var)
    with pytest.raises(ValueError, match="shape"):
        decompose(x, ref[:-1], ref_var[:-1])
    mask = np.zeros(ref.shape[:2], dtype=bool)
    mask[:10] = True
    d = decompose(x, ref, ref_var, mask=mask)
    assert d.noise == pytest.approx(np.mean(x.var(0, ddof=1)[:10]))


# Sharma, Wu and Dalal (2005), "The CIEDE2000 color-difference formula", Table 1: (Lab 1, Lab 2, ΔE00). Pairs 9-15
# straddle the hue-angle discontinuities the formula is known to get wrong in careless implementations.
SHARMA = [
    ((50.0, 2.6772, -79.7751), (50.0, 0.0, -82.7485), 2.0425),
    ((50.0, 3.1571, -77.2803), (50.0, 0.0, -82.7485), 2.8615),
    ((50.0, 2.8361, -74.0200), (50.0, 0.0, -82.7485), 3.4412),
    ((50.0, 0.0, 0.0), (50.0, -1.0, 2.0), 2.3669),
    ((50.0, 2.4900, -0.0010), (50.0, -2.4900, 0.0009), 7.1792),
    ((50.0, 2.4900, -0.0010), (50.0, -2.4900, 0.0011), 7.2195),
    ((50.0, -0.0010, 2.4900), (50.0, 0.0009, -2.4900), 4.8045),
    ((50.0, -0.0010, 2.4900), (50.0, 0.0011, -2.4900), 4.7461),
    ((50.0, 2.5, 0.0), (50.0, 0.0, -2.5), 4.3065),
    ((50.0, 2.5, 0.0), (73.0, 25.0, -18.0), 27.1492),
    ((50.0, 2.5, 0.0), (61.0, -5.0, 29.0), 22.8977),
    ((50.0, 2.5, 0.0), (56.0, -27.0, -3.0), 31.9030),
    ((50.0, 2.5, 0.0), (58.0, 24.0, 15.0), 19.4535),
]


def test_delta_e2000_matches_the_sharma_test_data():
    from comparisons.metrics import delta_e2000_lab

    a, b, expected = (np.array(v, dtype=np.float64) for v in zip(*SHARMA, strict=True))
    np.testing.assert_allclose(delta_e2000_lab(a, b), expected, atol=1e-4)
    np.testing.assert_allclose(delta_e2000_lab(b, a), expected, atol=1e-4)  # symmetric


def test_srgb_to_lab_of_white_and_primaries():
    from comparisons.metrics import srgb_to_lab

    lab = srgb_to_lab(np.array([[1.0, 1.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]))
    np.testing.assert_allclose(lab[0], (100.0, 0.0, 0.0), atol=0.01)
    np.testing.assert_allclose(lab[1], (53.24, 80.09, 67.20), atol=0.05)  # sRGB red under D65
    np.testing.assert_allclose(lab[2], (87.73, -86.18, 83.18), atol=0.05)
