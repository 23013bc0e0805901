"""The realtime gbuffer and its channels.

EXR channels (``gbuffer_<k>.exr``, run k, :mod:`realtime.io`): ``Z`` (view depth along the camera's forward axis, 0
where uncovered), ``N.X N.Y N.Z`` (world normal), ``albedo.R albedo.G albedo.B`` (linear), ``roughness``, ``coverage``
(0/1), and ``instance`` and ``point`` as exact UINT channels (``NO_ID`` where uncovered). The names match the ground
truth's AOV channels (:mod:`offline.reference`), so a comparison reads both the same way.

A gbuffer fresh from the resolve also holds its images on the device (``device``: ``coverage`` Bool, ``depth`` and
``roughness`` Float, ``position``, ``normal`` and ``albedo`` Array3f, each over the H·W pixels), so the lit frame
reads them without uploading the NumPy copies again; one read back from a file has none.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from shared_scene.imageio import exr_plane

NO_ID = 0xFFFFFFFF  # the id of "nothing drawn here"


@dataclass(frozen=True)
class GBuffer:
    depth: np.ndarray  # (H, W) view depth, 0 where uncovered
    normal: np.ndarray  # (H, W, 3) world normal
    albedo: np.ndarray  # (H, W, 3) linear
    roughness: np.ndarray  # (H, W)
    instance: np.ndarray  # (H, W) uint32, NO_ID where uncovered
    point: np.ndarray  # (H, W) uint32 index into the splatted points, NO_ID where uncovered
    coverage: np.ndarray  # (H, W) bool
    stats: dict = field(default_factory=dict)
    position: np.ndarray | None = None  # (H, W, 3) world position of the depth, for shading; not stored in the EXR
    device: dict | None = field(default=None, repr=False, compare=False)  # the resolve's own device arrays (below)

    def without_device(self) -> GBuffer:
        """This gbuffer without its device arrays (to keep past frames from holding device memory)."""
        return dataclasses.replace(self, device=None)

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
