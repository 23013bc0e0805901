"""The gradient sky, defined once for both renderers: ``ground`` below the horizon, ``lerp(horizon, zenith,
sin(elevation))`` above it, and the lat-long layout the ground truth bakes it into."""

from __future__ import annotations

import numpy as np

from ..scene import GradientSky


def gradient_sky_radiance(sky: GradientSky, direction: np.ndarray) -> np.ndarray:
    """Radiance (N, 3) arriving from unit directions (N, 3)."""
    s = np.asarray(direction, dtype=np.float64)[..., 1:2]
    above = np.asarray(sky.horizon) + np.clip(s, 0.0, 1.0) * (np.asarray(sky.zenith) - np.asarray(sky.horizon))
    return np.where(s < 0.0, np.asarray(sky.ground, dtype=np.float64), above)


def latlong_directions(width: int, height: int) -> np.ndarray:
    """Directions (H, W, 3) of the texels of a lat-long map in Mitsuba's ``envmap`` layout (measured): row v at polar
    angle ``θ = π v / (H - 1)`` from +y (first and last rows on the poles), column u at azimuth
    ``φ = 2π (u + 0.5) / W``, with ``d = (sin θ sin φ, cos θ, -sin θ cos φ)``."""
    theta = np.pi * np.arange(height) / (height - 1)
    phi = 2.0 * np.pi * (np.arange(width) + 0.5) / width
    t, p = np.meshgrid(theta, phi, indexing="ij")
    return np.stack([np.sin(t) * np.sin(p), np.cos(t), -np.sin(t) * np.cos(p)], -1)
