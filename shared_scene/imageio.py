"""Image output: sRGB PNG previews of linear images, written atomically; EXR files written and read back."""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image

from .errors import ClaybenchError
from .files import atomic_write
from .layers import RADIANCE


def linear_to_srgb(linear: np.ndarray) -> np.ndarray:
    """The sRGB transfer function (IEC 61966-2-1) of linear values clipped to [0, 1]."""
    x = np.clip(np.asarray(linear, dtype=np.float64), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def write_png(path: Path, image: np.ndarray) -> None:
    """Write an (H, W, 3) image: uint8 as is, floats taken as display values in [0, 1]."""
    if image.dtype != np.uint8:
        image = np.round(np.clip(image, 0.0, 1.0) * 255.0).astype(np.uint8)
    atomic_write(Path(path), lambda tmp: Image.fromarray(np.ascontiguousarray(image)).save(tmp, format="PNG"))


AOV_TRIPLES = ("albedo",)  # the RGB planes of a gbuffer or of the reference's AOVs: no light stage


def stage_prefix(stage: str) -> str:
    """The channel prefix of a light stage: ``radiance`` is ``R G B``, any other stage ``<stage>.R …``; its variance
    inserts ``var.`` after the prefix."""
    return "" if stage == RADIANCE else f"{stage}."


def stage_image(planes: dict[str, np.ndarray], stage: str, variance: bool = False) -> np.ndarray | None:
    """The (H, W, 3) image of ``stage`` (or of its variance) among ``planes``, None where it is absent."""
    names = [f"{stage_prefix(stage)}{'var.' if variance else ''}{c}" for c in "RGB"]
    if not all(n in planes for n in names):
        return None
    return np.stack([np.asarray(planes[n]) for n in names], -1)


def stage_names(planes: dict[str, np.ndarray]) -> list[str]:
    """The light stages among ``planes``, in their order: ``radiance`` when ``R G B`` are there, and every other
    ``<stage>.R <stage>.G <stage>.B`` (:mod:`shared_scene.layers`); variances (a ``var`` part in the name) and the
    AOVs (:data:`AOV_TRIPLES`) are not stages."""
    names = [RADIANCE] if {"R", "G", "B"} <= set(planes) else []
    for k in planes:
        name = k[: -len(".R")]
        if not k.endswith(".R") or name in AOV_TRIPLES or "var" in name.split("."):
            continue
        if {f"{name}.G", f"{name}.B"} <= set(planes):
            names.append(name)
    return names


def exr_plane(a) -> np.ndarray:
    """A plane as an EXR file stores it: unsigned integers as uint32, everything else as float32, contiguous."""
    a = np.asarray(a)
    return np.ascontiguousarray(a, dtype=np.uint32 if a.dtype.kind == "u" else np.float32)


def write_exr(path: Path, channels: dict[str, np.ndarray], comment: str = "") -> None:
    """Write single-channel (H, W) planes under their names (``R``, ``var.R``, ``N.X`` …), ZIP-compressed: unsigned
    integer planes as UINT channels (ids stay exact), every other plane as float32.

    Planes are copied contiguous first: OpenEXR writes strided views wrongly without complaint.
    """
    import OpenEXR

    planes = {name: exr_plane(a) for name, a in channels.items()}
    shapes = {a.shape for a in planes.values()}
    if len(shapes) != 1 or len(next(iter(shapes))) != 2:
        raise ValueError(f"{path}: every channel must be one (H, W) plane of the same size, got {sorted(shapes)}")
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    if comment:
        header["comment"] = comment

    def write(tmp: Path) -> None:
        with OpenEXR.File(header, planes) as f:
            f.write(str(tmp))

    atomic_write(Path(path), write)


def read_exr(path: Path) -> dict[str, np.ndarray]:
    """The planes of an EXR file by channel name (the inverse of :func:`write_exr`); a :class:`ClaybenchError` for
    a damaged file, with what the OpenEXR library prints of it kept off the terminal."""
    import OpenEXR

    try:
        with _library_stderr_hidden(), OpenEXR.File(str(path), separate_channels=True) as f:
            return {name: np.array(ch.pixels) for name, ch in f.channels().items()}
    except Exception as exc:  # OpenEXR reports damage as several exception types
        raise ClaybenchError(f"{path}: not a readable OpenEXR file ({exc})") from None


def exr_size(path: Path) -> tuple[int, int, list[str]]:
    """(width, height, channel names) from an EXR file's header alone; a :class:`ClaybenchError` where it has none."""
    import OpenEXR

    try:
        with _library_stderr_hidden(), OpenEXR.File(str(path), header_only=True) as f:
            header = f.header()
            lo, hi = header["dataWindow"]
            return int(hi[0] - lo[0] + 1), int(hi[1] - lo[1] + 1), [c.name for c in header["channels"]]
    except Exception as exc:
        raise ClaybenchError(f"{path}: not a readable OpenEXR file ({exc})") from None


@contextlib.contextmanager
def _library_stderr_hidden():
    """File descriptor 2 sent to a temporary file for the block: the OpenEXR library prints warnings of its own
    about damaged files, which the error raised for them already says."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with tempfile.TemporaryFile() as sink:
            os.dup2(sink.fileno(), 2)
            try:
                yield
            finally:
                os.dup2(saved, 2)
    finally:
        os.close(saved)
