"""The realtime gbuffer and how it is written: an EXR per run (seed) with named channels, PNG previews of the
first run, and ``frame.json`` (what was rendered: scene, frame, seeds, settings, each instance's voxel size).

EXR channels (``gbuffer_<k>.exr``, run k): ``Z`` (view depth along the camera's forward axis, 0 where
uncovered), ``N.X N.Y N.Z`` (world normal), ``albedo.R albedo.G albedo.B`` (linear), ``roughness``, ``coverage``
(0/1), and ``instance`` and ``point`` as exact UINT channels (``NO_ID`` where uncovered). The names match the
ground truth's AOV channels (:mod:`offline.reference`), so a comparison reads both the same way.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from shared_scene.errors import ClaybenchError
from shared_scene.files import read_document, refuse_existing, write_document
from shared_scene.imageio import linear_to_srgb, read_exr, write_exr, write_png

NO_ID = 0xFFFFFFFF
FORMAT = "claybench-frame"
PREVIEWS = ("albedo.png", "normal.png")
META = "frame.json"


def outputs(runs: int) -> list[str]:
    """The file names a frame of ``runs`` runs writes."""
    return [f"gbuffer_{k}.exr" for k in range(runs)] + list(PREVIEWS) + [META]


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


def channels(gb: GBuffer) -> dict[str, np.ndarray]:
    """The EXR planes of a gbuffer (module docstring)."""
    out = {"Z": gb.depth, "roughness": gb.roughness, "coverage": gb.coverage.astype(np.float32)}
    out.update({f"N.{c}": gb.normal[..., i] for i, c in enumerate("XYZ")})
    out.update({f"albedo.{c}": gb.albedo[..., i] for i, c in enumerate("RGB")})
    out.update({"instance": gb.instance.astype(np.uint32), "point": gb.point.astype(np.uint32)})
    return out


def write_runs(runs: list[GBuffer], out_dir: Path, meta: dict, overwrite: bool = False) -> list[Path]:
    """Every run's EXR, the first run's previews and ``frame.json``; refuses to replace files unless asked."""
    out_dir = Path(out_dir)
    targets = [out_dir / name for name in outputs(len(runs))]
    refuse_existing(targets, overwrite)
    for k, gb in enumerate(runs):
        write_exr(targets[k], channels(gb), f"claybench realtime gbuffer, run {k}")
    first = runs[0]
    write_png(out_dir / PREVIEWS[0], linear_to_srgb(first.albedo))
    write_png(out_dir / PREVIEWS[1], np.where(first.coverage[..., None], 0.5 + 0.5 * first.normal, 0.0))
    write_document(out_dir / META, FORMAT, {"runs": len(runs), **meta})
    return targets


def read_runs(folder: Path) -> tuple[list[dict[str, np.ndarray]], dict]:
    """(the runs' EXR planes, the frame.json document) of a folder :func:`write_runs` wrote."""
    folder = Path(folder)
    meta_path = folder / META
    meta = read_document(meta_path, FORMAT, "claybench frame")
    if not isinstance(meta.get("runs"), int) or meta["runs"] < 1:
        raise ClaybenchError(f"{meta_path}: runs: must be an integer >= 1")
    runs = []
    for k in range(meta["runs"]):
        path = folder / f"gbuffer_{k}.exr"
        if not path.is_file():
            raise ClaybenchError(f"{path}: no such file ({meta_path} lists {meta['runs']} runs)")
        runs.append(read_exr(path))
    return runs, meta
