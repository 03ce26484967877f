"""Projective TSDF fusion in a window around each camera, the voxel partition (Eq. 1) and the
2-D maps derived from it.

For each view, a (2h+1) × (2h+1) × nz block of voxels around the camera (h from the 1.7 m
integration range) is cut out with ``lax.dynamic_slice``; every voxel centre in it is projected
into the depth image (nearest pixel, pixel centres at integers), and voxels within the range,
in front of the camera, on a pixel with depth, and no farther than the truncation behind the
surface take the truncated signed distance into their running average (weight +1,
saturating). The signed distance is measured along the pixel's ray, (depth − voxel z-depth) ·
|p − c| / z, so the band of known voxels behind a surface is at most one truncation deep
whatever the viewing angle (a z-depth difference alone reaches 1/cos 68° ≈ 2.6 truncations
behind a wall at the corners of a 120° image); it is divided by the truncation and clipped to
[−1, 1]. The block is written back with ``lax.dynamic_update_slice``, and the 2-D maps of its
columns are re-derived from it: voxels outside the block did not change, nor did the maps there.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from acejax.mapping.connectivity import flood_fill
from acejax.mapping.projection import as_views, project_block, window_start
from acejax.mapping.state import TSDF_SCALE, MapSpec, MapState

FREE, OCCUPIED, UNKNOWN = 0, 1, 2  # voxel classes of Eq. 1


def voxel_classes(tsdf: jax.Array, weight: jax.Array) -> jax.Array:
    """Eq. 1: V = V_free ∪ V_occ ∪ V_unk. i8 codes FREE / OCCUPIED / UNKNOWN, shape of ``tsdf``.

    Unknown: never observed (weight 0). Occupied: observed with TSDF ≤ 0 (on or behind a
    surface). Free: observed with TSDF > 0.
    """
    occ = tsdf <= 0
    cls = jnp.where(occ, OCCUPIED, FREE)
    return jnp.where(weight == 0, UNKNOWN, cls).astype(jnp.int8)


def column_maps(spec: MapSpec, tsdf: jax.Array, weight: jax.Array):
    """2-D maps of voxel columns [..., nz]: (observed bool [...], obstacle bool [...]).

    observed: some voxel of the column is known. obstacle: some voxel of the body band is
    occupied.
    """
    k0, k1 = spec.body_band
    band_t = tsdf[..., k0:k1]
    band_w = weight[..., k0:k1]
    observed = jnp.any(weight > 0, axis=-1)
    obstacle = jnp.any((band_w > 0) & (band_t <= 0), axis=-1)
    return observed, obstacle


def _view_block(spec: MapSpec, origin: jax.Array, K: jax.Array, T_c2w: jax.Array, image_hw):
    """Window start i32 [2] of a view and the projection of its block (see project_block)."""
    nx, ny, nz = spec.shape
    h = spec.tsdf_half
    wx, wy = spec.window(h)
    cam_cell = jnp.floor((T_c2w[:2, 3] - origin[:2]) / spec.voxel_m).astype(jnp.int32)
    start = window_start(cam_cell, h, (wx, wy), (nx, ny))
    return start, project_block(spec, origin, start, jnp.arange(nz), K, T_c2w, wx, wy, image_hw)


def _measurements(spec: MapSpec, origin: jax.Array, depth, K, T_c2w):
    """Per view: window start i32 [V, 2], TSDF measurement f32 [V, wx, wy, nz] in [−1, 1] and
    whether it applies, bool [V, wx, wy, nz].

    Three stages, so that the depth lookup is a plain gather: the pixel of every voxel (a
    ``lax.map`` over views, whose outputs XLA materialises), the gather, then the arithmetic
    (the projection recomputed, cheaper than keeping it). Fused into the gather, the
    projection ran in XLA's scalar gather loop: twice the CPU time.
    """
    image_hw = depth.shape[1:]
    rng = spec.integration_range_m

    def pixels(view):
        start, (z, pixel, in_image, d2) = _view_block(spec, origin, *view, image_hw)
        return start, jnp.where(in_image & (d2 <= rng * rng), pixel, -1)

    start, pixel = jax.lax.map(pixels, (K, T_c2w))
    # per view in a loop: operand and indices share the slot-major layout (a vmapped gather
    # over views transposed the indices first: twice the CPU time)
    d = jax.lax.map(lambda a: a[0].reshape(-1)[jnp.maximum(a[1], 0)], (depth, pixel))

    def measure(view, px, dv):
        _, (z, _, _, d2) = _view_block(spec, origin, *view, image_hw)
        # distance along the ray: z-depth difference × ray length per unit z (|p − c| / z);
        # pixels without a hit give no measurement
        sdf = jnp.where((px >= 0) & (dv > 0),
                        (dv - z) * (jnp.sqrt(d2) / jnp.where(z > 1e-6, z, 1.0)), -jnp.inf)
        trunc = spec.truncation_m
        return jnp.clip(sdf / trunc, -1.0, 1.0), sdf >= -trunc

    obs, update = jax.vmap(measure)((K, T_c2w), pixel, d)
    return start, obs, update


def _fuse_view(spec: MapSpec, carry, view):
    """Fold one view's measurements into the window at ``start``. carry = (tsdf, weight,
    explored, obstacle) of the whole grid; view = (start [2], obs, update [wx, wy, nz])."""
    tsdf_all, weight_all, explored_all, obstacle_all = carry
    start, obs, update = view
    wx, wy, nz = obs.shape
    start2 = (start[0], start[1])
    start3 = (start[0], start[1], jnp.int32(0))
    tsdf = jax.lax.dynamic_slice(tsdf_all, start3, (wx, wy, nz))
    weight = jax.lax.dynamic_slice(weight_all, start3, (wx, wy, nz))

    w_old = weight.astype(jnp.float32)
    val_old = tsdf.astype(jnp.float32) * (1.0 / TSDF_SCALE)
    val_new = (w_old * val_old + obs) / (w_old + 1.0)
    code_new = jnp.clip(jnp.round(val_new * TSDF_SCALE), -TSDF_SCALE, TSDF_SCALE)
    tsdf = jnp.where(update, code_new.astype(jnp.int8), tsdf)
    weight = jnp.where(update, jnp.minimum(weight.astype(jnp.int32) + 1, spec.max_weight)
                       .astype(jnp.uint8), weight)

    observed, obstacle = column_maps(spec, tsdf, weight)
    explored = jax.lax.dynamic_slice(explored_all, start2, (wx, wy)) | observed
    return (jax.lax.dynamic_update_slice(tsdf_all, tsdf, start3),
            jax.lax.dynamic_update_slice(weight_all, weight, start3),
            jax.lax.dynamic_update_slice(explored_all, explored, start2),
            jax.lax.dynamic_update_slice(obstacle_all, obstacle, start2))


def agent_cell_of(map_: MapState, T_c2w: jax.Array) -> jax.Array:
    """The agent's cell i32 [2]: under the mean camera position of the views T_c2w [V, 4, 4]."""
    xy = jnp.mean(T_c2w[:, :2, 3], axis=0)
    return jnp.floor((xy - map_.origin[:2]) / map_.spec.voxel_m).astype(jnp.int32)


def integrate(map_: MapState, obs) -> MapState:
    """Fuse one slot's V depth views into the TSDF and re-derive the 2-D maps and the island.

    obs: anything with ``depth`` f32 [V, H, W] (z-depth m, 0 = no hit), ``K`` f32 [V, 3, 3] and
    ``T_c2w`` f32 [V, 4, 4] (OpenCV camera-to-world), e.g. the renderer's Obs for one slot.
    Views are fused in order. The agent's own cell (under the mean camera position) is marked
    explored, and the island is the 4-connected component of free cells (explored ∧ ¬obstacle,
    plus the agent's cell, where the agent stands) that contains the agent.
    """
    depth, K, T = as_views(obs, "integrate")
    views = _measurements(map_.spec, map_.origin, depth, K, T)

    def body(carry, view):
        return _fuse_view(map_.spec, carry, view), None

    carry = (map_.tsdf, map_.weight, map_.explored, map_.obstacle)
    tsdf, weight, explored, obstacle = jax.lax.scan(body, carry, views)[0]
    map_ = MapState(origin=map_.origin, tsdf=tsdf, weight=weight, explored=explored,
                    obstacle=obstacle, coverage=map_.coverage, island=map_.island,
                    agent_cell=map_.agent_cell, spec=map_.spec)
    return derive_island(map_, agent_cell_of(map_, T))


def derive_island(map_: MapState, agent_cell: jax.Array) -> MapState:
    """Mark the agent's cell explored and recompute the island around it."""
    nx, ny = map_.spec.shape[:2]
    inside = (agent_cell[0] >= 0) & (agent_cell[0] < nx) & (agent_cell[1] >= 0) & (
        agent_cell[1] < ny)
    here = (jnp.arange(nx)[:, None] == agent_cell[0]) & (jnp.arange(ny)[None, :] == agent_cell[1])
    here = here & inside
    explored = map_.explored | here
    free = (explored & ~map_.obstacle) | here
    island = flood_fill(free, here)
    return MapState(origin=map_.origin, tsdf=map_.tsdf, weight=map_.weight, explored=explored,
                    obstacle=map_.obstacle, coverage=map_.coverage, island=island,
                    agent_cell=agent_cell, spec=map_.spec)
