"""The quadratic error function of dual contouring: where a cell's tangent planes meet.

A cell whose surface crosses edges at points ``p_i`` with unit normals ``n_i`` has the QEF
``E(x) = Σ (n_i · (x - p_i))²`` (Ju et al., "Dual Contouring of Hermite Data", 2002). It is minimised about the mass
point ``c = mean p_i``: ``x = c + (AᵀA)⁺ Aᵀ(b - A c)`` with rows ``A_i = n_iᵀ``, ``b_i = n_i · p_i`` and the
pseudo-inverse dropping eigenvalues of ``AᵀA`` below :data:`TRUNCATION` × the largest (Lindstrom's truncated SVD), so
a flat cell moves only along its normal and an edge cell only across its edge. ``AᵀA``'s second eigenvalue over its
first is ``tan²(θ/2)`` for two planes at angle θ with as many crossings each: :func:`feature_rank` counts a cell as
sharp (rank ≥ 2) when the normals turn by more than :data:`FEATURE_ANGLE_DEG`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

TRUNCATION = 0.02  # relative eigenvalue below which a direction of AᵀA is left to the mass point
FEATURE_ANGLE_DEG = 30.0  # normals turning by more than this within a cell make it a feature (edge, corner)


@dataclass(frozen=True)
class Quadrics:
    """Per-cell sums of the Hermite data: ``ata`` (C, 3, 3) = Σ n nᵀ, ``atb`` (C, 3) = Σ n (n·p), ``mass`` (C, 3) =
    Σ p, ``normal`` (C, 3) = Σ n and ``count`` (C,)."""

    ata: np.ndarray
    atb: np.ndarray
    mass: np.ndarray
    normal: np.ndarray
    count: np.ndarray

    @classmethod
    def accumulate(cls, cells: int, cell: np.ndarray, p: np.ndarray, n: np.ndarray) -> Quadrics:
        """The sums over the crossings ``(p[k], n[k])`` of each cell ``cell[k]`` in ``[0, cells)``."""

        def total(weights: np.ndarray) -> np.ndarray:
            return np.bincount(cell, weights, minlength=cells)

        ata = np.stack([np.stack([total(n[:, i] * n[:, j]) for j in range(3)], -1) for i in range(3)], -2)
        d = np.einsum("ij,ij->i", n, p)

        def vector(columns) -> np.ndarray:
            return np.stack([total(col) for col in columns], -1)

        return cls(ata, vector(n.T * d), vector(p.T), vector(n.T), total(np.ones(len(cell))))

    @cached_property
    def eigen(self) -> tuple[np.ndarray, np.ndarray]:
        """``AᵀA``'s eigenvalues (C, 3), ascending, and eigenvectors (C, 3, 3), one per column."""
        return np.linalg.eigh(self.ata)

    def feature_rank(self) -> np.ndarray:
        """(C,) 1 for a smooth cell, 2 for an edge, 3 for a corner: eigenvalues of ``AᵀA`` above
        ``tan²(FEATURE_ANGLE_DEG / 2)`` × the largest (module docstring)."""
        lam = self.eigen[0]
        ratio = np.tan(np.radians(FEATURE_ANGLE_DEG) / 2) ** 2
        return 1 + np.count_nonzero(lam[:, :2] > ratio * lam[:, 2:3], axis=-1)

    def minimiser(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """(C, 3) the truncated least-squares minimiser of each cell's QEF about its mass point; where it is a line
        (an edge: one direction truncated), the point of that line inside the cell's box ``[lo, hi]`` nearest to it,
        or the point nearest the box's centre where the line passes by, so the vertices along an edge keep the order
        of their cells."""
        c = self.mass / self.count[:, None]
        lam, v = self.eigen
        keep = lam > TRUNCATION * lam[:, 2:3]
        inverse = np.where(keep, 1.0 / np.where(keep, lam, 1.0), 0.0)
        residual = self.atb - np.einsum("cij,cj->ci", self.ata, c)
        x = c + np.einsum("cij,cj,cj->ci", v, inverse, np.einsum("cji,cj->ci", v, residual))
        line = keep.sum(-1) == 2
        d = v[:, :, 0]  # the truncated direction: along the edge
        with np.errstate(divide="ignore", invalid="ignore"):
            s0, s1 = (lo - x) / d, (hi - x) / d
        enter = np.nanmax(np.where(d != 0, np.minimum(s0, s1), -np.inf), -1)
        leave = np.nanmin(np.where(d != 0, np.maximum(s0, s1), np.inf), -1)
        nearest_centre = np.einsum("ci,ci->c", 0.5 * (lo + hi) - x, d)
        s = np.where(enter <= leave, np.clip(0.0, enter, leave), nearest_centre)
        return np.where(line[:, None], x + s[:, None] * d, x)
