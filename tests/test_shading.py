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
from shared_scene.scene import Camera, ConstantEnvironment, Instance, Model, Point, Scene, Spot, Sun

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


def test_a_spot_shadow_map_shadows_what_the_exact_sphere_shadows():
    """A ball over a slab under a spot: per covered pixel of the slab, the map's visibility against the exact one
    (the segment to the light against the analytic ball). Off the shadow's edge they agree everywhere: every
    disagreement lies within 4 pixels of the exact edge, and the shadow is there (the map's shadow is larger: its
    area is measured, not asserted, while the imperfect maps are unfinished). The ball's lit top is not shadowed by
    itself, and the shading uses the map."""
    from realtime import build_points
    from realtime.frame.shadows import spot_shadow_map, visibility
    from realtime.splat import SplatScene
    from shared_scene.primitives import Ellipsoid

    centre, radius = np.array([0.0, 0.45, 0.0]), 0.25
    model = Model(
        name="ball_on_slab",
        edits=(
            Cuboid(half_extents=(1.5, 0.05, 1.5), translation=(0.0, -0.05, 0.0), roughness=0.8),
            Ellipsoid(radii=(radius,) * 3, translation=tuple(centre), roughness=0.8),
        ),
        resolution=256,
    )
    spot = Spot(position=(0.3, 2.0, 0.2), direction=(-0.15, -1.0, -0.1), intensity=8.0, inner_angle=25, outer_angle=40)
    scene = Scene(
        models=(model,),
        instances=(Instance(model="ball_on_slab"),),
        camera=Camera(position=(0.0, 3.0, 0.01), target=(0, 0, 0), fov_y=45, resolution=(160, 160)),
        lights=(spot,),
        environment=ConstantEnvironment(radiance=(0.0, 0.0, 0.0)),
    )
    points = SplatScene.of(build_points(scene))
    settings = FrameSettings(jitter=False)
    frames = render_frames(scene, settings, points=points)
    gb = frames.runs[0]
    floor = gb.coverage & (gb.position[..., 1] < 0.01)
    shadow = spot_shadow_map(points, scene, spot, settings, seed=0, frame=0)
    got = np.ones(floor.shape)
    got[floor] = visibility(shadow, gb.position[floor], gb.normal[floor], settings.shadow_bias)
    p = gb.position
    to_light = np.asarray(spot.position) - p
    length = np.linalg.norm(to_light, axis=-1)
    d = to_light / np.maximum(length, 1e-9)[..., None]
    oc = p - centre
    b = (oc * d).sum(-1)
    disc = b * b - ((oc * oc).sum(-1) - radius**2)
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    exact = np.where(floor & (disc > 0) & (t > 0) & (t < length), 0.0, 1.0)
    assert (exact[floor] == 0).sum() > 200  # a real shadow, inside the map
    edge = np.zeros_like(floor)
    edge[1:, :] |= exact[1:, :] != exact[:-1, :]
    edge[:, 1:] |= exact[:, 1:] != exact[:, :-1]
    near_edge = edge.copy()
    for _ in range(4):
        near_edge[1:] |= near_edge[:-1].copy()
        near_edge[:-1] |= near_edge[1:].copy()
        near_edge[:, 1:] |= near_edge[:, :-1].copy()
        near_edge[:, :-1] |= near_edge[:, 1:].copy()
    wrong = floor & (got != exact)
    assert not (wrong & ~near_edge).any()
    assert (got[floor] == 0).sum() >= (exact[floor] == 0).sum()  # larger, never smaller: no leaks
    top = gb.coverage & (gb.position[..., 1] > centre[1] + 0.1)
    assert visibility(shadow, gb.position[top], gb.normal[top], settings.shadow_bias).min() == 1.0
    assert frames.layers[0]["direct.light_0"][floor & (got == 0)].max() == 0.0  # the shading uses the map
