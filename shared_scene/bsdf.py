"""The project's one material, in Dr.Jit: exactly what Mitsuba 3.9.1's ``principled`` BSDF evaluates at metallic 0
and specular 0.5 (the ground truth's material, :mod:`offline.translate`), so the realtime shader reproduces it.

In the shading frame (z the normal), with ``wi`` towards the viewer and ``wo`` towards the light, both above the
surface (the BSDF is 0 otherwise), ``h = normalize(wi + wo)`` and ``α = max(0.001, roughness²)``:

- GGX ``D = 1 / (π α² ((h_x/α)² + (h_y/α)² + h_z²)²)``, 0 where ``D h_z ≤ 1e-20``;
- uncorrelated Smith ``G = G1(wi) G1(wo)``, ``G1(v) = 2 / (1 + sqrt(1 + α² (v_x² + v_y²) / v_z²))``, 0 where
  ``(v·h) v_z ≤ 0``;
- the exact unpolarised dielectric Fresnel ``F = fresnel(wi·h, η = 1.5)`` (η = 2 / (1 - sqrt(0.08 · 0.5)) - 1);
- specular ``F D G / (4 cos θi)`` (the cosine ``cos θo`` already applied, as Mitsuba's ``eval`` includes it);
- diffuse with retro-reflection ``cos θo · albedo / π · (f_d + f_r)``, ``f_d = (1 - F_i/2)(1 - F_o/2)``,
  ``F_x = (1 - cos θx)⁵``, ``R_r = 2 roughness (h·wo)²``, ``f_r = R_r (F_o + F_i + F_o F_i (R_r - 1))``.

The two lobes add; the diffuse lobe carries no (1 - F) weight. Tested against ``mi.BSDF.eval``.
"""

from __future__ import annotations

import math

import drjit as dr

from .backend import array_module

_m = array_module()
Float, Array3f = _m.Float, _m.Array3f

ETA = 2.0 / (1.0 - math.sqrt(0.08 * 0.5)) - 1.0  # principled's η at specular 0.5: 1.5
MIN_ALPHA = 1e-3


def fresnel_dielectric(cos_i, eta: float):
    """Unpolarised Fresnel reflectance of a dielectric interface of relative index ``eta`` (light arriving at
    ``cos_i`` from the outside when > 0, from the inside when < 0); 1 under total internal reflection."""
    outside = cos_i >= 0.0
    eta_it = dr.select(outside, eta, 1.0 / eta)
    eta_ti = dr.select(outside, 1.0 / eta, eta)
    cos_t_sqr = 1.0 - eta_ti * eta_ti * (1.0 - cos_i * cos_i)
    cos_i_abs, cos_t_abs = dr.abs(cos_i), dr.safe_sqrt(cos_t_sqr)
    r_s = (cos_i_abs - eta_it * cos_t_abs) / (cos_i_abs + eta_it * cos_t_abs)
    r_p = (eta_it * cos_i_abs - cos_t_abs) / (eta_it * cos_i_abs + cos_t_abs)
    r = 0.5 * (r_s * r_s + r_p * r_p)
    return dr.select(cos_t_sqr <= 0.0, 1.0, dr.select(cos_i_abs == 0.0, 1.0, r))


def ggx_d(h, alpha):
    """The GGX distribution ``D = 1 / (π α² ((h_x/α)² + (h_y/α)² + h_z²)²)`` of local half vectors h."""
    t = dr.square(h.x / alpha) + dr.square(h.y / alpha) + dr.square(h.z)
    return 1.0 / (math.pi * alpha * alpha * t * t)


def _smith_g1(v, h, alpha):
    tan2 = (v.x * v.x + v.y * v.y) / (v.z * v.z)
    g1 = 2.0 / (1.0 + dr.sqrt(1.0 + alpha * alpha * tan2))
    return dr.select(dr.dot(v, h) * v.z > 0.0, g1, 0.0)


def principled_eval(wi, wo, albedo, roughness):
    """The BSDF times ``cos θo`` (module docstring) for local directions ``wi``, ``wo`` (Array3f, unit) and the
    material (albedo Array3f, roughness Float), as Array3f."""
    diffuse, specular = principled_lobes(wi, wo, roughness)
    return albedo * diffuse + specular


def principled_lobes(wi, wo, roughness):
    """The two lobes of :func:`principled_eval` apart, each times ``cos θo``: (the diffuse lobe per unit albedo,
    the specular lobe), Floats, 0 unless both directions are above the surface."""
    cos_i, cos_o = wi.z, wo.z
    active = (cos_i > 0.0) & (cos_o > 0.0)
    alpha = dr.maximum(MIN_ALPHA, roughness * roughness)
    h = dr.normalize(wi + wo)
    h = dr.select(h.z < 0.0, -h, h)
    d = ggx_d(h, alpha)
    d = dr.select(d * h.z > 1e-20, d, 0.0)
    g = _smith_g1(wi, h, alpha) * _smith_g1(wo, h, alpha)
    specular = fresnel_dielectric(dr.dot(wi, h), ETA) * d * g / (4.0 * cos_i)
    f_o, f_i = dr.power(1.0 - cos_o, 5), dr.power(1.0 - cos_i, 5)
    f_d = (1.0 - 0.5 * f_i) * (1.0 - 0.5 * f_o)
    r_r = 2.0 * roughness * dr.square(dr.dot(h, wo))
    f_r = r_r * (f_o + f_i + f_o * f_i * (r_r - 1.0))
    diffuse = (cos_o / math.pi) * (f_d + f_r)
    return dr.select(active, diffuse, 0.0), dr.select(active, specular, 0.0)
