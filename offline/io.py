"""Reference sets on disk: a folder of ``reference.exr`` (channels in :mod:`offline.reference`), sRGB previews and
``reference.json`` (what was rendered: the scene, the resolution and every :class:`ReferenceSettings` field)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from shared_scene.errors import ClaybenchError
from shared_scene.files import read_document, refuse_existing, write_document
from shared_scene.imageio import linear_to_srgb, read_exr, write_exr, write_png

from .reference import ReferenceSet

OUTPUTS = ("reference.exr", "radiance.png", "ao.png", "normal.png", "albedo.png", "reference.json")
FORMAT = "claybench-reference"


def write_reference(ref: ReferenceSet, out_dir: Path, overwrite: bool = False) -> list[Path]:
    """The EXR, the previews and ``reference.json`` (written last: a folder with it is complete); refuses to replace
    files unless asked."""
    targets = [Path(out_dir) / name for name in OUTPUTS]
    refuse_existing(targets, overwrite)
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
    write_document(targets[5], FORMAT, ref.meta())
    return targets


def is_complete(folder: Path) -> bool:
    """Whether ``folder`` holds a reference set :func:`write_reference` finished."""
    return (Path(folder) / OUTPUTS[-1]).is_file()


def read_reference(folder: Path) -> ReferenceSet:
    """The reference set of a folder :func:`write_reference` wrote."""
    folder = Path(folder)
    meta = read_document(folder / OUTPUTS[-1], FORMAT, "claybench gt")
    exr = folder / OUTPUTS[0]
    if not exr.is_file():
        raise ClaybenchError(f"{exr}: no such file; is {folder} the output of `claybench gt`?")
    try:
        return ReferenceSet.from_channels(read_exr(exr), meta, str(folder))
    except KeyError as exc:
        raise ClaybenchError(f"{folder}: {exc.args[0]}: missing from reference.json or reference.exr") from None
