"""Deferred direct light: the shared BSDF times what each light delivers, and the ground truth's direct stage."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from offline import ReferenceSettings, render_reference
from realtime import FrameSettings, render_frames
from shared_scene.backend import array_module
from shared_scene.bsdf import principled_eval
from shared_scene.lights import ConstantEnvironment, Point, Spot, Sun
from shared_scene.primitives import Cuboid
from shared_scene.scene import Camera, Instance, Model, Scene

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
    face's normal, +z, decodes exactly (realtime.points: an odd number of octahedral levels); on the 128 levels of
    before it came back tilted 0.65°, which at roughness 0.3 brightened the face by 3-6 %."""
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


FOOT_RADIUS = 0.15  # the floor by the ball's contact point, where a shadow map that floats the shadow leaks
# Imperfect shadow maps at their defaults (128², 65536 samples): measured leaks 0.08 % (spot), 0.69 % (point,
# pull-push) and 0.05 % (point, enlarge) of the exact shadow; the lit floor 0.55 % and 1.2 % shadowed; every
# disagreement within 1.16 (spot), 3.38 (point, pull-push) and 1.35 (point, enlarge) texels of the exact edge.
ISM_LEAK, ISM_OVER, ISM_EDGE_TEXELS = 0.02, 0.02, 4.0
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
    x, y, _ = shadow.view.project(q)
    sx, sy, sz = shadow.view.project(silhouette)
    sx, sy = sx[sz > 0], sy[sz > 0]
    if len(sx) == 0:  # the ball is behind this map's view: no edge of its shadow lies in it
        return np.full(len(q), np.inf)
    return np.hypot(x[:, None] - sx[None], y[:, None] - sy[None]).min(-1)


def _ball_maps(kind: str, settings: FrameSettings):
    """The ball under SHADOW_LIGHTS[kind]: its scene, its frame and the light's maps (built once per setting)."""
    from realtime import build_points
    from realtime.frame.shadows import light_maps
    from realtime.splat import SplatScene

    scene = ball_scene(SHADOW_LIGHTS[kind])
    points = SplatScene.of(build_points(scene))
    frames = render_frames(scene, settings, points=points)
    return scene, frames, light_maps(points, scene, settings, seed=0, frame=0)[0]


def _disagreements(kind: str, maps, settings: FrameSettings, p, n, z):
    """The maps' visibility at points p (normals n, camera view depths z) of the floor, the exact one, and each
    disagreeing point's distance in texels to the exact edge, measured in the map it was looked up in."""
    got = maps.visibility(p, n, z, settings.shadow_bias)
    blocked, silhouette = _ball_shadow(SHADOW_LIGHTS[kind], p)
    wrong = got != np.where(blocked, 0.0, 1.0)
    which = maps.which(dr3(p), _m.Float(np.asarray(z, dtype=np.float32))).numpy()
    texels = np.zeros(len(p))
    for i, shadow in enumerate(maps.maps):
        here = wrong & (which == i)
        texels[here] = _texels_to_edge(shadow, p[here], silhouette)
    return got, blocked, texels[wrong]


def _ball_shadow_errors(kind: str, settings: FrameSettings):
    """The floor's covered pixels under SHADOW_LIGHTS[kind], and :func:`_disagreements` there; on the way, the
    ball's lit top is not shadowed by itself and the shading uses the maps."""
    scene, frames, maps = _ball_maps(kind, settings)
    gb = frames.runs[0]
    floor = gb.coverage & (gb.position[..., 1] < 0.01)
    p = gb.position[floor]
    got, blocked, texels = _disagreements(kind, maps, settings, p, gb.normal[floor], gb.depth[floor])
    assert blocked.sum() > 300  # a real shadow, inside the maps
    top = gb.coverage & (gb.position[..., 1] > 2 * BALL_RADIUS - 0.1)
    assert maps.visibility(gb.position[top], gb.normal[top], gb.depth[top], settings.shadow_bias).min() == 1.0
    assert frames.layers[0]["direct.light_0"][floor][got == 0].max() == 0.0  # the shading uses the maps
    return p, got, blocked, texels


def _foot_errors(kind: str, settings: FrameSettings):
    """:func:`_disagreements` at 4000 random points of the floor within FOOT_RADIUS of the ball's contact point,
    which the ball hides from the camera: where a map that floats the shadow off its caster leaks."""
    from shared_scene.camera import CameraFrame

    scene, _, maps = _ball_maps(kind, settings)
    rng = np.random.default_rng(5)
    r, phi = FOOT_RADIUS * np.sqrt(rng.random(4000)), 2 * np.pi * rng.random(4000)
    p = np.c_[r * np.cos(phi), np.zeros_like(r), r * np.sin(phi)]
    eye = CameraFrame.of(scene.camera)
    z = (p - eye.position) @ eye.forward
    return (p, *_disagreements(kind, maps, settings, p, np.broadcast_to([0.0, 1.0, 0.0], p.shape), z))


@pytest.mark.parametrize("holes", ["close", "enlarge"])
def test_sun_cascades_shadow_what_the_exact_ball_shadows(holes):
    """A ball resting on a slab under a sun, seen from above, with either way of handling the cascades' holes: per
    covered pixel of the floor, the cascades' visibility against the exact one (the way to the light against the
    analytic ball). The shadow's area is within 3 % of the exact one (measured 0.2 % closing the holes, 0.2 %
    enlarging the splats), every disagreement lies within 1.5 texels of the exact edge (measured 0.48 for both),
    nothing leaks by the ball's foot, the ball's lit top is not shadowed by itself, and the shading uses the maps."""
    settings = FrameSettings(jitter=False, cascade_resolution=256, cascade_holes=holes)
    _, got, blocked, texels = _ball_shadow_errors("sun", settings)
    assert (got == 0).sum() / blocked.sum() == pytest.approx(1.0, abs=0.03)
    assert np.all(texels <= 1.5)
    _, got, blocked, texels = _foot_errors("sun", settings)  # the floor by the foot, hidden from the camera
    assert blocked.sum() > 1000 and np.all(texels <= 1.5)


@pytest.mark.parametrize("holes", ["pull_push", "enlarge"])
@pytest.mark.parametrize("kind", ["spot", "point"])
def test_imperfect_shadow_maps_shadow_what_the_exact_ball_shadows(kind, holes):
    """The ball under a spot (one perspective map) or a point light (a dual paraboloid, the ball in the lower
    half) through the imperfect shadow maps at their defaults, either way of handling their holes. Sparse samples
    may leave a hole in the ball's map, so a few pixels may leak: at most ISM_LEAK of the exact shadow; the lit
    floor shadowed at most ISM_OVER; every disagreement within ISM_EDGE_TEXELS of the exact edge."""
    p, got, blocked, texels = _ball_shadow_errors(kind, FrameSettings(jitter=False, ism_holes=holes))
    assert (got[blocked] > 0).mean() <= ISM_LEAK
    assert (got[~blocked] == 0).mean() <= ISM_OVER
    assert np.all(texels <= ISM_EDGE_TEXELS)


@pytest.mark.parametrize("kind", ["sun", "point"])
def test_exact_visibility_marches_the_field_as_the_analytic_ball(kind):
    """shared_scene.trace.occluded from points just above the slab (outside the ball) towards the light: blocked
    exactly where the segment meets the analytic ball, but for points whose ray grazes it within 1e-3."""
    from shared_scene.trace import occluded

    light = SHADOW_LIGHTS[kind]
    rng = np.random.default_rng(3)
    p = np.c_[rng.uniform(-1.2, 1.2, 4000), np.full(4000, 0.01), rng.uniform(-1.2, 1.2, 4000)]
    p = p[np.linalg.norm(p - BALL_CENTRE, axis=-1) > BALL_RADIUS + 0.01]  # outside the ball, by its foot too
    d, length = light.rays(p)
    got = occluded(ball_scene(light), p, np.ascontiguousarray(d), length)
    blocked, _ = _ball_shadow(light, p)
    oc = p - BALL_CENTRE
    miss = np.linalg.norm(oc - (oc * d).sum(-1, keepdims=True) * d, axis=-1) - BALL_RADIUS
    assert blocked.sum() > 100 and np.all((got == blocked) | (np.abs(miss) < 1e-3))


def test_shadow_scores_count_the_maps_leaks_and_overshadowing():
    """Under the sun, the shadow scores of a frame against the exact field: a few leaks and a little overshadowing
    at the edge (the analytic test above puts it in place), and disagree = leak + over."""
    from comparisons.shadows import shadow_scores

    scene = ball_scene(SHADOW_LIGHTS["sun"])
    frames = render_frames(scene, FrameSettings(jitter=False, cascade_resolution=256), runs=2)
    scores = shadow_scores(frames, scene)["light_0"]
    assert scores["pixels"] == sum(int(gb.coverage.sum()) for gb in frames.runs)
    assert scores["leak"] < 0.01 and 0.0 < scores["over"] < 0.01  # measured 0.03 % and 0.25 %
    assert scores["disagree"] == pytest.approx(scores["leak"] + scores["over"])
    assert scores["bias"] == pytest.approx(scores["leak"] - scores["over"])


def test_stochastic_pcf_softens_only_the_edge_and_changes_every_frame():
    """With shadow_pcf = r texels, each frame's lookup is one binary tap offset within ±r: averaged over 16 frames,
    the floor's shadow edge is soft, and a pixel differs from the exact visibility only within r + 1.5 texels of
    the exact edge; the taps differ between frames, and shadow_pcf = 0 is the plain lookup."""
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
    maps = light_maps(points, scene, settings, seed=0, frame=0)[0]
    pixel = _m.UInt32(np.flatnonzero(floor).astype(np.uint32))
    plain = maps.visibility(p, n, z, settings.shadow_bias)
    assert np.array_equal(plain, maps.visibility(p, n, z, settings.shadow_bias, pcf_taps(0.0, 0, 0, 0, pixel)))
    frames = [maps.visibility(p, n, z, settings.shadow_bias, pcf_taps(radius, 0, f, 0, pixel)) for f in range(16)]
    assert not np.array_equal(frames[0], frames[1])
    mean = np.mean(frames, axis=0)
    blocked, silhouette = _ball_shadow(light, p)
    assert ((mean > 0) & (mean < 1)).sum() > 50  # softened
    differ = mean != np.where(blocked, 0.0, 1.0)  # the soft pixels among them
    which = maps.which(dr3(p), _m.Float(np.asarray(z, dtype=np.float32))).numpy()
    texels = np.zeros(len(p))
    for i, shadow in enumerate(maps.maps):
        here = differ & (which == i)
        texels[here] = _texels_to_edge(shadow, p[here], silhouette)
    assert np.all(texels[differ] <= radius + 1.5)
