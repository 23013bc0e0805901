"""Every reference stage but the radiance, estimated from the same camera rays in one Dr.Jit kernel per band of image
rows: each emitter's direct light, the fog's single scattering, the light of one interreflection, AO and the AOVs.

Each pixel averages ``spp`` rays at uniformly jittered positions in its footprint (the box filter of the radiance
references), traced through a scene without the fog box: the fog is homogeneous, so its transmittance along a ray
is the closed form ``T = exp(−σt ℓ)``, ℓ the length of the ray's part in the fog (all of it, or its span in the box).
For a camera ray with first surface hit x_s at distance t_s (t_s = ∞ when it escapes):

- ``direct.<e>`` (emitter e alone, the fog attenuating but not scattering): ``T(0, t_s) f(ω_i, ω_e) L_e V T_e / p_e``
  from one sample of e (V: the shadow ray is unblocked; f includes the cosine). A delta light is sampled exactly;
  the environment by the power heuristic between one emitter sample and one BSDF sample (a BSDF ray that escapes
  gathers ``L_env T(∞)``), and camera rays that escape see it directly (``L_env T(0, ∞)``).
- ``fog`` (single scattering, surfaces black and opaque, the environment hidden from camera rays): one distance t
  in the ray's fog span [t0, t1] with density ∝ σt e^{−σt (t − t0)}, so ``T σs / pdf = α (1 − e^{−σt (t1 − t0)})``
  (α = σs / σt), times ``Σ_e p_HG(ω_i, ω_e) L_e V T_e / p_e`` with one sample per emitter.
- ``indirect`` (paths camera → x_s → x₂ → emitter with exactly one interreflection, every emitter, the fog
  attenuating but not scattering): ``T(0, t_s) (f cos / p)(ω₁) T(x_s, x₂) Σ_e D_e(x₂)`` from one sample ω₁ of the
  BSDF at x_s (Mitsuba's ``bsdf.sample``, whose weight is ``f cos / p``) reaching the surface x₂, and ``D_e(x₂)``
  the ``direct.<e>`` estimator above at x₂ towards x_s (MIS for the environment against x₂'s BSDF). A sample that
  escapes ends a path of one bounce, already ``direct.environment``'s (there its power heuristic weighs the same
  ray): it adds nothing here. Mitsuba's radiance at ``max_depth`` 3 holds the paths of depth 2 and these; so this
  is the expectation of the radiance at depth 3 minus that at depth 2.
- AO and the AOVs: :mod:`offline.aov`'s definitions at x_s.

Splats (a loose model's masked squares, :mod:`offline.splats`) are traced by :mod:`offline.opacity`: a camera or
interreflection ray passes each with the probability of its null lobe, ``1 − α``, as the radiance's path tracer
does, and shadow, environment and AO rays carry the product of ``1 − α`` over the splats they cross.

As Mitsuba's ``volpath`` does, an emitter sample's transmittance ``T_e`` runs over the sample's distance
(``ds.dist``: the scene's bounding sphere for the sun and the environment), and an escaping ray's over all of its
length. These are the expectations of the Mitsuba renders that define the stages
(:func:`offline.reference.stages`), and tests/test_offline.py checks each against them.
"""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import mitsuba as mi
import numpy as np

from shared_scene.camera import CameraFrame
from shared_scene.fog import box_span
from shared_scene.layers import FOG, INDIRECT, direct
from shared_scene.scene import Scene

from .aov import AOVs, ao_ray, aov_fields
from .opacity import Surfaces
from .translate import medium

MAX_RAYS = 1 << 22  # camera rays traced at once
SHADOW_EPSILON = 1e-3  # as Mitsuba's ShadowEpsilon: an emitter sample's shadow ray stops this fraction short


@dataclass(frozen=True)
class OneBounce:
    """One seed's one-bounce estimates, per pixel."""

    direct: dict[str, np.ndarray]  # emitter key -> (H, W, 3)
    fog: np.ndarray | None  # (H, W, 3); None without fog
    indirect: np.ndarray  # (H, W, 3)
    ao: np.ndarray  # (H, W), averaged over the pixel's hits
    aovs: AOVs

    def stages(self) -> dict[str, np.ndarray]:
        """This seed's light stages by name (:mod:`shared_scene.layers`): ``direct.<e>``, ``fog``, ``indirect``."""
        fog = {} if self.fog is None else {FOG: self.fog}
        return {**{direct(key): image for key, image in self.direct.items()}, **fog, INDIRECT: self.indirect}


class HomogeneousFog:
    """The scene's fog in closed form: σt, α = σs / σt, its Henyey–Greenstein phase function (Mitsuba's own) and
    its box (None: everywhere)."""

    def __init__(self, scene: Scene):
        fog = scene.fog
        self.sigma_t = fog.sigma_s + fog.sigma_a
        self.albedo = fog.sigma_s / self.sigma_t if self.sigma_t > 0 else 0.0
        self.phase = mi.load_dict(medium(scene)["phase"])
        self.box = None if fog.bounds is None else (fog.bounds.min, fog.bounds.max)

    def span(self, o, d, t_end):
        """The part [t0, t1] of the ray o + t d, 0 ≤ t ≤ t_end, in the fog (t1 ≤ t0 when it misses)."""
        if self.box is None:
            return mi.Float(0.0), mi.Float(t_end)
        return box_span(o, d, t_end, *self.box)

    def transmittance(self, o, d, t_end):
        """``exp(−σt ℓ)`` over the ray's part in the fog."""
        if self.sigma_t == 0.0:
            return mi.Float(1.0)
        t0, t1 = self.span(o, d, t_end)
        return dr.exp(-self.sigma_t * dr.maximum(t1 - t0, 0.0))

    def toward(self, emitter, p, ds):
        """The transmittance of an emitter sample's shadow ray from ``p``: to ``ds.dist``, short by the shadow
        epsilon, as volpath's. An emitter at infinity seen through a box crosses all of it: its ``ds.dist`` ends on
        the bounding sphere of Mitsuba's scene, which holds the box (the scene traced here has none)."""
        infinite = mi.has_flag(emitter.flags(), mi.EmitterFlags.Infinite)
        reach = dr.inf if infinite and self.box is not None else ds.dist * (1.0 - SHADOW_EPSILON)
        return self.transmittance(p, ds.d, reach)


def render_one_bounce(
    mi_scene: mi.Scene, scene: Scene, spp: int, ao_distance: float, seed: int, brushes: tuple = ()
) -> OneBounce:
    """One seed of the one-bounce estimates (module docstring) of ``scene`` through ``mi_scene``, which must have
    no fog box (the scene's surfaces and emitters, keyed as :func:`offline.translate.emitters`; ``brushes`` those
    of its splats, :func:`offline.translate.splat_brushes`)."""
    w, h = scene.camera.resolution
    rows = max(1, MAX_RAYS // (w * spp))
    fog = HomogeneousFog(scene) if scene.fog is not None else None
    surfaces = Surfaces(mi_scene, brushes)
    bands = [_band(surfaces, scene, fog, spp, ao_distance, seed, y, min(h, y + rows)) for y in range(0, h, rows)]
    keys = [e.id() for e in mi_scene.emitters()]
    direct = {k: np.concatenate([b[k] for b in bands]) for k in keys}
    fog = np.concatenate([b[FOG] for b in bands]) if scene.fog is not None else None
    indirect = np.concatenate([b[INDIRECT] for b in bands])
    ao = np.concatenate([b["ao"] for b in bands])
    aovs = AOVs(*(np.concatenate([b["aovs"][i] for b in bands]) for i in range(len(AOVs.__dataclass_fields__))))
    return OneBounce(direct, fog, indirect, ao, aovs)


def _band(
    surfaces: Surfaces,
    scene: Scene,
    fog: HomogeneousFog | None,
    spp: int,
    ao_distance: float,
    seed: int,
    y0: int,
    y1: int,
) -> dict:
    """The estimates of image rows [y0, y1): ``spp`` lanes per pixel, pixel-major; lane i of the image draws from
    stream i of a PCG32 seeded by ``seed`` (opaque, so every band and seed runs the same compiled kernel)."""
    mi_scene = surfaces.scene
    w = scene.camera.resolution[0]
    first = dr.opaque(mi.UInt32, y0 * w * spp)
    lane = dr.arange(mi.UInt32, (y1 - y0) * w * spp)
    rng = mi.PCG32(dr.width(lane), dr.opaque(mi.UInt64, seed), mi.UInt64(lane + first))
    pixel = (lane + first) // spp
    x, y = mi.Float(pixel % w) + rng.next_float32(), mi.Float(pixel // w) + rng.next_float32()
    lens = mi.Point2f(rng.next_float32(), rng.next_float32())
    h = scene.camera.resolution[1]
    ray, _ = mi_scene.sensors()[0].sample_ray(0.0, 0.5, mi.Point2f(x / w, y / h), lens)
    si = surfaces.intersect(ray, mi.Bool(True), rng.next_float32)
    hit = si.is_valid()
    camera_t = _transmittance(fog, ray.o, ray.d, si.t)

    def sample2():
        return mi.Point2f(rng.next_float32(), rng.next_float32())

    surface = _SurfaceLobe(si, ray)
    per_sample = {}
    for e in mi_scene.emitters():
        value = camera_t * _direct_light(surfaces, e, si, surface, fog, hit, rng.next_float32, sample2)
        if e.is_environment():
            value += dr.select(hit, 0.0, camera_t * e.eval(si, ~hit))
        per_sample[e.id()] = value
    if fog is not None:
        per_sample[FOG] = _single_scattering(surfaces, fog, ray, si.t, rng.next_float32(), rng.next_float32, sample2)
    unblocked = surfaces.transmittance(ao_ray(mi_scene, si.p, si.sh_frame.n, sample2(), ao_distance), hit)
    per_sample[INDIRECT] = camera_t * _interreflected(surfaces, fog, si, surface, hit, rng.next_float32, sample2)
    depth, normal, albedo, rough = aov_fields(si, hit, CameraFrame.of(scene.camera))
    albedo *= surfaces.colour(si, hit)
    on_hits = [
        [dr.select(hit, c, 0.0) for c in f] for f in ((unblocked,), (depth,), tuple(normal), tuple(albedo), (rough,))
    ]
    counted = dr.select(hit, 1.0, 0.0)
    # One kernel for every ray's values: a block sum evaluates its input alone, so summing lazy values one channel
    # at a time would trace every ray again per channel.
    dr.eval(per_sample, on_hits, counted)
    means = {k: [dr.block_sum(c, spp) / spp for c in v] for k, v in per_sample.items()}
    hits = dr.block_sum(counted, spp)
    over_hits = [[dr.block_sum(c, spp) / dr.maximum(hits, 1.0) for c in f] for f in on_hits]
    dr.eval(means, over_hits, hits)
    rows = (y1 - y0, w)

    def image(columns) -> np.ndarray:
        out = np.stack([c.numpy() for c in columns], -1).astype(np.float64).reshape(*rows, len(columns))
        return out[..., 0] if len(columns) == 1 else out

    out = {k: image(v) for k, v in means.items()}
    ao, *fields = (image(f) for f in over_hits)
    return {**out, "ao": ao, "aovs": (*fields, hits.numpy().astype(np.float64).reshape(rows) / spp)}


def _transmittance(fog: HomogeneousFog | None, o, d, t_end):
    return mi.Float(1.0) if fog is None else fog.transmittance(o, d, t_end)


class _SurfaceLobe:
    """The BSDF at a surface hit, in world directions (values include the cosine)."""

    def __init__(self, si, ray):
        self.si, self.bsdf, self.ctx = si, si.bsdf(ray), mi.BSDFContext()

    def eval_pdf(self, wo, active):
        return self.bsdf.eval_pdf(self.ctx, self.si, self.si.to_local(wo), active)

    def sample(self, u1, u2, active):
        bs, weight = self.bsdf.sample(self.ctx, self.si, u1, u2, active)
        return self.si.to_world(bs.wo), weight, bs.pdf


class _PhaseLobe:
    """The fog's phase function at a medium point."""

    def __init__(self, phase, it):
        self.phase, self.it, self.ctx = phase, it, mi.PhaseFunctionContext()

    def eval_pdf(self, wo, active):
        return self.phase.eval_pdf(self.ctx, self.it, wo, active)

    def sample(self, u1, u2, active):
        return self.phase.sample(self.ctx, self.it, u1, u2, active)


def _direct_light(surfaces: Surfaces, emitter, it, lobe, fog, active, sample1, sample2):
    """Emitter ``emitter``'s light scattered by ``lobe`` at ``it`` (a surface hit or a medium point) into ``it.wi``:
    one emitter sample, and for an emitter that is not a delta one lobe sample, by the power heuristic; each
    attenuated by the fog along its shadow ray and by the splats it crosses (module docstring)."""
    ds, weight = emitter.sample_direction(it, sample2(), active)
    sampled = active & (ds.pdf > 0)
    seen = surfaces.transmittance(it.spawn_ray_to(ds.p), sampled)
    visible = sampled & (seen > 0.0)
    value, lobe_pdf = lobe.eval_pdf(ds.d, visible)
    delta = mi.has_flag(emitter.flags(), mi.EmitterFlags.Delta)
    mis = 1.0 if delta else _power_heuristic(ds.pdf, lobe_pdf)
    shadow_t = 1.0 if fog is None else fog.toward(emitter, it.p, ds)
    light = dr.select(visible, value * weight * mis * shadow_t * seen, 0.0)
    if delta:
        return light
    wo, lobe_weight, pdf = lobe.sample(sample1(), sample2(), active)
    sampled = active & (pdf > 0)
    open_sky = surfaces.transmittance(it.spawn_ray(wo), sampled)
    escaped = sampled & (open_sky > 0.0)
    sky = dr.zeros(mi.SurfaceInteraction3f, dr.width(wo))
    sky.wi = -wo
    toward = dr.zeros(mi.DirectionSample3f, dr.width(wo))
    toward.d = wo
    mis_lobe = _power_heuristic(pdf, emitter.pdf_direction(it, toward, escaped))
    gathered = lobe_weight * emitter.eval(sky, escaped) * mis_lobe * _transmittance(fog, it.p, wo, dr.inf) * open_sky
    return light + dr.select(escaped, gathered, 0.0)


def _interreflected(surfaces: Surfaces, fog, si, surface, active, sample1, sample2):
    """The light that leaves the surface hit ``si`` (x_s) along ``si.wi`` after exactly one interreflection (module
    docstring): one sample of its BSDF ``surface`` traced to x₂, every emitter's direct light at x₂
    (:func:`_direct_light`), the fog attenuating over x_s x₂; a sample that escapes is direct light, not this."""
    wo, weight, pdf = surface.sample(sample1(), sample2(), active)
    ray = si.spawn_ray(wo)
    x2 = surfaces.intersect(ray, active & (pdf > 0.0), sample1)
    reached = active & (pdf > 0.0) & x2.is_valid()
    lobe = _SurfaceLobe(x2, ray)
    emitters = surfaces.scene.emitters()
    light = sum(_direct_light(surfaces, e, x2, lobe, fog, reached, sample1, sample2) for e in emitters)
    return dr.select(reached, weight * _transmittance(fog, ray.o, ray.d, x2.t) * light, 0.0)


def _single_scattering(surfaces: Surfaces, fog: HomogeneousFog, ray, t_hit, u, sample1, sample2):
    """Light scattered once in the fog towards the camera along ``ray`` up to its hit at ``t_hit``, from every
    emitter (module docstring)."""
    t0, t1 = fog.span(ray.o, ray.d, t_hit)
    length = t1 - t0
    active = length > 0.0
    if fog.sigma_t == 0.0:
        return dr.zeros(mi.Color3f, dr.width(u))
    kept = _one_minus_exp(fog.sigma_t * dr.select(active, length, 0.0))  # 1 − e^{−σt ℓ}: ℓ = ∞ gives 1
    t = t0 - _log_one_minus(u * kept) / fog.sigma_t
    it = dr.zeros(mi.MediumInteraction3f, dr.width(u))
    it.p, it.wi, it.t = ray(t), -ray.d, t
    it.sh_frame = mi.Frame3f(it.wi)
    lobe = _PhaseLobe(fog.phase, it)
    emitters = surfaces.scene.emitters()
    total = sum(_direct_light(surfaces, e, it, lobe, fog, active, sample1, sample2) for e in emitters)
    return dr.select(active, fog.albedo * kept * total, 0.0)


def _power_heuristic(a, b):
    """``a² / (a² + b²)``, 1 where b = 0 (a delta or unmatched sample)."""
    a2, b2 = dr.square(a), dr.square(b)
    return dr.select(b2 > 0.0, a2 / (a2 + b2), 1.0)


def _one_minus_exp(x):
    """``1 − e^{−x}``, exact to float precision for small x too."""
    return dr.select(x < 1e-3, x * (1.0 - 0.5 * x), 1.0 - dr.exp(-x))


def _log_one_minus(y):
    """``log(1 − y)``, exact to float precision for small y too."""
    return dr.select(y < 1e-3, -y * (1.0 + 0.5 * y), dr.log(1.0 - y))
