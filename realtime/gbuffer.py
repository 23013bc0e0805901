"""The realtime gbuffer and how it is written: one EXR with named channels plus PNG previews.

EXR channels: ``Z`` (view depth along the camera's forward axis, 0 where uncovered), ``N.X N.Y N.Z`` (world
normal), ``albedo.R albedo.G albedo.B`` (linear), ``roughness``, ``coverage`` (0/1), and ``instance`` and
``point`` as exact UINT channels (``NO_ID`` where uncovered). The names match the ground truth's AOV channels
(:mod:`offline.reference`), so a comparison reads both the same way.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from shared_scene.files import refuse_existing
from shared_scene.imageio import linear_to_srgb, write_exr, write_png

NO_ID = 0xFFFFFFFF
OUTPUTS = ("gbuffer.exr", "albedo.png", "normal.png")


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


def write_gbuffer(gb: GBuffer, out_dir: Path, overwrite: bool = False, comment: str = "") -> list[Path]:
    """The EXR (module docstring) and sRGB previews of albedo and normals; refuses to replace files unless asked."""
    targets = [Path(out_dir) / name for name in OUTPUTS]
    refuse_existing(targets, overwrite)
    channels = {"Z": gb.depth, "roughness": gb.roughness, "coverage": gb.coverage.astype(np.float32)}
    channels.update({f"N.{c}": gb.normal[..., i] for i, c in enumerate("XYZ")})
    channels.update({f"albedo.{c}": gb.albedo[..., i] for i, c in enumerate("RGB")})
    channels.update({"instance": gb.instance.astype(np.uint32), "point": gb.point.astype(np.uint32)})
    write_exr(targets[0], channels, comment)
    write_png(targets[1], linear_to_srgb(gb.albedo))
    write_png(targets[2], np.where(gb.coverage[..., None], 0.5 + 0.5 * gb.normal, 0.0))
    return targets
