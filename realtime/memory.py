"""What drawing takes per pixel, for the estimates a job checks before it allocates (with the point clouds' per
block: :mod:`shared_scene.field.sizing`).

Measured as the slope of the peak resident set (VmHWM) over the pixel count, LLVM backend, ``tiny`` and
``seq_static`` at 640×360 × 1, 2 and 4:

- one lit frame (``claybench frame``, lighting on: the gbuffer, every layer, the AO, bounce and fog buffers, the
  EXR and PNGs written): 511 and 425 B per pixel between the three sizes;
- a sequence: 509 B per pixel for its first run, 279 for each further run (its TAA histories and frame), 12 for
  each frame × run it holds until it is scored (3 or 6 frames × 1 or 2 runs at 1280×720).

The constants round those up.
"""

from __future__ import annotations

FRAME_BYTES_PER_PIXEL = 512
RUN_BYTES_PER_PIXEL = 320
HELD_FRAME_BYTES_PER_PIXEL = 16


def frame_bytes(pixels: int, runs: int = 1) -> int:
    """A lit frame's bytes at ``pixels``, its ``runs`` runs held together."""
    return pixels * (FRAME_BYTES_PER_PIXEL + (runs - 1) * RUN_BYTES_PER_PIXEL)


def sequence_bytes(pixels: int, frames: int, runs: int) -> int:
    """A sequence's bytes at ``pixels``: ``runs`` runs drawn side by side and ``frames`` × ``runs`` frames held."""
    return frame_bytes(pixels, runs) + pixels * frames * runs * HELD_FRAME_BYTES_PER_PIXEL
