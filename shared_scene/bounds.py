"""The boxes that bound a model's field: each add's world box, the sculpture's nominal extent, and a box that
provably contains the surface (:func:`surface_margins`: how far smooth adds can push it out of their boxes), from
the edits' own bounds (:mod:`shared_scene.primitives`) and the fold's rules (DESIGN.md, "The SDF field"), in NumPy.
It lies beside the field's Dr.Jit package (:mod:`shared_scene.field`), not in it: the scene's records use it, and
they load without Dr.Jit.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .primitives import world_bounds

_BOX_MEMO: dict[int, tuple] = {}  # id(edits) → (edits, boxes); holding the tuple keeps its id from being reused
_BOX_MEMO_SIZE = 16


@dataclass(frozen=True)
class Boxes:
    """An edit tuple's boxes (:meth:`shared_scene.scene.Model.extent` and ``bounds`` return the first two):
    ``extent``, the adds' boxes grown by blend / 4; ``bounds``, their hull grown by :func:`surface_margins`; and the
    adds' world boxes."""

    extent: tuple[np.ndarray, np.ndarray]
    bounds: tuple[np.ndarray, np.ndarray]
    adds: np.ndarray  # (N,) positions of the adds in the edit tuple
    lo: np.ndarray  # (N, 3) their world boxes
    hi: np.ndarray


def edit_boxes(edits: tuple, base: tuple | None = None, changed: Sequence[int] = ()) -> Boxes:
    """The :class:`Boxes` of an edit tuple, memoised by identity, least recently used out (edits are immutable;
    large models ask for their boxes at every evaluation). ``base``: an edit tuple with the same operations that
    differs from ``edits`` only at the positions ``changed`` (an animated snapshot's edits and the model's), whose
    adds' world boxes are reused for the unchanged ones."""
    entry = _BOX_MEMO.pop(id(edits), None)
    if entry is not None and entry[0] is edits:
        _BOX_MEMO[id(edits)] = entry
        return entry[1]
    positions = np.flatnonzero([e.op == "add" for e in edits])
    adds = [edits[i] for i in positions]
    if base is None:
        lo, hi = world_bounds(adds)
    else:
        known = edit_boxes(base)
        lo, hi = known.lo.copy(), known.hi.copy()
        rows = np.flatnonzero(np.isin(positions, changed))
        if len(rows):
            lo[rows], hi[rows] = world_bounds([adds[r] for r in rows])
    pad = np.array([e.blend for e in adds])[:, None] / 4.0
    extent = ((lo - pad).min(axis=0), (hi + pad).max(axis=0))
    margins = surface_margins(adds, lo, hi)
    boxes = Boxes(extent, (lo.min(axis=0) - margins[0], hi.max(axis=0) + margins[1]), positions, lo, hi)
    if len(_BOX_MEMO) >= _BOX_MEMO_SIZE:
        _BOX_MEMO.pop(next(iter(_BOX_MEMO)))
    _BOX_MEMO[id(edits)] = (edits, boxes)
    return boxes


SMIN_DROP, SMIN_REACH = 0.25, 1.25  # smin lowers by at most r/4; an add at distance > R + 5r/4 cannot pull below R


def surface_margins(adds, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(2, 3) margins, ``[0]`` below and ``[1]`` above the hull [min lo, max hi] of the adds' boxes (lo, hi: each
    (N, 3)), such that the field is positive at every point beyond them: the surface lies in the hull so grown.

    Proof, for a point p beyond the face ``x = X + m`` of the hull (any face alike). p is at least
    ``m + g_j`` from add j's box, ``g_j = X - hi_j.x`` its gap to that face, so ``q_j = s_j floor_j((m + g_j) /
    s_j)`` (scale s_j, :meth:`EditBase.distance_floor`) bounds its world distance d_j from below. Three facts about
    the fold: ``smin(a, b, r) ≥ min(a, b) - r/4``, with equality to ``min(a, b)`` when ``|a - b| ≥ r``; a subtract
    never lowers the field (``smax(a, -d, r) ≥ a``); a paint leaves it unchanged. Let N be the smallest set of adds
    with ``q_j ≤ Q + 5 r_j / 4`` for all j in N, ``Q = Σ_N r_j / 4`` (a least fixed point), and require
    ``q_j > Q + r_j / 4`` on N. By induction over the fold, ``acc > Q_k`` after each step, Q_k the sum of ``r_j / 4``
    over the adds of N still to come: an add j in N gives ``acc ≥ min(acc', d_j) - r_j/4 > Q_k`` from
    ``acc' > Q_k + r_j/4`` and ``d_j ≥ q_j > Q + r_j/4``; an add j outside N has ``d_j > Q_k + 5 r_j / 4``, so either
    ``|acc' - d_j| ≥ r_j`` and ``acc = min(acc', d_j) > Q_k``, or ``acc' > d_j - r_j > Q_k + r_j/4`` and
    ``acc ≥ min(acc', d_j) - r_j/4 > Q_k``. The fold starts at +∞ and ends with Q = 0: f(p) > 0. Each margin is
    the smallest m for which the requirement holds, found by bisection; hard adds alone need none (f = min_j d_j).
    """
    blend = np.array([e.blend for e in adds], dtype=np.float64)
    if not blend.any():
        return np.zeros((2, 3))
    linear = np.array([e.floor_slope is not None for e in adds])
    slope = np.array([e.floor_slope or 0.0 for e in adds])
    curved = [(i, e) for i, e in enumerate(adds) if e.floor_slope is None]

    def holds(distance: np.ndarray) -> bool:
        q = np.where(linear, slope * distance, 0.0)  # a linear floor is scale-invariant: s · k (x / s) = k x
        for i, e in curved:
            q[i] = e.scale * e.distance_floor(distance[i] / e.scale)
        return _clear_of_the_surface(q, blend)

    def margin(gap: np.ndarray) -> float:
        top = float(blend.max()) * SMIN_REACH
        while not holds(top + gap):
            top *= 2.0
        bottom = 0.0
        for _ in range(48):
            mid = 0.5 * (bottom + top)
            bottom, top = (bottom, mid) if holds(mid + gap) else (mid, top)
        return top

    out = np.empty((2, 3))
    for axis in range(3):
        out[0, axis] = margin(lo[:, axis] - lo[:, axis].min())
        out[1, axis] = margin(hi[:, axis].max() - hi[:, axis])
    return out


def _clear_of_the_surface(q: np.ndarray, blend: np.ndarray) -> bool:
    """The requirement of :func:`surface_margins` at world-distance floors ``q``: ``q_j > Q + r_j / 4`` on N, where
    with ``key = q - 5 r / 4`` the adds join N in order of key (a stable sort) while their key is ≤ the sum of
    ``r / 4`` over those before them, and Q is that sum over N. A place in the order depends only on the smaller
    keys, so only the smallest keys are sorted (those up to the ``size``-th smallest, ties included), four times
    more each round until N closes among them; a round that does not close puts them all in N, so Q is at least
    their sum and one of them already too near for it answers no."""
    key, drop = q - SMIN_REACH * blend, SMIN_DROP * blend
    size = min(len(key), 256)
    while True:
        if size < len(key):
            candidates = np.flatnonzero(key <= np.partition(key, size - 1)[size - 1])
        else:
            candidates = np.arange(len(key))
        order = candidates[np.argsort(key[candidates], kind="stable")]
        partial = np.concatenate([[0.0], np.cumsum(drop[order])])
        closed = np.flatnonzero(key[order] > partial[:-1])
        if len(closed) or len(order) == len(key):
            near = order[: int(closed[0]) if len(closed) else len(order)]
            return bool(np.all(q[near] > partial[len(near)] + drop[near]))
        if np.any(q[order] <= partial[-1] + drop[order]):
            return False
        size *= 4
