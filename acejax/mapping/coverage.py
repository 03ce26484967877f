"""Visual coverage memory C_t (Eq. 21): C_t = C_{t−1} ∪ RayCast(I_t, x_t).

RayCast marks the 2-D cells that observation rays cross or hit within the coverage range
(3.5 m, ``ACEConfig.coverage_range_m``). It is computed in the projective (gather) form rather
than by marching rays (scatter): a cell counts as crossed or hit iff one of its column's sample
points (the voxel centres of the coverage band, floor to 1.6 m by default) lies within the range
of the camera, projects into the image, and lies no more than one voxel beyond the surface its
pixel sees, measured along the ray (pixels with no hit see to infinity). A ray crossing a column
passes within half a voxel of one of its samples, whose own ray is then unobstructed up to the
same surface, so the two forms differ only at occlusion edges and the image border, by under one
voxel. The hit cell itself is covered (the one-voxel allowance), cells behind it are not. Every
pixel is represented at the map's resolution, with no subsampling of rays, and the cost (window
cells × band levels per view) does not grow with the image size.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from acejax.mapping.projection import as_views, project_block, window_start
from acejax.mapping.state import MapSpec, MapState


def _seen(spec: MapSpec, origin: jax.Array, range_m, depth, K, T_c2w):
    """Per view: window start i32 [V, 2] and the window's covered cells bool [V, wx, wy].

    Staged as the TSDF's measurements (pixels, gather, arithmetic) so that the depth lookup
    is a plain gather.
    """
    nx, ny, _ = spec.shape
    h = spec.coverage_half
    wx, wy = spec.window(h)
    k0, k1 = spec.coverage_band
    image_hw = depth.shape[1:]

    def block(K, T):
        cam_cell = jnp.floor((T[:2, 3] - origin[:2]) / spec.voxel_m).astype(jnp.int32)
        start = window_start(cam_cell, h, (wx, wy), (nx, ny))
        return start, project_block(spec, origin, start, jnp.arange(k0, k1), K, T, wx, wy,
                                    image_hw, z_first=True)

    def pixels(view):
        start, (z, pixel, in_image, d2) = block(*view)
        return start, jnp.where(in_image & (d2 <= range_m * range_m), pixel, -1)

    start, pixel = jax.lax.map(pixels, (K, T_c2w))
    # (a vmapped gather here; in a loop over views, as the TSDF's, measured 1.5× slower)
    d = jax.vmap(lambda im, px: im.reshape(-1)[jnp.maximum(px, 0)])(depth, pixel)

    def seen(view, px, dv):
        _, (z, _, _, d2) = block(*view)
        # signed distance along the ray to the surface the pixel sees (as in the TSDF); a
        # pixel without a hit sees to infinity
        ahead = jnp.where(dv > 0, (dv - z) * (jnp.sqrt(d2) / jnp.where(z > 1e-6, z, 1.0)),
                          jnp.inf)
        return jnp.any((px >= 0) & (ahead >= -spec.voxel_m), axis=0)  # over the band

    return start, jax.vmap(seen)((K, T_c2w), pixel, d)


def coverage(map_: MapState, obs, range_m: jax.Array | float | None = None) -> MapState:
    """Accumulate one slot's V views into the coverage map (Eq. 21).

    obs: ``depth`` f32 [V, H, W], ``K`` [V, 3, 3], ``T_c2w`` [V, 4, 4] as for ``integrate``.
    range_m: f32 [] ray range (per slot, e.g. ``ACEParams.coverage_range_m``), clipped to the
    range the map was built for (which sizes the window); default that range.
    """
    spec = map_.spec
    r = spec.coverage_range_m if range_m is None else jnp.minimum(
        jnp.asarray(range_m, jnp.float32), spec.coverage_range_m)
    depth, K, T = as_views(obs, "coverage")
    start, seen = _seen(spec, map_.origin, r, depth, K, T)

    def body(cov, view):
        st, window = view
        st = (st[0], st[1])
        window = jax.lax.dynamic_slice(cov, st, window.shape) | window
        return jax.lax.dynamic_update_slice(cov, window, st), None

    cov = jax.lax.scan(body, map_.coverage, (start, seen))[0]
    return MapState(origin=map_.origin, tsdf=map_.tsdf, weight=map_.weight,
                    explored=map_.explored, obstacle=map_.obstacle, coverage=cov,
                    island=map_.island, agent_cell=map_.agent_cell, spec=spec)
