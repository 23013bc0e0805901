"""Realtime frames on disk: an EXR per run (``gbuffer_<k>.exr``, channels in :mod:`realtime.gbuffer`), PNG previews
of the first run, and ``frame.json`` (what was rendered: runs, frame, seeds, settings, each instance's voxel size)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from shared_scene.errors import ClaybenchError
from shared_scene.files import check_targets, read_document, write_document
from shared_scene.imageio import linear_to_srgb, read_exr, stage_image, stage_names, write_exr, write_png
from shared_scene.layers import AO, RADIANCE

from .frames import FRAME_META_KEYS, VISIBILITY, Frames
from .gbuffer import GBuffer

FORMAT = "claybench-frame"
PREVIEWS = ("albedo.png", "normal.png", "radiance.png")  # radiance.png with lighting on
META = "frame.json"


def outputs(runs: int) -> list[str]:
    """The file names a frame of ``runs`` runs writes."""
    return [f"gbuffer_{k}.exr" for k in range(runs)] + list(PREVIEWS) + [META]


def write_frames(frames: Frames, out_dir: Path, overwrite: bool = False) -> list[Path]:
    """Every run's EXR, the first run's previews and ``frame.json`` (written last); refuses to replace files unless
    asked."""
    out_dir = Path(out_dir)
    targets = [out_dir / name for name in outputs(len(frames.runs))]
    check_targets(targets, overwrite)
    for k, planes in enumerate(frames.channels()):
        write_exr(targets[k], planes, f"claybench realtime frame, run {k}")
    first = frames.runs[0]
    write_png(out_dir / PREVIEWS[0], linear_to_srgb(first.albedo))
    write_png(out_dir / PREVIEWS[1], np.where(first.coverage[..., None], 0.5 + 0.5 * first.normal, 0.0))
    if frames.layers:
        write_png(out_dir / PREVIEWS[2], linear_to_srgb(frames.layers[0][RADIANCE]))
    write_document(out_dir / META, FORMAT, frames.meta)
    return targets


def read_frames(folder: Path) -> Frames:
    """The frames of a folder :func:`write_frames` wrote."""
    folder = Path(folder)
    meta_path = folder / META
    meta = read_document(meta_path, FORMAT, "claybench frame")
    missing = [key for key in FRAME_META_KEYS if key not in meta]
    if missing:
        raise ClaybenchError(f"{meta_path}: {missing[0]}: missing (every frame.json `claybench frame` writes has it)")
    if not isinstance(meta["runs"], int) or meta["runs"] < 1:
        raise ClaybenchError(f"{meta_path}: runs: must be an integer >= 1")
    size = meta["resolution"]
    if not (isinstance(size, list) and len(size) == 2 and all(isinstance(v, int) and v > 0 for v in size)):
        raise ClaybenchError(f"{meta_path}: resolution: must be [width, height] in pixels, not {size!r}")
    runs, layers, seen = [], [], []
    for k in range(meta["runs"]):
        path = folder / f"gbuffer_{k}.exr"
        if not path.is_file():
            raise ClaybenchError(f"{path}: no such file ({meta_path} lists {meta['runs']} runs)")
        planes = read_exr(path)
        try:
            runs.append(GBuffer.from_channels(planes))
        except KeyError as exc:
            raise ClaybenchError(f"{path}: channel {exc.args[0]} is missing") from None
        if runs[-1].shape != (size[1], size[0]):
            h, w = runs[-1].shape
            raise ClaybenchError(f"{path}: {w}x{h} pixels, but {meta_path} says resolution {size[0]}x{size[1]}")
        layers.append(light_layers(planes))
        seen.append({int(k[len(VISIBILITY) :]): v for k, v in planes.items() if k.startswith(VISIBILITY)})
    meta = {k: v for k, v in meta.items() if k not in ("format", "version")}
    return Frames(runs, meta, str(folder), layers if all(layers) else [], seen if all(seen) else [])


def light_layers(planes: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The light layers among a run's planes (:func:`shared_scene.imageio.stage_names`), and ``AO`` where there."""
    out = {name: stage_image(planes, name) for name in stage_names(planes)}
    if out and AO in planes:
        out[AO] = planes[AO]
    return out
