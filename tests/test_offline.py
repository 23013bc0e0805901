"""Ground truth: light units, Mitsuba's own shapes and the shared light profiles agree with the translation."""

from __future__ import annotations

from pathlib import Path

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest
from scenes import FLOOR_VIEW, floor_points, floor_radiance, strip_form_factor, wall_and_floor

from offline import one_bounce, render
from offline.aov import ambient_occlusion
from offline.one_bounce import render_one_bounce
from offline.reference import ReferenceSet, render_reference, stages
from offline.render import model_mesh, spp_passes
from offline.settings import ReferenceSettings
from offline.support import unsupported
from offline.translate import Isolate, emitters, mitsuba_scene, sensor
from offline.variant import mitsuba_variant
from shared_scene.errors import ClaybenchError, SceneError
from shared_scene.imageio import stage_names
from shared_scene.layers import INDIRECT, RESIDUAL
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
    assert "not a readable OpenEXR file" in unsupported(envmap, tmp_path)[0].message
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


def _each_stage_is_mitsubas(scene: Scene, spp: int = 32) -> None:
    """Each stage of the reference (all but the radiance from offline.one_bounce) equals the Mitsuba render that
    defines it (offline.reference.stages) at 4× its spp, within the noise: per pixel (T3_TAIL), and each channel's
    image mean within 5 standard errors of that mean. (Not the mean of the per-pixel t: with 4 seeds its spread is
    about √3, the three channels carry the same noise, and skewed estimators, sparse interreflections or volpath's
    transmittance by tracking, shift it by 3–12 standard errors with no bias in the image.)"""
    settings = ReferenceSettings(spp=spp, seeds=4, max_depth=3)
    ref = render_reference(scene, settings, HERE)
    plan = stages(scene, HERE, settings.max_depth)
    assert set(plan) == set(ref.stages)
    for name, defined in plan.items():
        own = defined.render(scene, HERE, 4 * spp, settings.seeds)
        stage = ref.stages[name]
        z = (stage.mean - own.mean) / np.sqrt(stage.variance + own.variance + 1e-12)
        assert np.mean(np.abs(z) > T3_TAIL) < 0.02, name
        pixels = z[..., 0].size
        error = np.sqrt((stage.variance + own.variance).reshape(-1, 3).sum(0)) / pixels
        assert np.all(np.abs((stage.mean - own.mean).reshape(-1, 3).mean(0)) <= 5 * error), name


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


WALL_VIEW = Camera(position=(1.2, 1.4, 2.4), target=(0.0, 0.35, 0.2), fov_y=50, resolution=(24, 16))


@pytest.mark.parametrize("fog", [None, Fog(sigma_s=0.1, sigma_a=0.02, g=0.3)], ids=["clear", "fog everywhere"])
def test_one_bounce_stages_of_a_sunlit_wall_and_floor_are_mitsubas(fog):
    """The wall and the floor (tests/scenes.py) under an oblique sun, seen from the side: ``indirect`` is a sixth of
    the light. Clear, with a constant sky too, so that x₂ samples a delta light and the environment (MIS); in fog
    everywhere, the sun alone (offline.support refuses a light and the sky together there)."""
    sky = (0.3, 0.3, 0.3) if fog is None else (0.0, 0.0, 0.0)
    scene = wall_and_floor(sun_direction=(-0.3, -0.8, -0.6), sky=sky, camera=WALL_VIEW, resolution=32, fog=fog)
    _each_stage_is_mitsubas(scene)


SETS = ReferenceSettings(spp=32, seeds=4, max_depth=3)
BANDS = ((0.04, 0.15), (0.15, 0.3), (0.3, 0.5), (0.5, 0.8))  # metres from the wall's foot


@pytest.fixture(scope="module")
def wall_reference():
    """The reference set of the wall and the floor seen from above (tests/scenes.py), paths up to depth 3."""
    return render_reference(wall_and_floor(), SETS, HERE)


def _floor_bands(mean: np.ndarray, variance: np.ndarray, expected: np.ndarray):
    """Per band of distance x from the wall's foot (:data:`BANDS`): the mean of the red channel over its pixels, the
    standard error of that mean, and the mean of ``expected`` (per pixel) there."""
    x = floor_points()[..., 2]
    for lo, hi in BANDS:
        band = (x >= lo) & (x < hi)
        yield mean[band, 0].mean(), np.sqrt(variance[band, 0].sum()) / band.sum(), expected[band].mean()


def test_indirect_light_on_a_lambertian_floor_is_the_strip_form_factor():
    """Lambertian wall and floor (albedo ρ = 0.8, the one-bounce pass through Mitsuba's ``diffuse``): the floor's
    ``indirect`` is ``ρ_f ρ_w (E/π) F(x)`` within 4 standard errors and 2 % for the wall's finite width (6 m:
    quadrature over it puts the floor 0.03 % below the closed form at 0.04 m, 1.7 % below at 0.8 m)."""
    scene = wall_and_floor()
    diffuse = {"type": "diffuse", "reflectance": {"type": "mesh_attribute", "name": "vertex_albedo"}}
    mi_scene = mitsuba_scene(scene, HERE, {"corner": model_mesh(scene.models[0])}, 32, isolate=Isolate(bsdf=diffuse))
    passes = [render_one_bounce(mi_scene, scene, 32, 0.5, seed).indirect for seed in range(4)]
    ref = render.mean_and_variance(passes, 32)
    expected = 0.8 * 0.8 * 3.0 / np.pi * strip_form_factor(floor_points()[..., 2])
    for mean, error, closed in _floor_bands(ref.mean, ref.variance, expected):
        assert abs(mean - closed) < 4 * error + 0.02 * closed, (mean, closed, error)


def test_indirect_light_with_the_projects_bsdf_is_the_integral_over_the_wall(wall_reference):
    """The project's BSDF (principled, roughness 1): the reference's ``indirect`` on the floor is the integral of
    Mitsuba's own BSDF over the wall (tests/scenes.py: floor_radiance, per image row, at its middle column) within 4
    standard errors and 1 % (the columns' offsets from the middle change it by under 0.3 %), 10–20 % above the
    Lambertian closed form (the retro-reflection at grazing angles)."""
    points = floor_points()
    rows = [floor_radiance(p, FLOOR_VIEW.position) for p in points[:, points.shape[1] // 2]]
    expected = np.repeat(np.array(rows)[:, None], points.shape[1], 1)
    stage = wall_reference.stages[INDIRECT]
    for mean, error, integral in _floor_bands(stage.mean, stage.variance, expected):
        assert abs(mean - integral) < 4 * error + 0.01 * integral, (mean, integral, error)
    lambertian = 0.8 * 0.8 * 3.0 / np.pi * strip_form_factor(points[..., 2])
    assert np.all((expected > 1.1 * lambertian) & (expected < 1.2 * lambertian))


def _within_noise(r) -> bool:
    """Whether a reference is zero within its noise: per pixel (T3_TAIL) and each channel's image mean."""
    z = r.mean / np.sqrt(r.variance + 1e-12)
    error = np.sqrt(r.variance.reshape(-1, 3).sum(0)) / z[..., 0].size
    return np.mean(np.abs(z) > T3_TAIL) < 0.02 and bool(np.all(np.abs(r.mean.reshape(-1, 3).mean(0)) <= 5 * error))


def test_the_residual_is_the_light_beyond_one_interreflection(wall_reference):
    """The wall and the floor traced to depth 3 hold nothing but direct light and one interreflection: the residual
    is zero within its noise. Traced to depth 8 (the default), it holds the light that went floor → wall → floor →
    wall (about a tenth of the floor's), many standard errors above zero."""
    assert RESIDUAL not in wall_reference.stages
    assert _within_noise(wall_reference.residual())
    deeper = render_reference(wall_and_floor(), SETS.replace(max_depth=8), HERE).residual()
    error = np.sqrt(deeper.variance[..., 0].sum()) / deeper.mean[..., 0].size
    assert deeper.mean[..., 0].mean() > 8 * error and not _within_noise(deeper)


def test_the_channels_round_trip_keeps_indirect_and_the_residual(wall_reference):
    """``indirect`` and the residual's variance survive channels/from_channels; a set from before them (no such
    planes) reads back without them, and has no residual."""
    ref, planes = wall_reference, wall_reference.channels()
    back = ReferenceSet.from_channels(planes, ref.meta(), "a folder")
    assert set(back.stages) == set(ref.stages) and INDIRECT in back.stages and RESIDUAL not in stage_names(planes)
    np.testing.assert_array_equal(back.stages[INDIRECT].mean, ref.stages[INDIRECT].mean.astype(np.float32))
    np.testing.assert_array_equal(back.residual().variance, ref.residual().variance.astype(np.float32))
    np.testing.assert_allclose(back.residual().mean, ref.residual().mean, atol=1e-6)
    older = {k: v for k, v in planes.items() if not k.startswith((f"{INDIRECT}.", f"{RESIDUAL}."))}
    before = ReferenceSet.from_channels(older, ref.meta(), "an older folder")
    assert INDIRECT not in before.stages and before.residual() is None
