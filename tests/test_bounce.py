"""Light between surfaces (realtime/frame/bounce.py): the bilateral filter against its invariants, the layer against
the closed form of a wall lighting a floor, and the switch."""

from __future__ import annotations

import math

import drjit as dr
import numpy as np
from scenes import strip_form_factor, wall_and_floor

from realtime import FrameSettings, render_frames
from realtime.frame.bounce import bilateral
from realtime.frame.sky import directional_albedo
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
    noise within a plane is averaged: its variance falls by more than 5× at radius 2 (a 5×5 window, in two passes)."""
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


def test_a_sunlit_wall_lights_the_floor_as_the_strip_form_factor_says():
    """The wall and the floor of tests/scenes.py (a sun head-on at a 1 m wall, grazing the floor): the floor's
    ``indirect`` (4 runs of 16 rays) against what the frame models, ``ρ_f R_d(μ, r) · (ρ_w R_d(1, r) + R_s(1, r))
    (E/π) F(x)`` (the wall's mean outgoing radiance under the head-on sun over the strip's form factor, the floor's
    diffuse lobe as the sky light's), per band of distance x from the wall. From 0.15 m on, within [0.75, 1.1] of it
    plus 4 standard errors (measured 0.88–0.93): the stated voxel term, the cells at the wall's foot averaging the
    unlit floor's points with the wall's, and the shell and the lift moving the wall by up to a voxel. Nearer, where
    the wall fills the floor's view through those cells, at least 0.6 (measured 0.72). The real BSDF is 11–19 % above
    the Lambertian wall here (tests/scenes.py); the reference's own ``indirect`` is held to it in
    tests/test_offline.py."""
    scene = wall_and_floor(resolution=192)
    frames = render_frames(scene, FrameSettings(ao_rays=16), runs=4)
    gb = frames.runs[0]
    indirect = np.stack([layers["indirect"][..., 0] for layers in frames.layers])
    x = gb.position[..., 2]
    v = np.asarray(scene.camera.position) - gb.position
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    mu = np.clip((gb.normal * v).sum(-1), 0.0, 1.0).astype(np.float32).ravel()
    r_d = directional_albedo(Float(mu), Float(gb.roughness.astype(np.float32).ravel()))[0].numpy()
    wall_d, wall_s = (float(t.numpy()[0]) for t in directional_albedo(Float([1.0]), Float([1.0])))
    model = 0.8 * r_d.reshape(x.shape) * (0.8 * wall_d + wall_s) * 3.0 / math.pi * strip_form_factor(x)
    for (lo, hi), floor in (((0.05, 0.15), 0.6), ((0.15, 0.3), 0.75), ((0.3, 0.5), 0.75), ((0.5, 0.8), 0.75)):
        mask = gb.coverage & (x >= lo) & (x < hi)
        assert mask.sum() >= 50, (lo, hi)
        runs = indirect[:, mask].mean(1)
        sem = runs.std(ddof=1) / math.sqrt(len(runs))
        expected = model[mask].mean()
        assert floor * expected - 4 * sem <= runs.mean() <= 1.1 * expected + 4 * sem, ((lo, hi), runs.mean(), expected)


def test_the_bounce_switched_off_writes_no_indirect_layer_and_leaves_the_rest():
    """``bounce=False``: no ``indirect`` layer, and the radiance is the frame's with the bounce less its layer."""
    scene = wall_and_floor(resolution=64)
    on = render_frames(scene, FrameSettings(), runs=1).layers[0]
    off = render_frames(scene, FrameSettings(bounce=False), runs=1).layers[0]
    assert "indirect" not in off and on["indirect"].max() > 0.05
    np.testing.assert_allclose(on["radiance"] - on["indirect"], off["radiance"], atol=1e-5)
