"""Navigation along the ground-truth shortest path (the simulator's motion model).

The agent moves towards a target cell by descending a geodesic distance field computed on the
scene's navigable grid (acejax.world.geodesic), up to ``step_length_m`` of path per decision
step (paper protocol: 1.0 m); the walked path is a shortest path of the 8-connected grid.
Pure JAX, one slot; vmap for B.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

from acejax.world.geodesic import descend


def walk(dist: jax.Array, cell: jax.Array, cell_m: float, step_length_m: jax.Array,
         max_moves: int) -> tuple[jax.Array, jax.Array]:
    """Walk the shortest path down ``dist`` from ``cell`` for at most ``step_length_m``.

    dist: f32 [nx, ny] geodesic distance (m) to the target set, +inf where unreachable
    (acejax.world.geodesic.distance_field). cell: i32 [2] start cell. step_length_m: [] metres.
    max_moves: static bound on moves (:func:`max_moves_for`). Returns (end cell i32 [2], path
    length f32 [] metres): the last cell of the shortest path whose path length fits the step;
    the agent stays put at the target or where the target is unreachable.
    """
    cells, valid, _, _ = descend(dist, cell, cell_m, max_moves + 1)
    seg = jnp.linalg.norm((cells[1:] - cells[:-1]).astype(jnp.float32), axis=-1) * cell_m
    walked = jnp.concatenate([jnp.zeros((1,), jnp.float32), jnp.cumsum(seg)])
    fits = valid & (walked <= step_length_m + 1e-6)
    last = jnp.max(jnp.where(fits, jnp.arange(cells.shape[0]), 0))
    return cells[last], walked[last]


def max_moves_for(step_length_m: float, cell_m: float) -> int:
    """Static move bound: every move is at least one cell long, so this many always suffice."""
    return int(math.ceil(step_length_m / cell_m + 1e-6))


def heading(from_xy: jax.Array, to_xy: jax.Array, yaw: jax.Array) -> jax.Array:
    """Yaw facing the direction of travel; unchanged when the agent did not move."""
    d = to_xy - from_xy
    moved = jnp.linalg.norm(d) > 1e-6
    return jnp.where(moved, jnp.arctan2(d[1], d[0]), yaw)
