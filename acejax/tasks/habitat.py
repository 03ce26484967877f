"""Habitat frame conversion: Habitat is y-up with the agent looking along -z; acejax is z-up
with yaw about +z from +x.

Position: (x, y, z)_habitat → (x, −z, y). This is a proper rotation (+90° about x), so
handedness is kept. A Habitat agent rotated by θ about +y looks along (−sin θ, 0, −cos θ), which
maps to (−sin θ, cos θ, 0): yaw = θ + π/2.
"""

from __future__ import annotations

import math

import numpy as np


def position_from_habitat(p) -> np.ndarray:
    """[..., 3] Habitat y-up positions → [..., 3] z-up positions."""
    p = np.asarray(p, dtype=np.float64)
    return np.stack([p[..., 0], -p[..., 2], p[..., 1]], -1).astype(np.float32)


def position_to_habitat(p) -> np.ndarray:
    p = np.asarray(p, dtype=np.float64)
    return np.stack([p[..., 0], p[..., 2], -p[..., 1]], -1).astype(np.float32)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def yaw_from_habitat_quaternion(q, order: str = "xyzw") -> float:
    """Yaw (radians, about +z from +x) of an agent whose Habitat rotation is quaternion ``q``.

    Habitat's episode files store [x, y, z, w]; A-EQA question files (as distributed with the
    3D-Mem release) store [w, x, y, z]. Only the heading matters for an agent: the forward
    vector (0, 0, −1) is rotated by ``q`` and its ground-plane angle is taken.
    """
    q = np.asarray(q, dtype=np.float64)
    if q.shape != (4,):
        raise ValueError(f"quaternion must have 4 components, got shape {q.shape}")
    if order == "xyzw":
        x, y, z, w = q
    elif order == "wxyz":
        w, x, y, z = q
    else:
        raise ValueError(f"unknown quaternion order {order!r}")
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if n < 1e-9:
        raise ValueError("zero quaternion")
    x, y, z, w = x / n, y / n, z / n, w / n
    # Third column of the rotation matrix, negated: R·(0, 0, -1).
    fx = -(2 * (x * z + w * y))
    fz = -(1 - 2 * (x * x + y * y))
    # Habitat forward (fx, ·, fz) → z-up (fx, −fz).
    return _wrap(math.atan2(-fz, fx))


def yaw_to_habitat_quaternion(yaw: float) -> list[float]:
    """Inverse of :func:`yaw_from_habitat_quaternion` for a pure heading, as [x, y, z, w]."""
    theta = yaw - math.pi / 2
    return [0.0, math.sin(theta / 2), 0.0, math.cos(theta / 2)]
