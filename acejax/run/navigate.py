"""Navigation along the ground-truth shortest path (the simulator's motion model).

The agent moves towards a target cell by descending a geodesic distance field computed on the
scene's navigable grid (acejax.world.geodesic), up to ``step_length_m`` of path per decision
step (paper protocol: 1.0 m). Each move goes to the 8-neighbour with the smallest distance, so
the walked path is a shortest path of the 8-connected grid. Pure JAX, one slot; vmap for B.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

_OFFS = jnp.array([(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1) if (di, dj) != (0, 0)],
                  jnp.int32)
_COST = jnp.sqrt(jnp.sum(_OFFS.astype(jnp.float32) ** 2, -1))  # 1 or √2 cells


def walk(dist: jax.Array, cell: jax.Array, cell_m: float, step_length_m: jax.Array,
         max_moves: int) -> tuple[jax.Array, jax.Array]:
    """Descend ``dist`` from ``cell`` for at most ``step_length_m`` of path.

    dist: f32 [nx, ny] geodesic distance (m) to the target set, +inf where unreachable.
    cell: i32 [2] start cell. step_length_m: [] metres. max_moves: static bound on moves
    (≥ step_length / cell_m). Returns (end cell i32 [2], path length f32 [] metres). The agent
    stops early at the target (dist 0), at a local minimum, or when the next move would exceed
    the step length.
    """
    nx, ny = dist.shape

    def body(_, carry):
        c, walked = carry
        nb = c[None, :] + _OFFS
        inside = (nb[:, 0] >= 0) & (nb[:, 0] < nx) & (nb[:, 1] >= 0) & (nb[:, 1] < ny)
        d_nb = jnp.where(inside, dist[jnp.clip(nb[:, 0], 0, nx - 1), jnp.clip(nb[:, 1], 0, ny - 1)],
                         jnp.inf)
        k = jnp.argmin(d_nb)  # ties: the first offset, so the walk is deterministic
        step = _COST[k] * cell_m
        ok = (d_nb[k] < dist[c[0], c[1]]) & (walked + step <= step_length_m + 1e-6)
        return jnp.where(ok, nb[k], c), walked + jnp.where(ok, step, 0.0)

    return jax.lax.fori_loop(0, max_moves, body, (cell.astype(jnp.int32), jnp.float32(0.0)))


def max_moves_for(step_length_m: float, cell_m: float) -> int:
    """Static move bound: axis-aligned moves are the shortest, so this many always suffice."""
    return int(math.ceil(step_length_m / cell_m + 1e-6))


def heading(from_xy: jax.Array, to_xy: jax.Array, yaw: jax.Array) -> jax.Array:
    """Yaw facing the direction of travel; unchanged when the agent did not move."""
    d = to_xy - from_xy
    moved = jnp.linalg.norm(d) > 1e-6
    return jnp.where(moved, jnp.arctan2(d[1], d[0]), yaw)
