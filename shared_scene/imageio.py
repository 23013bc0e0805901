"""Image output: sRGB PNG previews of linear images, written atomically."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from .files import atomic_write


def linear_to_srgb(linear: np.ndarray) -> np.ndarray:
    """The sRGB transfer function (IEC 61966-2-1) of linear values clipped to [0, 1]."""
    x = np.clip(np.asarray(linear, dtype=np.float64), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def write_png(path: Path, image: np.ndarray) -> None:
    """Write an (H, W, 3) image: uint8 as is, floats taken as display values in [0, 1]."""
    if image.dtype != np.uint8:
        image = np.round(np.clip(image, 0.0, 1.0) * 255.0).astype(np.uint8)
    atomic_write(Path(path), lambda tmp: Image.fromarray(np.ascontiguousarray(image)).save(tmp, format="PNG"))
