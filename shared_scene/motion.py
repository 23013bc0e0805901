"""Where an instance is at time t: the one rigid-motion formula both renderers and the TAA reprojection use.

``x_world(t) = T + v t + s · exp(ω t) · R₀ · x_model``: the instance's ``translation`` T moves at the linear
velocity v, and the model turns about its own origin (the pivot, at T + v t) at the angular velocity ω (axis ·
rad/s, world frame), starting from its ``rotation`` R₀; ``exp(ω t)`` is the rotation by angle |ω| t about ω / |ω|.
t = 0 is the instant of frame 0 and of the ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .primitives import rotation_matrix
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
