"""Shared fixtures: a small map grid, a synthetic room with a door and furniture, and a short
walk of panoramas through it (depth ray-cast analytically by :mod:`.scenes`)."""

import numpy as np
import pytest

from acejax.config import CameraConfig, MapConfig

from .scenes import panorama, room_boxes

# 8 m × 8 m × 3.2 m at 0.1 m (80 is not a multiple of 32, so bit-packed rows carry padding)
SMALL = MapConfig(extent_xy_m=8.0, max_frontier_cells=512)
CAM = CameraConfig(width=64, height=64)
ROOM_BOUNDS = (np.array([-0.5, -0.5, 0.0]), np.array([6.5, 5.5, 2.6]))
TABLE = ((3.6, 1.0, 0.0), (4.6, 1.8, 0.75))
WALK = ((2.33, 2.07, 0.3), (3.12, 3.64, 1.2), (4.71, 3.93, -0.4))


@pytest.fixture(scope="session")
def room():
    return room_boxes(size=(6.0, 5.0), door=(2.0, 3.0), extra=[TABLE])


@pytest.fixture(scope="session")
def walk(room):
    """[(agent_pose [3], (depth [V, H, W], K [V, 3, 3], T_c2w [V, 4, 4])), ...]."""
    return [(np.array(p, np.float32), panorama(room, p[:2], p[2], CAM)) for p in WALK]
