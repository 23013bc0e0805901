"""The fog's geometry, one definition for both renderers: the part of a ray inside the fog's box."""

from __future__ import annotations

import drjit as dr

from .backend import array_module

_m = array_module()
Float = _m.Float


def box_span(o, d, t_end, lo, hi):
    """The part [t0, t1] of the rays o + t d, 0 ≤ t ≤ t_end, inside the box [lo, hi] (t1 ≤ t0 where a ray misses
    it): the slab test per axis, a ray parallel to a pair of faces lying between them or not as its origin does.
    ``lo``, ``hi``: the box's corners as three floats each, or as Array3f (opaque corners keep one kernel for
    every box)."""
    near, far = dr.zeros(Float, dr.width(t_end)), Float(t_end)
    for i in range(3):
        a, b = (c[i] if isinstance(c, _m.Array3f) else float(c[i]) for c in (lo, hi))
        inside = (o[i] >= a) & (o[i] <= b)
        flat = d[i] == 0.0
        inv = dr.rcp(dr.select(flat, 1.0, d[i]))
        ta, tb = (a - o[i]) * inv, (b - o[i]) * inv
        near = dr.maximum(near, dr.select(flat, dr.select(inside, -dr.inf, dr.inf), dr.minimum(ta, tb)))
        far = dr.minimum(far, dr.select(flat, dr.select(inside, dr.inf, -dr.inf), dr.maximum(ta, tb)))
    return near, far
