"""The gbuffer's covered pixels on the device, gathered once per run for every stage that shades them (shadow
lookups, direct light, AO and sky light), and the way back to images."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.field import device_array, device_points

from ..gbuffer import GBuffer

_m = array_module()
Float, UInt32, Array3f = _m.Float, _m.UInt32, _m.Array3f


@dataclass(frozen=True)
class Surface:
    """Per covered pixel, in row-major order: its index (UInt32), world position, unit normal, view depth, albedo,
    roughness and instance id; ``shape`` (H, W) of the image they came from, and its z-buffer ``depth``."""

    pixel: object
    p: object
    n: object
    z: object
    albedo: object
    roughness: object
    instance: object
    shape: tuple[int, int]
    depth: object  # Float over all H·W pixels: the view depth, ∞ where nothing is drawn (the z-buffer)

    @classmethod
    def of(cls, gbuffer: GBuffer) -> Surface:
        """The covered pixels of ``gbuffer``: the resolve's own device arrays, or its NumPy images' covered pixels
        uploaded where it has none."""
        covered = gbuffer.device or covered_pixels(gbuffer)
        h, w = gbuffer.shape
        depth = dr.full(Float, dr.inf, h * w)
        if dr.width(covered["pixel"]):
            dr.scatter(depth, covered["depth"], covered["pixel"])
        out = cls(
            covered["pixel"],
            covered["position"],
            dr.normalize(covered["normal"]),
            covered["depth"],
            covered["albedo"],
            covered["roughness"],
            covered["instance"],
            (h, w),
            depth,
        )
        dr.eval(out.n, out.depth)
        return out

    @property
    def count(self) -> int:
        return dr.width(self.pixel)

    @cached_property
    def position_image(self):
        """The world positions as a device image (0 where nothing is drawn), made once for every stage that
        gathers its neighbours' (the AO's z-buffer march, the bounce's filter)."""
        return self.image(self.p)

    def image(self, values, background: float = 0.0):
        """Per-pixel ``values`` (Array3f or Float) scattered into a device image of the full frame, ``background``
        elsewhere."""
        h, w = self.shape
        out = dr.full(type(values), background, h * w)
        dr.scatter(out, values, self.pixel)
        return out


def to_numpy(image, shape: tuple[int, int]) -> np.ndarray:
    """A device image (Array3f or Float over H·W pixels) as (H, W, 3) or (H, W)."""
    h, w = shape
    dr.eval(image)
    if isinstance(image, Float):
        return image.numpy().reshape(h, w)
    return dr.ravel(image).numpy().reshape(h, w, 3)


def covered_pixels(gbuffer: GBuffer) -> dict:
    """The covered pixels of the gbuffer's NumPy images uploaded to the device, as :attr:`GBuffer.device` holds
    them."""
    pixel = np.flatnonzero(gbuffer.coverage.reshape(-1))
    out = {"pixel": device_array(pixel.astype(np.uint32), UInt32)}
    out.update({k: device_points(getattr(gbuffer, k).reshape(-1, 3)[pixel]) for k in ("position", "normal", "albedo")})
    out.update({k: device_array(getattr(gbuffer, k).reshape(-1)[pixel]) for k in ("depth", "roughness")})
    out["instance"] = device_array(gbuffer.instance.reshape(-1)[pixel].astype(np.uint32), UInt32)
    return out
