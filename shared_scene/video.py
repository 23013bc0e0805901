"""MP4 previews through imageio-ffmpeg (its bundled ffmpeg): H.264, yuv420p, so browsers play them."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np

from .files import atomic_write

FPS = 30


def even_frame(image: np.ndarray) -> np.ndarray:
    """An (H, W, 3) uint8 frame padded by edge replication to even sides (yuv420p halves both)."""
    h, w = image.shape[:2]
    return np.ascontiguousarray(np.pad(image, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge"))


def write_mp4(path: Path, frames: Iterable[np.ndarray], fps: float = FPS) -> None:
    """Write uint8 (H, W, 3) frames, all of one size, as an H.264 MP4 at ``fps``, atomically."""
    import imageio_ffmpeg

    frames = [even_frame(f) for f in frames]
    if not frames:
        raise ValueError("an MP4 needs at least one frame")
    h, w = frames[0].shape[:2]

    def write(tmp: Path) -> None:
        writer = imageio_ffmpeg.write_frames(
            str(tmp), (w, h), fps=fps, codec="libx264", pix_fmt_out="yuv420p", macro_block_size=1,
            output_params=["-f", "mp4"], ffmpeg_log_level="error",
        )  # fmt: skip
        writer.send(None)
        for frame in frames:
            writer.send(frame)
        writer.close()

    atomic_write(Path(path), write)
