"""The whole per-step mapping update of one slot, and its batched, jit-compiled form."""

from __future__ import annotations

import functools

import jax

from acejax.mapping.coverage import coverage
from acejax.mapping.frontiers import Frontiers, frontiers
from acejax.mapping.state import MapState
from acejax.mapping.tsdf import integrate


def map_step(map_: MapState, obs, agent_pose: jax.Array, coverage_range_m=None
             ) -> tuple[MapState, Frontiers]:
    """integrate (TSDF, 2-D maps, island) → coverage (Eq. 21) → frontiers with κ (Eq. 22).

    One slot: obs holds depth [V, H, W], K [V, 3, 3], T_c2w [V, 4, 4]; agent_pose f32 [3].
    """
    map_ = integrate(map_, obs)
    map_ = coverage(map_, obs, coverage_range_m)
    return map_, frontiers(map_, agent_pose)


@functools.partial(jax.jit, donate_argnums=(0,))
def map_step_batch(map_: MapState, obs, agent_pose: jax.Array, coverage_range_m: jax.Array
                   ) -> tuple[MapState, Frontiers]:
    """:func:`map_step` over a leading slot axis B (maps donated: updated in place).

    map_ MapState [B], obs [B, V, ...], agent_pose [B, 3], coverage_range_m f32 [B].
    """
    return jax.vmap(map_step)(map_, obs, agent_pose, coverage_range_m)
