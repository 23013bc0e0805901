"""A shadow map and its lookup: a depth image seen from a light through one of two projections.

A map's view has an origin o and orthonormal axes (f forward, r right, u up), R texels a side. For a world point p,
``q = p − o``:

- perspective (``kind`` 0; a spot's map, a sun cascade): ``den = q·f``, depth ``d = q·f``;
- paraboloid (``kind`` 1; one half of a point light's dual paraboloid, Brabec et al. 2002): ``den = |q| + q·f``,
  depth ``d = |q|``;

and the texel coordinates are ``x = (q·r / (s den) + 1) R / 2``, ``y = (1 − q·u / (s den)) R / 2`` with ``s`` the
tangent of the half field of view (1 for a paraboloid, whose hemisphere q·f ≥ 0 fills the unit disc). Only points
with ``q·f > 0`` fall in the map. One texel spans ``t = 2 s den / R`` world units across at p: at view depth z for
a perspective map, and ``(1 + cos θ)`` times the texel angle 2/R at distance |q| for a paraboloid.

Lookup of p with normal n: p is lit when ``d ≤ D[⌊y⌋, ⌊x⌋] + b`` with the slope-scaled bias
``b = bias · t · (1 + σ)``, σ the depth the surface's tangent plane gains over a texel, in texel sizes:
``σ = (|n·r| + |n·u|) d / |n·q|`` for a perspective map (a texel across and a texel up), ``σ = |n × q| / |n·q|``
(the tangent of the incidence angle) for a paraboloid's radial depth, with |n·q| held at ≥ 0.05 |q| (grazing).
Points outside the map are lit (outside a spot's cone, where it gives nothing anyway; a cascade's or a
paraboloid's caller picks a map that holds the point).
Stochastic PCF moves each lookup by per-pixel texel offsets (:func:`pcf_taps`).
"""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.camera import CameraFrame
from shared_scene.field import device_array
from shared_scene.scene import Camera

from ..sampling import run_keys, uniform

_m = array_module()
Float, UInt32, Int32, Array3f = _m.Float, _m.UInt32, _m.Int32, _m.Array3f

MIN_FACING = 0.05  # |cos| between a normal and the way to the light below which the slope is held (grazing surfaces)
PERSPECTIVE, PARABOLOID = 0, 1


@dataclass(frozen=True)
class MapView:
    """Where a map looks from and how it projects (module docstring)."""

    origin: np.ndarray
    forward: np.ndarray
    right: np.ndarray
    up: np.ndarray
    tan_half: float  # s: 1 for a paraboloid
    kind: int  # PERSPECTIVE or PARABOLOID
    resolution: int

    @classmethod
    def of_camera(cls, camera: Camera) -> MapView:
        """The perspective view of a square camera."""
        frame = CameraFrame.of(camera)
        return cls(frame.position, frame.forward, frame.right, frame.up, frame.tan_half_fov, PERSPECTIVE,
                   camera.resolution[0])  # fmt: skip

    @classmethod
    def paraboloid(cls, origin, forward, up, resolution: int) -> MapView:
        """The paraboloid over the hemisphere around ``forward`` (``up`` is made orthogonal to it)."""
        f = np.asarray(forward, dtype=np.float64) / np.linalg.norm(forward)
        u = np.asarray(up, dtype=np.float64) - (np.asarray(up) @ f) * f
        u /= np.linalg.norm(u)
        return cls(np.asarray(origin, dtype=np.float64), f, np.cross(f, u), u, 1.0, PARABOLOID, resolution)

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, y, depth) of world points (N, 3) in texels (module docstring); depth ≤ 0 behind the map."""
        q = np.asarray(points, dtype=np.float64) - self.origin
        along = q @ self.forward
        dist = np.linalg.norm(q, axis=-1)
        den = along + dist if self.kind == PARABOLOID else along
        x = (q @ self.right / (self.tan_half * den) + 1.0) * (0.5 * self.resolution)
        y = (1.0 - q @ self.up / (self.tan_half * den)) * (0.5 * self.resolution)
        return x, y, np.where(along > 0, dist if self.kind == PARABOLOID else along, -1.0)


def view_table(views: list[MapView]) -> dict:
    """The views' numbers as device arrays, one entry per view, under the names :func:`locate` reads: gathered by
    each point's map index, one compiled lookup serves any views."""

    def column(get):
        return device_array([get(v) for v in views])

    table = {
        key: Array3f(*(column(lambda v, key=key, c=c: getattr(v, key)[c]) for c in range(3)))
        for key in ("origin", "forward", "right", "up")
    }
    table["tan_half"] = column(lambda v: v.tan_half)
    table["radial"] = column(lambda v: float(v.kind == PARABOLOID))
    return table


def locate(view: dict, resolution: int, p):
    """(x, y, depth, den, in front) of device points p in their maps (module docstring), ``view`` the maps'
    numbers per point (:func:`view_table`, gathered)."""
    q = p - view["origin"]
    along = dr.dot(q, view["forward"])
    dist = dr.norm(q)
    radial = view["radial"]
    den = along + radial * dist
    scale = view["tan_half"] * den
    x = (dr.dot(q, view["right"]) / scale + 1.0) * (0.5 * resolution)
    y = (1.0 - dr.dot(q, view["up"]) / scale) * (0.5 * resolution)
    return x, y, dr.lerp(along, dist, radial), den, along > 0


@dataclass(frozen=True)
class ShadowMap:
    """A map's view and its depths: texel (x, y) of the map is ``atlas[offset + y R + x]`` (∞ where nothing is
    drawn), so many maps can share one device array."""

    view: MapView
    atlas: object  # Float
    offset: int = 0

    @property
    def depth(self) -> np.ndarray:
        """The map's (R, R) depths."""
        r = self.view.resolution
        return self.atlas.numpy()[self.offset : self.offset + r * r].astype(np.float64).reshape(r, r)


def compare(view: dict, atlas, offset, r: int, p, n, bias_texels: float, taps=None):
    """1 where device points p with normals n see the light in their map, 0 where it holds something nearer, as a
    lazy Float (module docstring). The maps are given per point by their ``view`` numbers (:func:`view_table`,
    gathered) and the ``offset`` of their texels in ``atlas``, all R texels a side;
    ``taps``: per point (dx, dy) texel offsets of the lookup."""
    x, y, depth, den, front = locate(view, r, p)
    if taps is not None:
        x, y = x + taps[0], y + taps[1]
    ix, iy = Int32(dr.floor(x)), Int32(dr.floor(y))
    inside = front & (ix >= 0) & (ix < r) & (iy >= 0) & (iy < r)
    nearest = dr.gather(Float, atlas, offset + UInt32(dr.select(inside, iy * r + ix, 0)), inside)
    q = p - view["origin"]
    facing = dr.maximum(dr.abs(dr.dot(q, n)), MIN_FACING * dr.norm(q))
    planar = (dr.abs(dr.dot(n, view["right"])) + dr.abs(dr.dot(n, view["up"]))) * depth
    slope = dr.lerp(planar, dr.norm(dr.cross(n, q)), view["radial"]) / facing
    bias = bias_texels * (2.0 * view["tan_half"] * den / r) * (1.0 + slope)
    return dr.select(~inside | (depth <= nearest + bias), 1.0, 0.0)


def pcf_taps(radius: float, seed: int, frame: int, light: int, pixel):
    """Stochastic PCF: per pixel, one tap offset uniformly in [−radius, radius]² texels, drawn anew for each seed,
    frame and light (TAA averages the taps into a filtered edge); None without PCF (radius 0)."""
    if radius <= 0.0:
        return None
    keys = run_keys(seed, frame)
    u, v = (uniform(*keys, light, axis, pixel) for axis in (0x7063_6678, 0x7063_6679))
    return (2.0 * u - 1.0) * radius, (2.0 * v - 1.0) * radius
