"""Reference sets on disk: a folder of ``reference.exr`` (channels in :mod:`offline.reference`), sRGB previews and
``reference.json`` (written last: what was rendered, the scene, the resolution, its identity and every
:class:`ReferenceSettings` field, and the EXR's SHA-256, checked on every read)."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from shared_scene.errors import ClaybenchError
from shared_scene.files import check_targets, read_document, write_document
from shared_scene.imageio import linear_to_srgb, read_exr, write_exr, write_png

from .reference import ReferenceSet

META = "reference.json"
OUTPUTS = ("reference.exr", "radiance.png", "ao.png", "normal.png", "albedo.png", META)
FORMAT = "claybench-reference"


def write_reference(ref: ReferenceSet, out_dir: Path, overwrite: bool = False) -> list[Path]:
    """The EXR, the previews and ``reference.json`` (written last: a folder with it is complete); refuses to replace
    files unless asked."""
    targets = [Path(out_dir) / name for name in OUTPUTS]
    check_targets(targets, overwrite)
    rad, ao, s = ref.radiance, ref.ao, ref.settings
    write_exr(
        targets[0],
        ref.channels(),
        f"claybench ground truth: {s.seeds} seeds x {s.spp} spp, AO distance {s.ao_distance}",
    )
    write_png(targets[1], linear_to_srgb(rad.mean))
    write_png(targets[2], linear_to_srgb(np.repeat(ao.mean[..., None], 3, -1)))
    write_png(targets[3], 0.5 + 0.5 * ref.aovs.normal)
    write_png(targets[4], linear_to_srgb(ref.aovs.albedo))
    write_document(targets[5], FORMAT, {**ref.meta(), "exr_sha256": file_sha256(targets[0])})
    return targets


def file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def is_complete(folder: Path) -> bool:
    """Whether ``folder`` holds a reference set :func:`write_reference` finished."""
    return (Path(folder) / META).is_file()


def read_reference(folder: Path) -> ReferenceSet:
    """The reference set of a folder :func:`write_reference` wrote; a :class:`ClaybenchError` naming the file when
    the EXR is missing, does not match the SHA-256 recorded in ``reference.json``, or holds non-finite values."""
    folder = Path(folder)
    meta = read_document(folder / META, FORMAT, "claybench gt")
    exr = folder / OUTPUTS[0]
    if not exr.is_file():
        raise ClaybenchError(f"{exr}: no such file; is {folder} the output of `claybench gt`?")
    if meta.get("exr_sha256") != file_sha256(exr):
        raise ClaybenchError(f"{exr}: does not match the SHA-256 in {folder / META} (damaged or replaced)")
    planes = read_exr(exr)
    bad = [name for name, plane in planes.items() if not np.isfinite(plane).all()]
    if bad:
        raise ClaybenchError(f"{exr}: non-finite values in {', '.join(bad[:4])}")
    try:
        return ReferenceSet.from_channels(planes, meta, str(folder))
    except (KeyError, TypeError, ValueError) as exc:
        raise ClaybenchError(f"{folder}: {exc}: missing or malformed in reference.json or reference.exr") from None
