"""Sequences on disk: ``run_<k>/frame_<ffff>.exr`` per run and frame, ``preview.mp4`` and ``sequence.json``.

A frame's EXR holds the gbuffer's planes (:mod:`realtime.gbuffer`), the TAA output as ``R G B`` and, with
``taa_layers``, its accumulated ``direct.environment.R …``, ``fog.R …`` and ``AO``; the frame's own light layers
under ``raw.`` (``raw.R …``, ``raw.direct.light_<i>.R …``, ``raw.AO``); the motion vectors in pixels from the
previous frame as ``motion.X motion.Y``; ``history``, 1 where the pixel used its history; and with
``taa_coverage`` the coverage TAA resolved (:mod:`realtime.frame.taa_coverage`) as ``taa.coverage``. The preview
shows run 0, the frame alone on the left and the TAA output on the right, in sRGB. ``sequence.json`` records the
frames, runs, seeds, settings, each frame's instant and identity (:mod:`shared_scene.identity`), its stage
milliseconds (mean over the runs) and the models evaluated again for it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from shared_scene.imageio import exr_plane, linear_to_srgb, stage_prefix, write_exr
from shared_scene.layers import RADIANCE

from .sequence import SequenceFrame
from .settings import FrameSettings

FORMAT = "claybench-sequence"
META = "sequence.json"
PREVIEW = "preview.mp4"
TAA_COVERAGE = "taa.coverage"  # the EXR plane of the resolved coverage


def frame_path(out_dir: Path, run: int, index: int) -> Path:
    return Path(out_dir) / f"run_{run}" / f"frame_{index:04d}.exr"


def outputs(frames: int, runs: int) -> list[Path]:
    """The file names a sequence of ``frames`` × ``runs`` writes, relative to its folder."""
    names = [frame_path(Path(), k, f) for k in range(runs) for f in range(frames)]
    return names + [Path(PREVIEW), Path(META)]


def _planes(images: dict[str, np.ndarray], prefix: str = "") -> dict[str, np.ndarray]:
    """Light layers as EXR planes (``R G B`` for the radiance, ``<layer>.R …`` otherwise), under ``prefix``."""
    out = {}
    for name, image in images.items():
        if image.ndim == 2:
            out[f"{prefix}{name}"] = exr_plane(image)
            continue
        out.update({f"{prefix}{stage_prefix(name)}{c}": exr_plane(image[..., i]) for i, c in enumerate("RGB")})
    return out


def frame_planes(frame: SequenceFrame, run: int) -> dict[str, np.ndarray]:
    """One run's EXR planes of a frame (module docstring)."""
    planes = frame.gbuffers[run].channels()
    planes.update(_planes(frame.resolved[run]))
    planes.update(_planes(frame.raw[run], "raw."))
    motion = frame.motion[run]
    planes.update({"motion.X": exr_plane(motion[..., 0]), "motion.Y": exr_plane(motion[..., 1])})
    planes["history"] = exr_plane(frame.history[run].astype(np.float32))
    if frame.coverage:
        planes[TAA_COVERAGE] = exr_plane(frame.coverage[run])
    return planes


def write_frame(frame: SequenceFrame, out_dir: Path) -> list[Path]:
    """Every run's EXR of one frame."""
    paths = []
    for k in range(len(frame.gbuffers)):
        paths.append(frame_path(out_dir, k, frame.index))
        write_exr(paths[-1], frame_planes(frame, k), f"claybench sequence frame {frame.index}, run {k}")
    return paths


def preview_image(frame: SequenceFrame) -> np.ndarray:
    """Run 0's frame alone beside its TAA output, sRGB uint8 (black without lighting)."""
    h, w = frame.gbuffers[0].shape
    raw = frame.raw[0].get(RADIANCE, np.zeros((h, w, 3)))
    out = frame.resolved[0].get(RADIANCE, np.zeros((h, w, 3)))
    both = np.concatenate([raw, out], axis=1)
    return np.round(linear_to_srgb(both) * 255.0).astype(np.uint8)


def frame_record(identity_at, frame: SequenceFrame) -> dict:
    """What ``sequence.json`` records of one frame; ``identity_at(t)`` is the sequence's identity at an instant
    (:func:`shared_scene.identity.identity_over_time`)."""
    stages = sorted({name for ms in frame.timing_ms for name in ms})
    mean_ms = {s: float(np.mean([ms.get(s, 0.0) for ms in frame.timing_ms])) for s in stages}
    return {
        "frame": frame.index,
        "time": frame.time,
        "identity": identity_at(frame.time),
        "timing_ms": mean_ms,
        "rebuild_ms": frame.rebuild_ms,
        "history_used": float(np.mean([h.mean() for h in frame.history])),
    }


def sequence_meta(settings: FrameSettings, frames: int, runs: int, seed: int, records: list[dict]) -> dict:
    """The fields of ``sequence.json``."""
    return {
        "frames": frames,
        "runs": runs,
        "seeds": [seed + k for k in range(runs)],
        "frame_dt": settings.frame_dt,
        "settings": settings.as_dict(),
        "per_frame": records,
    }
