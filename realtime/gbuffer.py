"""The realtime gbuffer and its channels.

EXR channels (``gbuffer_<k>.exr``, run k, :mod:`realtime.io`): ``Z`` (view depth along the camera's forward axis, 0
where uncovered), ``N.X N.Y N.Z`` (world normal), ``albedo.R albedo.G albedo.B`` (linear), ``roughness``, ``coverage``
(0/1), and ``instance`` and ``point`` as exact UINT channels (``NO_ID`` where uncovered). The names match the ground
truth's AOV channels (:mod:`offline.reference`), so a comparison reads both the same way.

A gbuffer fresh from the resolve is held as its covered pixels on the device (``device``: ``pixel``, their
row-major indices, and every channel but ``coverage``, one entry per covered pixel): the lit frame reads them
there, and the NumPy images are read back only when first asked for (a realtime frame never reads its gbuffer
back). One built from images, or read back from a file, has none."""

from __future__ import annotations

import numpy as np

from shared_scene.backend import array_module
from shared_scene.imageio import exr_plane

NO_ID = 0xFFFFFFFF  # the id of "nothing drawn here"

IDS = ("instance", "point")  # uint32 channels, NO_ID where uncovered; every other channel is 0 there


class _Channel:
    """A gbuffer image attribute: the NumPy image, read back from the covered pixels on the device the first time
    it is asked for where the gbuffer came from the resolve."""

    def __set_name__(self, owner, name: str) -> None:
        self.name = name

    def __get__(self, gbuffer, owner=None):
        return self if gbuffer is None else gbuffer._image(self.name)


class GBuffer:
    """One frame's gbuffer (module docstring): ``depth`` (H, W) view depth, 0 where uncovered; ``normal`` (H, W, 3)
    world normal; ``albedo`` (H, W, 3) linear; ``roughness`` (H, W); ``instance`` and ``point`` (H, W) uint32 ids;
    ``coverage`` (H, W) bool; ``position`` (H, W, 3) world position of the depth (for shading, not in the EXR);
    ``stats``; ``device``, the covered pixels on the device, or None."""

    depth = _Channel()
    normal = _Channel()
    albedo = _Channel()
    roughness = _Channel()
    instance = _Channel()
    point = _Channel()
    coverage = _Channel()
    position = _Channel()

    def __init__(self, depth, normal, albedo, roughness, instance, point, coverage, stats=None, position=None):
        """A gbuffer of NumPy images (``position`` may be None: a gbuffer read from a file has none)."""
        self._images = dict(
            depth=depth, normal=normal, albedo=albedo, roughness=roughness, instance=instance, point=point,
            coverage=coverage, position=position,
        )  # fmt: skip
        self.shape = tuple(depth.shape)
        self.stats = {} if stats is None else stats
        self.device = None

    @classmethod
    def on_device(cls, shape: tuple[int, int], device: dict, stats: dict) -> GBuffer:
        """A gbuffer held as its covered pixels on the device (``device``: ``pixel`` and every channel but
        ``coverage``, one entry per covered pixel); its images are read back when first asked for."""
        out = cls.__new__(cls)
        out._images, out.shape, out.stats, out.device = {}, tuple(shape), stats, device
        return out

    def _image(self, name: str):
        if name not in self._images:
            self._read_back()
        return self._images[name]

    def _read_back(self) -> None:
        """Every image from the covered pixels on the device."""
        h, w = self.shape
        pixel = self.device["pixel"].numpy()
        coverage = np.zeros(h * w, dtype=bool)
        coverage[pixel] = True
        self._images["coverage"] = coverage.reshape(h, w)
        for name, value in self.device.items():
            if name == "pixel":
                continue
            vector = isinstance(value, array_module().Array3f)
            flat = np.stack([c.numpy() for c in value], -1) if vector else value.numpy()
            image = np.full((h * w, *flat.shape[1:]), NO_ID if name in IDS else 0, dtype=flat.dtype)
            image[pixel] = flat
            self._images[name] = image.reshape(h, w, *flat.shape[1:])

    def without_device(self) -> GBuffer:
        """This gbuffer with its images read back and no device arrays (to keep past frames from holding device
        memory)."""
        return GBuffer(*(getattr(self, k) for k in CHANNELS), stats=self.stats, position=self.position)

    def channels(self) -> dict[str, np.ndarray]:
        """The EXR planes (module docstring), as the file stores them."""
        out = {"Z": self.depth, "roughness": self.roughness, "coverage": self.coverage.astype(np.float32)}
        out.update({f"N.{c}": self.normal[..., i] for i, c in enumerate("XYZ")})
        out.update({f"albedo.{c}": self.albedo[..., i] for i, c in enumerate("RGB")})
        out.update({"instance": self.instance.astype(np.uint32), "point": self.point.astype(np.uint32)})
        return {k: exr_plane(v) for k, v in out.items()}

    @classmethod
    def from_channels(cls, planes: dict[str, np.ndarray]) -> GBuffer:
        """The inverse of :meth:`channels`."""

        def vec(prefix: str, names: str) -> np.ndarray:
            return np.stack([planes[f"{prefix}.{c}"] for c in names], -1)

        return cls(
            planes["Z"], vec("N", "XYZ"), vec("albedo", "RGB"), planes["roughness"],
            planes["instance"], planes["point"], planes["coverage"] > 0,
        )  # fmt: skip


CHANNELS = ("depth", "normal", "albedo", "roughness", "instance", "point", "coverage")
