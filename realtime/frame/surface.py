"""The gbuffer's covered pixels on the device, gathered once per run for every stage that shades them (shadow
lookups, direct light, AO and sky light), and the way back to images."""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.field import device_array, device_points

from ..gbuffer import GBuffer

_m = array_module()
Float, UInt32, Array3f = _m.Float, _m.UInt32, _m.Array3f


@dataclass(frozen=True)
class Surface:
    """Per covered pixel, in row-major order: its index (UInt32), world position, unit normal, view depth, albedo
    and roughness; ``shape`` (H, W) of the image they came from."""

    pixel: object
    p: object
    n: object
    z: object
    albedo: object
    roughness: object
    shape: tuple[int, int]

    @classmethod
    def of(cls, gbuffer: GBuffer) -> Surface:
        """The covered pixels of ``gbuffer``: its images uploaded whole and gathered on the device."""
        pixel = dr.compress(device_array(gbuffer.coverage, _m.Bool))

        def covered(image):
            if image.ndim == 3:
                return dr.gather(Array3f, device_points(image.reshape(-1, 3)), pixel)
            return dr.gather(Float, device_array(image), pixel)

        out = cls(
            pixel,
            covered(gbuffer.position),
            dr.normalize(covered(gbuffer.normal)),
            covered(gbuffer.depth),
            covered(gbuffer.albedo),
            covered(gbuffer.roughness),
            gbuffer.depth.shape,
        )
        dr.eval(out.pixel, out.p, out.n, out.z, out.albedo, out.roughness)
        return out

    @property
    def count(self) -> int:
        return dr.width(self.pixel)

    def image(self, values, background=0.0):
        """Per-pixel ``values`` (Array3f or Float) scattered into a device image of the full frame, ``background``
        elsewhere (a value, or a full-frame array of the same type)."""
        h, w = self.shape
        kind = type(values)
        out = dr.full(kind, background, h * w) if isinstance(background, float) else kind(background)
        dr.scatter(out, values, self.pixel)
        return out


def to_numpy(image, shape: tuple[int, int]) -> np.ndarray:
    """A device image (Array3f or Float over H·W pixels) as (H, W, 3) or (H, W)."""
    h, w = shape
    dr.eval(image)
    if isinstance(image, Float):
        return image.numpy().reshape(h, w)
    return dr.ravel(image).numpy().reshape(h, w, 3)
