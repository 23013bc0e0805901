"""The ground truth's per-stage sample counts (offline.pilot): the pilot's per-sample variance against its closed
form, the count it chooses against the floors it promises, the stages' means against the equal-spp render, and the
cache key and old sets."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scenes import wall_and_floor

from offline import ReferenceSettings, render_reference
from offline.pilot import Noise, covered_by, noise, one_bounce_count, squared_difference
from offline.reference_cache import reference_key
from shared_scene import builtin
from shared_scene.layers import AO, RADIANCE

SPP, SEEDS = 32, 4


def test_per_sample_variance_is_half_the_mean_squared_difference_of_two_samples():
    """Two independent images of unit-variance noise about a non-zero mean: V ≈ 1 over the covered pixels (those
    either gives a value), uncovered pixels left out, and the radiance's is taken over the same pixels; the count is
    ⌈spp · max V_light / V_radiance there⌉, AO aside."""
    rng = np.random.default_rng(1)
    a, b = (2.0 + rng.normal(0, 1, (200, 200, 3)) for _ in range(2))
    a[:50], b[:50] = 0.0, 0.0  # a quarter the stage does not reach
    radiance = np.zeros((200, 200))
    radiance[50:] = 4.0  # the radiance's σ² on the stage's pixels; none elsewhere (a noiseless sky)
    v = noise(squared_difference(a, b), radiance, covered_by(a, b))
    assert v.stage == pytest.approx(1.0, rel=0.02) and v.radiance == 4.0
    variance = {RADIANCE: Noise(0.5, 0.5), "direct.sun": Noise(0.1, 0.5), "indirect": Noise(0.3, 0.6), AO: Noise(9, 1)}
    assert one_bounce_count(64, variance) == 32  # ⌈64 · max(0.1 / 0.5, 0.3 / 0.6)⌉
    assert one_bounce_count(64, {RADIANCE: Noise(0.5, 0.5)}) == 64 and one_bounce_count(8, variance) == 4


@pytest.fixture(scope="module")
def pairs():
    """Two test scenes (the wall and floor under a sun and a sky; the default scene, fog and three emitters), each
    rendered with the count the pilot chooses and at the radiance's count."""
    scenes = {
        "wall and floor": wall_and_floor(sky=(0.3, 0.35, 0.4)).scaled(0.5),
        "default": builtin.get("default").scaled(0.1),
    }
    out = {}
    for name, scene in scenes.items():
        chosen = render_reference(scene, ReferenceSettings(spp=SPP, seeds=SEEDS, mesh_factor=0.5), Path("."))
        equal = render_reference(
            scene, ReferenceSettings(spp=SPP, seeds=SEEDS, mesh_factor=0.5, one_bounce_spp=SPP), Path(".")
        )
        out[name] = chosen, equal
    return out


def test_the_chosen_count_puts_every_light_stages_floor_at_or_below_the_radiances(pairs):
    """On each test scene the pilot chooses fewer one-bounce samples than the radiance's, and every light stage's
    measured noise floor (reference.json's, from the seeds' spread) is at most the radiance's on the same pixels,
    within the 15 % that four seeds leave the measured floors."""
    for name, (chosen, equal) in pairs.items():
        count = chosen.settings.one_bounce_spp
        assert 1 <= count < SPP, name
        for stage, f in chosen.noise_floors().items():
            if stage not in (RADIANCE, AO):
                assert f["floor"] <= 1.15 * f["radiance"], (name, stage, f)
        assert chosen.stages[RADIANCE].spp == SPP and chosen.stages["indirect"].spp == count
        assert chosen.ao.spp == count and equal.settings.one_bounce_spp == SPP


def test_the_stage_means_are_those_of_the_equal_spp_render_within_their_noise(pairs):
    """Every stage's mean at the chosen count equals the equal-spp render's within the noise of both: the sum of
    their difference over the image within 4 standard errors, and over 4 × 4-pixel blocks at most 2 % beyond 4
    (a block's sum: a pixel's variance from four seeds is too rough a scale for a per-pixel test, with Student's
    three degrees of freedom). The radiance is the same render, bit for bit."""

    def blocks(x):
        h, w = (n - n % 4 for n in x.shape[:2])
        return x[:h, :w].reshape(h // 4, 4, w // 4, 4, -1).sum((1, 3))

    for name, (chosen, equal) in pairs.items():
        assert np.array_equal(chosen.radiance.mean, equal.radiance.mean), name
        for stage, ref in chosen.stages.items():
            other = equal.stages[stage]
            difference, variance = ref.mean - other.mean, ref.variance + other.variance
            if not variance.any():
                continue
            assert abs(difference.sum() / np.sqrt(variance.sum())) < 4.0, (name, stage)
            d, v = blocks(difference), blocks(variance)
            seen = v > 0
            assert np.mean(np.abs(d[seen]) > 4.0 * np.sqrt(v[seen])) < 0.02, (name, stage)


def test_the_cache_key_changes_with_the_counts_and_an_old_set_reads_as_equal_spp(tmp_path):
    """The cache key names the one-bounce count (0, chosen, apart from any given one); a reference.json from before
    the count was recorded reads back with the one-bounce stages at the radiance's spp."""
    from offline.io import read_reference, write_reference

    scene = builtin.get("tiny")
    keys = {reference_key(scene, ReferenceSettings(spp=8, one_bounce_spp=n), Path(".")) for n in (0, 4, 8)}
    assert len(keys) == 3
    ref = render_reference(scene.scaled(0.05), ReferenceSettings(spp=8, seeds=2, mesh_factor=0.5), Path("."))
    write_reference(ref, tmp_path / "gt")
    meta = json.loads((tmp_path / "gt" / "reference.json").read_text())
    assert meta["one_bounce_spp"] == ref.settings.one_bounce_spp and set(meta["noise_floor"]) >= {RADIANCE, AO}
    del meta["one_bounce_spp"]
    (tmp_path / "gt" / "reference.json").write_text(json.dumps(meta))
    old = read_reference(tmp_path / "gt")
    assert old.settings.one_bounce_spp == 8 and old.stages["indirect"].spp == 8 and old.ao.spp == 8
