"""The 3D Hilbert curve index of integer grid cells (Skilling, "Programming the Hilbert curve", AIP 2004).

``hilbert_index(cells, bits)`` maps cells of the cube ``[0, 2^bits)³`` one to one onto ``[0, 8^bits)`` so that
consecutive indices are face-adjacent cells. Skilling's transform turns the coordinates into the "transposed"
index (undo the excess rotations level by level, then Gray-encode); the index interleaves its bits, x first.
Every aligned sub-cube of side ``2^k`` is one run of ``8^k`` consecutive indices, which is why sorting voxels by
this index also puts the 4³ bricks in Hilbert order.
"""

from __future__ import annotations

import numpy as np


def hilbert_index(cells: np.ndarray, bits: int) -> np.ndarray:
    """(N, 3) integer cells in ``[0, 2^bits)³`` → (N,) uint64 Hilbert indices (module docstring)."""
    if not 1 <= bits <= 21:
        raise ValueError("bits: the index of 3 × bits must fit 63 bits")
    x = [np.asarray(cells[:, a], dtype=np.uint64).copy() for a in range(3)]
    top = np.uint64(1) << np.uint64(bits - 1)
    q = top
    while q > 1:
        p = q - np.uint64(1)
        for i in range(3):
            high = (x[i] & q) != 0
            t = (x[0] ^ x[i]) & p
            x[0] = np.where(high, x[0] ^ p, x[0] ^ t)
            if i:
                x[i] = np.where(high, x[i], x[i] ^ t)
        q >>= np.uint64(1)
    for i in range(1, 3):
        x[i] ^= x[i - 1]
    t = np.zeros_like(x[0])
    q = top
    while q > 1:
        t = np.where((x[2] & q) != 0, t ^ (q - np.uint64(1)), t)
        q >>= np.uint64(1)
    x = [c ^ t for c in x]
    index = np.zeros_like(x[0])
    for b in range(bits - 1, -1, -1):
        for i in range(3):
            index = (index << np.uint64(1)) | ((x[i] >> np.uint64(b)) & np.uint64(1))
    return index
