"""Where an instance is at time t: the one rigid-motion formula both renderers and the TAA reprojection use.

``x_world(t) = T + v t + s · exp(ω t) · R₀ · x_model``: the instance's ``translation`` T moves at the linear
velocity v, and the model turns about its own origin (the pivot, at T + v t) at the angular velocity ω (axis ·
rad/s, world frame), starting from its ``rotation`` R₀; ``exp(ω t)`` is the rotation by angle |ω| t about ω / |ω|.
t = 0 is the instant of frame 0 and of the ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .primitives import rotation_matrix

if TYPE_CHECKING:  # scene.py poses its instances with this module
    from .scene import Instance


@dataclass(frozen=True)
class Pose:
    rotation: np.ndarray  # (3, 3)
    translation: np.ndarray  # (3,)
    scale: float

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Model-space points (N, 3) → world."""
        return self.translation + self.scale * np.asarray(points) @ self.rotation.T


def axis_angle_matrix(omega: np.ndarray) -> np.ndarray:
    """``exp(ω)``: Rodrigues' rotation by |ω| about ω / |ω| (the identity for ω = 0)."""
    angle = float(np.linalg.norm(omega))
    if angle == 0.0:
        return np.eye(3)
    k = np.asarray(omega, dtype=np.float64) / angle
    cross = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * cross + (1 - np.cos(angle)) * cross @ cross


def instance_pose(inst: Instance, t: float) -> Pose:
    """The instance's pose at time ``t`` seconds (module docstring)."""
    rotation = rotation_matrix(inst.rotation)
    translation = np.asarray(inst.translation, dtype=np.float64)
    if inst.motion is not None:
        rotation = axis_angle_matrix(np.asarray(inst.motion.angular) * t) @ rotation
        translation = translation + np.asarray(inst.motion.linear) * t
    return Pose(rotation, translation, float(inst.scale))


def matrix_quaternion(rotation: np.ndarray) -> tuple[float, float, float, float]:
    """The unit quaternion (w, x, y, z), w ≥ 0, of a rotation matrix R: the inverse of
    :func:`shared_scene.primitives.rotation_matrix`. Shepperd's method, from the largest of
    ``4w² = 1 + tr R``, ``4x² = 1 + R₀₀ - R₁₁ - R₂₂``, ``4y² = 1 - R₀₀ + R₁₁ - R₂₂``, ``4z² = 1 - R₀₀ - R₁₁ + R₂₂``
    (so the division is well conditioned), the other three by ``4wx = R₂₁ - R₁₂``, ``4wy = R₀₂ - R₂₀``,
    ``4wz = R₁₀ - R₀₁``, ``4xy = R₀₁ + R₁₀``, ``4xz = R₀₂ + R₂₀``, ``4yz = R₁₂ + R₂₁``."""
    r = np.asarray(rotation, dtype=np.float64)
    squares = 1.0 + np.array([r.trace(), *(2 * r[i, i] - r.trace() for i in range(3))])
    big = int(np.argmax(squares))
    skew = (r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1])  # 4w·(x, y, z)
    sym = {(0, 1): r[0, 1] + r[1, 0], (0, 2): r[0, 2] + r[2, 0], (1, 2): r[1, 2] + r[2, 1]}  # 4·(xy, xz, yz)
    four = 2.0 * np.sqrt(squares[big])  # 4 × the largest component
    q = np.empty(4)
    q[big] = four / 4.0
    for other in range(4):
        if other != big:
            lo, hi = sorted((big, other))
            q[other] = (skew[hi - 1] if lo == 0 else sym[(lo - 1, hi - 1)]) / four
    q /= np.linalg.norm(q)
    return tuple(float(c) for c in (q if q[0] >= 0 else -q))
