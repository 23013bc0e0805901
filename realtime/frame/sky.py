"""The environment on the device: its radiance by direction, its light on a surface by the split sum, and the
tables that split needs.

Radiance: the lat-long map of :meth:`shared_scene.lights.EnvironmentLight.latlong` (Mitsuba's ``envmap`` layout: row v
at polar angle ``θ = π v / (H − 1)`` from +y, column u at azimuth ``φ = 2π (u + ½) / W``), looked up bilinearly,
wrapping in φ (:func:`latlong_lookup`).

Split sum (Karis 2013). The environment's light reflected by the shared BSDF,
``∫ f(ωi, ωo) cos θo L(ωo) V(ωo) dωo``, is taken lobe by lobe as (what the lobe reflects of a uniform white sky) ×
(the light it sees):

- diffuse: ``albedo · R_d(μ, r) · L̄_d``, with L̄_d the cosine-weighted mean of ``L V`` over the hemisphere, which the
  AO rays estimate (:mod:`.ao`);
- specular: ``R_s(μ, r) · L̄_s(ρ, r) · A``, with L̄_s the environment prefiltered by the GGX lobe of roughness r
  about the mirror direction ρ (Karis's n = v = ρ: weights ``n·l`` over half vectors drawn from D, normalised),
  and A the AO fraction as the lobe's occlusion;
- ``R_d``, ``R_s``: each lobe's directional albedo (cosine included, per unit albedo for R_d) at μ = cos θi and
  roughness r, tabulated over μ and r (:func:`albedo_table`).

What it leaves out: the correlation between a lobe and its light (the split itself, exact only for a constant
environment), the lobe's stretch and shift away from ρ at grazing view (n = v = ρ), occlusion of the specular lobe
beyond the AO fraction, the prefiltered map's detail finer than :data:`PREFILTER_SIZE` texels, and any light
reflected between surfaces.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.bsdf import MIN_ALPHA, ggx_d, principled_lobes
from shared_scene.field import device_points
from shared_scene.lights import latlong_directions
from shared_scene.scene import Scene

from ..sampling import cosine_hemisphere
from .shading import shading_frame

_m = array_module()
Float, UInt32, Int32, Array3f = _m.Float, _m.UInt32, _m.Int32, _m.Array3f

PREFILTER_LEVELS = 6  # roughness 0, 0.2, … 1
PREFILTER_SIZE = (128, 65)  # lat-long width, height of each prefiltered level
PREFILTER_SAMPLES = 256  # GGX half vectors per prefiltered texel, the same stratified set for every texel
TABLE_SIZE = 32  # nodes in μ and in roughness of the directional-albedo tables
TABLE_SAMPLES = 32  # a side of the stratified square of samples per table node


def latlong_lookup(texels, size: tuple[int, int], d, first=0):
    """Bilinear radiance (Array3f) in the unit directions ``d`` of the lat-long map of ``size`` (W, H) that starts
    at texel ``first`` of ``texels`` (Array3f, row-major; module docstring)."""
    w, h = size
    theta = dr.acos(dr.clip(d.y, -1.0, 1.0))
    phi = dr.atan2(d.x, -d.z)
    phi = dr.select(phi < 0.0, phi + 2.0 * math.pi, phi)
    fu = phi * (w / (2.0 * math.pi)) - 0.5
    fv = dr.clip(theta * ((h - 1) / math.pi), 0.0, h - 1.0)
    u0, v0 = dr.floor(fu), dr.minimum(dr.floor(fv), h - 2.0)
    a, b = fu - u0, fv - v0
    c0 = UInt32(Int32(u0) + w) % w
    c1 = (c0 + 1) % w
    row = first + UInt32(v0) * w

    def texel(r, c):
        return dr.gather(Array3f, texels, r + c)

    top = texel(row, c0) * (1.0 - a) + texel(row, c1) * a
    bottom = texel(row + w, c0) * (1.0 - a) + texel(row + w, c1) * a
    return top * (1.0 - b) + bottom * b


@dataclass(frozen=True)
class Sky:
    """The scene's environment on the device (module docstring)."""

    texels: object  # Array3f, H · W: the lat-long radiance
    size: tuple[int, int]  # (W, H)
    prefiltered: object  # Array3f, PREFILTER_LEVELS · h · w, level by level
    emits: bool  # whether any texel is above 0

    def radiance(self, d):
        """L(d) for unit directions d."""
        return latlong_lookup(self.texels, self.size, d)

    def specular(self, reflected, roughness):
        """L̄_s: the prefiltered radiance about the mirror directions ``reflected`` at ``roughness``, linear between
        the two nearest levels."""
        w, h = PREFILTER_SIZE
        level = dr.clip(roughness, 0.0, 1.0) * (PREFILTER_LEVELS - 1)
        lo = dr.minimum(dr.floor(level), PREFILTER_LEVELS - 2.0)
        t = level - lo
        first = UInt32(lo) * (w * h)
        below = latlong_lookup(self.prefiltered, PREFILTER_SIZE, reflected, first)
        above = latlong_lookup(self.prefiltered, PREFILTER_SIZE, reflected, first + w * h)
        return below * (1.0 - t) + above * t


def sky_of(scene: Scene, folder: Path = Path(".")) -> Sky:
    """The :class:`Sky` of the scene's environment (an environment map is read from ``folder``), built once per
    environment."""
    return _sky(scene.environment, Path(folder))


@lru_cache(maxsize=4)
def _sky(environment, folder: Path) -> Sky:
    radiance = environment.latlong(folder)
    h, w = radiance.shape[:2]
    texels = device_points(radiance.reshape(-1, 3))
    return Sky(texels, (w, h), prefilter(texels, (w, h)), bool(np.any(radiance > 0.0)))


def ggx_half_vector(u1, u2, alpha):
    """A half vector about +z with density D(h) cos θh (GGX of roughness ``alpha``): ``cos² θh = (1 − u1) /
    (1 + (α² − 1) u1)``, φ = 2π u2."""
    cos2 = (1.0 - u1) / (1.0 + (alpha * alpha - 1.0) * u1)
    sin_theta = dr.safe_sqrt(1.0 - cos2)
    s, c = dr.sincos(2.0 * math.pi * u2)
    return Array3f(sin_theta * c, sin_theta * s, dr.safe_sqrt(cos2))


def prefilter(texels, size: tuple[int, int]):
    """Every prefiltered level of the map (module docstring): level j at roughness j / (levels − 1), each texel the
    ``n·l``-weighted mean of L over :data:`PREFILTER_SAMPLES` directions l = reflect(ρ, h), h drawn from the GGX
    lobe about ρ on one stratified set (midpoints in u1, the golden-ratio sequence in u2)."""
    w, h = PREFILTER_SIZE
    rho = device_points(latlong_directions(w, h).reshape(-1, 3))
    lane = dr.arange(UInt32, PREFILTER_LEVELS * w * h)
    texel = lane % (w * h)
    rho = dr.gather(Array3f, rho, texel)
    roughness = Float(lane // (w * h)) / (PREFILTER_LEVELS - 1)
    alpha = dr.maximum(MIN_ALPHA, roughness * roughness)
    s, t = shading_frame(rho)
    n = PREFILTER_SAMPLES

    def body(i, total, weight):
        u1 = (Float(i) + 0.5) / n
        u2 = Float(i) * 0.6180339887498949
        u2 = u2 - dr.floor(u2)
        m = ggx_half_vector(u1, u2, alpha)
        half = s * m.x + t * m.y + rho * m.z
        light = 2.0 * dr.dot(rho, half) * half - rho
        cos = dr.maximum(dr.dot(rho, light), 0.0)
        return i + 1, total + latlong_lookup(texels, size, dr.normalize(light)) * cos, weight + cos

    zero = dr.zeros(Float, dr.width(lane))
    _, total, weight = dr.while_loop(
        (dr.zeros(UInt32, dr.width(lane)), dr.zeros(Array3f, dr.width(lane)), zero),
        lambda i, total, weight: i < n,
        body,
    )
    out = total / dr.maximum(weight, 1e-12)
    dr.eval(out)
    return out


@lru_cache(maxsize=1)
def albedo_table():
    """(R_d, R_s) as Floats over ``TABLE_SIZE``² nodes, μ-major: node (i, j) at μ = (i + ½) / N and roughness
    j / (N − 1). R_d averages the diffuse lobe over cosine-distributed ωo (``f_d π / cos θo``), R_s the specular
    lobe over GGX half vectors (``f_s / pdf``, pdf = D cos θh / (4 ωo·h)), each on a ``TABLE_SAMPLES``² grid of
    stratum midpoints."""
    n, k = TABLE_SIZE, TABLE_SAMPLES
    node = dr.arange(UInt32, n * n)
    mu = (Float(node // n) + 0.5) / n
    roughness = Float(node % n) / (n - 1)
    alpha = dr.maximum(MIN_ALPHA, roughness * roughness)
    wi = Array3f(dr.safe_sqrt(1.0 - mu * mu), 0.0, mu)

    def body(i, diffuse, specular):
        u1, u2 = (Float(i % k) + 0.5) / k, (Float(i // k) + 0.5) / k
        wo = cosine_hemisphere(u1, u2)
        f_d, _ = principled_lobes(wi, wo, roughness)
        diffuse = diffuse + dr.select(wo.z > 0.0, f_d * math.pi / wo.z, 0.0)
        m = ggx_half_vector(u1, u2, alpha)
        wo = 2.0 * dr.dot(wi, m) * m - wi
        _, f_s = principled_lobes(wi, wo, roughness)
        pdf = ggx_d(m, alpha) * m.z / (4.0 * dr.abs(dr.dot(wo, m)))
        specular = specular + dr.select((wo.z > 0.0) & (pdf > 0.0), f_s / pdf, 0.0)
        return i + 1, diffuse, specular

    start = (dr.zeros(UInt32, n * n), dr.zeros(Float, n * n), dr.zeros(Float, n * n))
    _, diffuse, specular = dr.while_loop(start, lambda i, a, b: i < k * k, body)
    out = diffuse / (k * k), specular / (k * k)
    dr.eval(out)
    return out


@lru_cache(maxsize=1)
def hemispherical_albedo_table():
    """(R̄_d, R̄_s) as Floats over the ``TABLE_SIZE`` roughness nodes of :func:`albedo_table`: each lobe's albedo
    averaged over cosine-distributed incidence, ``R̄ = 2 ∫₀¹ R(μ) μ dμ``, by the midpoint rule on the table's μ
    nodes."""
    n = TABLE_SIZE
    mu = (np.arange(n) + 0.5) / n
    out = tuple(Float(((2.0 / n) * (mu @ np.asarray(t).reshape(n, n))).astype(np.float32)) for t in albedo_table())
    dr.eval(out)
    return out


def hemispherical_albedo(roughness):
    """(R̄_d, R̄_s) at ``roughness`` (Float), linear in :func:`hemispherical_albedo_table`: the mean outgoing
    radiance over cosine-distributed directions of a surface under a uniform white sky (R̄_d per unit albedo)."""
    j, b = _roughness_node(roughness)
    return tuple(
        dr.gather(Float, table, j) * (1 - b) + dr.gather(Float, table, j + 1) * b
        for table in hemispherical_albedo_table()
    )


def _roughness_node(roughness):
    """(j, b): the tables' roughness node below ``roughness`` (UInt32, clamped to the last interval) and the
    fraction of the way to the next."""
    y = dr.clip(roughness, 0.0, 1.0) * (TABLE_SIZE - 1)
    j0 = dr.minimum(dr.floor(y), TABLE_SIZE - 2.0)
    return UInt32(j0), y - j0


def directional_albedo(mu, roughness):
    """(R_d, R_s) at μ = cos θi and ``roughness`` (Floats), bilinear in :func:`albedo_table`, clamped to its nodes."""
    n = TABLE_SIZE
    x = dr.clip(mu * n - 0.5, 0.0, n - 1.0)
    i0 = dr.minimum(dr.floor(x), n - 2.0)
    a, i = x - i0, UInt32(i0)
    j, b = _roughness_node(roughness)
    out = []
    for table in albedo_table():

        def node(di, dj, table=table):
            return dr.gather(Float, table, (i + di) * n + j + dj)

        out.append((node(0, 0) * (1 - b) + node(0, 1) * b) * (1 - a) + (node(1, 0) * (1 - b) + node(1, 1) * b) * a)
    return tuple(out)
