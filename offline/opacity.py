"""The surfaces as the one-bounce pass traces them (:mod:`offline.one_bounce`): opaque meshes, and the loose
models' splats (:mod:`offline.splats`), whose opacity at a hit is their brush's alpha there (the bitmap their
``mask`` reads in the radiance; the mesh attribute ``face_brush`` names the brush, 0 an opaque surface).

- A ray's first hit (:meth:`Surfaces.intersect`): each splat it meets stops it with the probability of its alpha
  (one uniform number per splat met), as Mitsuba's path tracer passes a ``mask`` with the probability of its null
  lobe; so the hit point, and everything estimated there, has the expectation of the radiance's.
- Visibility along a segment (:meth:`Surfaces.transmittance`): the product of ``1 − α`` over the splats it crosses
  (0 at an opaque surface), the expectation of that stochastic visibility, with none of its noise.

At most :data:`MAX_LAYERS` splats are passed on one ray; a ray that meets more stops at the last (or counts as
blocked): :data:`MAX_LAYERS` layers of alpha ≥ 0.1 let less than 2 % through. A scene without loose models traces
Mitsuba's own ``ray_intersect`` and ``ray_test``.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

from .splats import brush_bitmap

MAX_LAYERS = 32


class Surfaces:
    """``mi_scene``'s surfaces with their opacity (module docstring); ``brushes``: the scene's
    (:func:`offline.translate.splat_brushes`, whose ``face_brush`` they are), () without splats."""

    def __init__(self, mi_scene: mi.Scene, brushes: tuple = ()):
        self.scene = mi_scene
        self.textures = {1 + i: mi.load_dict(brush_bitmap(b)) for i, b in enumerate(brushes)}
        self.colours = {1 + i: mi.load_dict(brush_bitmap(b, colour=True)) for i, b in enumerate(brushes) if b.coloured}

    def colour(self, si, active):
        """The brush's colour at hits ``si`` (white on an opaque surface and on a brush without one): what the
        splat's albedo is multiplied by (:func:`offline.splats.splat_bsdf`)."""
        return _per_brush(self.colours, si, active, lambda texture: texture.eval(si, active), mi.Color3f(1.0))

    def alpha(self, si, active):
        """The opacity at hits ``si``: 1 on an opaque surface, the brush's alpha at ``si.uv`` on a splat."""
        return _per_brush(self.textures, si, active, lambda texture: texture.eval_1(si, active), mi.Float(1.0))

    def intersect(self, ray, active, next_float):
        """The first hit along ``ray`` that is not passed (module docstring); ``si.t`` from ``ray.o``."""
        si = self.scene.ray_intersect(ray, active)
        if not self.textures:
            return si
        pending = active & si.is_valid()  # a hit not yet kept or passed
        for _ in range(MAX_LAYERS - 1):
            through = pending & (next_float() >= self.alpha(si, pending))
            if not dr.any(through):
                break
            onward = si.spawn_ray(ray.d)
            onward.maxt = ray.maxt - si.t
            further = self.scene.ray_intersect(onward, through)
            further.t += si.t
            si = dr.select(through, further, si)
            pending = through & si.is_valid()
        return si

    def transmittance(self, ray, active):
        """The fraction of ``ray`` (up to ``ray.maxt``) that no surface stops (module docstring)."""
        if not self.textures:
            return dr.select(self.scene.ray_test(ray, active), 0.0, 1.0)
        left = mi.Float(1.0)
        for _ in range(MAX_LAYERS):
            si = self.scene.ray_intersect(ray, active)
            met = active & si.is_valid()
            left = dr.select(met, left * (1.0 - self.alpha(si, met)), left)
            active = met & (left > 0.0)
            if not dr.any(active):
                break
            onward = si.spawn_ray(ray.d)
            onward.maxt = ray.maxt - si.t
            ray = dr.select(active, onward, ray)
        return dr.select(active, 0.0, left)


def _per_brush(textures: dict, si, active, value, default):
    """``value(texture)`` of the texture of each hit's brush (``textures``: ``face_brush`` index → texture, a face
    attribute, exact, not interpolated), ``default`` where its brush has none."""
    out = default
    if textures:
        brush = si.shape.eval_attribute_1("face_brush", si, active)
        for index, texture in textures.items():
            out = dr.select(brush == index, value(texture), out)
    return out
