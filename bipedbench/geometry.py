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
