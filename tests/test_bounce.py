"""Light between surfaces (realtime/frame/bounce.py): the radiance cascades against their points binned in NumPy, the
bilateral filter against its invariants, and the layer against the closed form of a wall lighting a floor."""

from __future__ import annotations

import drjit as dr
import numpy as np

from realtime.frame.bounce import bilateral
from realtime.frame.surface import Surface
from realtime.gbuffer import GBuffer
from shared_scene.backend import array_module

_m = array_module()
Float, Array3f = _m.Float, _m.Array3f


def two_planes(h: int = 16, w: int = 16) -> GBuffer:
    """A gbuffer of two facing-camera planes side by side, the right one 1 m farther (depth 2 and 3)."""
    depth = np.where(np.arange(w)[None, :] < w // 2, 2.0, 3.0) * np.ones((h, 1))
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float64)
    position = np.stack([xs * 0.01, ys * 0.01, -depth], -1)
    normal = np.broadcast_to((0.0, 0.0, 1.0), (h, w, 3)).copy()
    albedo = np.full((h, w, 3), 0.5)
    ids = np.zeros((h, w), dtype=np.uint32)
    gb = GBuffer(depth, normal, albedo, np.full((h, w), 0.5), ids, ids, np.ones((h, w), dtype=bool), position=position)
    return gb


def test_the_bilateral_filter_keeps_a_constant_and_does_not_cross_a_depth_step():
    """A constant over the covered pixels is kept (the weights are normalised); a value that differs between two
    planes 1 m apart in depth stays apart (the plane-distance weight is e^{-(1 / 0.04)²} across the step), while
    noise within a plane is averaged: its variance falls by more than 5× at radius 2 (25 taps)."""
    surface = Surface.of(two_planes())
    constant = bilateral(Array3f(0.3, 0.2, 0.1) + dr.zeros(Array3f, surface.count), surface, 2)
    expected = np.tile((0.3, 0.2, 0.1), (surface.count, 1))
    np.testing.assert_allclose(np.stack([c.numpy() for c in constant], -1), expected, rtol=1e-5)
    left = (surface.pixel.numpy() % 16) < 8
    rng = np.random.default_rng(3)
    noisy = np.where(left, 1.0, 5.0) + rng.normal(0.0, 0.5, surface.count)
    out = bilateral(Array3f(*(Float(noisy.astype(np.float32)),) * 3), surface, 2)[0].numpy()
    assert np.all(np.abs(out[left] - 1.0) < 0.5) and np.all(np.abs(out[~left] - 5.0) < 0.5)
    inner = (surface.pixel.numpy() % 16 > 2) & (surface.pixel.numpy() % 16 < 5)
    assert out[inner].var() * 5 < noisy[inner].var()
