"""acejax.mapping: the spatial substrate of ACE (paper §III, §IV-D; Eq. 1–2, 21–22), pure JAX.

One slot's functions, ``jax.vmap``-ed for a batch (``map_step_batch`` is the jitted batch):

- :func:`init_map` → :class:`MapState` (TSDF int8/uint8 voxels, explored / obstacle / coverage /
  island maps), :func:`integrate` (windowed projective TSDF, Eq. 1, 2-D maps, island),
  :func:`coverage` (C_t, Eq. 21), :func:`frontiers` → :class:`Frontiers` (Eq. 2, κ of Eq. 22),
  :func:`frontier_view_poses` (poses for I(F)), :func:`map_step` (all of them in order).
- :mod:`acejax.mapping.reference`: the plain NumPy reference (tests and benchmarks only).
"""

from acejax.mapping.coverage import coverage
from acejax.mapping.frontiers import Frontiers, frontiers, kappa
from acejax.mapping.state import (DepthViews, MapBoundsError, MapSpec, MapState, init_map,
                                  select_slots)
from acejax.mapping.step import map_step, map_step_batch
from acejax.mapping.tsdf import FREE, OCCUPIED, UNKNOWN, integrate, voxel_classes
from acejax.mapping.views import frontier_view_poses

__all__ = [
    "DepthViews", "FREE", "Frontiers", "MapBoundsError", "MapSpec", "MapState", "OCCUPIED",
    "UNKNOWN", "coverage", "frontier_view_poses", "frontiers", "init_map", "integrate", "kappa",
    "map_step", "map_step_batch", "select_slots", "voxel_classes",
]
