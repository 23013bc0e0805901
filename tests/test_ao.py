"""Ambient occlusion and sky light: open ground is unoccluded exactly, the AO at a wall's foot against its closed
form with and without the wall on screen, the voxel cascades against the surface they mark, the split sum's
tables against Mitsuba's BSDF, the sky lookup against Mitsuba's envmap, and the noise of K averaged frames."""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

from offline.variant import mitsuba_variant
from realtime import FrameSettings, build_points, render_frames
from realtime.frame.ao import ScreenView, ambient_occlusion
from realtime.frame.sky import directional_albedo, hemispherical_albedo, latlong_lookup, sky_of
from realtime.frame.surface import Surface
from realtime.frame.voxels import voxel_cascades
from realtime.splat import SplatScene
from shared_scene.backend import array_module
from shared_scene.field import device_points
from shared_scene.lights import ConstantEnvironment, GradientSky
from shared_scene.primitives import Cuboid, Ellipsoid
from shared_scene.scene import Camera, Instance, Model, Scene

_m = array_module()
Float, Array3f = _m.Float, _m.Array3f
SKY = (0.3, 0.5, 0.7)
REACH = 0.5  # FrameSettings.ao_distance
WALL_FACE = 0.1  # the wall's face is the plane z = 0.1
FRONT = Camera(position=(0.0, 1.2, 2.2), target=(0.0, 0.0, 0.4), fov_y=45, resolution=(64, 48))
BEHIND = Camera(position=(0.0, 1.0, 0.16), target=(0.0, 0.0, 0.62), fov_y=50, resolution=(64, 48))  # wall unseen


def ground_scene(camera: Camera, wall: bool, environment=ConstantEnvironment(radiance=SKY)) -> Scene:
    """A 4 m square slab with its top at y = 0 and, with ``wall``, a 2 m high, 4 m long wall on it whose face is
    the plane z = 0.1; no lights."""
    edits = (Cuboid(half_extents=(2.0, 0.1, 2.0), translation=(0.0, -0.1, 0.0), roughness=0.8),)
    if wall:
        edits += (Cuboid(half_extents=(2.0, 1.0, 0.1), translation=(0.0, 1.0, 0.0), roughness=0.8),)
    model = Model(name="ground", edits=edits, resolution=128)
    return Scene(models=(model,), instances=(Instance(model="ground"),), camera=camera, environment=environment)


def wall_foot_ao(h):
    """The exact AO at height 0 on the ground a distance h from an infinite tall wall, rays reaching
    :data:`REACH`: a cosine-distributed direction projects uniformly onto the unit disk (Malley), and the ray meets
    the wall within the reach when its component towards the wall is at least a = h / reach, the disk's segment of
    area ``acos a − a √(1 − a²)``."""
    a = np.clip(np.asarray(h) / REACH, 0.0, 1.0)
    return 1.0 - (np.arccos(a) - a * np.sqrt(1.0 - a * a)) / math.pi


def ground_bands(frames):
    """{(lo, hi): pixel mask} of run 0's ground pixels (up-facing, away from the slab's sides) by their distance h
    from the wall's face, and h."""
    gb = frames.runs[0]
    ground = gb.coverage & (gb.normal[..., 1] > 0.9) & (np.abs(gb.position[..., 0]) < 1.0)
    h = gb.position[..., 2] - WALL_FACE
    bands = ((0.05, 0.15), (0.15, 0.3), (0.3, 0.5))
    return {band: ground & (h >= band[0]) & (h < band[1]) for band in bands}, h


@pytest.mark.parametrize("trace", ["both", "zbuffer", "cascades"])
def test_open_ground_is_unoccluded_exactly(trace):
    """A slab without a wall: every covered pixel's AO is exactly 1 and its ray mean L̄_d exactly the constant
    sky L, for every trace (the normal offset lifts the cascades' rays off the slab's own voxels, the z-buffer's
    depth bias off its own depth)."""
    scene = ground_scene(FRONT, wall=False)
    settings = FrameSettings(ao_trace=trace, ao_rays=4)
    frames = render_frames(scene, settings, runs=2)
    for layers, gb in zip(frames.layers, frames.runs, strict=True):
        assert gb.coverage.mean() > 0.5
        assert np.all(layers["AO"][gb.coverage] == 1.0)
    points = SplatScene.of(build_points(scene))
    surface = Surface.of(frames.runs[0])
    view = ScreenView.of(surface, scene, settings, 0, 0)
    cascades = voxel_cascades(points, scene, settings.ao_cascades, settings.ao_cascade_size, REACH)
    occlusion = ambient_occlusion(surface, view, settings, cascades, sky_of(scene), None, 0, 0)
    sky = np.stack([c.numpy() for c in occlusion.sky], -1)
    np.testing.assert_allclose(sky, np.broadcast_to(SKY, sky.shape), rtol=1e-6)


def test_the_sky_light_is_the_split_sum_of_a_constant_sky():
    """Open ground under a constant sky L: ``direct.environment`` is ``L (albedo R_d + R_s)`` at each pixel's
    μ = n·v and roughness (the split sum is exact for a constant sky with nothing in the way), and the empty pixels
    show L."""
    scene = ground_scene(Camera(position=(0.0, 0.6, 2.4), target=(0.0, 0.3, 0.0), fov_y=45, resolution=(48, 36)),
                         wall=False)  # fmt: skip
    frames = render_frames(scene, FrameSettings(jitter=False))
    gb, env = frames.runs[0], frames.layers[0]["direct.environment"]
    covered = gb.coverage
    assert 0.2 < covered.mean() < 0.9
    v = np.asarray(scene.camera.position) - gb.position[covered]
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    n = gb.normal[covered] / np.linalg.norm(gb.normal[covered], axis=-1, keepdims=True)
    mu = np.clip((n * v).sum(-1), 0.0, 1.0)
    r_d, r_s = (t.numpy() for t in directional_albedo(Float(mu.astype(np.float32)),
                                                       Float(gb.roughness[covered].astype(np.float32))))  # fmt: skip
    expected = np.asarray(SKY) * (gb.albedo[covered] * r_d[:, None] + r_s[:, None])
    np.testing.assert_allclose(env[covered], expected, rtol=2e-4, atol=1e-6)
    np.testing.assert_allclose(env[~covered], np.broadcast_to(SKY, env[~covered].shape), rtol=1e-5)


def mitsuba_albedos(mu, roughness: float) -> tuple[float, float]:
    """(R_d, R_s) of Mitsuba's ``principled`` (metallic 0, specular 0.5) averaged over incidences at cos θi = ``mu``
    (a NumPy array of 2²⁰): the mean weight of one of its own BSDF samples per incidence is R_s at base colour 0 and
    R_s + R_d at base colour 1 (the diffuse lobe is linear in it)."""
    mitsuba_variant()
    means = []
    for base in (0.0, 1.0):
        bsdf = mi.load_dict({"type": "principled", "base_color": {"type": "rgb", "value": [base] * 3},
                             "roughness": roughness, "metallic": 0.0, "specular": 0.5})  # fmt: skip
        si = dr.zeros(mi.SurfaceInteraction3f, len(mu))
        si.wi = mi.Vector3f(mi.Float(np.sqrt(1.0 - mu * mu).astype(np.float32)), 0.0, mi.Float(mu.astype(np.float32)))
        si.sh_frame = mi.Frame3f(mi.Vector3f(0.0, 0.0, 1.0))
        rng = mi.PCG32(len(mu))
        _, weight = bsdf.sample(
            mi.BSDFContext(), si, rng.next_float32(), mi.Point2f(rng.next_float32(), rng.next_float32())
        )
        means.append(float(np.mean(np.asarray(weight[0]))))
    return means[1] - means[0], means[0]


@pytest.mark.parametrize("mu, roughness", [(0.9, 0.3), (0.3, 0.7), (0.05, 0.1), (0.6, 0.0), (0.15, 1.0)])
def test_the_directional_albedo_tables_are_mitsubas(mu, roughness):
    """R_d and R_s at (μ, roughness) against :func:`mitsuba_albedos` at that one incidence: within 1.5 % of each
    (measured ≤ 0.4 %)."""
    expected = mitsuba_albedos(np.full(1 << 20, mu), roughness)
    r_d, r_s = (float(t.numpy()[0]) for t in directional_albedo(Float(mu), Float(roughness)))
    assert r_d == pytest.approx(expected[0], rel=0.015)
    assert r_s == pytest.approx(expected[1], rel=0.015)


@pytest.mark.parametrize("roughness", [0.0, 0.35, 1.0])
def test_the_hemispherical_albedos_are_mitsubas_over_cosine_distributed_incidence(roughness):
    """R̄_d and R̄_s at ``roughness`` against :func:`mitsuba_albedos` over 2²⁰ incidences drawn with density 2μ (μ =
    √u, u uniform): the mean outgoing radiance over cosine-distributed directions under a uniform white sky, which
    the bounce's cells hold. Within 2 % of each (measured ≤ 0.2 %)."""
    mu = np.sqrt(np.random.default_rng(5).random(1 << 20))
    expected = mitsuba_albedos(mu, roughness)
    mean_d, mean_s = (float(t.numpy()[0]) for t in hemispherical_albedo(Float(roughness)))
    assert mean_d == pytest.approx(expected[0], rel=0.02)
    assert mean_s == pytest.approx(expected[1], rel=0.02)


def test_the_sky_lookup_is_mitsubas_envmap():
    """Bilinear radiance of a random 16×9 lat-long map in 2000 random directions against Mitsuba's ``envmap``
    ``eval`` of the same bitmap (same layout, same filter): within 1e-5."""
    mitsuba_variant()
    rng = np.random.default_rng(1)
    image = rng.random((9, 16, 3)).astype(np.float32)
    d = rng.normal(size=(2000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    env = mi.load_dict({"type": "envmap", "bitmap": mi.Bitmap(image)})
    si = dr.zeros(mi.SurfaceInteraction3f, len(d))
    si.wi = -mi.Vector3f(*(mi.Float(d[:, i].astype(np.float32)) for i in range(3)))
    expected = np.stack([np.asarray(c) for c in env.eval(si)], -1)
    got = latlong_lookup(device_points(image.reshape(-1, 3)), (16, 9), device_points(d))
    got = np.stack([c.numpy() for c in got], -1)
    np.testing.assert_allclose(got, expected, atol=1e-5)


def test_a_constant_sky_prefilters_to_itself():
    """Every prefiltered level of a constant sky is that constant (the weights are normalised), and the gradient
    sky's roughest level is smoother than its sharpest: its spread over the texels is smaller."""
    levels = np.stack([c.numpy() for c in sky_of(ground_scene(FRONT, False)).prefiltered], -1)
    np.testing.assert_allclose(levels, np.broadcast_to(SKY, levels.shape), rtol=1e-5)
    gradient = np.stack([c.numpy() for c in sky_of(ground_scene(FRONT, False, GradientSky())).prefiltered], -1)
    per_level = gradient.reshape(6, -1, 3)
    assert np.all(per_level[-1].std(0) < 0.8 * per_level[0].std(0))


def test_the_cascades_mark_the_surface_and_nothing_else():
    """A ball of radius 0.5: every set voxel of every cascade lies within √3 voxels (and the points' spacing) of
    the sphere, and the voxels whose centre is within a quarter voxel of it are set, all but 1 %."""
    ball = Model(name="ball", edits=(Ellipsoid(radii=(0.5, 0.5, 0.5)),), resolution=96)
    camera = Camera(position=(0.0, 0.0, 1.6), target=(0.0, 0.0, 0.0), fov_y=40, resolution=(32, 32))
    scene = Scene(models=(ball,), instances=(Instance(model="ball"),), camera=camera)
    points = SplatScene.of(build_points(scene))
    cascades = voxel_cascades(points, scene, 4, 64, REACH)
    occupied = cascades.occupancy()
    spacing = points.voxel0["ball"]
    holding = 0
    for c in range(cascades.count):
        v = cascades.voxel[c]
        index = np.indices(occupied[c].shape).reshape(3, -1).T  # z, y, x
        centre = cascades.lo[c] + (index[:, ::-1] + 0.5) * v
        distance = np.abs(np.linalg.norm(centre, axis=1) - 0.5)
        on, near = occupied[c].ravel(), distance < 0.25 * v
        if not near.any():  # the finest cascades lie in front of the camera, short of the ball
            assert not on.any()
            continue
        holding += 1
        assert distance[on].max() <= math.sqrt(3) * v / 2 + max(spacing, v), (c, distance[on].max() / v)
        assert on[near].mean() > 0.99, (c, on[near].mean())
    assert holding >= 2


def test_the_ao_at_a_walls_foot_is_its_closed_form_within_the_voxels_bias():
    """A wall on the ground seen from the front: the AO of 16 runs of 4 rays, per band of distance from the wall,
    against :func:`wall_foot_ao` within 4 standard errors plus a bias bound of 0.1 (measured ≤ 0.072: the 1-bit
    shell is a voxel thick, so the wall seems up to a voxel nearer)."""
    frames = render_frames(ground_scene(FRONT, wall=True), FrameSettings(ao_rays=4), runs=16)
    ao = np.stack([layers["AO"] for layers in frames.layers])
    bands, h = ground_bands(frames)
    for band, mask in bands.items():
        assert mask.sum() >= 30, band
        runs = ao[:, mask].mean(1)
        sem = runs.std(ddof=1) / math.sqrt(len(runs))
        assert abs(runs.mean() - wall_foot_ao(h[mask]).mean()) < 4 * sem + 0.1, (band, runs.mean())


def test_the_zbuffer_alone_misses_the_wall_off_screen():
    """The camera in front of the wall looks away from it: the z-buffer holds no wall, so with it alone the ground
    at the wall's foot is unoccluded (bias over 0.2 at 5–15 cm: the closed form is 0.63 there), while the cascades,
    built from every point, see the wall (bias under 0.05, measured 0.032)."""
    scene = ground_scene(BEHIND, wall=True)
    bands, h = None, None
    bias = {}
    for trace in ("zbuffer", "both"):
        frames = render_frames(scene, FrameSettings(ao_rays=4, ao_trace=trace), runs=8)
        bands, h = ground_bands(frames)
        ao = np.stack([layers["AO"] for layers in frames.layers])
        mask = bands[(0.05, 0.15)]
        assert mask.sum() >= 100
        bias[trace] = ao[:, mask].mean() - wall_foot_ao(h[mask]).mean()
    assert bias["zbuffer"] > 0.2, bias
    assert abs(bias["both"]) < 0.05, bias


def test_averaging_frames_divides_the_ao_noise_by_their_count():
    """The property TAA relies on: over 32 independent frames (seeds) of the wall's AO, the variance of the mean of
    K frames, pooled over the ground pixels near the wall, is the one-frame variance / K within 20 % for K = 2, 4, 8;
    and the K-frame means share one expectation (the bias stays): their means agree within 4 σ."""
    frames = render_frames(ground_scene(FRONT, wall=True), FrameSettings(), runs=32)
    bands, _ = ground_bands(frames)
    near = bands[(0.05, 0.15)] | bands[(0.15, 0.3)]
    ao = np.stack([layers["AO"][near] for layers in frames.layers])
    one = ao.var(0, ddof=1).mean()
    assert one > 0.05
    for k in (2, 4, 8):
        means = ao.reshape(32 // k, k, -1).mean(1)
        assert means.var(0, ddof=1).mean() * k == pytest.approx(one, rel=0.2)
        image = means.mean(1)
        assert abs(image.mean() - ao.mean()) < 4 * image.std(ddof=1) / math.sqrt(len(image)) + 1e-9


def test_a_frame_of_sky_alone_shows_the_sky():
    """The camera looks up, away from the slab: nothing is drawn, the AO plane is 0 and ``direct.environment``, the
    radiance, is the constant sky at every pixel."""
    up = Camera(position=(0.0, 1.0, 0.0), target=(0.0, 2.0, 0.3), fov_y=40, resolution=(32, 24))
    frames = render_frames(ground_scene(up, wall=False), FrameSettings())
    layers = frames.layers[0]
    assert not frames.runs[0].coverage.any() and np.all(layers["AO"] == 0.0)
    np.testing.assert_allclose(layers["radiance"], np.broadcast_to(SKY, layers["radiance"].shape), rtol=1e-5)


BALL_R, BALL_H = 0.1, 0.2  # a ball of radius R, its centre h above the floor
BALL_BANDS = ((0.0, 0.5), (0.5, 1.0), (1.0, 2.0), (2.0, 3.0))  # ρ / R: every band's ball lies within the reach


def ball_over_floor() -> Scene:
    """A ball of radius :data:`BALL_R` hovering with its centre :data:`BALL_H` above a 2 m floor (top y = 0), under a
    constant sky, no lights, seen from 45° above."""
    floor = Model(name="floor", edits=(Cuboid(half_extents=(1.0, 0.05, 1.0), translation=(0.0, -0.05, 0.0)),),
                  resolution=128)  # fmt: skip
    ball = Model(name="ball", edits=(Ellipsoid(radii=(BALL_R,) * 3),), resolution=32)
    camera = Camera(position=(0.0, 0.9, 0.9), target=(0.0, 0.0, 0.0), fov_y=40, resolution=(96, 72))
    instances = (Instance(model="floor"), Instance(model="ball", translation=(0.0, BALL_H, 0.0)))
    sky = ConstantEnvironment(radiance=SKY)
    return Scene(models=(floor, ball), instances=instances, camera=camera, environment=sky)


def ball_ao(rho, radius=BALL_R, lift=0.0):
    """The unoccluded cosine fraction at a point ``lift`` above the floor, ρ from the foot of a ball of ``radius``
    centred :data:`BALL_H` above the floor: 1 − F with F = R² h / d³ the ball's form factor (h the centre's height
    above the point, d² = ρ² + h²; the ball above the point's horizon and within the reach)."""
    h = BALL_H - lift
    d = np.sqrt(np.asarray(rho) ** 2 + h**2)
    return 1.0 - radius**2 * h / d**3


@pytest.mark.parametrize("trace", ["both", "cascades", "zbuffer"])
def test_the_ao_under_a_hovering_ball_is_its_closed_form_within_the_stated_bias(trace):
    """Floor pixels by their distance ρ from the ball's foot, 8 runs of 16 rays: the AO lies within 4 standard
    errors of the closed form's bracket, from :func:`ball_ao` of the ball itself (nothing more open) down to the
    stated bias. Where the cascades march: the ball grown by one voxel v of the cascade that holds it (the 1-bit
    shell of the voxels containing the surface stands up to a voxel outside it) seen from ``ao_lift`` voxels above
    the floor (the march starts there). Where the z-buffer marches: the ball grown to √3 R (its test counts the
    ball's instance box as solid behind its front, and that box lies inside the ball of radius √3 R). Measured with
    128³ cascades, foot band (closed form 0.76): 0.649 with the cascades and with both (the bracket's floor 0.646),
    0.58 with the z-buffer (floor 0.25; 0.38 before the instance-box test); with 64³, 0.51 (floor 0.50)."""
    scene = ball_over_floor()
    settings = FrameSettings(ao_trace=trace, ao_rays=16, ao_cascade_size=128)
    frames = render_frames(scene, settings, runs=8)
    gb = frames.runs[0]
    floor = gb.coverage & (gb.normal[..., 1] > 0.95) & (gb.position[..., 1] < 0.01)
    rho = np.hypot(gb.position[..., 0], gb.position[..., 2])
    points = SplatScene.of(build_points(scene))
    cascades = voxel_cascades(points, scene, settings.ao_cascades, settings.ao_cascade_size, REACH)
    voxel = float(cascades.finest_voxel(device_points(np.array([[0.0, BALL_H, 0.0]]))).numpy()[0])
    lift = settings.ao_lift * voxel
    floor_of = {
        "cascades": ((BALL_R + voxel, lift),),
        "zbuffer": ((math.sqrt(3.0) * BALL_R, 0.0),),
    }
    floor_of["both"] = floor_of["cascades"] + floor_of["zbuffer"]
    ao = np.stack([layers["AO"] for layers in frames.layers])
    for lo, hi in BALL_BANDS:
        mask = floor & (rho >= lo * BALL_R) & (rho < hi * BALL_R)
        assert mask.sum() >= 10, (lo, hi)
        runs = ao[:, mask].mean(1)
        sem = runs.std(ddof=1) / math.sqrt(len(runs))
        high = ball_ao(rho[mask]).mean()
        low = 1.0 - sum(1.0 - ball_ao(rho[mask], r, lifted).mean() for r, lifted in floor_of[trace])
        assert low - 4 * sem <= runs.mean() <= high + 4 * sem, (trace, (lo, hi), runs.mean(), low, high)
