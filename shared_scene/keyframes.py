"""Keyframe interpolation: cubic Hermite splines (Catmull-Rom or monotone tangents) and piecewise slerp.

Keys are ``(t_k, p_k)``, k = 0 … K-1, times strictly increasing; values are float64 arrays (K,) or (K, D). Every
interpolant passes through its keys and is constant before the first key and after the last:
``p(t) = p_0`` for ``t ≤ t_0``, ``p(t) = p_{K-1}`` for ``t ≥ t_{K-1}``. On key interval k, ``h = t_{k+1} - t_k``
and ``s = (t - t_k) / h ∈ [0, 1]``.
"""

from __future__ import annotations

import numpy as np


def _keys(times, values) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(times, dtype=np.float64), np.asarray(values, dtype=np.float64)


def _interval(times: np.ndarray, t) -> tuple[np.ndarray, np.ndarray]:
    """(k, s) for each instant of ``t``: the key interval ``[t_k, t_{k+1}]`` holding it (the first or last one
    outside the keys) and ``s = (t - t_k) / (t_{k+1} - t_k)`` clamped to [0, 1]. Needs K ≥ 2."""
    t = np.asarray(t, dtype=np.float64)
    k = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
    s = np.clip((t - times[k]) / (times[k + 1] - times[k]), 0.0, 1.0)
    return k, s


def _per_key(s: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``s`` shaped to broadcast against one key's value (trailing value axes)."""
    return s.reshape(s.shape + (1,) * (values.ndim - 1))


def catmull_rom_tangents(times, values) -> np.ndarray:
    """Non-uniform finite-difference tangents ``m_k = (p_{k+1} - p_{k-1}) / (t_{k+1} - t_{k-1})``, one-sided at
    the ends (``m_0 = (p_1 - p_0) / (t_1 - t_0)``, ``m_{K-1} = (p_{K-1} - p_{K-2}) / (t_{K-1} - t_{K-2})``); zero for
    one key."""
    times, values = _keys(times, values)
    if len(times) < 2:
        return np.zeros_like(values)
    m = np.empty_like(values)
    m[1:-1] = (values[2:] - values[:-2]) / _per_key(times[2:] - times[:-2], values)
    m[0] = (values[1] - values[0]) / (times[1] - times[0])
    m[-1] = (values[-1] - values[-2]) / (times[-1] - times[-2])
    return m


def fritsch_carlson_tangents(times, values) -> np.ndarray:
    """:func:`catmull_rom_tangents` limited (Fritsch & Carlson 1980) so that the Hermite spline is monotone on each
    key interval, hence stays within the range of the interval's two keys. Per component, with secants
    ``δ_k = (p_{k+1} - p_k) / h_k``: ``m_k = 0`` where ``δ_{k-1} δ_k ≤ 0`` (a local extremum or a flat interval
    beside key k); then with ``α_k = m_k / δ_k``, ``β_k = m_{k+1} / δ_k`` and ``τ_k = min(1, 3 / √(α_k² + β_k²))``
    on each interval (τ = 1 where δ_k = 0), ``m_k ← m_k · min(τ_{k-1}, τ_k)``, which puts every (α, β) in the
    circle of radius 3, a region of monotonicity."""
    times, values = _keys(times, values)
    m = catmull_rom_tangents(times, values)
    if len(times) < 2:
        return m
    delta = np.diff(values, axis=0) / _per_key(np.diff(times), values)
    m[1:-1] = np.where(delta[:-1] * delta[1:] > 0, m[1:-1], 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        radius = np.hypot(m[:-1] / delta, m[1:] / delta)
        tau = np.where(delta != 0, np.minimum(1.0, 3.0 / radius), 1.0)
    limit = np.ones_like(m)
    limit[:-1] = tau
    limit[1:] = np.minimum(limit[1:], tau)
    return m * limit


def hermite(times, values, t, monotone: bool = False) -> np.ndarray:
    """The cubic Hermite spline through the keys at the instants ``t`` (scalar or array; result shape
    ``t.shape + values.shape[1:]``): on interval k,
    ``p(t) = h00(s) p_k + h10(s) h m_k + h01(s) p_{k+1} + h11(s) h m_{k+1}`` with ``h00 = 2s³ - 3s² + 1``,
    ``h10 = s³ - 2s² + s``, ``h01 = -2s³ + 3s²``, ``h11 = s³ - s²``. Tangents m: :func:`catmull_rom_tangents`, or
    with ``monotone`` :func:`fritsch_carlson_tangents`, and the result clipped to the interval's key range (which
    it cannot leave but by rounding). C¹ at interior keys."""
    times, values = _keys(times, values)
    if len(times) == 1:
        return np.broadcast_to(values[0], np.shape(t) + values.shape[1:]).copy()
    m = fritsch_carlson_tangents(times, values) if monotone else catmull_rom_tangents(times, values)
    k, s = _interval(times, t)
    h = _per_key(times[k + 1] - times[k], values)
    s = _per_key(s, values)
    s2, s3 = s * s, s * s * s
    p0, p1 = values[k], values[k + 1]
    p = (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * h * m[k] + (3 * s2 - 2 * s3) * p1 + (s3 - s2) * h * m[k + 1]
    if monotone:
        p = np.clip(p, np.minimum(p0, p1), np.maximum(p0, p1))
    return p


def slerp(q0, q1, s) -> np.ndarray:
    """Spherical linear interpolation of quaternions along the shortest arc, for ``s`` in [0, 1] (scalar or array;
    result (..., 4)): with q0, q1 normalised and q1 negated when ``q0 · q1 < 0``, ``θ = arccos(q0 · q1)`` and
    ``q(s) = (sin((1 - s) θ) q0 + sin(s θ) q1) / sin θ``, normalised; the normalised chord
    ``(1 - s) q0 + s q1`` where θ < 1e-6. The angle from q0 is s θ: constant angular speed."""
    q0, q1 = _keys(q0, q1)
    q0 = q0 / np.linalg.norm(q0, axis=-1, keepdims=True)
    q1 = q1 / np.linalg.norm(q1, axis=-1, keepdims=True)
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    theta = np.arccos(np.clip(np.abs(dot), 0.0, 1.0))
    s = np.asarray(s, dtype=np.float64)[..., None]
    small = theta < 1e-6
    sin_theta = np.where(small, 1.0, np.sin(theta))
    w0 = np.where(small, 1.0 - s, np.sin((1.0 - s) * theta) / sin_theta)
    w1 = np.where(small, s, np.sin(s * theta) / sin_theta)
    q = w0 * q0 + w1 * q1
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def slerp_keys(times, quaternions, t) -> np.ndarray:
    """Piecewise :func:`slerp` through quaternion keys (K, 4) at the instants ``t``: on interval k,
    ``slerp(q_k, q_{k+1}, s)``; the normalised first or last key outside the keys."""
    times, quaternions = _keys(times, quaternions)
    if len(times) == 1:
        q = quaternions[0] / np.linalg.norm(quaternions[0])
        return np.broadcast_to(q, np.shape(t) + (4,)).copy()
    k, s = _interval(times, t)
    return slerp(quaternions[k], quaternions[k + 1], s)
