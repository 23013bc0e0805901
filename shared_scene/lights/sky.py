"""The environment as both renderers see it: the gradient sky (``ground`` below the horizon, ``lerp(horizon,
zenith, sin(elevation))`` above it), the lat-long layout of Mitsuba's ``envmap``, and every environment type as
one lat-long radiance map in that layout (:func:`environment_latlong`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..imageio import read_exr
from ..scene import ConstantEnvironment, EnvironmentMap, GradientSky

SKY_RESOLUTION = (512, 257)  # lat-long width, height of the baked gradient sky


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


def environment_latlong(env: ConstantEnvironment | GradientSky | EnvironmentMap, folder: Path) -> np.ndarray:
    """The radiance (H, W, 3) of the environment in :func:`latlong_directions`' layout: a constant one as a 2×4
    map of its value, the gradient sky baked at :data:`SKY_RESOLUTION`, a map read from ``folder`` and scaled."""
    if env.type == "constant":
        return np.broadcast_to(np.asarray(env.radiance, dtype=np.float64), (2, 4, 3)).copy()
    if env.type == "gradient_sky":
        w, h = SKY_RESOLUTION
        return gradient_sky_radiance(env, latlong_directions(w, h).reshape(-1, 3)).reshape(h, w, 3)
    planes = read_exr(Path(folder) / env.path)
    return env.scale * np.stack([np.asarray(planes[c], dtype=np.float64) for c in "RGB"], -1)
