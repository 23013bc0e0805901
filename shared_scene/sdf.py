"""Signed distances of the ten primitives, in Dr.Jit: the one definition every consumer calls.

Every function takes a point in the primitive's local frame (see :mod:`shared_scene.primitives`) and returns a
signed distance, negative inside. "Exact" means the Euclidean distance to the surface; "bound" means a
1-Lipschitz function with the right sign whose magnitude never exceeds the true distance, so the evaluator may
cull with it. The formulas follow Quílez's catalogue (exact forms) except where stated.
"""

from __future__ import annotations

import drjit as dr

from .backend import array_module
from .primitives import PRIMITIVES

_m = array_module()
Float, UInt32, Array2f, Array3f = _m.Float, _m.UInt32, _m.Array2f, _m.Array3f

STROKE_SEGMENTS = 16
_TINY = 1e-20


def _len2(x, y):
    return dr.sqrt(dr.fma(x, x, y * y))


def _extrude(d2, dz):
    """Exact extrusion of a 2D distance ``d2`` by a slab distance ``dz``: ``min(max(w), 0) + |max(w, 0)|``."""
    return dr.minimum(dr.maximum(d2, dz), 0.0) + _len2(dr.maximum(d2, 0.0), dr.maximum(dz, 0.0))


def sd_ellipsoid(p, radii):
    """Bound ``(|p / radii| - 1) · min(radii)``: the map p ↦ p / radii stretches by at most 1 / min(radii)."""
    return (dr.norm(p / radii) - 1.0) * dr.min(radii)


def sd_cuboid(p, half_extents, rounding):
    """Exact: box of ``half_extents - rounding`` dilated by ``rounding``."""
    q = dr.abs(p) - (half_extents - rounding)
    return dr.norm(dr.maximum(q, 0.0)) + dr.minimum(dr.max(q), 0.0) - rounding


def sd_cylinder(p, radius, half_height, rounding):
    """Exact: cylinder of (radius - rounding, half_height - rounding) dilated by ``rounding``."""
    return _extrude(_len2(p.x, p.z) - (radius - rounding), dr.abs(p.y) - (half_height - rounding)) - rounding


def sd_cone(p, radius_bottom, radius_top, half_height):
    """Exact capped cone about y: ``s · sqrt(min(|ca|², |cb|²))`` with ca the cap and cb the slant residual."""
    qx, qy = _len2(p.x, p.z), p.y
    k2x, k2y = radius_top - radius_bottom, 2.0 * half_height
    cap_r = dr.select(qy < 0.0, radius_bottom, radius_top)
    ca_x, ca_y = qx - dr.minimum(qx, cap_r), dr.abs(qy) - half_height
    t = dr.clip(((radius_top - qx) * k2x + (half_height - qy) * k2y) / (k2x * k2x + k2y * k2y), 0.0, 1.0)
    cb_x, cb_y = qx - radius_top + k2x * t, qy - half_height + k2y * t
    s = dr.select((cb_x < 0.0) & (ca_y < 0.0), -1.0, 1.0)
    return s * dr.sqrt(dr.minimum(ca_x * ca_x + ca_y * ca_y, cb_x * cb_x + cb_y * cb_y))


def sd_torus(p, major_radius, minor_radius):
    """Exact: ``|(|p.xz| - R, p.y)| - r``."""
    return _len2(_len2(p.x, p.z) - major_radius, p.y) - minor_radius


def sd_biscuit(p, radius, half_thickness):
    """Exact: the disc of radius ``radius - half_thickness`` in the xz plane, dilated by ``half_thickness``."""
    return _len2(dr.maximum(_len2(p.x, p.z) - (radius - half_thickness), 0.0), p.y) - half_thickness


def sd_markoid(p, radii, powers):
    """Bound for the superellipsoid ``H(p) = Σ s_i^{e_i} = 1``, ``s_i = |p_i| / radii_i``, powers e_i ∈ [2, 16].

    With E = max e_i and e = min e_i:
      outside (H ≥ 1): ``(H^{1/E} - 1) · min(radii)``;
      inside  (H < 1): ``(H^{1/e} - 1) · min(radii) · e / E``.
    Writing t_i = s_i^{e_i} / H, ``|∂H^{1/E}/∂s_i| = (e_i/E) t_i^{1-1/e_i} H^{1/E-1/e_i}``, which squares and
    sums to ≤ Σ t_i = 1 when H ≥ 1 and e_i ≥ 2; the inside form is bounded by E/e the same way. Both pieces
    are 1-Lipschitz and vanish on the surface, hence so is the whole. ``H^{1/E}`` is evaluated as
    ``M · (Σ (u_i / M)^E)^{1/E}``, ``u_i = s_i^{e_i/E}``, ``M = max u_i``, so far points do not overflow.
    """
    e_max, e_min = dr.max(powers), dr.min(powers)
    log_s = dr.log2(dr.maximum(dr.abs(p) / radii, _TINY))
    log_u = log_s * (powers / e_max)  # log2 u_i
    log_m = dr.max(log_u)  # log2 M
    total = dr.sum(dr.exp2((log_u - log_m) * e_max))  # Σ (u_i / M)^E
    log_g = log_m + dr.log2(total) / e_max  # log2 H^{1/E}
    g = dr.exp2(log_g)
    r = dr.min(radii)
    inside = (dr.exp2(log_g * (e_max / e_min)) - 1.0) * r * (e_min / e_max)
    return dr.select(g >= 1.0, (g - 1.0) * r, inside)


def _sd_isosceles(px, py, qx, qy):
    """Exact 2D isosceles triangle with apex at the origin and base from (-qx, qy) to (qx, qy)."""
    px = dr.abs(px)
    h = dr.clip((px * qx + py * qy) / (qx * qx + qy * qy), 0.0, 1.0)
    ax, ay = px - qx * h, py - qy * h
    bx, by = px - qx * dr.clip(px / qx, 0.0, 1.0), py - qy
    s = -dr.sign(qy)
    d2 = dr.minimum(ax * ax + ay * ay, bx * bx + by * by)
    side = dr.minimum(s * (px * qy - py * qx), s * (py - qy))
    return -dr.sqrt(d2) * dr.sign(side)


def sd_triangular_prism(p, half_width, height, half_depth):
    """Exact: the triangle (apex y = +height/2, base y = -height/2) extruded by ``half_depth`` along z."""
    d2 = _sd_isosceles(p.x, p.y - 0.5 * height, half_width, -height)
    return _extrude(d2, dr.abs(p.z) - half_depth)


def sd_pyramid(p, half_base, height):
    """Exact square pyramid, in units of the base width ``k = 2 half_base``.

    Below the base plane the nearest point is on the base square. Above it, Quílez's unit-base form gives the
    distance to the side faces and their edges outside; inside, the convex solid's exact depth is the smallest
    distance to a face plane, ``max(side, -y)``.
    """
    k = 2.0 * half_base
    h = height / k
    x, y, z = dr.abs(p.x) / k, p.y / k, dr.abs(p.z) / k
    below = _len2(_len2(dr.maximum(x - 0.5, 0.0), dr.maximum(z - 0.5, 0.0)), y)
    swap = z > x
    x, z = dr.select(swap, z, x) - 0.5, dr.select(swap, x, z) - 0.5
    m2 = h * h + 0.25
    qx, qy, qz = z, h * y - 0.5 * x, h * x + 0.5 * y
    s = dr.maximum(-qx, 0.0)
    t = dr.clip((qy - 0.5 * z) / (m2 + 0.25), 0.0, 1.0)
    a = m2 * (qx + s) * (qx + s) + qy * qy
    b = m2 * (qx + 0.5 * t) * (qx + 0.5 * t) + (qy - m2 * t) * (qy - m2 * t)
    d2 = dr.select(dr.minimum(qy, -qx * m2 - qy * 0.5) > 0.0, 0.0, dr.minimum(a, b))
    side = dr.sqrt((d2 + qz * qz) / m2) * dr.sign(qz)
    above = dr.select(side < 0.0, dr.maximum(side, -y), side)
    return k * dr.select(y <= 0.0, below, above)


def sd_round_cone(p, a, b, ra, rb):
    """Exact distance to the convex hull of the balls (a, ra) and (b, rb); the larger ball if one holds the other."""
    ba = b - a
    l2 = dr.maximum(dr.squared_norm(ba), _TINY)
    rr = ra - rb
    a2 = l2 - rr * rr
    il2 = 1.0 / l2
    pa = p - a
    y = dr.dot(pa, ba)
    z = y - l2
    x2 = dr.squared_norm(pa * l2 - ba * y)
    y2, z2 = y * y * l2, z * z * l2
    k = dr.sign(rr) * rr * rr * x2
    near_b = dr.sign(z) * a2 * z2 > k
    near_a = ~near_b & (dr.sign(y) * a2 * y2 < k)
    contained = a2 <= 0.0
    big_c, big_r = dr.select(ra >= rb, a, b), dr.maximum(ra, rb)
    # One square root: pick the case's argument first.
    arg = dr.select(near_b, x2 + z2, dr.select(near_a, x2 + y2, x2 * a2 * il2))
    arg = dr.select(contained, dr.squared_norm(p - big_c), arg)
    root = dr.sqrt(arg)
    d = dr.select(near_b, root * il2 - rb, dr.select(near_a, root * il2 - ra, (root + y * rr) * il2 - ra))
    return dr.select(contained, root - big_r, d)


def bezier(points, t):
    """Cubic Bézier ``Σ C(3,i) (1-t)^{3-i} t^i P_i``."""
    s = 1.0 - t
    return (
        points[0] * (s * s * s)
        + points[1] * (3.0 * s * s * t)
        + points[2] * (3.0 * s * t * t)
        + points[3] * (t * t * t)
    )


def _chord_end(points, r0, r1, j):
    """Centre ``B(j / S)`` and radius ``lerp(r0, r1, j / S)`` of chord end ``j`` (UInt32 per lane)."""
    t = Float(j) * (1.0 / STROKE_SEGMENTS)
    return bezier(points, t), dr.lerp(r0, r1, t)


def walk_chords(points, r0, r1, first, last, state, step):
    """Fold ``state = step(j, a, b, ra, rb, state)`` over chords ``first ≤ j < last`` (per lane), chord ``j``
    joining the balls ``(a, ra)`` at ``B(j / S)`` and ``(b, rb)`` at ``B((j + 1) / S)``; each end is computed once."""

    def body(j, a, ra, inner):
        b, rb = _chord_end(points, r0, r1, j + 1)
        return j + 1, b, rb, step(j, a, b, ra, rb, inner)

    j0 = dr.zeros(UInt32, dr.width(r0)) + UInt32(first)
    a0, ra0 = _chord_end(points, r0, r1, j0)
    return dr.while_loop((j0, a0, ra0, state), lambda j, *_: j < last, body)[3]


def sd_stroke(ps, points, r0, r1, first=0, last=STROKE_SEGMENTS):
    """Exact outside, bound inside: the union of round cones between consecutive samples of the curve.

    The stroke is the sphere of radius ``lerp(r0, r1, t)`` swept along the chords joining ``B(k / STROKE_SEGMENTS)``;
    each chord piece is the convex hull of its end balls, i.e. the same sweep with linear centre and radius.
    A minimum of exact distances is exact outside the union and a bound inside it. Only chords
    ``first ≤ j < last`` are visited (per lane): the evaluator narrows that range where it proves the others
    cannot be the minimum. Evaluates every point of ``ps`` (a tuple of Array3f) against each chord once.
    """

    def step(j, a, b, ra, rb, ds):
        return tuple(dr.minimum(d, sd_round_cone(p, a, b, ra, rb)) for p, d in zip(ps, ds, strict=True))

    n = dr.width(ps[0])
    return walk_chords(points, r0, r1, first, last, tuple(dr.full(Float, dr.inf, n) for _ in ps), step)


def stroke_chord_range(ps, points, r0, r1, first, last, distances, radius):
    """The smallest range of chords that holds, for each point of ``ps``, every chord whose distance can come within
    ``2 radius`` of the stroke's distance there: over a ball of that radius the others never attain the minimum.
    Returns ``(first, last)`` per point."""

    def step(j, a, b, ra, rb, bounds):
        lo, hi = list(bounds[0]), list(bounds[1])
        for i, (p, d) in enumerate(zip(ps, distances, strict=True)):
            needed = sd_round_cone(p, a, b, ra, rb) - radius <= d + radius
            lo[i] = dr.select(needed & (lo[i] > j), j, lo[i])
            hi[i] = dr.select(needed, j + 1, hi[i])
        return tuple(lo), tuple(hi)

    n = dr.width(ps[0])
    empty = (tuple(dr.full(UInt32, STROKE_SEGMENTS, n) for _ in ps), tuple(dr.zeros(UInt32, n) for _ in ps))
    return walk_chords(points, r0, r1, first, last, empty, step)


def _vec3(params, base, j):
    return Array3f(*(dr.gather(Float, params, base + j + i) for i in range(3)))


def _scalar(params, base, j):
    return dr.gather(Float, params, base + j)


def _ellipsoid(p, params, base):
    return sd_ellipsoid(p, _vec3(params, base, 0))


def _cuboid(p, params, base):
    return sd_cuboid(p, _vec3(params, base, 0), _scalar(params, base, 3))


def _cylinder(p, params, base):
    return sd_cylinder(p, *(_scalar(params, base, j) for j in range(3)))


def _cone(p, params, base):
    return sd_cone(p, *(_scalar(params, base, j) for j in range(3)))


def _torus(p, params, base):
    return sd_torus(p, *(_scalar(params, base, j) for j in range(2)))


def _biscuit(p, params, base):
    return sd_biscuit(p, *(_scalar(params, base, j) for j in range(2)))


def _markoid(p, params, base):
    return sd_markoid(p, _vec3(params, base, 0), _vec3(params, base, 3))


def _triangular_prism(p, params, base):
    return sd_triangular_prism(p, *(_scalar(params, base, j) for j in range(3)))


def _pyramid(p, params, base):
    return sd_pyramid(p, *(_scalar(params, base, j) for j in range(2)))


def _stroke_params(params, base):
    return [_vec3(params, base, 3 * i) for i in range(4)], _scalar(params, base, 12), _scalar(params, base, 13)


# Indexed by PRIMITIVE_ID: each reads its parameters from the packed buffer at ``base`` (see primitives.params).
DISTANCE_BY_ID = (
    _ellipsoid,
    _cuboid,
    _cylinder,
    _cone,
    _torus,
    _biscuit,
    _markoid,
    _triangular_prism,
    _pyramid,
)
STROKE_ID = len(DISTANCE_BY_ID)
assert [f.__name__.lstrip("_") for f in DISTANCE_BY_ID] + ["stroke"] == [
    c.model_fields["type"].default for c in PRIMITIVES
]


def primitive_distance(primitive_id, points, params, base, chords=(0, STROKE_SEGMENTS)):
    """Signed local distances of primitive ``primitive_id`` (UInt32 per lane), parameters at ``params[base:]``,
    at each local point of ``points`` (a tuple of Array3f): one dispatch for all of them. A stroke visits only
    its chords ``chords[0] ≤ j < chords[1]`` (per lane); other primitives ignore the range."""

    def target(f):
        return lambda ps, b, first, last: tuple(f(p, params, b) for p in ps)  # the buffer is captured, not passed

    def stroke(ps, b, first, last):
        return sd_stroke(ps, *_stroke_params(params, b), first, last)

    targets = [target(f) for f in DISTANCE_BY_ID] + [stroke]
    return dr.switch(primitive_id, targets, points, base, UInt32(chords[0]), UInt32(chords[1]))


def primitive_chord_range(primitive_id, points, params, base, chords, distances, radius):
    """Per point, the chord range a stroke needs within ``radius`` (local units) of it; ``chords`` unchanged for
    other primitives. See :func:`stroke_chord_range`."""

    def other(ps, b, first, last, ds, r):
        return tuple(first for _ in ps), tuple(last for _ in ps)

    def stroke(ps, b, first, last, ds, r):
        return stroke_chord_range(ps, *_stroke_params(params, b), first, last, ds, r)

    targets = [other] * len(DISTANCE_BY_ID) + [stroke]
    return dr.switch(primitive_id, targets, points, base, UInt32(chords[0]), UInt32(chords[1]), distances, radius)
