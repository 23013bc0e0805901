"""The environment, light from every direction at infinity, one record per type (``constant``, ``gradient_sky``,
``envmap``) behind one interface: ``latlong(folder)``, its radiance as a lat-long map in the layout of Mitsuba's
``envmap`` (:func:`latlong_directions`), which the realtime sky reads; ``emitter(folder)``, the Mitsuba emitter
(None where it emits nothing); ``emits``; ``sidecar``, the file it reads, if any. The gradient sky is ``ground`` below
the horizon and ``lerp(horizon, zenith, sin(elevation))`` above it. Shadowed by occlusion (the AO rays), its fog
light gathered by the sky probes."""

from __future__ import annotations

from abc import abstractmethod
from pathlib import Path
from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import Field, field_validator

from ..imageio import read_exr
from ..primitives import NonNegative, Record, RelativePath, relative_path
from .base import Category, FogSampling, ShadowProjection, check_declarations

SKY_RESOLUTION = (512, 257)  # lat-long width, height of the baked gradient sky


def latlong_directions(width: int, height: int) -> np.ndarray:
    """Directions (H, W, 3) of the texels of a lat-long map in Mitsuba's ``envmap`` layout (measured): row v at polar
    angle ``θ = π v / (H - 1)`` from +y (first and last rows on the poles), column u at azimuth
    ``φ = 2π (u + 0.5) / W``, with ``d = (sin θ sin φ, cos θ, -sin θ cos φ)``."""
    theta = np.pi * np.arange(height) / (height - 1)
    phi = 2.0 * np.pi * (np.arange(width) + 0.5) / width
    t, p = np.meshgrid(theta, phi, indexing="ij")
    return np.stack([np.sin(t) * np.sin(p), np.cos(t), -np.sin(t) * np.cos(p)], -1)


class EnvironmentLight(Record):
    """The interface of an environment type (module docstring)."""

    category: ClassVar = Category.ENVIRONMENT
    shadow: ClassVar = ShadowProjection.OCCLUSION
    fog_sampling: ClassVar = FogSampling.PROBES
    sidecar: ClassVar[str | None] = None

    @abstractmethod
    def latlong(self, folder: Path) -> np.ndarray:
        """The radiance (H, W, 3) in :func:`latlong_directions`' layout."""

    @abstractmethod
    def emitter(self, folder: Path) -> dict | None:
        """The Mitsuba emitter; None where it emits nothing."""

    @classmethod
    def __pydantic_init_subclass__(cls, **kwargs):
        super().__pydantic_init_subclass__(**kwargs)
        check_declarations(cls)

    @property
    def emits(self) -> bool:
        return True


class ConstantEnvironment(EnvironmentLight):
    type: Literal["constant"] = "constant"
    radiance: tuple[NonNegative, NonNegative, NonNegative] = (0.5, 0.5, 0.5)

    @property
    def emits(self) -> bool:
        return any(self.radiance)

    def latlong(self, folder: Path) -> np.ndarray:
        """A 2×4 map of its value."""
        return np.broadcast_to(np.asarray(self.radiance, dtype=np.float64), (2, 4, 3)).copy()

    def emitter(self, folder: Path) -> dict | None:
        """None when black: leaving it out keeps Mitsuba from spending light samples on it."""
        if not self.emits:
            return None
        return {"type": "constant", "radiance": {"type": "rgb", "value": list(self.radiance)}}


class GradientSky(EnvironmentLight):
    """Radiance by elevation: ``ground`` below the horizon, ``horizon`` → ``zenith`` as sin(elevation) goes 0 → 1."""

    type: Literal["gradient_sky"] = "gradient_sky"
    zenith: tuple[NonNegative, NonNegative, NonNegative] = (0.25, 0.45, 0.9)
    horizon: tuple[NonNegative, NonNegative, NonNegative] = (0.8, 0.85, 0.9)
    ground: tuple[NonNegative, NonNegative, NonNegative] = (0.25, 0.22, 0.2)

    def radiance(self, direction: np.ndarray) -> np.ndarray:
        """Radiance (N, 3) arriving from unit directions (N, 3)."""
        s = np.asarray(direction, dtype=np.float64)[..., 1:2]
        above = np.asarray(self.horizon) + np.clip(s, 0.0, 1.0) * (np.asarray(self.zenith) - np.asarray(self.horizon))
        return np.where(s < 0.0, np.asarray(self.ground, dtype=np.float64), above)

    def latlong(self, folder: Path) -> np.ndarray:
        """Baked at :data:`SKY_RESOLUTION`."""
        w, h = SKY_RESOLUTION
        return self.radiance(latlong_directions(w, h).reshape(-1, 3)).reshape(h, w, 3)

    def emitter(self, folder: Path) -> dict:
        import mitsuba as mi

        return {"type": "envmap", "bitmap": mi.Bitmap(self.latlong(folder).astype(np.float32))}


class EnvironmentMap(EnvironmentLight):
    """Lat-long EXR map (relative to the scene file's folder) scaled by ``scale``."""

    sidecar: ClassVar[str] = "path"

    type: Literal["envmap"] = "envmap"
    path: RelativePath
    scale: NonNegative = 1.0

    @field_validator("path")
    @classmethod
    def _exr(cls, v):
        if not v.lower().endswith(".exr"):
            raise ValueError("must name an .exr file")
        return relative_path(v)

    def latlong(self, folder: Path) -> np.ndarray:
        """The map read from ``folder``, scaled."""
        planes = read_exr(Path(folder) / self.path)
        return self.scale * np.stack([np.asarray(planes[c], dtype=np.float64) for c in "RGB"], -1)

    def emitter(self, folder: Path) -> dict:
        return {"type": "envmap", "filename": str(Path(folder) / self.path), "scale": self.scale}


Environment = Annotated[ConstantEnvironment | GradientSky | EnvironmentMap, Field(discriminator="type")]
