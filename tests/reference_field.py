"""An independent float64 numpy reference of the SDF field, written from the geometry, not from sdf.py.

Three layers, each usable on its own:

* ``inside(edit, p)``: membership of local points in the primitive, straight from the geometric definition in
  the :mod:`shared_scene.primitives` docstring (a cone is ``|y| <= h`` and ``rho <= lerp(r_b, r_t, (y+h)/2h)``,
  a rounded box is "distance to the inner box <= rounding", a stroke is a union of balls ...).
* ``SurfaceCloud``: a brute-force sampler that needs nothing but ``inside``. It casts axis-aligned lines through
  the padded local bounding box on a square lattice of spacing ``h`` (three families, one per axis), samples
  each line every ``h_line``, bisects every sign change of the membership to 1e-9 and keeps the crossing. Every
  cloud point lies on the surface (within 1e-9), so ``min |q - s|`` over the cloud is never *below* the true
  distance (up to 1e-9), and it exceeds it by at most the cloud's covering radius, ``<= sqrt(3/2) h`` on a
  smooth patch (the best-aligned line family meets the patch at least every ``h`` in projection, at a slope
  below sqrt(2)). Creases thinner than the lattice (a cone apex, a prism ridge) are missed by the crossings, so
  the cloud also holds points every ``h`` along the primitive's sharp edges (:func:`sharp_features`; they are on
  the surface by definition). :data:`COVER` is the stated factor.
* ``local_distance(edit, p)`` closed forms and :func:`reference_fold`, the field contract of
  :mod:`shared_scene.field` (smin, smax, blend weights, transform) on top of them. The exact primitives are
  computed generically: solids of revolution as a 2D distance to the meridian polygon (min over its boundary
  segments, sign from membership), prism and pyramid as convex polyhedra (outside: min over the face
  triangles; inside: the largest face-plane distance), the stroke as ``min_t |p - c(t)| - r(t)`` over its
  chords (the distance to a union of balls, minimised in closed form). The two bound primitives use the bound
  formulas documented in primitives.py / sdf.py, since there the formula *is* the contract.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np

STROKE_SEGMENTS = 16  # the chord count the stroke is defined with (primitives.Stroke, sdf.STROKE_SEGMENTS)
COVER = 1.5  # brute-force covering radius, in units of the lattice spacing h (>= sqrt(3/2) ~ 1.22, edges)


def f32(x):
    """Round to float32 and back: the device sees every parameter and coordinate in float32."""
    return np.asarray(x, dtype=np.float32).astype(np.float64)


# --------------------------------------------------------------------------------------------------------------
# small geometry helpers
# --------------------------------------------------------------------------------------------------------------


def quaternion_matrix(q) -> np.ndarray:
    """Rotation of the (normalised) quaternion (w, x, y, z) via its axis-angle form (Rodrigues)."""
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q)
    w, v = q[0], q[1:]
    s = np.linalg.norm(v)
    if s < 1e-300:
        return np.eye(3)
    k = v / s
    theta = 2.0 * np.arctan2(s, w)
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) * np.cos(theta) + np.sin(theta) * kx + (1.0 - np.cos(theta)) * np.outer(k, k)


def _seg2(px, py, ax, ay, bx, by):
    """Distance from 2D points to the segment a-b."""
    ux, uy = bx - ax, by - ay
    l2 = ux * ux + uy * uy
    t = np.clip(((px - ax) * ux + (py - ay) * uy) / l2, 0.0, 1.0) if l2 > 0 else 0.0
    return np.hypot(px - ax - t * ux, py - ay - t * uy)


def _seg3(p, a, b):
    """Distance from 3D points (N, 3) to the segment a-b."""
    u = b - a
    l2 = u @ u
    t = np.clip((p - a) @ u / l2, 0.0, 1.0) if l2 > 0 else np.zeros(len(p))
    return np.linalg.norm(p - a - t[:, None] * u, axis=1)


def point_triangle_distance(p, a, b, c):
    """Unsigned distance from points (N, 3) to the solid triangle abc."""
    n = np.cross(b - a, c - a)
    n = n / np.linalg.norm(n)
    h = (p - a) @ n
    proj = p - h[:, None] * n
    inside = np.ones(len(p), bool)
    for u, v in ((a, b), (b, c), (c, a)):
        inside &= np.cross(v - u, proj - u) @ n >= 0.0
    edges = np.minimum(np.minimum(_seg3(p, a, b), _seg3(p, b, c)), _seg3(p, c, a))
    return np.where(inside, np.abs(h), edges)


@dataclass(frozen=True)
class ConvexPolyhedron:
    """A convex solid given by its vertices and its faces (vertex index loops, counter-clockwise seen from outside)."""

    vertices: np.ndarray
    faces: tuple[tuple[int, ...], ...]

    def signed_distance(self, p):
        v = self.vertices
        centroid = v.mean(axis=0)
        plane = np.full(len(p), -np.inf)
        outside = np.full(len(p), np.inf)
        for f in self.faces:
            a = v[f[0]]
            n = np.cross(v[f[1]] - a, v[f[2]] - a)
            n = n / np.linalg.norm(n)
            if (centroid - a) @ n > 0:  # orientation does not matter to the caller
                n = -n
            plane = np.maximum(plane, (p - a) @ n)
            for i in range(1, len(f) - 1):  # fan triangulation
                outside = np.minimum(outside, point_triangle_distance(p, a, v[f[i]], v[f[i + 1]]))
        return np.where(plane <= 0.0, plane, outside)


def _meridian(p):
    """(rho, y) of local points for solids of revolution about y."""
    return np.hypot(p[:, 0], p[:, 2]), p[:, 1]


def _rect_sd(x, y, x0, x1, y0, y1):
    """Signed distance to the 2D rectangle [x0, x1] x [y0, y1] (possibly of zero width or height)."""
    dx = np.maximum(np.maximum(x0 - x, x - x1), 0.0)
    dy = np.maximum(np.maximum(y0 - y, y - y1), 0.0)
    inner = np.maximum(np.maximum(x0 - x, x - x1), np.maximum(y0 - y, y - y1))  # <= 0 iff inside
    return np.where((dx > 0) | (dy > 0), np.hypot(dx, dy), np.minimum(inner, 0.0))


def bernstein_bezier(points, t):
    """Cubic Bézier from the Bernstein basis: sum_i C(3, i) (1 - t)^(3 - i) t^i P_i; t (K,) -> (K, 3)."""
    points = np.asarray(points, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)[:, None]
    return sum(comb(3, i) * (1.0 - t) ** (3 - i) * t**i * points[i] for i in range(4))


def stroke_chords(points, r0, r1):
    """Chord end centres (17, 3) and radii (17,): B(k/16) with radius lerp(r0, r1, k/16)."""
    t = np.arange(STROKE_SEGMENTS + 1) / STROKE_SEGMENTS
    return bernstein_bezier(points, t), r0 + (r1 - r0) * t


def ball_sweep_excess(p, c0, c1, r0, r1):
    """``min over u in [0, 1] of |p - lerp(c0, c1, u)| - lerp(r0, r1, u)``: the signed distance to the sweep.

    f(u) is convex (a norm of an affine map minus a linear term), so the minimum is at the clamped stationary
    point or at an end. With L = |c1 - c0|, a the axial and rho the radial coordinate of p, k = (r1 - r0) / L,
    the stationary point of sqrt((s - a)^2 + rho^2) - k s is s = a + k rho / sqrt(1 - k^2) (exists iff |k| < 1).
    Outside the union of balls this is the Euclidean distance to it (distance to a union of balls is the min of
    |p - c| - r); inside it is minus the radius of the largest ball of the family around p, which is the inside
    distance of a convex hull of two balls.
    """
    d = c1 - c0
    length = np.linalg.norm(d)
    ends = np.minimum(np.linalg.norm(p - c0, axis=1) - r0, np.linalg.norm(p - c1, axis=1) - r1)
    if length < 1e-300:
        return np.linalg.norm(p - c0, axis=1) - max(r0, r1)
    axis = d / length
    a = (p - c0) @ axis
    rho = np.linalg.norm(p - c0 - a[:, None] * axis, axis=1)
    k = (r1 - r0) / length
    if abs(k) >= 1.0:
        return ends
    s = np.clip(a + k * rho / np.sqrt(1.0 - k * k), 0.0, length)
    u = s / length
    mid = np.linalg.norm(p - c0 - s[:, None] * axis, axis=1) - (r0 + (r1 - r0) * u)
    return np.minimum(ends, mid)


# --------------------------------------------------------------------------------------------------------------
# per-primitive membership (from the geometric definitions) and closed-form distances
# --------------------------------------------------------------------------------------------------------------


def shape(edit) -> dict:
    """The edit's shape parameters rounded to float32, as arrays."""
    return {n: f32(getattr(edit, n)) for n in type(edit).shape_fields()}


def inside(edit, p) -> np.ndarray:
    """Membership of local points (N, 3) in the closed primitive, from the geometric definition."""
    s, x, y, z = shape(edit), p[:, 0], p[:, 1], p[:, 2]
    name = edit.type
    if name == "ellipsoid":
        return np.sum((p / s["radii"]) ** 2, axis=1) <= 1.0
    if name == "cuboid":
        inner, r = s["half_extents"] - s["rounding"], s["rounding"]
        return np.linalg.norm(np.maximum(np.abs(p) - inner, 0.0), axis=1) <= r
    if name == "cylinder":
        rho, r = np.hypot(x, z), s["rounding"]
        ex, ey = np.maximum(rho - (s["radius"] - r), 0.0), np.maximum(np.abs(y) - (s["half_height"] - r), 0.0)
        return ex * ex + ey * ey <= r * r
    if name == "cone":
        h, rb, rt = s["half_height"], s["radius_bottom"], s["radius_top"]
        return (np.abs(y) <= h) & (np.hypot(x, z) <= rb + (rt - rb) * (y + h) / (2.0 * h))
    if name == "torus":
        return (np.hypot(x, z) - s["major_radius"]) ** 2 + y * y <= s["minor_radius"] ** 2
    if name == "biscuit":
        t = s["half_thickness"]
        ex = np.maximum(np.hypot(x, z) - (s["radius"] - t), 0.0)
        return ex * ex + y * y <= t * t
    if name == "markoid":
        return np.sum(np.abs(p / s["radii"]) ** s["powers"], axis=1) <= 1.0
    if name == "triangular_prism":
        hw, hh, hd = s["half_width"], 0.5 * s["height"], s["half_depth"]
        return (np.abs(z) <= hd) & (y >= -hh) & (y <= hh) & (np.abs(x) <= hw * (hh - y) / s["height"])
    if name == "pyramid":
        b, h = s["half_base"], s["height"]
        return (y >= 0.0) & (y <= h) & (np.maximum(np.abs(x), np.abs(z)) <= b * (1.0 - y / h))
    if name == "stroke":
        return stroke_excess(s, p, membership=True) <= 0.0
    raise ValueError(name)


def stroke_excess(s, p, membership: bool = False):
    """min over the 16 chords and t of |p - c(t)| - r(t): <= 0 exactly on the union of balls.

    With ``membership`` only the sign is wanted: chords whose padded box misses a point are skipped (their
    excess there is positive), and such points keep +inf.
    """
    c, r = stroke_chords(s["points"], s["radii"][0], s["radii"][1])
    out = np.full(len(p), np.inf)
    cols = [np.ascontiguousarray(p[:, i]) for i in range(3)] if membership else None
    for k in range(STROKE_SEGMENTS):
        if membership:
            m = max(r[k], r[k + 1])
            lo, hi = np.minimum(c[k], c[k + 1]) - m, np.maximum(c[k], c[k + 1]) + m
            idx = np.nonzero((cols[0] >= lo[0]) & (cols[0] <= hi[0]))[0]
            for i in (1, 2):
                v = cols[i][idx]
                idx = idx[(v >= lo[i]) & (v <= hi[i])]
            out[idx] = np.minimum(out[idx], ball_sweep_excess(p[idx], c[k], c[k + 1], r[k], r[k + 1]))
        else:
            out = np.minimum(out, ball_sweep_excess(p, c[k], c[k + 1], r[k], r[k + 1]))
    return out


def _prism(s) -> ConvexPolyhedron:
    hw, hh, hd = s["half_width"], 0.5 * s["height"], s["half_depth"]
    tri = [(-hw, -hh), (hw, -hh), (0.0, hh)]
    v = np.array([(x, y, zz) for zz in (-hd, hd) for x, y in tri])
    return ConvexPolyhedron(v, ((0, 1, 2), (3, 4, 5), (0, 1, 4, 3), (1, 2, 5, 4), (2, 0, 3, 5)))


def _pyramid(s) -> ConvexPolyhedron:
    b, h = s["half_base"], s["height"]
    v = np.array([(-b, 0, -b), (b, 0, -b), (b, 0, b), (-b, 0, b), (0, h, 0)], dtype=np.float64)
    return ConvexPolyhedron(v, ((0, 1, 2, 3), (0, 1, 4), (1, 2, 4), (2, 3, 4), (3, 0, 4)))


def local_distance(edit, p) -> np.ndarray:
    """Closed-form local signed distance of the primitive (exact ones exact, bound ones the documented bound)."""
    s, x, y, z = shape(edit), p[:, 0], p[:, 1], p[:, 2]
    name = edit.type
    if name == "ellipsoid":  # documented bound (|p / radii| - 1) min(radii); exact for a sphere
        return (np.linalg.norm(p / s["radii"], axis=1) - 1.0) * np.min(s["radii"])
    if name == "cuboid":
        e, r = s["half_extents"] - s["rounding"], s["rounding"]
        outside = np.linalg.norm(p - np.clip(p, -e, e), axis=1)
        depth = np.min(e - np.abs(p), axis=1)
        return np.where(outside > 0, outside, -depth) - r
    if name == "cylinder":
        rho, r = np.hypot(x, z), s["rounding"]
        a, b = s["radius"] - r, s["half_height"] - r
        return _rect_sd(rho, y, -a, a, -b, b) - r
    if name == "cone":
        rho, h, rb, rt = np.hypot(x, z), s["half_height"], s["radius_bottom"], s["radius_top"]
        corners = ((0.0, -h), (rb, -h), (rt, h), (0.0, h))  # the meridian boundary, axis excluded
        d = np.min([_seg2(rho, y, *corners[i], *corners[i + 1]) for i in range(3)], axis=0)
        return np.where(inside(edit, p), -d, d)
    if name == "torus":
        return np.hypot(np.hypot(x, z) - s["major_radius"], y) - s["minor_radius"]
    if name == "biscuit":
        t = s["half_thickness"]
        return _seg2(np.hypot(x, z), y, 0.0, 0.0, s["radius"] - t, 0.0) - t
    if name == "markoid":  # documented bound (sdf.sd_markoid)
        e, r = s["powers"], np.min(s["radii"])
        big, small = np.max(e), np.min(e)
        hsum = np.sum(np.abs(p / s["radii"]) ** e, axis=1)
        return np.where(hsum >= 1.0, (hsum ** (1.0 / big) - 1.0) * r, (hsum ** (1.0 / small) - 1.0) * r * small / big)
    if name == "triangular_prism":
        return _prism(s).signed_distance(p)
    if name == "pyramid":
        return _pyramid(s).signed_distance(p)
    if name == "stroke":
        return stroke_excess(s, p)
    raise ValueError(name)


def local_box(edit, pad: float = 0.0):
    """A local box containing the primitive (computed here, not taken from ``local_bounds``)."""
    s = shape(edit)
    name = edit.type
    if name in ("ellipsoid", "markoid"):
        hi = s["radii"]
    elif name == "cuboid":
        hi = s["half_extents"]
    elif name == "cylinder":
        hi = np.array([s["radius"], s["half_height"], s["radius"]])
    elif name == "cone":
        r = max(s["radius_bottom"], s["radius_top"])
        hi = np.array([r, s["half_height"], r])
    elif name == "torus":
        r = s["major_radius"] + s["minor_radius"]
        hi = np.array([r, s["minor_radius"], r])
    elif name == "biscuit":
        hi = np.array([s["radius"], s["half_thickness"], s["radius"]])
    elif name == "triangular_prism":
        hi = np.array([s["half_width"], 0.5 * s["height"], s["half_depth"]])
    elif name == "pyramid":
        b = s["half_base"]
        return np.array([-b, 0.0, -b]) - pad, np.array([b, s["height"], b]) + pad
    elif name == "stroke":
        c, r = stroke_chords(s["points"], *s["radii"])
        m = max(s["radii"])
        return c.min(axis=0) - m - pad, c.max(axis=0) + m + pad
    else:
        raise ValueError(name)
    return -hi - pad, hi + pad


# --------------------------------------------------------------------------------------------------------------
# brute-force closest-point sampling
# --------------------------------------------------------------------------------------------------------------


def _polyline_points(segments, h):
    out = []
    for a, b in segments:
        a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
        n = max(int(np.ceil(np.linalg.norm(b - a) / h)), 1)
        out.append(a + np.linspace(0.0, 1.0, n + 1)[:, None] * (b - a))
    return np.concatenate(out) if out else np.zeros((0, 3))


def _circle(radius, y, h):
    n = max(int(np.ceil(2 * np.pi * radius / h)), 1)
    a = np.arange(n) * (2 * np.pi / n)
    return np.stack([radius * np.cos(a), np.full(n, y), radius * np.sin(a)], -1)


def sharp_features(edit, h) -> np.ndarray:
    """Points every ``h`` along the sharp edges and apices of the primitive (part of its surface by definition).

    Line crossings miss features thinner than the lattice (a cone apex, a prism ridge), so the covering radius
    of the crossings alone is only valid on smooth patches; these points restore it at the creases.
    """
    s = shape(edit)
    name = edit.type
    if name == "cuboid" and s["rounding"] == 0:
        hx, hy, hz = s["half_extents"]
        corners = [np.array([sx * hx, sy * hy, sz * hz]) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
        edges = [(a, b) for i, a in enumerate(corners) for b in corners[i + 1 :] if np.sum(a != b) == 1]
        return _polyline_points(edges, h)
    if name == "cylinder" and s["rounding"] == 0:
        return np.concatenate([_circle(s["radius"], y, h) for y in (-s["half_height"], s["half_height"])])
    if name == "cone":
        hh = s["half_height"]
        pts = [
            _circle(r, y, h) if r > 0 else np.array([[0.0, y, 0.0]])
            for r, y in ((s["radius_bottom"], -hh), (s["radius_top"], hh))
        ]
        return np.concatenate(pts)
    if name in ("triangular_prism", "pyramid"):
        poly = _prism(s) if name == "triangular_prism" else _pyramid(s)
        edges = set()
        for f in poly.faces:
            for i in range(len(f)):
                edges.add(tuple(sorted((f[i], f[(i + 1) % len(f)]))))
        return _polyline_points([(poly.vertices[i], poly.vertices[j]) for i, j in sorted(edges)], h)
    return np.zeros((0, 3))


class SurfaceCloud:
    """Surface points of a primitive found by bisecting membership changes along three lattices of lines.

    ``h`` is the lattice spacing across the lines (it sets the covering radius, see the module docstring) and
    ``h_line`` the sampling step along them (it must be below the thinnest feature so no crossing is missed on
    the best-aligned family).
    """

    def __init__(self, edit, h: float, h_line: float | None = None, tol: float = 1e-9):
        self.edit, self.h = edit, h
        h_line = 3.0 * h if h_line is None else h_line
        lo, hi = local_box(edit, pad=2.0 * h)
        self.center = 0.5 * (lo + hi)
        pieces = []
        for axis in range(3):
            u, v = [a for a in range(3) if a != axis]
            # an irrational offset keeps lattice lines off faces, edges and apices placed on round numbers
            gu = np.arange(lo[u] + 0.3819660 * h, hi[u], h)
            gv = np.arange(lo[v] + 0.6180339 * h, hi[v], h)
            gl = np.linspace(lo[axis], hi[axis], max(int(np.ceil((hi[axis] - lo[axis]) / h_line)) + 1, 3))
            for chunk in np.array_split(gu, max(1, len(gu) * len(gv) * len(gl) // 2_000_000 + 1)):
                U, V = np.meshgrid(chunk, gv, indexing="ij")
                U, V = U.ravel(), V.ravel()
                pts = np.empty((len(U), len(gl), 3))
                pts[..., u], pts[..., v], pts[..., axis] = U[:, None], V[:, None], gl[None, :]
                mem = inside(edit, pts.reshape(-1, 3)).reshape(len(U), len(gl))
                li, lk = np.nonzero(mem[:, :-1] != mem[:, 1:])
                if not len(li):
                    continue
                a = pts[li, lk].copy()
                b = pts[li, lk + 1].copy()
                ina = mem[li, lk]
                steps = int(np.ceil(np.log2((gl[1] - gl[0]) / tol)))
                for _ in range(steps):
                    m = 0.5 * (a + b)
                    same = inside(edit, m) == ina
                    a[same] = m[same]
                    b[~same] = m[~same]
                pieces.append(0.5 * (a + b))
        pieces.append(sharp_features(edit, h))
        self.points = np.concatenate(pieces) - self.center  # centred: keeps the dot-product expansion accurate
        self._sq = np.sum(self.points**2, axis=1)

    def __len__(self):
        return len(self.points)

    def unsigned(self, q, chunk: int = 40_000) -> np.ndarray:
        """min |q - s| over the cloud (q local, (N, 3)): never below the true distance (up to 1e-9)."""
        q = np.asarray(q, dtype=np.float64) - self.center
        qq = np.sum(q * q, axis=1)
        best = np.full(len(q), np.inf)
        arg = np.zeros(len(q), dtype=np.int64)
        for i in range(0, len(self.points), chunk):
            s = self.points[i : i + chunk]
            d2 = qq[:, None] - 2.0 * q @ s.T + self._sq[None, i : i + chunk]
            j = np.argmin(d2, axis=1)
            v = d2[np.arange(len(q)), j]
            better = v < best
            best[better], arg[better] = v[better], i + j[better]
        # the expansion picks the nearest point; its distance is then recomputed without cancellation
        return np.linalg.norm(q - self.points[arg], axis=1)

    def signed(self, q) -> np.ndarray:
        """Brute-force signed distance: the cloud distance, negative where ``inside``."""
        d = self.unsigned(q)
        return np.where(inside(self.edit, np.asarray(q, dtype=np.float64)), -d, d)

    @property
    def resolution(self) -> float:
        """The stated bound on (cloud distance - true distance): COVER * h."""
        return COVER * self.h


# --------------------------------------------------------------------------------------------------------------
# the field contract (shared_scene.field module docstring)
# --------------------------------------------------------------------------------------------------------------


def ref_smin(a, b, r):
    """min(a, b) - max(r - |a - b|, 0)^2 / (4 r); the plain min where r = 0."""
    a, b, r = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (a, b, r)))
    with np.errstate(invalid="ignore"):
        e = np.maximum(r - np.abs(a - b), 0.0)
    e = np.where(np.isnan(e), 0.0, e)  # |inf - inf| cannot happen in the fold; guard anyway
    corr = np.divide(e * e, 4.0 * r, out=np.zeros_like(e), where=r > 0)
    return np.minimum(a, b) - corr


def ref_smax(a, b, r):
    """max(a, b) + max(r - |a - b|, 0)^2 / (4 r)."""
    return -ref_smin(-np.asarray(a, dtype=np.float64), -np.asarray(b, dtype=np.float64), r)


def ref_blend_weight(a, b, r):
    """clamp(0.5 + 0.5 (a - b) / r, 0, 1); a step (1 where b < a) at r = 0."""
    a, b, r = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (a, b, r)))
    with np.errstate(invalid="ignore", divide="ignore"):
        soft = np.clip(0.5 + 0.5 * np.divide(a - b, r, out=np.zeros_like(a), where=r > 0), 0.0, 1.0)
    soft = np.where(np.isinf(a) & (r > 0), np.where(a > 0, 1.0, 0.0), soft)
    return np.where(r > 0, soft, np.where(b < a, 1.0, 0.0))


def world_distance(edit, points) -> np.ndarray:
    """d_world = s · d_local(R^T (p - t) / s), with float32-rounded transform."""
    rot = quaternion_matrix(edit.rotation)
    t, s = f32(edit.translation), float(f32(edit.scale))
    local = (np.asarray(points, dtype=np.float64) - t) @ rot / s  # rows: R^T (p - t)
    return s * local_distance(edit, local)


def reference_fold(edits, points, step_margin: float = 1e-4):
    """The field contract in float64: (distance, albedo, roughness, colour_ambiguous).

    ``colour_ambiguous`` marks points where a hard (r = 0) step weight is within ``step_margin`` of flipping:
    there the float32 device may legitimately take the other branch, so colour is not comparable.
    """
    points = np.asarray(points, dtype=np.float64)
    n = len(points)
    acc = np.full(n, np.inf)
    albedo, rough = np.zeros((n, 3)), np.zeros(n)
    ambiguous = np.zeros(n, bool)
    for e in edits:
        d = world_distance(e, points)
        r = float(f32(e.blend))
        if e.op == "add":
            w = ref_blend_weight(acc, d, r)
            if r == 0:
                ambiguous |= np.abs(acc - d) < step_margin
            acc = ref_smin(acc, d, r)
        elif e.op == "subtract":
            w = np.zeros(n)
            acc = ref_smax(acc, -d, r)
        elif e.op == "paint":
            w = ref_blend_weight(0.0, d, r)
            if r == 0:
                ambiguous |= np.abs(d) < step_margin
        else:
            raise ValueError(e.op)
        albedo = albedo + (f32(e.albedo) - albedo) * w[:, None]
        rough = rough + (float(f32(e.roughness)) - rough) * w
    return acc, albedo, rough, ambiguous
