"""Small rotation helpers shared by the backends (one convention everywhere)."""

from __future__ import annotations

import math

import numpy as np


def quat_to_rpy(w: float, x: float, y: float, z: float) -> np.ndarray:
    """Roll, pitch, yaw (x-y-z extrinsic, as ``pybullet.getEulerFromQuaternion``)."""
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    sin_pitch = max(-1.0, min(1.0, 2.0 * (w * y - z * x)))
    pitch = math.asin(sin_pitch)
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.array([roll, pitch, yaw])


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """3×3 rotation matrix of the unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def quat_multiply(a, b) -> tuple[float, float, float, float]:
    """The Hamilton product ``a ⊗ b`` of quaternions (w, x, y, z): rotation b, then a."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return (
        float(w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2),
        float(w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2),
        float(w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2),
        float(w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2),
    )
