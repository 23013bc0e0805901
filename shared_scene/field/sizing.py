"""A job's memory before it runs: band blocks at a resolution, extrapolated from two coarse evaluations, times the
bytes each stage was measured to need per block.

Measured peaks (VmHWM over the process's baseline, LLVM backend, head_1k at 256 and 512):
the evaluator 2.3-2.9 kB per band block, the LOD point clouds 3.5-4.8 kB per level-0 block (every level and the
points included); the ground-truth mesher 6 kB (head_50k at 1024: 10.6 GB for 1.87M blocks).
"""

from __future__ import annotations

import numpy as np

from ..errors import ClaybenchError
from ..memory import available_bytes
from ..scene import Model
from .evaluator import evaluate
from .fold import EditTable

COARSE = (64, 128)  # resolutions of the evaluations that size a job before it runs
EVALUATOR_BYTES_PER_BLOCK = 3_000
POINTS_BYTES_PER_BLOCK = 5_000
MESHER_BYTES_PER_BLOCK = 6_000


def extrapolated_blocks(coarse: tuple[int, int], finer: tuple[int, int], resolution: int) -> float:
    """Band blocks at ``resolution`` from two coarse (resolution, block count) evaluations: blocks grow as
    resolution^e, e fitted to the two (between 2, a smooth surface, and 3); fine detail such as fur gives e > 2."""
    (r1, b1), (r2, b2) = coarse, finer
    e = 2.0 if r2 == r1 or b1 == 0 else float(np.clip(np.log(max(b2, 1) / b1) / np.log(r2 / r1), 2.0, 3.0))
    return b2 * (resolution / r2) ** e


def estimated_blocks(model: Model, resolution: int, table: EditTable | None = None) -> float:
    """Band blocks of ``model`` at ``resolution``, from evaluations at :data:`COARSE` (or less)."""
    table = table or EditTable.of(model.edits)
    sizes = [(r, evaluate(model, r, table=table)[1].BlockCount) for r in sorted({min(c, resolution) for c in COARSE})]
    return extrapolated_blocks(sizes[0], sizes[-1], resolution)


def require_memory(what: str, estimate: float, limit: int | None, advice: str) -> int:
    """``estimate`` bytes as an int; a :class:`ClaybenchError` naming ``what`` when it exceeds ``limit`` (default:
    the memory available now)."""
    cap = available_bytes() if limit is None else limit
    if estimate > cap:
        raise ClaybenchError(
            f"{what} needs about {_size(estimate)}, more than the {_size(cap)} "
            f"{'available' if limit is None else 'allowed'}; {advice}, or raise --memory-limit"
        )
    return int(estimate)


def _size(nbytes: float) -> str:
    return f"{nbytes / 2**30:.1f} GiB" if nbytes >= 2**30 else f"{nbytes / 2**20:.1f} MiB"
