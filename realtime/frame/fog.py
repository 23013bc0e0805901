"""Single scattering in the scene's homogeneous fog: equi-angular sampling for the spots and point lights, a
stratified march for the sun, and the transmittance that attenuates what lies behind the fog.

The fog is the scene's (σs, σa, Henyey–Greenstein g, optional box), as the ground truth renders it
(:mod:`offline.one_bounce`): σt = σs + σa, the transmittance over a segment is ``exp(−σt ℓ)`` with ℓ its length in
the fog (all of it, or its span in the box), and the phase function is Mitsuba's ``hg``,
``p(cos θ) = (1 − g²) / (4π (1 + g² − 2g cos θ)^{3/2})``, θ the angle between the camera ray and the way to the
light (g > 0 scatters forward).

For a camera ray o + t d whose part in the fog is [t0, t1] (t1 = ∞ for a ray that escapes fog everywhere), the
``fog`` layer is ``L = ∫ σs T(t0, t) Σ_k p(θ_k) E_k(x) T_k(x) V_k(x) dt`` over x = o + t d, with
``T(t0, t) = exp(−σt (t − t0))`` (the fog fills [t0, t1]), E_k what light k delivers at x
(:meth:`shared_scene.lights.Light.incident`), T_k the transmittance from x to it and V_k its visibility from its shadow
maps (:mod:`.shadows`; a medium point is looked up as a point facing the light). The camera rays are the
splatter's, through each pixel's sample position (the pixel centre less the frame's jitter). Each light is sampled
as it declares (:class:`shared_scene.lights.FogSampling`):

- **equi-angular** (spots and point lights): ``fog_samples`` equi-angular samples per pixel per frame (Kulla & Fajardo
  2012) over [t0, t1], clipped to the light's cone where it has one (a spot's outer cone, :func:`cone_span`). With Δ =
  (P − o)·d and D = |P − o − Δ d| for the light at P, and θa, θb = atan2(t_a − Δ, D), atan2(t_b − Δ, D): ``t = Δ + D
  tan(θa + ξ (θb − θa))`` with pdf ``D / ((θb − θa)(D² + (t − Δ)²))``, which cancels the light's 1/r². Where θb − θa <
  1e-6 (a short segment far from the light) the sample is uniform on [t_a, t_b].
- **march** (the sun): ``fog_sun_steps`` points stratified along [t0, min(t1, t0 + fog_sun_reach)], one jittered offset
  per pixel and frame, each weighted by its stratum's length; a sun's T_k runs to the box's far side, or, with fog
  everywhere, over ``2 R`` (Mitsuba's directional emitter places its samples at twice the scene's bounding radius R; R
  here is that of the instances' model boxes, which hold Mitsuba's meshes).
- **probes** (the environment): ``fog_sky_steps`` points stratified along [t0, min(t1, end)] as the sun's (end: the
  scene sphere's far side with fog everywhere, beyond which the last point's light is integrated in closed form), each
  weighted by its stratum's length and reading the phase-weighted sky it sees from the probes of :mod:`.sky_probes` (the
  sky's visibility through the voxel cascades, and its transmittance, in L1 spherical harmonics).

The surface behind the fog is attenuated by T(t0, t1) along the camera ray and by T_k along each light's way
(:func:`transmittance`), as the reference's ``direct.<light>`` stages are.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.fog import box_span
from shared_scene.layers import FOG
from shared_scene.lights import Category, FogSampling, require_implemented
from shared_scene.scene import Scene

from ..sampling import run_keys, uniform
from ..splat.view import View
from .cascades import scene_box
from .stage import FrameContext, Output, Stage

_m = array_module()
Float, UInt32, Bool, Array3f = _m.Float, _m.UInt32, _m.Bool, _m.Array3f

SAMPLINGS = (FogSampling.MARCH, FogSampling.EQUIANGULAR)  # of the lights; the environment's probes are its own
MIN_ANGLE = 1e-6  # equi-angular: below this angle range the sample is uniform in distance


@dataclass(frozen=True)
class Medium:
    """The scene's fog on the device: σs, σt, g, the box (None: everywhere), and the sphere (centre, R) around the
    instances' model boxes at the frame's time (for a sun in fog everywhere)."""

    sigma_s: float
    sigma_t: float
    g: float
    box: tuple | None  # (lo, hi) numpy (3,)
    sphere: tuple  # (centre numpy (3,), radius)

    @classmethod
    def of(cls, scene: Scene, t: float = 0.0) -> Medium | None:
        """The fog of ``scene`` at time ``t``; None without fog."""
        fog = scene.fog
        if fog is None:
            return None
        box = None if fog.bounds is None else (np.asarray(fog.bounds.min), np.asarray(fog.bounds.max))
        lo, hi = scene_box(scene, t)
        sphere = (0.5 * (lo + hi), 0.5 * float(np.linalg.norm(hi - lo)))
        return cls(fog.sigma_s, fog.sigma_s + fog.sigma_a, fog.g, box, sphere)

    def span(self, o, d, t_end):
        """The part [t0, t1] of the rays o + t d, 0 ≤ t ≤ t_end, in the fog (t1 ≤ t0 where a ray misses it)."""
        if self.box is None:
            return dr.zeros(Float, dr.width(t_end)), Float(t_end)
        return box_span(o, d, t_end, *self.box)

    def transmittance(self, o, d, t_end):
        """``exp(−σt ℓ)``, ℓ the length of the rays' part in the fog."""
        t0, t1 = self.span(o, d, t_end)
        length = dr.maximum(t1 - t0, 0.0)
        return dr.select(length > 0.0, dr.exp(-self.sigma_t * length), 1.0)

    def phase(self, cos_theta):
        """Henyey–Greenstein (module docstring), cos θ between the propagation and the scattered direction."""
        g = self.g
        denom = 1.0 + g * g - 2.0 * g * cos_theta
        return (1.0 - g * g) / (4.0 * math.pi * denom * dr.sqrt(denom))


def equiangular_sample(u, o, d, light, t_a, t_b):
    """(t, pdf) of equi-angular samples (module docstring) on [t_a, t_b] of the rays o + t d for a light at
    ``light`` (Array3f), from uniforms ``u``; uniform in t where the angle range is below :data:`MIN_ANGLE`."""
    delta, dist, theta_a, span = _angles(o, d, light, t_a, t_b)
    angular = span >= MIN_ANGLE
    t = dr.select(angular, delta + dist * dr.tan(theta_a + u * span), t_a + u * (t_b - t_a))
    return t, _density(t, delta, dist, span, t_a, t_b)


def equiangular_pdf(t, o, d, light, t_a, t_b):
    """The density of :func:`equiangular_sample` at distances t."""
    delta, dist, _, span = _angles(o, d, light, t_a, t_b)
    return _density(t, delta, dist, span, t_a, t_b)


def _angles(o, d, light, t_a, t_b):
    """Δ, D, θa and θb − θa of the module docstring."""
    delta = dr.dot(light - o, d)
    dist = dr.norm(light - o - delta * d)
    theta_a = dr.atan2(t_a - delta, dist)
    return delta, dist, theta_a, dr.atan2(t_b - delta, dist) - theta_a


def _density(t, delta, dist, span, t_a, t_b):
    """``D / ((θb − θa)(D² + (t − Δ)²))``, or the uniform density below :data:`MIN_ANGLE`."""
    return dr.select(span >= MIN_ANGLE, dist / (span * (dist * dist + dr.square(t - delta))), dr.rcp(t_b - t_a))


def cone_span(o, d, apex, axis, cos_outer: float, t0, t1):
    """[t_a, t_b]: the part of [t0, t1] of the rays o + t d inside the cone {x : (x − apex)·axis ≥ |x − apex| cos}
    (convex for an outer angle under 90°, so one interval; empty as t_b ≤ t_a). Its boundary solves
    ``((w + t d)·a)² = cos² |w + t d|²``, w = o − apex: the roots split the line into at most three intervals, and
    the one whose probe point lies in the cone's forward half is kept."""
    w = o - apex
    da, wa = dr.dot(d, axis), dr.dot(w, axis)
    c2 = cos_outer * cos_outer
    a = da * da - c2
    b = da * wa - c2 * dr.dot(d, w)
    c = wa * wa - c2 * dr.squared_norm(w)
    disc = b * b - a * c
    root = dr.sqrt(dr.maximum(disc, 0.0))
    safe_a = dr.select(dr.abs(a) > 1e-12, a, 1e-12)
    r0, r1 = (-b - root) / safe_a, (-b + root) / safe_a
    lo, hi = dr.minimum(r0, r1), dr.maximum(r0, r1)

    def inside(t):
        x = w + t * d
        return dr.dot(x, axis) >= cos_outer * dr.norm(x)

    def clip(a_, b_):
        return dr.maximum(a_, t0), dr.minimum(b_, t1)

    probe = 0.5 * (dr.maximum(t0, -1e30) + dr.minimum(t1, 1e30))  # the segment's middle, for a ray with no roots
    none_a, none_b = clip(dr.select(inside(probe), t0, dr.inf), t1)
    mid_a, mid_b = clip(lo, hi)
    left_a, left_b = clip(-dr.inf, lo)
    right_a, right_b = clip(hi, dr.inf)
    mid_in = inside(0.5 * (lo + hi))
    left_in = inside(lo - (hi - lo) - 1.0)
    out_a = dr.select(mid_in, mid_a, dr.select(left_in, left_a, right_a))
    out_b = dr.select(mid_in, mid_b, dr.select(left_in, left_b, right_b))
    return dr.select(disc > 0.0, out_a, none_a), dr.select(disc > 0.0, out_b, none_b)


def local_light_scattering(medium: Medium, light, o, d, t0, t1, u, visibility=None):
    """One equi-angular estimate of a spot's or point light's single scattering along each ray's fog part
    [t0, t1] (module docstring); ``visibility(x, towards)``: the light's shadow-map visibility at medium points
    (None: unshadowed)."""
    apex = Array3f(*(float(v) for v in light.position))
    t_a, t_b = t0, t1
    cone = light.cone()
    if cone is not None:
        axis = dr.normalize(Array3f(*(float(v) for v in cone[0])))
        t_a, t_b = cone_span(o, d, apex, axis, math.cos(math.radians(cone[1])), t0, t1)
    active = t_b > t_a
    t, pdf = equiangular_sample(u, o, d, apex, t_a, dr.select(active, t_b, t_a + 1.0))
    x = o + t * d
    towards, received = light.incident(x)
    to_light = dr.norm(apex - x)
    weight = medium.sigma_s * dr.exp(-medium.sigma_t * (t - t0)) * medium.phase(dr.dot(d, towards)) / pdf
    weight *= medium.transmittance(x, towards, to_light)
    if visibility is not None:
        weight *= visibility(x, towards)
    return dr.select(active & (pdf > 0.0), weight * received, 0.0)


def sun_scattering(medium: Medium, light, o, d, t0, t1, offset, steps: int, visibility=None):
    """The sun's single scattering along each ray's fog part, marched at ``steps`` stratified points moved by
    ``offset`` ∈ [0, 1) (module docstring). With fog everywhere the march stops where the ray leaves the scene's
    sphere, and the rest, unshadowed, is integrated in closed form."""
    towards, received = light.incident(o)
    end = _march_end(medium, o, d, t0, t1)
    length = dr.maximum(end - t0, 0.0)
    stratum = length / steps
    total = dr.zeros(Float, dr.width(t0))
    for i in range(steps):
        t = t0 + (i + offset) * stratum
        x = o + t * d
        value = dr.exp(-medium.sigma_t * (t - t0)) * to_infinity(medium, x, towards) * stratum
        if visibility is not None:
            value *= visibility(x, towards)
        total += value
    if medium.box is None and medium.sigma_t > 0.0:  # beyond the scene: ∫ e^{−σt (t − t0)} dt over [end, t1]
        tail = (dr.exp(-medium.sigma_t * (end - t0)) - dr.exp(-medium.sigma_t * (t1 - t0))) / medium.sigma_t
        total += tail * to_infinity(medium, o, towards)
    return dr.select(t1 > t0, medium.sigma_s * medium.phase(dr.dot(d, towards)) * total * received, 0.0)


def sky_scattering(medium: Medium, probes, o, d, t0, t1, jitter, steps: int):
    """The environment's single scattering along each ray's fog part (module docstring), marched at ``steps``
    stratified points; ``jitter(i)``: the uniforms of step i (Float offset, Array3f probe jitter)."""
    end = _march_end(medium, o, d, t0, t1)
    stratum = dr.maximum(end - t0, 0.0) / steps
    total = dr.zeros(Array3f, dr.width(t0))
    for i in range(steps):
        offset, u = jitter(i)
        t = t0 + (i + offset) * stratum
        light = probes.light(o + t * d, d, medium.g, u)
        total += light * (dr.exp(-medium.sigma_t * (t - t0)) * stratum)
        if i == steps - 1 and medium.box is None and medium.sigma_t > 0.0:
            tail = (dr.exp(-medium.sigma_t * (end - t0)) - dr.exp(-medium.sigma_t * (t1 - t0))) / medium.sigma_t
            total += light * tail
    return dr.select(t1 > t0, medium.sigma_s * total, 0.0)


def _march_end(medium: Medium, o, d, t0, t1):
    """Where a march along the fog part [t0, t1] stops: t1, or with fog everywhere the scene sphere's far side."""
    if medium.box is not None:
        return t1
    centre, radius = Array3f(*(float(v) for v in medium.sphere[0])), medium.sphere[1]
    along = dr.dot(centre - o, d)
    exit_ = along + dr.sqrt(dr.maximum(radius * radius - dr.squared_norm(centre - o - along * d), 0.0))
    return dr.clip(exit_, t0, t1)


def to_infinity(medium: Medium, x, towards):
    """The transmittance from points x towards an emitter at infinity (the sun, the sky): across the box to its far
    side, or over 2 R with fog everywhere (module docstring)."""
    if medium.box is None:
        return math.exp(-medium.sigma_t * 2.0 * medium.sphere[1])
    return medium.transmittance(x, towards, dr.inf)


def light_transmittance(medium: Medium, light, p, towards):
    """T_k: what the fog leaves of light k's light on its way to points p (``towards`` the light)."""
    if light.category == Category.DIRECTIONAL:
        return to_infinity(medium, p, towards)
    return medium.transmittance(p, towards, dr.norm(Array3f(*(float(v) for v in light.position)) - p))


def surface_transmittance(medium: Medium, light, eye, p, towards):
    """What the fog leaves of light k's light at surface points p seen from ``eye``: T along the camera ray times
    T_k along the light's way (module docstring)."""
    view = p - eye
    return medium.transmittance(eye, dr.normalize(view), dr.norm(view)) * light_transmittance(medium, light, p, towards)


def pixel_rays(scene: Scene, settings, seed: int, frame: int):
    """(eye, ray, forward) of every pixel's camera ray through its sample position, as the splatter's resolve
    (:meth:`realtime.splat.view.View.pixel_ray`: ``ray`` reaches depth 1 along the view axis); all opaque."""
    view = View.of(scene, settings, seed, frame)
    pixel = dr.arange(UInt32, view.frame.width * view.frame.height)
    return view.vec("position"), view.pixel_ray(pixel), view.vec("forward")


def fog_layer(surface, scene: Scene, medium: Medium, settings, maps: dict, seed: int, frame: int, probes=None):
    """The ``fog`` layer of one run, an Array3f over the H·W pixels on the device (its :class:`.surface.Surface`) in
    ``medium`` (the scene's at the frame's time, :meth:`Medium.of`; module docstring): every pixel's camera ray
    (through its sample position, to its surface or escaping), each light's single scattering along it, visibility
    from ``maps`` ({light index: :class:`.shadows.LightMaps`}; a light without maps is unshadowed), and the sky's
    from ``probes`` (:class:`.sky_probes.SkyProbes`; None: no sky in the fog)."""
    h, w = surface.shape
    pixel = dr.arange(UInt32, w * h)
    o, ray, forward = pixel_rays(scene, settings, seed, frame)
    d = dr.normalize(ray)
    depth = surface.depth
    t0, t1 = medium.span(o, d, depth * dr.norm(ray))
    keys = run_keys(seed, frame)
    total = dr.zeros(Array3f, w * h)
    for k, light in enumerate(scene.lights):
        require_implemented(light, k, "the realtime fog", "fog_sampling", SAMPLINGS)

        def seen(x, towards, k=k):
            return maps[k].lit(x, towards, dr.dot(x - o, forward), settings.shadow_bias) if k in maps else 1.0

        if light.fog_sampling == FogSampling.MARCH:
            offset = uniform(*keys, 0xF0650000 + k, pixel)
            total += sun_scattering(medium, light, o, d, t0, t1, offset, settings.fog_sun_steps, seen)
            continue
        for m in range(settings.fog_samples):
            u = uniform(*keys, 0xF0660000 + 256 * k + m, pixel)
            total += local_light_scattering(medium, light, o, d, t0, t1, u, seen) / settings.fog_samples
    if probes is not None:

        def jitter(i):
            u = [uniform(*keys, 0xF0670000 + 4 * i + c, pixel) for c in range(4)]
            return u[0], Array3f(u[1], u[2], u[3])

        total += sky_scattering(medium, probes, o, d, t0, t1, jitter, settings.fog_sky_steps)
    dr.eval(total)
    return total


class FogStage(Stage):
    """The ``fog`` layer, added to the radiance, where the scene has fog and it is on."""

    name = timer = FOG

    def layers(self, scene: Scene) -> tuple[str, ...]:
        return (FOG,)

    def enabled(self, ctx: FrameContext) -> bool:
        return ctx.settings.lighting and ctx.medium is not None

    def run(self, ctx: FrameContext) -> Output:
        maps, probes = ctx.products.get("shadow.maps", {}), ctx.products.get("fog.sky_probes")
        image = fog_layer(ctx.surface, ctx.scene, ctx.medium, ctx.settings, maps, ctx.seed, ctx.frame, probes)
        return Output({FOG: image}, image)
