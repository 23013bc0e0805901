"""Ground truth: light units, Mitsuba's own shapes and the shared light profiles agree with the translation."""

from __future__ import annotations

from pathlib import Path

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

from offline import one_bounce, render
from offline.aov import ambient_occlusion
from offline.one_bounce import render_one_bounce
from offline.reference import render_reference, stages
from offline.render import model_mesh, spp_passes
from offline.settings import ReferenceSettings
from offline.support import unsupported
from offline.translate import Isolate, emitters, mitsuba_scene, sensor
from offline.variant import mitsuba_variant
from shared_scene.errors import ClaybenchError, SceneError
from shared_scene.lights import ConstantEnvironment, EnvironmentMap, GradientSky, Point, Spot, Sun, spot_falloff
from shared_scene.primitives import Cuboid, Ellipsoid
from shared_scene.scene import Box, Camera, Fog, Instance, Model, Scene

mitsuba_variant()

HERE = Path(".")
# A pixel's difference over its standard error estimated from 4 seeds is Student-t with about 3 degrees of freedom
# (the noisier side dominates): |t| > 6 has probability 0.9 %, so a per-pixel check allows 2 % of pixels past it.
T3_TAIL = 6.0


def test_diffuse_plane_under_the_sun_gives_rho_e_over_pi():
    """A sun of irradiance E head-on on a diffuse slab of albedo ρ, seen head-on, has radiance ρE/π."""
    slab = Model(name="slab", edits=(Cuboid(half_extents=(1.0, 1.0, 0.05), albedo=(0.5, 0.25, 0.125)),), resolution=32)
    scene = Scene(
        models=(slab,),
        instances=(Instance(model="slab"),),
        camera=Camera(position=(0, 0, 3), target=(0, 0, 0), fov_y=20, resolution=(16, 16)),
        lights=(Sun(direction=(0, 0, -1), irradiance=2.0),),
        environment=ConstantEnvironment(radiance=(0, 0, 0)),
    )
    diffuse = {"type": "diffuse", "reflectance": {"type": "mesh_attribute", "name": "vertex_albedo"}}
    ref = render.render(scene, HERE, spp=4, seeds=2, max_depth=2, isolate=Isolate(bsdf=diffuse))
    centre = ref.mean[4:12, 4:12].reshape(-1, 3)
    np.testing.assert_allclose(centre, np.tile(np.array([0.5, 0.25, 0.125]) * 2.0 / np.pi, (len(centre), 1)), rtol=2e-3)


def test_sphere_edit_matches_mitsubas_native_sphere_within_the_noise():
    """The meshed sphere edit and Mitsuba's analytic sphere, same material and light, differ by noise only."""
    sphere = Model(
        name="ball", edits=(Ellipsoid(radii=(0.5,) * 3, albedo=(0.6, 0.4, 0.3), roughness=0.4),), resolution=32
    )
    scene = Scene(
        models=(sphere,),
        instances=(Instance(model="ball"),),
        camera=Camera(position=(0.4, 0.6, 2.5), target=(0, 0, 0), fov_y=30, resolution=(32, 32)),
        lights=(Sun(direction=(-0.3, -1.0, -0.4), irradiance=3.0),),
        environment=ConstantEnvironment(radiance=(0.3, 0.3, 0.3)),
    )
    meshed = render.render(scene, HERE, spp=32, seeds=4, max_depth=3)
    native = []
    for k in range(4):
        doc = {
            "type": "scene",
            "integrator": {"type": "path", "max_depth": 3},
            "sensor": sensor(scene.camera, 32, k),
            **emitters(scene, HERE),
            "ball": {
                "type": "sphere",
                "radius": 0.5,
                "bsdf": {
                    "type": "principled",
                    "metallic": 0.0,
                    "specular": 0.5,
                    "roughness": 0.4,
                    "base_color": {"type": "rgb", "value": [0.6, 0.4, 0.3]},
                },
            },
        }
        native.append(np.asarray(mi.render(mi.load_dict(doc), spp=32, seed=k), dtype=np.float64))
    native = np.stack(native)
    n_mean = native.mean(0)
    n_var = native.var(0, ddof=1) / len(native)
    z = (meshed.mean - n_mean) / np.sqrt(meshed.variance + n_var + 1e-12)
    assert np.mean(np.abs(z) > 4) < 0.03  # a few silhouette pixels at most
    overall = (meshed.mean - n_mean).mean() / np.sqrt((meshed.variance + n_var).sum()) * z.size
    assert abs(overall) < 4


@pytest.mark.parametrize("inner, outer", [(20.0, 30.0), (5.0, 45.0)])
def test_spot_falloff_is_mitsubas(inner, outer):
    axis = np.array([0.3, -1.0, 0.2]) / np.linalg.norm([0.3, -1.0, 0.2])
    scene = Scene(
        models=(Model(name="m", edits=(Ellipsoid(),), resolution=16),),
        instances=(Instance(model="m"),),
        lights=(Spot(position=(0, 2, 0), direction=tuple(axis), intensity=5.0, inner_angle=inner, outer_angle=outer),),
    )
    spot = mi.load_dict(emitters(scene, HERE)["light_0"])
    angles = np.linspace(0, outer + 5, 41)
    side = np.cross(axis, [1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    dirs = np.cos(np.radians(angles))[:, None] * axis + np.sin(np.radians(angles))[:, None] * side
    it = dr.zeros(mi.SurfaceInteraction3f, len(angles))
    it.p = mi.Point3f(*(np.array([0, 2, 0]) + 2.0 * dirs).T)
    _, weight = spot.sample_direction(it, mi.Point2f(0.5, 0.5))
    emitted = np.asarray(weight)[0] * 4.0 / 5.0  # weight = I · falloff / r², r = 2
    np.testing.assert_allclose(emitted, spot_falloff(np.cos(np.radians(angles)), inner, outer), atol=1e-4)


@pytest.mark.parametrize(
    "light",
    [
        Sun(direction=(0.3, -1.0, 0.4), irradiance=2.5, colour=(1.0, 0.9, 0.7)),
        Spot(position=(0.5, 2.0, -0.3), direction=(0.1, -1.0, 0.2), intensity=7.0, inner_angle=15, outer_angle=40),
        Point(position=(-1.0, 1.5, 0.5), intensity=4.0, colour=(0.6, 0.8, 1.0)),
    ],
)
def test_each_lights_incident_profile_is_its_mitsuba_emitters(light):
    """What the realtime shader receives from a light (direction and radiometric weight) is what the ground truth's
    emitter gives Mitsuba's own light sampling at the same points."""
    from shared_scene.backend import array_module

    rng = np.random.default_rng(4)
    p = rng.uniform(-1.0, 1.0, (500, 3)) * [1.5, 0.5, 1.5]
    emitter = mi.load_dict(light.emitter())
    it = dr.zeros(mi.SurfaceInteraction3f, len(p))
    it.p = mi.Point3f(*p.T.astype(np.float32))
    ds, weight = emitter.sample_direction(it, mi.Point2f(0.5, 0.5))
    _m = array_module()
    towards, received = light.incident(_m.Array3f(*(_m.Float(c.astype(np.float32)) for c in p.T)))

    def rows(v) -> np.ndarray:  # a 3-vector of arrays or literals as (N, 3)
        return np.stack([np.broadcast_to(np.asarray(c), len(p)) for c in v], -1)

    np.testing.assert_allclose(rows(towards), rows(ds.d), atol=1e-5)
    np.testing.assert_allclose(rows(received), rows(weight), rtol=1e-4, atol=1e-5)


def test_gradient_sky_bake_matches_the_shared_profile():
    sky = GradientSky(zenith=(0.1, 0.3, 0.9), horizon=(0.9, 0.8, 0.7), ground=(0.2, 0.15, 0.1))
    scene = Scene(
        models=(Model(name="m", edits=(Ellipsoid(),), resolution=16),),
        instances=(Instance(model="m"),),
        environment=sky,
    )
    env = mi.load_dict(emitters(scene, HERE)["environment"])
    rng = np.random.default_rng(2)
    d = rng.normal(size=(2000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d = d[np.abs(d[:, 1]) > 0.02]  # the horizon is a step; the bake blurs it over one texel
    si = dr.zeros(mi.SurfaceInteraction3f, len(d))
    si.wi = mi.Vector3f(*(-d).T)
    got = np.stack([np.asarray(c) for c in env.eval(si)], -1)
    np.testing.assert_allclose(got, sky.radiance(d), atol=2e-3)


def test_model_mesh_carries_the_fields_material():
    model = Model(
        name="m",
        edits=(
            Ellipsoid(albedo=(1, 0, 0), roughness=0.2),
            Ellipsoid(op="paint", radii=(2, 0.1, 2), albedo=(0, 0, 1), roughness=0.9),
        ),
        resolution=24,
    )
    mm = model_mesh(model)
    band = np.abs(mm.mesh.vertices[:, 1]) < 0.05  # inside the painted slab
    assert np.allclose(mm.albedo[band], (0, 0, 1), atol=1e-5) and np.allclose(mm.roughness[band], 0.9, atol=1e-5)
    far = np.abs(mm.mesh.vertices[:, 1]) > 0.2
    assert np.allclose(mm.albedo[far], (1, 0, 0), atol=1e-5) and np.allclose(mm.roughness[far], 0.2, atol=1e-5)


def _slab_scene():
    slab = Model(
        name="slab",
        edits=(Cuboid(half_extents=(1.0, 1.0, 0.05), albedo=(0.5, 0.25, 0.125), roughness=0.3),),
        resolution=32,
    )
    return Scene(
        models=(slab,),
        instances=(Instance(model="slab"),),
        camera=Camera(position=(0, 0, 3), target=(0, 0, 0), fov_y=20, resolution=(16, 16)),
    )


def test_mean_and_variance_are_the_sample_mean_and_the_variance_of_that_mean():
    rng = np.random.default_rng(5)
    images = [rng.normal(size=(3, 4, 3)) for _ in range(5)]
    ref = render.mean_and_variance(images, spp=7)
    stack = np.stack(images)
    np.testing.assert_allclose(ref.mean, stack.mean(0), rtol=1e-12)
    np.testing.assert_allclose(ref.variance, stack.var(0, ddof=1) / 5, rtol=1e-12)
    assert (ref.spp, ref.seeds) == (7, 5)


def test_the_references_variance_of_the_mean_is_calibrated():
    """Two independent K-seed references of one scene differ by what their variances say: per pixel and channel
    ``E[(m1 - m2)²] = E[v1 + v2]``; the two means agree within four standard errors."""
    scene = _slab_scene()
    scene = scene.model_copy(update={"camera": scene.camera.model_copy(update={"resolution": (32, 32)})})
    mi_scene = mitsuba_scene(scene, HERE, {"slab": model_mesh(scene.models[0])}, spp=8, max_depth=3)
    k = 4
    images = [render.render_seed(mi_scene, 8, seed) for seed in range(2 * k)]
    a, b = render.mean_and_variance(images[:k], 8), render.mean_and_variance(images[k:], 8)
    x, y = ((a.mean - b.mean) ** 2).ravel(), (a.variance + b.variance).ravel()
    assert y.mean() > 0
    standard_error = np.sqrt((x.var() + y.var()) / x.size)
    assert abs(x.mean() - y.mean()) < 4 * standard_error, (x.mean(), y.mean(), standard_error)


@pytest.mark.parametrize("max_rays", [one_bounce.MAX_RAYS, 100])
def test_aovs_of_a_slab_seen_head_on(max_rays, monkeypatch):
    """Exact AOVs of a flat face, whether the rays are traced at once or one image row per band."""
    monkeypatch.setattr(one_bounce, "MAX_RAYS", max_rays)
    scene = _slab_scene()
    meshes = {"slab": model_mesh(scene.models[0])}
    aovs = render_one_bounce(mitsuba_scene(scene, HERE, meshes, spp=4), scene, 4, ao_distance=1.0, seed=0).aovs
    assert aovs.depth.shape == (16, 16) and aovs.normal.shape == (16, 16, 3)
    c = (slice(2, 14), slice(2, 14))
    np.testing.assert_allclose(aovs.depth[c], 2.95, atol=1e-4)  # view depth of the face at z = 0.05
    np.testing.assert_allclose(aovs.normal[c], np.broadcast_to([0, 0, 1], aovs.normal[c].shape), atol=1e-4)
    np.testing.assert_allclose(aovs.albedo[c], np.broadcast_to([0.5, 0.25, 0.125], aovs.albedo[c].shape), atol=1e-5)
    np.testing.assert_allclose(aovs.roughness[c], 0.3, atol=1e-5)
    assert np.all(aovs.coverage[c] == 1.0)


def test_ambient_occlusion_open_ground_and_wall_foot():
    """AO is 1 on open ground, and half the cosine-weighted hemisphere is lost at the foot of a tall wall."""
    ground = Cuboid(half_extents=(4.0, 0.1, 4.0), translation=(0, -0.1, 0))
    wall = Cuboid(half_extents=(0.1, 4.0, 4.0), translation=(0.1, 4.0, 0))
    model = Model(name="corner", edits=(ground, wall), resolution=96)
    scene = Scene(models=(model,), instances=(Instance(model="corner"),))
    mi_scene = mitsuba_scene(scene, HERE, {"corner": model_mesh(model)}, spp=1)
    x = np.array([-3.0, -1.0, -0.3, -0.15])
    points = np.stack([x, np.zeros_like(x), np.zeros_like(x)], -1)
    ao = ambient_occlusion(mi_scene, points, np.tile([0.0, 1.0, 0.0], (len(x), 1)), 4000, 100.0)
    assert ao[0] > 0.7 and np.all(np.diff(ao) < 0)  # the 8 m wall still hides a quarter from 3 m away
    assert 0.4 < ao[-1] < 0.6
    open_ground = ambient_occlusion(mi_scene, points[:1], np.array([[0.0, 1.0, 0.0]]), 4000, 0.5)
    assert open_ground[0] == 1.0


def test_ambient_occlusion_near_a_wall_is_the_cosine_weighted_closed_form():
    """On open ground at distance c·D from a tall, wide wall, with AO distance D, a cosine-distributed ray is
    blocked when its component toward the wall exceeds c: the projected disc's segment, so
    ``AO = 1 - (acos c - c sqrt(1 - c²)) / π``. Uniform weighting would give ``1 - (1 - c) / 2`` (0.05 higher at
    c = 0.5), far outside the tolerance."""
    ground = Cuboid(half_extents=(4.0, 0.1, 4.0), translation=(0, -0.1, 0))
    wall = Cuboid(half_extents=(0.1, 4.0, 4.0), translation=(0.1, 4.0, 0))
    model = Model(name="corner", edits=(ground, wall), resolution=96)
    scene = Scene(models=(model,), instances=(Instance(model="corner"),))
    mi_scene = mitsuba_scene(scene, HERE, {"corner": model_mesh(model)}, spp=1)
    c, reach = np.array([0.25, 0.5, 0.75]), 1.0
    points = np.stack([-c * reach, np.zeros_like(c), np.zeros_like(c)], -1)
    ao = ambient_occlusion(mi_scene, points, np.tile([0.0, 1.0, 0.0], (len(c), 1)), 40_000, reach, seed=3)
    expected = 1.0 - (np.arccos(c) - c * np.sqrt(1.0 - c * c)) / np.pi
    np.testing.assert_allclose(ao, expected, atol=0.012)
    assert np.all(np.abs(ao - (1.0 - (1.0 - c) / 2.0))[1:] > 0.03)


@pytest.mark.parametrize("g", [0.0, 0.5, -0.4])
def test_single_scattered_fog_matches_the_closed_form(g):
    """Looking down a fog slab of depth L with the sun behind the camera, light scatters straight back:
    ``L_ss = E σs p(π) (1 - e^{-2σt L}) / (2σt)`` with the Henyey–Greenstein ``p(π) = (1 - g) / (4π (1 + g)²)``
    (1 / 4π when isotropic): forward-scattering fog (g > 0) sends less back."""
    sigma_s, sigma_a, depth, irradiance = 0.2, 0.05, 5.0, 3.0
    far_ball = Model(name="ball", edits=(Ellipsoid(radii=(0.1,) * 3, translation=(20, 20, 50)),), resolution=8)
    scene = Scene(
        models=(far_ball,),
        instances=(Instance(model="ball"),),
        camera=Camera(position=(0, 0, 0), target=(0, 0, -1), fov_y=2.0, resolution=(8, 8)),
        lights=(Sun(direction=(0, 0, -1), irradiance=irradiance),),
        environment=ConstantEnvironment(radiance=(0, 0, 0)),
        fog=Fog(sigma_s=sigma_s, sigma_a=sigma_a, g=g, bounds=Box(min=(-50, -50, -depth), max=(50, 50, 0.001))),
    )
    ref = render_reference(scene, ReferenceSettings(spp=32, seeds=4), HERE)
    fog = ref.stages["fog"]
    sigma_t = sigma_s + sigma_a
    back = (1 - g) / (4 * np.pi * (1 + g) ** 2)
    expected = irradiance * sigma_s * back * (1 - np.exp(-2 * sigma_t * depth)) / (2 * sigma_t)
    error = np.sqrt(fog.variance.mean() / fog.variance.size)
    assert abs(fog.mean.mean() - expected) < 4 * error + 2e-3 * expected


def ball_on_a_slab(lights: tuple, resolution: int, fog: Fog | None = None) -> Scene:
    """A squashed ball on a slab, one model, under ``lights`` and the gradient sky, 24×16 pixels."""
    model = Model(
        name="m",
        edits=(Ellipsoid(radii=(0.5, 0.4, 0.5)), Cuboid(half_extents=(1.5, 0.05, 1.5), translation=(0, -0.45, 0))),
        resolution=resolution,
    )
    return Scene(
        models=(model,),
        instances=(Instance(model="m"),),
        camera=Camera(position=(0.5, 1.0, 3.0), target=(0, 0, 0), fov_y=35, resolution=(24, 16)),
        lights=lights,
        environment=GradientSky(),
        fog=fog,
    )


def test_direct_stages_add_up_to_one_bounce_radiance():
    """Each light alone, summed over the lights and the sky, is the full one-bounce image: light is linear."""
    scene = ball_on_a_slab(
        (
            Sun(direction=(-0.5, -1, -0.2), irradiance=2.0),
            Spot(position=(1, 2, 1), direction=(-1, -2, -1), intensity=8.0, inner_angle=15, outer_angle=30),
        ),
        resolution=32,
    )
    ref = render_reference(scene, ReferenceSettings(spp=16, seeds=4, max_depth=2), HERE)
    total = ref.stages["radiance"]
    parts = [ref.stages[k] for k in ("direct.light_0", "direct.light_1", "direct.environment")]
    diff = total.mean - sum(p.mean for p in parts)
    sigma = np.sqrt(total.variance + sum(p.variance for p in parts))
    assert abs(diff.mean()) < 4 * np.sqrt((sigma**2).sum()) / diff.size
    assert np.mean(np.abs(diff) > T3_TAIL * sigma + 1e-6) < 0.02


def test_mesh_resolution_n_and_2n_differ_by_less_than_the_noise():
    """Halving the ground-truth mesh's voxel changes the render by less than the reference's own noise."""
    model = Model(
        name="m",
        edits=(
            Ellipsoid(radii=(0.5, 0.35, 0.4), albedo=(0.7, 0.5, 0.3)),
            Ellipsoid(radii=(0.2,) * 3, translation=(0.35, 0.25, 0.1), blend=0.1),
            Cuboid(op="subtract", half_extents=(0.15,) * 3, translation=(-0.4, 0.2, 0.3)),
        ),
        resolution=48,
    )
    scene = Scene(
        models=(model,),
        instances=(Instance(model="m"),),
        camera=Camera(position=(0.6, 0.8, 2.4), target=(0, 0, 0), fov_y=32, resolution=(32, 24)),
        lights=(Sun(direction=(-0.4, -1.0, -0.5), irradiance=3.0),),
        environment=GradientSky(),
    )
    refs = [
        render.render(scene, HERE, spp=16, seeds=4, max_depth=3, meshes={"m": model_mesh(model, factor=f)})
        for f in (1, 2)
    ]
    diff = refs[0].mean - refs[1].mean
    sigma = np.sqrt(refs[0].variance + refs[1].variance)
    assert abs(diff.mean()) < 4 * np.sqrt((sigma**2).sum()) / diff.size
    assert np.mean(np.abs(diff) > 4 * sigma + 1e-6) < 0.02


def test_surfaces_in_a_fog_box_see_the_sun_through_it():
    """An absorbing fog box holding the camera and a lit slab that crosses its side face:
    L = ρE/π · exp(−σa (d_sun + d_camera)), both paths lying in the box."""
    sigma_a, top = 0.1, 4.0
    scene = _slab_scene().model_copy(
        update={
            "lights": (Sun(direction=(0, 0, -1), irradiance=2.0),),
            "environment": ConstantEnvironment(radiance=(0, 0, 0)),
            "fog": Fog(sigma_s=0.0, sigma_a=sigma_a, bounds=Box(min=(-0.5, -2, -1), max=(2, 2, top))),
        }
    )
    diffuse = {"type": "diffuse", "reflectance": {"type": "mesh_attribute", "name": "vertex_albedo"}}
    ref = render.render(scene, HERE, spp=64, seeds=4, max_depth=2, isolate=Isolate(bsdf=diffuse))
    face = 0.05
    expected = np.array([0.5, 0.25, 0.125]) * 2.0 / np.pi * np.exp(-sigma_a * ((top - face) + (3.0 - face)))
    c = (slice(4, 12), slice(4, 12))
    mean = ref.mean[c].reshape(-1, 3).mean(0)
    error = np.sqrt(ref.variance[c].reshape(-1, 3).sum(0)) / ref.variance[c].reshape(-1, 3).shape[0]
    assert np.all(np.abs(mean - expected) < 4 * error + 2e-3 * expected)


def test_unsupported_combinations_are_named_before_rendering(tmp_path):
    """A camera on a face of the fog box, a missing or non-EXR environment map, and fog everywhere with a sky and a
    light together, are refused by field."""
    slab = _slab_scene()
    on_face = slab.model_copy(update={"fog": Fog(bounds=Box(min=(-5, -5, -5), max=(5, 5, 3)))})
    assert [i.path for i in unsupported(on_face, tmp_path)] == ["camera.position"]
    with pytest.raises(SceneError, match="scene: camera.position: lies on a face"):
        mitsuba_scene(on_face, tmp_path, {"slab": model_mesh(slab.models[0])}, spp=1)
    envmap = slab.model_copy(update={"environment": EnvironmentMap(path="sky.exr")})
    assert "no such file" in unsupported(envmap, tmp_path)[0].message
    (tmp_path / "sky.exr").write_bytes(b"not an exr")
    assert "not an OpenEXR file" in unsupported(envmap, tmp_path)[0].message
    inside = slab.model_copy(update={"fog": Fog(bounds=Box(min=(-5, -5, -5), max=(5, 5, 5)))})
    assert unsupported(slab, tmp_path) == [] and unsupported(inside, tmp_path) == []
    sun = (Sun(direction=(0, -1, 0)),)
    everywhere = slab.model_copy(update={"fog": Fog(), "lights": sun, "environment": GradientSky()})
    assert [i.path for i in unsupported(everywhere, tmp_path)] == ["fog.bounds"]
    dark = everywhere.model_copy(update={"environment": ConstantEnvironment(radiance=(0, 0, 0))})
    boxed = everywhere.model_copy(update={"fog": Fog(bounds=Box(min=(-5, -5, -5), max=(5, 5, 5)))})
    assert unsupported(dark, tmp_path) == [] and unsupported(boxed, tmp_path) == []


def test_a_model_without_surface_is_refused():
    """An add carved away whole by a larger subtract leaves nothing to mesh."""
    carved = (Ellipsoid(radii=(0.2,) * 3), Ellipsoid(radii=(0.3,) * 3, op="subtract"))
    hollow = Model(name="hollow", edits=carved, resolution=16)
    with pytest.raises(ClaybenchError, match="'hollow': no surface"):
        model_mesh(hollow, cache=False)


def test_spp_passes_bound_the_wavefront_and_keep_every_sample():
    for pixels, spp in [(16, 3), (640 * 360, 256), (8192 * 8192, 7), (1, 1)]:
        passes = spp_passes(pixels, spp)
        assert sum(passes) == spp and max(passes) - min(passes) <= 1
        assert max(passes) * pixels <= render.MAX_WAVEFRONT or max(passes) == 1


def test_rendering_in_passes_is_the_same_estimator(monkeypatch):
    """Splitting each seed's samples into passes changes the noise, not the mean: ρE/π on the slab either way."""
    monkeypatch.setattr(render, "MAX_WAVEFRONT", 16 * 16 * 3)
    assert len(spp_passes(16 * 16, 8)) == 3
    scene = _slab_scene().model_copy(
        update={
            "lights": (Sun(direction=(0, 0, -1), irradiance=2.0),),
            "environment": ConstantEnvironment(radiance=(0, 0, 0)),
        }
    )
    diffuse = {"type": "diffuse", "reflectance": {"type": "mesh_attribute", "name": "vertex_albedo"}}
    ref = render.render(scene, HERE, spp=8, seeds=2, max_depth=2, isolate=Isolate(bsdf=diffuse))
    expected = np.array([0.5, 0.25, 0.125]) * 2.0 / np.pi
    np.testing.assert_allclose(ref.mean[4:12, 4:12].reshape(-1, 3), np.tile(expected, (64, 1)), rtol=2e-3)


def test_ao_and_aovs_ignore_the_fog_box():
    """The fog box is a medium boundary, not a surface: AOV coverage and AO see the slab alone."""
    slab = _slab_scene()
    wide = slab.model_copy(
        update={
            "camera": slab.camera.model_copy(update={"fov_y": 60.0}),
            "fog": Fog(sigma_s=0.1, bounds=Box(min=(-5, -5, -5), max=(5, 5, 5))),
        }
    )
    ref = render_reference(wide, ReferenceSettings(spp=2, seeds=2, ao_distance=20.0), HERE)
    corner = ref.aovs.coverage[:2, :2]  # beyond the slab's edge at this field of view
    assert np.all(corner == 0.0) and np.all(ref.aovs.coverage[6:10, 6:10] == 1.0)
    assert np.all(ref.ao.mean[6:10, 6:10] == 1.0)  # nothing above the slab within 20 m but the box's faces


def _each_stage_is_mitsubas(scene: Scene, spp: int = 16) -> None:
    """Each stage of the reference (all but the radiance from offline.one_bounce) equals the Mitsuba render that
    defines it (offline.reference.stages) at 4× its spp, within the noise."""
    settings = ReferenceSettings(spp=spp, seeds=4, max_depth=3)
    ref = render_reference(scene, settings, HERE)
    plan = stages(scene, HERE, settings.max_depth)
    assert set(plan) == set(ref.stages)
    for name, (isolate, depth) in plan.items():
        own = render.render(scene, HERE, 4 * spp, settings.seeds, max_depth=depth, isolate=isolate)
        stage = ref.stages[name]
        z = (stage.mean - own.mean) / np.sqrt(stage.variance + own.variance + 1e-12)
        assert np.mean(np.abs(z) > T3_TAIL) < 0.02, name
        assert abs(z.mean()) * np.sqrt(z.size) < 5, name


def test_one_bounce_stages_are_mitsubas_stage_renders():
    """A fog box holding the camera, a sun, a point light, a spot and the sky: every stage is Mitsuba's."""
    lights = (
        Sun(direction=(-0.5, -1, -0.2), irradiance=2.0),
        Point(position=(1, 1.5, 1), intensity=3.0),
        Spot(position=(1, 2, 1), direction=(-1, -2, -1), intensity=8.0, inner_angle=15, outer_angle=30),
    )
    box = Box(min=(-1, -0.3, -1), max=(1.2, 1.5, 4.0))
    _each_stage_is_mitsubas(
        ball_on_a_slab(lights, resolution=24, fog=Fog(sigma_s=0.3, sigma_a=0.05, g=-0.2, bounds=box))
    )


@pytest.mark.parametrize("light", ["sun", "point", "sky"])
def test_one_bounce_stages_in_fog_everywhere_are_mitsubas(light):
    """Fog everywhere, one emitter at a time. Mitsuba's volpath with a medium everywhere does not add emitters up
    (beside a sky, a sun loses most of its in-scattered light), while the one-bounce pass is linear in them; each
    emitter alone is the case where the two must agree."""
    fog = Fog(sigma_s=0.1, sigma_a=0.02, g=0.3)
    lights = {"sun": (Sun(direction=(-0.5, -1, -0.2), irradiance=2.0),), "point": (Point(position=(1, 1.5, 1)),)}
    scene = ball_on_a_slab(lights.get(light, ()), resolution=24, fog=fog)
    if light != "sky":
        scene = scene.model_copy(update={"environment": ConstantEnvironment(radiance=(0, 0, 0))})
    _each_stage_is_mitsubas(scene)
