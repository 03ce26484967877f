"""Evidential visual points: grid cell + point in the cell → image point → pixel → world point
(paper Eq. 11-13), batched in jnp.

The VLM answers a visual point as a cell r_k of the 3x3 grid and a point (x, y) normalised
*within* that cell (Eq. 11; ``kinds.VisualPointRequest``). Here:

1. cell point → image-normalised u_k = ((col + x) / 3, (row + y) / 3)  (same rule as
   ``regions.cell_point_to_image``);
2. Eq. 12: ū_k = [u_k (W_k − 1), v_k (H_k − 1)] at the resolution of the depth map D_k (pixel
   centres at integers, ``acejax.render.camera``);
3. Eq. 13: z_k = T_k^{c→w} [D_k(ū_k) K⁻¹ [ū_k, v̄_k, 1]ᵀ; 1], with D_k read at the nearest
   pixel of ū_k; a point whose depth is missing (no hit) is returned invalid.

Shapes: any leading batch axes ``...`` shared by all inputs (one entry per visual point).
"""

from __future__ import annotations

import jax.numpy as jnp

from acejax.perception.regions import GRID, N_CELLS
from acejax.render.camera import backproject, normalized_to_pixel


def cell_point_to_uv(cell: jnp.ndarray, point: jnp.ndarray) -> jnp.ndarray:
    """Image-normalised u_k [..., 2] of cell-normalised points ``point`` [..., 2] (clipped to
    [0, 1]) in grid cells ``cell`` [...] (0-8, row-major from the top left; clipped)."""
    c = jnp.clip(jnp.asarray(cell, jnp.int32), 0, N_CELLS - 1)
    p = jnp.clip(jnp.asarray(point, jnp.float32), 0.0, 1.0)
    row, col = c // GRID, c % GRID
    return jnp.stack([(col + p[..., 0]) / GRID, (row + p[..., 1]) / GRID], -1)


def uv_to_pixel(uv: jnp.ndarray, width: int, height: int) -> jnp.ndarray:
    """Eq. 12: pixel ū_k [..., 2] = (u (W - 1), v (H - 1))."""
    u, v = normalized_to_pixel(uv[..., 0], uv[..., 1], width, height)
    return jnp.stack([u, v], -1)


def pixel_to_world(pixel: jnp.ndarray, depth: jnp.ndarray, K: jnp.ndarray,
                   T_c2w: jnp.ndarray):
    """Eq. 13 at pixels ``pixel`` [..., 2] of depth maps ``depth`` [..., H, W] (z-depth m,
    0 = no hit) with intrinsics K [..., 3, 3] and poses T_c2w [..., 4, 4].

    Returns (world points [..., 3], valid [...] bool: the nearest pixel has depth)."""
    H, W = depth.shape[-2:]
    px = jnp.clip(jnp.round(pixel[..., 0]).astype(jnp.int32), 0, W - 1)
    py = jnp.clip(jnp.round(pixel[..., 1]).astype(jnp.int32), 0, H - 1)
    flat = depth.reshape(depth.shape[:-2] + (H * W,))
    d = jnp.take_along_axis(flat, (py * W + px)[..., None], axis=-1)[..., 0]
    world = backproject(pixel[..., 0], pixel[..., 1], d, K, T_c2w)
    valid = d > 0.0
    return jnp.where(valid[..., None], world, 0.0), valid


def visual_point_world(cell: jnp.ndarray, point: jnp.ndarray, depth: jnp.ndarray,
                       K: jnp.ndarray, T_c2w: jnp.ndarray):
    """Cell + point in the cell → world point (Eq. 11-13) for a batch of visual points.

    cell [...] int; point [...,2] cell-normalised; depth [..., H, W]; K [..., 3, 3];
    T_c2w [..., 4, 4]. Returns (world [..., 3], valid [...], pixel ū_k [..., 2])."""
    H, W = depth.shape[-2:]
    pixel = uv_to_pixel(cell_point_to_uv(cell, point), W, H)
    world, valid = pixel_to_world(pixel, depth, K, T_c2w)
    return world, valid, pixel
