"""Scores over time against closed forms: synthetic sequences of known bias, noise, offsets and blur, and the report."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from comparisons import temporal_report
from comparisons.metrics import REL_MSE_EPSILON
from comparisons.temporal import (
    blur,
    convergence,
    flicker,
    floor_of,
    frames_to_floor,
    ghosting,
    high_pass,
    temporal_scores,
    trail_error,
)
from comparisons.temporal_report import plot_over_frames, write_sequence_report
from shared_scene.errors import ClaybenchError

K, F, H, W = 16, 4, 16, 16


def rng():
    return np.random.default_rng(5)


def texture(r, frames=F) -> np.ndarray:
    return r.uniform(0.2, 0.8, (frames, H, W, 3))


def test_convergence_recovers_bias_and_noise_and_adds_up():
    """Runs = truth + b + N(0, σ²), a reference = truth + N(0, σ_R²) given with σ_R²: bias2 ≈ b², noise ≈ σ²
    (K · H · W · 3 = 12288 samples a frame: relative standard errors about 1.3 % for the noise and 1 % for bias2;
    the tolerance is 6 %), and mse = bias2 + noise to rounding."""
    r = rng()
    b, sigma, sigma_r = 0.1, 0.05, 0.03
    truth = texture(r)
    runs = truth + b + r.normal(0, sigma, (K, *truth.shape))
    reference = truth + r.normal(0, sigma_r, truth.shape)
    c = convergence(runs, reference, np.full(truth.shape, sigma_r**2))
    np.testing.assert_allclose(c["bias2"], b**2, rtol=0.06)
    np.testing.assert_allclose(c["noise"], sigma**2, rtol=0.06)
    np.testing.assert_allclose(c["mse"], b**2 + sigma**2, rtol=0.06)
    np.testing.assert_allclose(c["mse"], c["bias2"] + c["noise"], rtol=1e-12)
    unsubtracted = convergence(runs, reference)["bias2"]  # the reference's noise reads as bias when not given
    np.testing.assert_allclose(unsubtracted, b**2 + sigma_r**2, rtol=0.06)


def test_relmse_of_a_constant_reference_and_coverage_counts_only_covered_pixels():
    r = rng()
    b, sigma, level = 0.1, 0.05, 0.5
    reference = np.full((F, H, W, 3), level)
    runs = reference + b + r.normal(0, sigma, (K, *reference.shape))
    c = convergence(runs, reference)
    np.testing.assert_allclose(c["relmse"], (b**2 + sigma**2) / (level**2 + REL_MSE_EPSILON), rtol=0.06)
    coverage = np.ones((K, F, H, W), dtype=bool)
    coverage[3, :, :4] = False  # one run misses these rows: they count for none
    broken = runs.copy()
    broken[:, :, :4] = 100.0
    np.testing.assert_allclose(convergence(broken, reference, coverage=coverage)["mse"], c["mse"], rtol=0.05)
    with pytest.raises(ValueError, match="at least 2"):
        convergence(runs[:1], reference)


def test_frames_to_floor_of_an_exponential_convergence():
    """curve = f (1 + 9 e^(-t/5)) is within 10 % of f from 9 e^(-t/5) ≤ 0.1, t ≥ 5 ln 90 = 22.5: frame 23."""
    t = np.arange(64)
    curve = 0.01 * (1 + 9 * np.exp(-t / 5))
    floor = floor_of(curve, tail=8)
    assert floor == pytest.approx(0.01 * (1 + 9 * np.exp(-t[-8:] / 5).mean()))
    assert floor_of(curve, tail=1000) == pytest.approx(curve.mean())
    assert frames_to_floor(curve, floor, within=0.1) == 23
    assert frames_to_floor(np.full(5, 2.0), 2.0) == 0
    assert frames_to_floor(np.array([5.0, 1.0, 1.0, 3.0]), 1.0) is None
    assert frames_to_floor(np.array([5.0, np.nan, 1.0, 1.0]), 1.0) == 2


def test_flicker_is_zero_for_a_constant_offset_and_a_for_an_alternating_one():
    r = rng()
    reference = texture(r, frames=6)
    a = 0.2
    assert np.allclose(flicker(reference + 0.3, reference), 0.0)
    alternating = reference + a / 2 * (-1.0) ** np.arange(6)[:, None, None, None]
    np.testing.assert_allclose(flicker(alternating, reference), a)
    runs = np.stack([alternating, reference + 0.1])  # per run a and 0: averaged a/2
    assert flicker(runs, reference).shape == (5,)
    np.testing.assert_allclose(flicker(runs, reference), a / 2)


def test_ghosting_counts_only_the_masked_pixels():
    r = rng()
    reference = texture(r)
    mask = np.zeros((F, H, W), dtype=bool)
    mask[0, 2:5, 3:9] = True
    mask[1, 0, 0] = True  # frame 2 and 3: nothing disoccluded
    images = reference + np.where(mask[..., None], -0.2, 5.0)  # far off outside the mask, which does not count
    g = ghosting(images, reference, mask)
    np.testing.assert_allclose(g["mse"][:2], 0.04)
    np.testing.assert_allclose(g["mean_abs"][:2], 0.2)
    assert np.isnan(g["mse"][2:]).all() and list(g["pixels"]) == [18, 1, 0, 0]
    per_run = np.stack([mask, np.zeros_like(mask)])  # the second run's frames have nothing disoccluded
    g2 = ghosting(np.stack([images, images + 1.0]), reference, per_run)
    np.testing.assert_allclose(g2["mse"][:2], 0.04)
    np.testing.assert_allclose(g2["pixels"], [9, 0.5, 0, 0])


def test_trail_error_counts_only_what_the_history_made_worse():
    r = rng()
    reference = texture(r)
    worse = np.zeros((F, H, W, 1), dtype=bool)
    worse[:, :4] = True  # a quarter of the pixels: history 0.3 off where the raw frame is 0.1 off
    images = reference + np.where(worse, 0.3, 0.0)
    raw = reference + np.where(worse, 0.1, 0.5)  # elsewhere the history is better: it adds nothing
    np.testing.assert_allclose(trail_error(images, raw, reference), 0.2 / 4)


def test_blur_is_zero_when_equal_positive_when_blurred_negative_when_noisy():
    r = rng()
    reference = texture(r)
    boxed = np.stack([reference[..., c] - high_pass(reference[..., c]) for c in range(3)], -1)
    assert np.allclose(blur(reference, reference), 0.0)
    assert (blur(boxed, reference) > 0.5).all()
    assert (blur(reference + r.normal(0, 0.1, reference.shape), reference) < 0).all()
    assert np.isnan(blur(reference, np.full_like(reference, 0.5))).all()  # a flat reference has no high frequencies


def test_high_pass_of_a_constant_is_zero_and_of_an_impulse_is_the_box_kernel():
    impulse = np.zeros((1, 5, 5))
    impulse[0, 2, 2] = 9.0
    expected = -np.ones((5, 5))
    expected[0], expected[-1], expected[:, 0], expected[:, -1] = 0, 0, 0, 0
    expected[2, 2] = 8.0
    np.testing.assert_allclose(high_pass(impulse)[0], expected)
    np.testing.assert_allclose(high_pass(np.full((2, 4, 3), 0.7)), 0.0, atol=1e-15)


def sequence_scores(r, label: str, offset: float):
    reference = texture(r, frames=6)
    decay = np.exp(-np.arange(6) / 2)[None, :, None, None, None]
    runs = reference + offset + decay * r.normal(0, 0.1, (4, *reference.shape))
    mask = np.zeros((6, H, W), dtype=bool)
    mask[1, :3, :3] = True
    return temporal_scores(runs, reference, mask=mask, raw=runs + 0.01, label=label, tail=2)


def test_temporal_scores_to_json_is_plain_json_with_nan_as_null():
    s = sequence_scores(rng(), "taa", 0.05)
    doc = s.to_json()
    text = json.dumps(doc, allow_nan=False)
    assert json.loads(text) == doc
    assert doc["frames"] == 6 and doc["runs"] == 4 and doc["label"] == "taa" and len(doc["curves"]["flicker"]) == 5
    assert doc["curves"]["ghosting"]["mse"][0] is None and doc["curves"]["ghosting"]["pixels"][1] == 9
    assert doc["summary"]["floor"] == pytest.approx(np.mean(s.mse[-2:]))
    assert doc["summary"]["mean_ghosting"] == pytest.approx(s.ghosting["mse"][1])
    reference = texture(rng())
    plain = temporal_scores(np.stack([reference, reference + 0.1]), reference)
    assert plain.ghosting is None and plain.to_json()["summary"]["mean_trail"] is None


def test_plot_over_frames_writes_a_png_and_refuses_to_replace_it(tmp_path):
    path = tmp_path / "noise.png"
    curves = {"off": np.linspace(1, 0.5, 8), "on": np.geomspace(1, 0.01, 8)}
    assert plot_over_frames(curves, "noise", path, floors={"on": 0.01, "reference": 0.02}) == path
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ClaybenchError, match="already exists"):
        plot_over_frames(curves, "noise", path)
    plot_over_frames(curves, "noise", path, log=False, start=1, overwrite=True)


def sources(page: str) -> list[str]:
    return re.findall(r"""(?:src|href)\s*=\s*["']([^"']*)["']""", page)


def test_sequence_report_is_self_contained_and_holds_the_table(tmp_path, monkeypatch):
    r = rng()
    scores = {"taa off": sequence_scores(r, "off", 0.0), "taa on": sequence_scores(r, "on", 0.05)}
    plot = plot_over_frames({m: s.mse for m, s in scores.items()}, "MSE", tmp_path / "mse.png")
    video = tmp_path / "clips" / "sequence.mp4"
    video.parent.mkdir()
    video.write_bytes(b"\x00\x00\x00\x18ftypmp42 not really a video")
    out = tmp_path / "report"
    path = write_sequence_report(out, scores, {"MSE over frames": plot}, video)
    page = path.read_text(encoding="utf-8")
    assert path == out / "sequence_report.html"
    assert all(s.startswith("data:") for s in sources(page)) and "<video controls loop>" in page
    for mode, s in scores.items():
        summary = s.summary()
        assert mode in page
        for key in ("final_noise", "floor", "mean_ghosting", "mean_flicker", "blur"):
            assert f"{summary[key]:.4g}" in page, key
    with pytest.raises(ClaybenchError, match="already exists"):
        write_sequence_report(out, scores, {}, None)
    monkeypatch.setattr(temporal_report, "VIDEO_EMBED_BYTES", 8)
    page = write_sequence_report(out, scores, {"MSE over frames": plot}, video, overwrite=True).read_text()
    assert [s for s in sources(page) if not s.startswith("data:")] == ["../clips/sequence.mp4"]


def test_blur_takes_the_noise_out_of_both_energies():
    """Runs of the exact image (64 × 64 white texture) with noise σ = 0.1 against a reference with noise 0.1 (its
    variance given): blur is 0 within 0.05; without the reference's variance the same runs look blurred."""
    r = rng()
    exact = r.uniform(0.2, 0.8, (4, 64, 64, 3))
    runs = exact[None] + r.normal(0, 0.1, (8, *exact.shape))
    reference = exact + r.normal(0, 0.1, exact.shape)
    variance = np.full(exact.shape, 0.01)
    assert np.abs(blur(runs, reference, reference_variance=variance)).max() < 0.05
    assert (blur(runs, reference) > 0.05).all()


def test_a_sequence_without_disoccluded_pixels_says_so_instead_of_nan(tmp_path):
    """No pixel disoccluded: the report's table, the ghosting plot and the command's line say "no disoccluded
    pixels" where the ghosting MSE (NaN, null in the JSON) would be; with disoccluded pixels they show the number."""
    from claybench.console import sequence_line
    from comparisons.temporal import NO_DISOCCLUSION

    r = rng()
    reference = texture(r, frames=6)
    runs = reference + r.normal(0, 0.05, (2, *reference.shape))
    still = temporal_scores(runs, reference, mask=np.zeros((6, H, W), dtype=bool), label="still")
    moving = sequence_scores(r, "moving", 0.05)
    assert not still.disoccluded and np.isnan(still.summary()["mean_ghosting"]) and moving.disoccluded
    assert still.to_json()["summary"]["mean_ghosting"] is None
    cells = re.findall(r"<td[^>]*>([^<]*)</td>", temporal_report.scores_table({"still": still, "moving": moving}))
    assert NO_DISOCCLUSION in cells and not [c for c in cells if "nan" in c.lower()]
    assert f"{moving.summary()['mean_ghosting']:.4g}" in cells
    assert sequence_line("still", still).endswith(f"ghosting {NO_DISOCCLUSION}")
    assert sequence_line("moving", moving).endswith(f"ghosting {moving.summary()['mean_ghosting']:.4g}")
    curves = {"still": still.ghosting["mse"]}
    empty = plot_over_frames(curves, "MSE", tmp_path / "empty.png", empty=NO_DISOCCLUSION)
    blank = plot_over_frames(curves, "MSE", tmp_path / "blank.png")
    assert empty.read_bytes() != blank.read_bytes()  # the note is drawn where nothing else is
    drawn = {"moving": moving.ghosting["mse"]}
    assert (
        plot_over_frames(drawn, "MSE", tmp_path / "a.png", empty=NO_DISOCCLUSION).read_bytes()
        == plot_over_frames(drawn, "MSE", tmp_path / "b.png").read_bytes()
    )  # a curve with values: no note


def test_a_sequence_is_scored_against_the_modelled_reference_too():
    """Runs = the modelled reference (the sum of the stages the frames carry) + N(0, σ²), the full reference that
    plus 0.1 of light no stage holds: against the modelled reference bias² ≈ 0 (within 4 standard errors of its
    estimate) and the MSE is the noise, against the full one bias² ≈ 0.1²; the unmodelled share is 100 · 0.1 / the
    full reference's mean in every frame; the JSON, the report's table and the command line's line carry them."""
    from claybench.console import sequence_line
    from comparisons.modelled import ModelledReference

    r = rng()
    modelled = texture(r)
    full = modelled + 0.1
    runs = modelled + r.normal(0, 0.05, (K, *modelled.shape))
    zeros = np.zeros_like(modelled)
    s = temporal_scores(runs, full, modelled=ModelledReference(("direct.light_0",), (), modelled, zeros))
    np.testing.assert_allclose(s.bias2, 0.1**2, rtol=0.06)
    stderr = 0.05**2 / K * np.sqrt(2 * K / (K - 1)) / np.sqrt(H * W * 3)  # of the mean of b̂² − s²/K, b = 0
    assert np.all(np.abs(s.modelled["bias2"]) < 4 * stderr)
    np.testing.assert_allclose(s.modelled["mse"], s.modelled["noise"] + s.modelled["bias2"], rtol=1e-12)
    np.testing.assert_allclose(s.unmodelled, 100 * 0.1 / full.mean((1, 2, 3)), rtol=1e-12)
    doc = json.loads(json.dumps(s.to_json(), allow_nan=False))
    assert doc["modelled"]["stages"] == ["direct.light_0"] and len(doc["modelled"]["curves"]["mse"]) == F
    assert doc["summary"]["unmodelled_share"] == pytest.approx(float(np.mean(s.unmodelled)))
    cells = re.findall(r"<td[^>]*>([^<]*)</td>", temporal_report.scores_table({"taa": s}))
    assert f"{s.summary()['modelled_floor']:.4g}" in cells and f"{s.summary()['unmodelled_share']:.1f}" in cells
    assert "direct.light_0" in temporal_report.definitions({"taa": s})
    assert f"it leaves out {s.summary()['unmodelled_share']:.1f} %" in sequence_line("taa", s)
    plain = temporal_scores(runs, full)
    assert plain.to_json()["modelled"] is None and plain.summary()["modelled_floor"] is None
