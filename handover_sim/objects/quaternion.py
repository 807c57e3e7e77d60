"""Small rotation helpers of the object schema: unit quaternions (w, x, y, z)."""

from __future__ import annotations

import math

import numpy as np

Quat = tuple[float, float, float, float]

#: The identity rotation.
IDENTITY: Quat = (1.0, 0.0, 0.0, 0.0)


def side_vector(side: str) -> np.ndarray:
    """Unit vector of a side name such as ``"+x"`` or ``"-z"``."""
    vector = np.zeros(3)
    vector["xyz".index(side[1])] = 1.0 if side[0] == "+" else -1.0
    return vector


def quat_to_matrix(quat: Quat) -> np.ndarray:
    """3×3 rotation matrix of a unit quaternion."""
    w, x, y, z = quat
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def quat_multiply(a: Quat, b: Quat) -> Quat:
    """Hamilton product ``a ⊗ b``."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return (
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    )


def normalised(quat: tuple[float, ...]) -> Quat | None:
    """``quat`` scaled to unit length; None for a zero quaternion."""
    norm = float(np.linalg.norm(quat))
    if norm == 0:
        return None
    return tuple(q / norm for q in quat)  # type: ignore[return-value]


#: Rotation taking a part's z axis onto the object's x, y or z axis.
AXIS_QUATS: dict[str, Quat] = {
    "z": IDENTITY,
    "x": (math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0),
    "y": (math.sqrt(0.5), -math.sqrt(0.5), 0.0, 0.0),
}


def direction_quat(direction: np.ndarray) -> Quat:
    """Shortest rotation taking +z onto the unit vector ``direction``."""
    z = np.array([0.0, 0.0, 1.0])
    cross = np.cross(z, direction)
    dot = float(np.dot(z, direction))
    if dot < -1 + 1e-12:
        return (0.0, 1.0, 0.0, 0.0)
    quat = np.array([1.0 + dot, *cross])
    return tuple(quat / np.linalg.norm(quat))  # type: ignore[return-value]
