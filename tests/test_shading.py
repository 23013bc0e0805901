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


# How far from the exact edge a map may disagree, in its texels: measured 1.0 (sun), 1.75 (spot) and 1.64 (point)
# closing the holes; 1.75, 2.41 and 2.81 enlarging the splats, which overhang a silhouette.
EDGE_TEXELS = {"close": 2.0, "enlarge": 3.0}
BALL_CENTRE, BALL_RADIUS = np.array([0.0, 0.25, 0.0]), 0.25  # resting on the slab's top at the origin
SHADOW_LIGHTS = {
    "sun": Sun(direction=(0.6, -1.0, 0.3), irradiance=2.0),
    "spot": Spot(position=(1.0, 1.6, 0.5), direction=(-1.0, -1.6, -0.5), intensity=8.0, inner_angle=25, outer_angle=40),
    "point": Point(position=(0.35, 0.9, 0.25), intensity=2.0),
}


def _ball_shadow(light, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Whether the ball blocks each point's way to the light, and the ball's silhouette circle seen from the light
    (centre, radius, axis): the circle of the tangent cone's contact, or the great circle across a sun."""
    if light.type == "sun":
        d = -np.asarray(light.direction) / np.linalg.norm(light.direction)
        d, length, axis = np.broadcast_to(d, p.shape), np.full(len(p), np.inf), d
        centre, rho = BALL_CENTRE, BALL_RADIUS
    else:
        to_light = np.asarray(light.position) - p
        length = np.linalg.norm(to_light, axis=-1)
        d = to_light / length[:, None]
        v = BALL_CENTRE - np.asarray(light.position)
        dist = np.linalg.norm(v)
        axis = v / dist
        centre = BALL_CENTRE - axis * BALL_RADIUS**2 / dist
        rho = BALL_RADIUS * np.sqrt(1.0 - (BALL_RADIUS / dist) ** 2)
    oc = p - BALL_CENTRE
    b = (oc * d).sum(-1)
    disc = b * b - ((oc * oc).sum(-1) - BALL_RADIUS**2)
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    blocked = (disc > 0) & (t > 0) & (t < length)
    u = np.cross(axis, [0.0, 1.0, 0.0] if abs(axis[1]) < 0.9 else [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    w = np.cross(axis, u)
    phi = np.linspace(0.0, 2.0 * np.pi, 4096, endpoint=False)[:, None]
    return blocked, centre + rho * (np.cos(phi) * u + np.sin(phi) * w)


def ball_scene(light) -> Scene:
    """The ball resting on the slab under ``light``, seen from above."""
    from shared_scene.primitives import Ellipsoid

    model = Model(
        name="ball_on_slab",
        edits=(
            Cuboid(half_extents=(1.5, 0.05, 1.5), translation=(0.0, -0.05, 0.0), roughness=0.8),
            Ellipsoid(radii=(BALL_RADIUS,) * 3, translation=tuple(BALL_CENTRE), roughness=0.8),
        ),
        resolution=256,
    )
    return Scene(
        models=(model,),
        instances=(Instance(model="ball_on_slab"),),
        camera=Camera(position=(0.2, 2.5, 0.8), target=(0.1, 0, 0), fov_y=45, resolution=(200, 200)),
        lights=(light,),
        environment=ConstantEnvironment(radiance=(0.0, 0.0, 0.0)),
    )


def _texels_to_edge(shadow, q: np.ndarray, silhouette: np.ndarray) -> np.ndarray:
    """Each point's distance, in the map's texels, to the ball's silhouette as the map sees it."""
    from shared_scene.camera import CameraFrame

    frame = CameraFrame.of(shadow.camera)
    x, y, _ = frame.project(q)
    sx, sy, sz = frame.project(silhouette)
    sx, sy = sx[sz > 0], sy[sz > 0]
    if len(sx) == 0:  # the ball is behind this map's view: no edge of its shadow lies in it
        return np.full(len(q), np.inf)
    return np.hypot(x[:, None] - sx[None], y[:, None] - sy[None]).min(-1)


@pytest.mark.parametrize("holes", ["close", "enlarge"])
@pytest.mark.parametrize("kind", sorted(SHADOW_LIGHTS))
def test_shadow_maps_shadow_what_the_exact_ball_shadows(kind, holes):
    """A ball resting on a slab under a sun (cascades), a spot (one map) or a point light (a cube of six, the shadow
    over several faces), seen from above, with either way of handling the maps' holes: per covered pixel of the
    floor, the maps' visibility against the exact one (the way to the light against the analytic ball). Every
    disagreement lies within EDGE_TEXELS of the exact edge, measured in the map the pixel was looked up in, and
    shadows too much (no leaks, the floor by the contact point included); the ball's lit top is not shadowed by
    itself; and the shading uses the maps. The shadow's area against the exact one is not asserted (measured
    1.08–1.18 closing the holes, 1.17–1.28 enlarging the splats)."""
    from realtime import build_points
    from realtime.frame.shadows import light_maps
    from realtime.splat import SplatScene

    light = SHADOW_LIGHTS[kind]
    scene = ball_scene(light)
    points = SplatScene.of(build_points(scene))
    settings = FrameSettings(jitter=False, cascade_resolution=256, shadow_holes=holes)
    frames = render_frames(scene, settings, points=points)
    gb = frames.runs[0]
    floor = gb.coverage & (gb.position[..., 1] < 0.01)
    p, n, z = gb.position[floor], gb.normal[floor], gb.depth[floor]
    maps = light_maps(points, scene, light, settings, seed=0, frame=0)
    got = maps.visibility(p, n, z, settings.shadow_bias)
    blocked, silhouette = _ball_shadow(light, p)
    exact = np.where(blocked, 0.0, 1.0)
    assert (exact == 0).sum() > 300  # a real shadow, inside the maps
    wrong = got != exact
    which = maps.which(p, z)
    texels = np.zeros(len(p))
    for i, shadow in enumerate(maps.maps):
        here = wrong & (which == i)
        texels[here] = _texels_to_edge(shadow, p[here], silhouette)
    assert np.all(texels[wrong] <= EDGE_TEXELS[holes])
    assert np.all(got[blocked] == 0.0)  # no light leaks through the ball: every error shadows too much
    contact = np.linalg.norm(p, axis=-1) < 0.3  # the floor by the ball's foot, where the camera sees past it
    assert (contact & blocked).sum() > 3  # so the no-leak check covers it
    top = gb.coverage & (gb.position[..., 1] > 2 * BALL_RADIUS - 0.1)
    assert maps.visibility(gb.position[top], gb.normal[top], gb.depth[top], settings.shadow_bias).min() == 1.0
    lit_floor = frames.layers[0]["direct.light_0"][floor]
    assert lit_floor[got == 0].max() == 0.0  # the shading uses the maps


@pytest.mark.parametrize("kind", ["sun", "point"])
def test_exact_visibility_marches_the_field_as_the_analytic_ball(kind):
    """shared_scene.trace.occluded from points just above the slab (outside the ball) towards the light: blocked
    exactly where the segment meets the analytic ball, but for points whose ray grazes it within 1e-3."""
    from comparisons.shadows import light_rays
    from shared_scene.trace import occluded

    light = SHADOW_LIGHTS[kind]
    rng = np.random.default_rng(3)
    p = np.c_[rng.uniform(-1.2, 1.2, 4000), np.full(4000, 0.01), rng.uniform(-1.2, 1.2, 4000)]
    p = p[np.linalg.norm(p - BALL_CENTRE, axis=-1) > BALL_RADIUS + 0.01]  # outside the ball, by its foot too
    d, length = light_rays(light, p)
    got = occluded(ball_scene(light), p, np.ascontiguousarray(d), length)
    blocked, _ = _ball_shadow(light, p)
    oc = p - BALL_CENTRE
    miss = np.linalg.norm(oc - (oc * d).sum(-1, keepdims=True) * d, axis=-1) - BALL_RADIUS
    assert blocked.sum() > 100 and np.all((got == blocked) | (np.abs(miss) < 1e-3))


def test_shadow_scores_count_the_maps_leaks_and_overshadowing():
    """Under the sun, the shadow scores of a frame against the exact field: no leaks (the analytic test above),
    a little overshadowing at the edge, and disagree = leak + over."""
    from comparisons.shadows import shadow_scores

    scene = ball_scene(SHADOW_LIGHTS["sun"])
    frames = render_frames(scene, FrameSettings(jitter=False, cascade_resolution=256), runs=2)
    scores = shadow_scores(frames, scene)["light_0"]
    assert scores["pixels"] == sum(int(gb.coverage.sum()) for gb in frames.runs)
    assert scores["leak"] < 1e-3 and 0.0 < scores["over"] < 0.02
    assert scores["disagree"] == pytest.approx(scores["leak"] + scores["over"])
    assert scores["bias"] == pytest.approx(scores["leak"] - scores["over"])


def test_stochastic_pcf_softens_only_the_edge_and_changes_every_frame():
    """With shadow_pcf = r texels, each frame's lookup is one binary tap offset within ±r: averaged over 16 frames,
    the floor's shadow edge is soft, and a pixel differs from the exact visibility only within r + EDGE_TEXELS
    ["close"] texels of the exact edge; the taps differ between frames, and shadow_pcf = 0 is the plain lookup."""
    from realtime import build_points
    from realtime.frame.shadows import light_maps, pcf_taps
    from realtime.splat import SplatScene

    radius = 1.5
    light = SHADOW_LIGHTS["sun"]
    scene = ball_scene(light)
    points = SplatScene.of(build_points(scene))
    settings = FrameSettings(jitter=False, cascade_resolution=256, shadow_pcf=radius)
    gb = render_frames(scene, settings, points=points).runs[0]
    floor = gb.coverage & (gb.position[..., 1] < 0.01)
    p, n, z = gb.position[floor], gb.normal[floor], gb.depth[floor]
    maps = light_maps(points, scene, light, settings, seed=0, frame=0)
    pixel = _m.UInt32(np.flatnonzero(floor).astype(np.uint32))
    plain = maps.visibility(p, n, z, settings.shadow_bias)
    assert np.array_equal(plain, maps.visibility(p, n, z, settings.shadow_bias, pcf_taps(0.0, 0, 0, 0, pixel)))
    frames = [maps.visibility(p, n, z, settings.shadow_bias, pcf_taps(radius, 0, f, 0, pixel)) for f in range(16)]
    assert not np.array_equal(frames[0], frames[1])
    mean = np.mean(frames, axis=0)
    blocked, silhouette = _ball_shadow(light, p)
    assert ((mean > 0) & (mean < 1)).sum() > 50  # softened
    differ = mean != np.where(blocked, 0.0, 1.0)  # the soft pixels among them
    which = maps.which(p, z)
    texels = np.zeros(len(p))
    for i, shadow in enumerate(maps.maps):
        here = differ & (which == i)
        texels[here] = _texels_to_edge(shadow, p[here], silhouette)
    assert np.all(texels[differ] <= radius + EDGE_TEXELS["close"])
