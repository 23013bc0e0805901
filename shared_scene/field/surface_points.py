"""One point per dual voxel the surface crosses, on the voxel's trilinear surface: the realtime point clouds'
(:mod:`realtime.points`) and a loose model's seeds' (:mod:`shared_scene.splat_seeds`).

A point starts at the mean of its voxel's edge crossings (surface nets, :func:`.dual_grid.crossing_mean`) and takes
:data:`NEWTON_STEPS` Newton steps ``p ← p - f ∇f / |∇f|²`` on the voxel's trilinear interpolant ``f``, clamped to
the voxel. A point the clamp holds on a face of the voxel off the surface (``|f| > ON_SURFACE · h``: where the zero
set leaves the voxel along the gradient, a few points in a thousand) is found instead by :data:`BISECTIONS` halvings
of the segment to the corner of the other sign, which lies in the voxel. So every point lies on the interpolated
surface (exact for a plane, about ``h² f''/8`` off the true one: 0.13 h on a tube one voxel thick). Its normal is
``∇f / |∇f|`` there (outward: the field grows outside), and its albedo and roughness are the trilinear blend of the
corners' materials.
"""

from __future__ import annotations

import drjit as dr

from ..backend import array_module
from .dual_grid import CORNERS, corner_indices, crossing_mean, local_voxel, trilinear
from .sparse import BLOCK, SparseField, unpack_material

_m = array_module()
Float, UInt32, Array3f = _m.Float, _m.UInt32, _m.Array3f

NEWTON_STEPS = 3
ON_SURFACE = 1e-5  # |f| / h below which a point is on the interpolated surface
BISECTIONS = 24  # halvings of a stuck point's segment: 6e-8 of it


def _bisected(d, u):
    """Zeros of the trilinear interpolants of corner values ``d`` on the segments from ``u`` to the corner whose value
    has the other sign and the largest magnitude (the segment lies in the voxel, its ends of opposite signs):
    :data:`BISECTIONS` halvings."""
    f, _ = trilinear(d, u)
    far, best = dr.zeros(Array3f, dr.width(u)), dr.zeros(Float, dr.width(u))
    for value, corner in zip(d, CORNERS, strict=True):
        other = -dr.sign(f) * value
        far = dr.select(other > best, Array3f(*(float(c) for c in corner)), far)
        best = dr.maximum(best, other)
    near = Array3f(u)
    for _ in range(BISECTIONS):
        mid = 0.5 * (near + far)
        same = dr.sign(trilinear(d, mid)[0]) == dr.sign(f)
        near, far = dr.select(same, mid, near), dr.select(same, far, mid)
    return 0.5 * (near + far)


def surface_points(field: SparseField, b, c):
    """(position, unit normal, albedo, roughness, node) of the points of dual voxels (b, c) on the surface (module
    docstring), Dr.Jit arrays; ``node`` (Array3u) the voxel's lower corner."""
    index = corner_indices(field, b, c)
    d = [dr.gather(Float, field.distance, i) for i in index]
    u = crossing_mean(d)
    for _ in range(NEWTON_STEPS):
        f, g = trilinear(d, u)
        u = dr.clip(u - g * (f / dr.maximum(dr.squared_norm(g), 1e-20)), 0.0, 1.0)
    f, _ = trilinear(d, u)
    stuck = dr.compress(dr.abs(f) > dr.opaque(Float, ON_SURFACE * field.voxel_size))
    if dr.width(stuck):
        dr.scatter(u, _bisected([dr.gather(Float, c, stuck) for c in d], dr.gather(Array3f, u, stuck)), stuck)
    _, g = trilinear(d, u)
    albedo, roughness = Array3f(0.0), Float(0.0)
    for i, (cx, cy, cz) in enumerate(CORNERS):
        w = (u.x if cx else 1.0 - u.x) * (u.y if cy else 1.0 - u.y) * (u.z if cz else 1.0 - u.z)
        a, r = unpack_material(dr.gather(UInt32, field.material, index[i]))
        albedo += w * a
        roughness += w * r
    node = dr.gather(_m.Array3u, field.block, b) * BLOCK + _m.Array3u(*local_voxel(c))
    origin = Array3f(*(dr.opaque(Float, float(v)) for v in field.origin))  # an animated model's moves
    position = origin + (Array3f(node) + u) * field.voxel_size
    return position, dr.normalize(g), albedo, roughness, node
