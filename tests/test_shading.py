"""Deferred direct light: the shared BSDF times what each light delivers, and the ground truth's direct stage."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from offline import ReferenceSettings, render_reference
from realtime import FrameSettings, render_frames
from shared_scene.backend import array_module
from shared_scene.bsdf import principled_eval
from shared_scene.primitives import Cuboid
from shared_scene.scene import Camera, ConstantEnvironment, Instance, Model, Point, Scene, Sun

_m = array_module()
SUN = Sun(direction=(-0.3, -0.2, -1.0), irradiance=2.0, colour=(1.0, 0.9, 0.8))
SLAB = Model(
    name="slab",
    edits=(Cuboid(half_extents=(1.0, 1.0, 0.05), albedo=(0.5, 0.25, 0.125), roughness=0.8),),
    resolution=32,
)


def slab_scene(*lights) -> Scene:
    return Scene(
        models=(SLAB,),
        instances=(Instance(model="slab"),),
        camera=Camera(position=(0.2, -0.1, 3.0), target=(0, 0, 0), fov_y=20, resolution=(24, 24)),
        lights=lights,
        environment=ConstantEnvironment(radiance=(0.0, 0.0, 0.0)),
    )


def dr3(a: np.ndarray):
    a = np.asarray(a, dtype=np.float32).reshape(-1, 3)
    return _m.Array3f(*(_m.Float(np.ascontiguousarray(a[:, i])) for i in range(3)))


def test_the_lit_slab_is_the_bsdf_times_the_irradiance():
    """The frame's radiance is E · colour · f(wi, wo) cos θo with wi towards the eye and wo against the sun, in a
    tangent frame of the gbuffer's own (octahedrally packed) normal built here by Gram–Schmidt, and the gbuffer's
    material: the BSDF is isotropic, so any tangent gives the same value."""
    scene = slab_scene(SUN)
    frames = render_frames(scene, FrameSettings(jitter=False))
    gb, layers = frames.runs[0], frames.layers[0]
    covered = gb.coverage
    assert covered.all()
    p = gb.position[covered]
    wi = np.asarray(scene.camera.position) - p
    wi /= np.linalg.norm(wi, axis=-1, keepdims=True)
    wo = np.broadcast_to(-np.asarray(SUN.direction) / np.linalg.norm(SUN.direction), p.shape)
    n = gb.normal[covered] / np.linalg.norm(gb.normal[covered], axis=-1, keepdims=True)
    s = np.cross(n, (0.0, 1.0, 0.0))
    s /= np.linalg.norm(s, axis=-1, keepdims=True)
    t = np.cross(n, s)

    def local(v):
        return np.stack([(v * s).sum(-1), (v * t).sum(-1), (v * n).sum(-1)], -1)

    f = principled_eval(dr3(local(wi)), dr3(local(wo)), dr3(gb.albedo[covered]),
                        _m.Float(np.ascontiguousarray(gb.roughness[covered], dtype=np.float32)))  # fmt: skip
    expected = np.stack([c.numpy() for c in f], -1) * SUN.irradiance * np.asarray(SUN.colour)
    np.testing.assert_allclose(layers["radiance"][covered], expected, rtol=1e-5, atol=1e-7)
    np.testing.assert_array_equal(layers["direct.light_0"], layers["radiance"])
    assert np.allclose(n, (0, 0, 1), atol=0.03)  # the face's normal, to the packing's precision


@pytest.mark.parametrize("light", [SUN, Point(position=(0.4, 0.3, 1.2), intensity=1.5)])
def test_direct_light_agrees_with_the_reference_direct_stage(light):
    """Against the ground truth's ``direct.light_0`` of the same scene: the mean over the face within four standard
    errors of the reference plus 1.5 % (the realtime material travels as 8-bit sRGB albedo and roughness). The
    slab is rough on purpose: at roughness 0.3 the 7-bit octahedral normal (a 0.65° tilt here) moves the GGX
    highlight enough to brighten the face by 3-6 %, a real bias of the packing that the scores are there to report."""
    scene = slab_scene(light)
    frames = render_frames(scene, FrameSettings(jitter=False))
    ref = render_reference(scene, ReferenceSettings(spp=16, seeds=4, mesh_factor=1.0), Path("."))
    stage = ref.stages["direct.light_0"]
    inner = (slice(3, -3), slice(3, -3))
    rt, gt = frames.layers[0]["direct.light_0"][inner], stage.mean[inner]
    standard_error = np.sqrt(stage.variance[inner].mean(axis=(0, 1)) / rt[..., 0].size)
    difference = np.abs(rt.mean(axis=(0, 1)) - gt.mean(axis=(0, 1)))
    assert np.all(difference < 4 * standard_error + 0.015 * gt.mean(axis=(0, 1))), (difference, standard_error)
    assert np.abs(rt - gt).mean() < 0.05 * gt.mean() + 4 * np.sqrt(stage.variance[inner].mean())
