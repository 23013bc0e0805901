"""A brush's mini point clouds: for each side k = 1, 2, 4, …, :data:`MAX_SIDE`, the k × k samples of the splat's
square at ``((a + ½) / k, (b + ½) / k)``, each carrying the brush's alpha averaged over its cell (a box filter of
:data:`SUPERSAMPLE`² evaluations of :meth:`shared_scene.splat_brush.Brush.alpha` per cell of the finest level),
so that the expected coverage of a cell is the brush's mean alpha there at every size."""

from __future__ import annotations

import numpy as np

from shared_scene.splat_brush import Brush

MAX_SIDE = 64  # samples along a side of the finest mini cloud
LEVELS = 7  # k = 1, 2, …, 64
SUPERSAMPLE = 4  # evaluations per side of a finest cell


def level_offsets() -> np.ndarray:
    """Where each level's samples start in :func:`mini_clouds`' array: ``Σ_{l' < l} 4^l'``."""
    return np.concatenate([[0], np.cumsum(4 ** np.arange(LEVELS))[:-1]]).astype(np.uint32)


def mini_clouds(brush: Brush) -> np.ndarray:
    """Every level's sample alphas, level by level, each row-major (sample ``a + k b``) (module docstring)."""
    n = MAX_SIDE * SUPERSAMPLE
    t = (np.arange(n) + 0.5) / n
    u, v = np.meshgrid(t, t)  # [v, u]
    fine = brush.alpha(u, v)
    out = []
    for level in range(LEVELS):
        k = 1 << level
        out.append(fine.reshape(k, n // k, k, n // k).mean(axis=(1, 3)).reshape(-1))
    return np.concatenate(out).astype(np.float32)
