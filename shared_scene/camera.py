"""The one camera model: pixel → ray, world → pixel, thin-lens sampling. Both renderers derive from it.

Frame: ``forward = normalize(target - position)``, ``right = normalize(forward × up)``, ``true_up = right × forward``
(right-handed, y up). Pixel ``(x, y)`` is continuous over ``[0, W) × [0, H)``, rows going down; its ray direction
is ``normalize(forward + sx · right + sy · true_up)`` with ``sx = (2x/W - 1) · tan(fov_y / 2) · W/H`` and
``sy = (1 - 2y/H) · tan(fov_y / 2)``. A thin lens of radius ``a`` focused at distance ``f`` (along forward) starts the
ray at ``position + a (-u · right + v · true_up)``, ``(u, v)`` a point of the unit disk (Shirley's concentric map of
a square sample; u runs along Mitsuba's camera-space x, which points left), and aims it at the pinhole ray's point
at depth ``f``. This is Mitsuba's ``perspective`` /
``thinlens`` sensor with ``fov_axis = "y"`` and ``look_at(position, target, up)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .scene import Camera


@dataclass(frozen=True)
class CameraFrame:
    position: np.ndarray
    forward: np.ndarray
    right: np.ndarray
    up: np.ndarray
    tan_half_fov: float
    width: int
    height: int

    @classmethod
    def of(cls, camera: Camera) -> CameraFrame:
        position = np.asarray(camera.position, dtype=np.float64)
        forward = np.subtract(camera.target, position)
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, camera.up)
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        w, h = camera.resolution
        return cls(position, forward, right, up, float(np.tan(np.radians(camera.fov_y) / 2)), w, h)

    @property
    def aspect(self) -> float:
        return self.width / self.height

    def screen(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """(sx, sy): the pinhole direction is ``forward + sx right + sy up`` (unnormalised)."""
        sx = (2.0 * np.asarray(x, dtype=np.float64) / self.width - 1.0) * self.tan_half_fov * self.aspect
        sy = (1.0 - 2.0 * np.asarray(y, dtype=np.float64) / self.height) * self.tan_half_fov
        return sx, sy

    def pinhole_ray(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """(origins (N, 3), unit directions (N, 3)) through pixel positions ``x``, ``y``."""
        sx, sy = self.screen(x, y)
        d = self.forward + sx[..., None] * self.right + sy[..., None] * self.up
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        return np.broadcast_to(self.position, d.shape).copy(), d

    def thin_lens_ray(self, x, y, lens_sample, aperture_radius: float, focus_distance: float):
        """Rays through pixel positions from lens points ``concentric_disk(lens_sample)`` (N, 2) ∈ [0, 1)²."""
        sx, sy = self.screen(x, y)
        uv = aperture_radius * concentric_disk(np.asarray(lens_sample, dtype=np.float64))
        origin = self.position - uv[..., :1] * self.right + uv[..., 1:] * self.up
        focus = self.position + focus_distance * (self.forward + sx[..., None] * self.right + sy[..., None] * self.up)
        d = focus - origin
        return origin, d / np.linalg.norm(d, axis=-1, keepdims=True)

    def project(self, points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World points (N, 3) → (pixel x, pixel y, view depth along forward): the inverse of :meth:`pinhole_ray`."""
        rel = np.asarray(points, dtype=np.float64) - self.position
        depth = rel @ self.forward
        sx, sy = (rel @ self.right) / depth, (rel @ self.up) / depth
        x = (sx / (self.tan_half_fov * self.aspect) + 1.0) * 0.5 * self.width
        y = (1.0 - sy / self.tan_half_fov) * 0.5 * self.height
        return x, y, depth


def concentric_disk(u: np.ndarray) -> np.ndarray:
    """Shirley–Chiu concentric map of the unit square (N, 2) onto the unit disk, as Mitsuba's
    ``warp.square_to_uniform_disk_concentric``."""
    a, b = 2.0 * u[..., 0] - 1.0, 2.0 * u[..., 1] - 1.0
    first = np.abs(a) > np.abs(b)
    r = np.where(first, a, b)
    with np.errstate(divide="ignore", invalid="ignore"):
        phi = np.where(first, np.pi / 4 * b / a, np.pi / 2 - np.pi / 4 * a / b)
    phi = np.where((a == 0) & (b == 0), 0.0, phi)
    return np.stack([r * np.cos(phi), r * np.sin(phi)], -1)
