"""Single scattering in fog: the phase function against Mitsuba's, equi-angular sampling against its pdf (χ²) and
against quadrature of the integral it estimates (a z-test), the sun's march, and the frame's fog layer against the
reference's fog stage."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from offline import ReferenceSettings, render_reference
from realtime import FrameSettings, render_frames
from realtime.frame.fog import Medium, equiangular_pdf, equiangular_sample, local_light_scattering, sun_scattering
from shared_scene.backend import array_module
from shared_scene.lights import ConstantEnvironment, Point, Spot, Sun
from shared_scene.lights.spot import spot_falloff
from shared_scene.primitives import Cuboid
from shared_scene.scene import Box, Camera, Fog, Instance, Model, Scene

_m = array_module()
Float, Array3f = _m.Float, _m.Array3f
ORIGIN, DIRECTION = np.array([0.1, 0.2, -0.3]), np.array([0.8, 0.1, 0.3]) / np.linalg.norm([0.8, 0.1, 0.3])


def medium(sigma_s=0.3, sigma_a=0.1, g=0.4, box=None) -> Medium:
    lo, hi = (np.array(box[0]), np.array(box[1])) if box else (np.zeros(3), np.ones(3))
    return Medium(sigma_s, sigma_s + sigma_a, g, box and (lo, hi), (np.zeros(3), 2.0))


def rays(n: int):
    """n copies of the test ray (ORIGIN, DIRECTION) as device arrays."""
    return (Array3f(*(Float(np.full(n, v, np.float32)) for v in ORIGIN)),
            Array3f(*(Float(np.full(n, v, np.float32)) for v in DIRECTION)))  # fmt: skip


def adaptive_simpson(f, a: float, b: float, tol: float = 1e-11) -> float:
    """∫_a^b f by adaptive Simpson quadrature (f takes and returns NumPy arrays)."""

    def simpson(a, fa, m, fm, b, fb):
        return (b - a) / 6 * (fa + 4 * fm + fb)

    def recurse(a, fa, m, fm, b, fb, whole, tol, depth):
        lm, rm = 0.5 * (a + m), 0.5 * (m + b)
        flm, frm = f(np.array([lm, rm]))
        left, right = simpson(a, fa, lm, flm, m, fm), simpson(m, fm, rm, frm, b, fb)
        if depth > 40 or abs(left + right - whole) <= 15 * tol:
            return left + right + (left + right - whole) / 15
        return recurse(a, fa, lm, flm, m, fm, left, tol / 2, depth + 1) + recurse(
            m, fm, rm, frm, b, fb, right, tol / 2, depth + 1
        )

    m = 0.5 * (a + b)
    fa, fm, fb = f(np.array([a, m, b]))
    return recurse(a, fa, m, fm, b, fb, simpson(a, fa, m, fm, b, fb), tol, 0)


def test_the_phase_function_is_mitsubas_hg():
    """p(cos θ) against Mitsuba's ``hg`` eval for random directions and g, wi = −d (Mitsuba's wi points back along
    the ray), and it integrates to 1 over the sphere."""
    import drjit as dr
    import mitsuba as mi

    from offline.variant import mitsuba_variant

    mitsuba_variant()
    rng = np.random.default_rng(0)
    for g in (-0.6, 0.0, 0.3, 0.85):
        d, wo = (rng.normal(size=(2000, 3)) for _ in range(2))
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        wo /= np.linalg.norm(wo, axis=-1, keepdims=True)
        mei = dr.zeros(mi.MediumInteraction3f, len(d))
        mei.wi = mi.Vector3f(*(-d).T)
        value, _ = mi.load_dict({"type": "hg", "g": g}).eval_pdf(mi.PhaseFunctionContext(), mei, mi.Vector3f(*wo.T))
        ours = medium(g=g).phase(Float((d * wo).sum(-1).astype(np.float32))).numpy()
        np.testing.assert_allclose(ours, np.asarray(value)[0], rtol=2e-5)
        mu = np.linspace(-1, 1, 200001)
        assert 2 * math.pi * np.trapezoid(medium(g=g).phase(Float(mu.astype(np.float32))).numpy(), mu) == (
            pytest.approx(1.0, abs=2e-4)
        )


@pytest.mark.parametrize("t_b", [6.0, math.inf])
def test_equiangular_samples_follow_their_pdf(t_b):
    """200,000 samples on [0.3, t_b] for a light off the ray: the χ² of their histogram over 40 bins of equal
    probability (the CDF of t is (atan2(t − Δ, D) − θa) / (θb − θa)) lies within 4σ of its degrees of freedom; the
    pdf the sampler returns is equiangular_pdf's, and it integrates to 1."""
    n, bins = 200_000, 40
    o, d = rays(n)
    light = Array3f(2.0, 0.9, 0.4)
    u = Float(np.random.default_rng(1).random(n).astype(np.float32))
    t, pdf = equiangular_sample(u, o, d, light, Float(0.3), Float(t_b))
    t_np = t.numpy().astype(np.float64)
    p = np.array([2.0, 0.9, 0.4])
    delta = (p - ORIGIN) @ DIRECTION
    dist = np.linalg.norm(p - ORIGIN - delta * DIRECTION)
    theta_a, theta_b = math.atan2(0.3 - delta, dist), math.atan2(t_b - delta, dist)
    cdf = (np.arctan2(t_np - delta, dist) - theta_a) / (theta_b - theta_a)
    counts = np.bincount(np.minimum((cdf * bins).astype(int), bins - 1), minlength=bins)
    chi2 = ((counts - n / bins) ** 2 / (n / bins)).sum()
    assert abs(chi2 - (bins - 1)) < 4 * math.sqrt(2 * (bins - 1)), chi2
    again = equiangular_pdf(t, o, d, light, Float(0.3), Float(t_b)).numpy()
    np.testing.assert_allclose(pdf.numpy(), again, rtol=1e-5)
    grid = delta + dist * np.tan(np.linspace(theta_a, theta_b, 100001)[1:-1])
    g_o, g_d = rays(len(grid))
    dens = equiangular_pdf(Float(grid.astype(np.float32)), g_o, g_d, light, Float(0.3), Float(t_b)).numpy()
    assert np.trapezoid(dens, grid) == pytest.approx(1.0, abs=2e-3 if t_b < math.inf else 2e-2)


LIGHTS = {
    "point": Point(position=(2.0, 0.9, 0.4), intensity=3.0, colour=(1.0, 0.5, 0.25)),
    "spot": Spot(
        position=(2.5, 1.5, 0.2), direction=(0.39, -0.95, 0.55), intensity=5.0, inner_angle=15, outer_angle=30
    ),
}


@pytest.mark.parametrize("kind", sorted(LIGHTS))
def test_equiangular_scattering_is_unbiased(kind):
    """Unoccluded single scattering from a point light or a spot (its cone crossing the ray) on [0, 6] of the ray:
    the mean of 400,000 one-sample estimates agrees with adaptive quadrature of σs T(0, t) p(θ) I f(t) / r² T(r)
    (over 60 pieces, so the cone's crossing cannot slip between the probes) within four standard errors, per
    colour channel."""
    light, fog = LIGHTS[kind], medium()
    n = 400_000
    o, d = rays(n)
    u = Float(np.random.default_rng(2).random(n).astype(np.float32))
    est = local_light_scattering(fog, light, o, d, Float(0.0), Float(6.0), u)
    samples = np.stack([c.numpy() for c in est], -1).astype(np.float64)
    p = np.asarray(light.position)

    def integrand(t):
        x = ORIGIN + t[:, None] * DIRECTION
        to_light = p - x
        r = np.linalg.norm(to_light, axis=-1)
        w = to_light / r[:, None]
        cos = w @ DIRECTION
        phase = (1 - fog.g**2) / (4 * math.pi * (1 + fog.g**2 - 2 * fog.g * cos) ** 1.5)
        falloff = 1.0
        if kind == "spot":
            axis = np.asarray(light.direction) / np.linalg.norm(light.direction)
            falloff = spot_falloff(-(w @ axis), light.inner_angle, light.outer_angle)
        return fog.sigma_s * np.exp(-fog.sigma_t * (t + r)) * phase * light.intensity * falloff / r**2

    exact = sum(adaptive_simpson(integrand, a, a + 0.1) for a in np.arange(0.0, 6.0, 0.1))  # no feature missed
    assert exact > 1e-3
    mean, sem = samples.mean(0), samples.std(0) / math.sqrt(n)
    expected = exact * np.asarray(light.colour)
    assert np.all(np.abs(mean - expected) < 4 * sem), (mean, expected, sem)
    if kind == "spot":  # the cone's clip: samples land only where the spot shines, so the estimate is rarely 0
        assert (samples[:, 0] > 0).mean() > 0.99


def test_the_sun_march_is_unbiased_in_a_fog_box():
    """A sun over a fog box the ray crosses: the mean over 20,000 jittered 4-step marches agrees with quadrature of
    σs T(t0, t) p E T_sun(x) over the ray's span in the box within four standard errors."""
    box = ((-1.0, -1.0, -1.0), (2.0, 1.5, 1.0))
    fog, sun = medium(box=box), Sun(direction=(0.3, -1.0, 0.2), irradiance=2.0)
    n = 20_000
    o, d = rays(n)
    t0, t1 = fog.span(o, d, Float(np.full(n, np.inf, np.float32)))
    offset = Float(np.random.default_rng(3).random(n).astype(np.float32))
    est = sun_scattering(fog, sun, o, d, t0, t1, offset, 4)
    samples = est[0].numpy().astype(np.float64)
    lo, hi = np.array(box[0]), np.array(box[1])
    towards = -np.asarray(sun.direction) / np.linalg.norm(sun.direction)
    a, b = float(t0.numpy()[0]), float(t1.numpy()[0])

    def integrand(t):
        x = ORIGIN + t[:, None] * DIRECTION
        leave = np.min(np.maximum((lo - x) / towards, (hi - x) / towards), axis=-1)
        cos = towards @ DIRECTION
        phase = (1 - fog.g**2) / (4 * math.pi * (1 + fog.g**2 - 2 * fog.g * cos) ** 1.5)
        return fog.sigma_s * np.exp(-fog.sigma_t * (t - a)) * phase * 2.0 * np.exp(-fog.sigma_t * leave)

    exact = adaptive_simpson(integrand, a, b)
    assert b > a + 1.0 and exact > 1e-3
    assert abs(samples.mean() - exact) < 4 * samples.std() / math.sqrt(n) + 1e-6, (samples.mean(), exact)


def fog_scene(*lights) -> Scene:
    """A slab seen from above through a box of fog, lit from above, nothing between the lights and the fog."""
    slab = Model(name="slab", edits=(Cuboid(half_extents=(1.5, 0.05, 1.5), roughness=0.7),), resolution=32)
    return Scene(
        models=(slab,),
        instances=(Instance(model="slab"),),
        camera=Camera(position=(0.3, 2.2, 2.4), target=(0, 0, 0), fov_y=40, resolution=(24, 18)),
        lights=lights,
        environment=ConstantEnvironment(radiance=(0.0, 0.0, 0.0)),
        fog=Fog(sigma_s=0.4, sigma_a=0.1, g=0.3, bounds=Box(min=(-2.0, 0.0, -2.0), max=(2.0, 1.2, 2.0))),
    )


def test_the_fog_layer_agrees_with_the_reference_fog_stage():
    """Point light, spot and sun in a fog box over a slab: the realtime fog layer averaged over 32 seeds against
    the reference's fog stage (single scattering of every emitter, the ground truth's), mean over the image within
    four standard errors of both plus 2 % (measured 0.1 %); the fog dims the slab's direct light as the reference's
    stages do, within 2 % inside the slab (measured 0.4 %)."""
    scene = fog_scene(
        Point(position=(0.5, 1.0, 0.3), intensity=2.0),
        Spot(position=(-0.6, 1.1, -0.2), direction=(0.2, -1.0, 0.1), intensity=4.0, outer_angle=35),
        Sun(direction=(0.2, -1.0, -0.3), irradiance=1.5),
    )
    frames = render_frames(scene, FrameSettings(shadows=False), runs=32)  # jittered, as the reference's pixel filter
    truth = ReferenceSettings(spp=1, one_bounce_spp=1024, seeds=2, mesh_factor=1.0)  # the radiance is not scored
    ref = render_reference(scene, truth, Path("."))
    rt = np.stack([layers["fog"] for layers in frames.layers])
    stage = ref.stages["fog"]
    rt_mean, gt_mean = rt.mean((0, 1, 2)), stage.mean.mean((0, 1))
    rt_sem = rt.mean((1, 2)).std(0) / math.sqrt(len(rt))
    gt_sem = np.sqrt(stage.variance.mean((0, 1)) / stage.mean[..., 0].size)
    assert np.all(gt_sem < 0.03 * gt_mean)  # a test with the power to see a 10 % bias
    assert np.all(np.abs(rt_mean - gt_mean) < 4 * np.hypot(rt_sem, gt_sem) + 0.02 * gt_mean), (rt_mean, gt_mean)
    covered = frames.runs[0].coverage
    inner = covered.copy()  # the slab less 2 pixels at its edge, where the reference's pixels are partly covered
    for axis in (0, 1):
        for shift in (-2, -1, 1, 2):
            inner &= np.roll(covered, shift, axis=axis)
    for k in range(3):
        direct = np.mean([layers[f"direct.light_{k}"][inner].mean() for layers in frames.layers])
        assert direct == pytest.approx(ref.stages[f"direct.light_{k}"].mean[inner].mean(), rel=0.02)


def test_averaging_frames_divides_the_fog_noise_by_their_count():
    """The property TAA relies on: over 64 independent frames (seeds) of the fog layer, the variance of the mean of
    K frames, pooled over the pixels, is the one-frame variance / K within 20 % for K = 2, 4, 8; and the K-frame
    means share one expectation (averaging removes noise, not bias): their image means agree within 4 σ."""
    scene = fog_scene(Point(position=(0.5, 1.0, 0.3), intensity=2.0), Sun(direction=(0.2, -1.0, -0.3), irradiance=1.5))
    frames = render_frames(scene, FrameSettings(shadows=False), runs=64)
    fog = np.stack([layers["fog"][..., 0] for layers in frames.layers])
    lit = fog.mean(0) > 0
    one = fog[:, lit].var(0, ddof=1).mean()
    for k in (2, 4, 8):
        means = fog[:, lit].reshape(64 // k, k, -1).mean(1)
        assert means.var(0, ddof=1).mean() * k == pytest.approx(one, rel=0.2)
        image = means.mean(1)
        assert abs(image.mean() - fog[:, lit].mean()) < 4 * image.std(ddof=1) / math.sqrt(len(image))


def test_the_sun_cascades_shadow_the_fog():
    """A plate over half of the fog box under the sun: with shadows the fog layer's image mean is within 3 % of the
    reference's fog stage (measured 1.8 % over: the cascades' edge, and the march's 4 taps a pixel), without them
    over 20 % off (measured 27 %): the march looks the sun's visibility up in its cascades."""
    from shared_scene.primitives import Cuboid

    plate = Cuboid(half_extents=(1.6, 0.03, 0.9), translation=(0.0, 1.0, -0.8))
    scene = fog_scene(Sun(direction=(0.2, -1.0, -0.3), irradiance=1.5))
    model = scene.models[0]
    scene = scene.model_copy(
        update={"models": (model.model_copy(update={"edits": (*model.edits, plate), "resolution": 64}),)}
    )
    ref = render_reference(scene, ReferenceSettings(spp=512, seeds=2, mesh_factor=1.0), Path(".")).stages["fog"]
    for shadows, low, high in ((True, 0.97, 1.03), (False, 1.2, np.inf)):
        frames = render_frames(scene, FrameSettings(shadows=shadows), runs=16)
        ratio = np.mean([layers["fog"].mean() for layers in frames.layers]) / ref.mean.mean()
        assert low < ratio < high, (shadows, ratio)


def test_the_skys_light_in_the_fog_agrees_with_the_reference():
    """A constant sky over the fog box and its slab, no lights: the fog layer (the sky's in-scattering from the
    probes, which see the sky through the voxel cascades) averaged over 16 seeds against the reference's fog stage,
    image mean within 4 standard errors of both plus 3 % (measured 0.6 % low; 1.8 % low with 16³ probes of 64
    rays)."""
    scene = fog_scene().model_copy(update={"environment": ConstantEnvironment(radiance=(0.4, 0.5, 0.6))})
    ref = render_reference(scene, ReferenceSettings(spp=512, seeds=2, mesh_factor=1.0), Path(".")).stages["fog"]
    frames = render_frames(scene, FrameSettings(), runs=16)
    rt = np.stack([layers["fog"] for layers in frames.layers])
    rt_mean, gt_mean = rt.mean((0, 1, 2)), ref.mean.mean((0, 1))
    rt_sem = rt.mean((1, 2)).std(0) / math.sqrt(len(rt))
    gt_sem = np.sqrt(ref.variance.mean((0, 1)) / ref.mean[..., 0].size)
    assert np.all(np.abs(rt_mean - gt_mean) < 4 * np.hypot(rt_sem, gt_sem) + 0.03 * gt_mean), (rt_mean, gt_mean)
