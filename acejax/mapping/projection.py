"""Geometry shared by the projective kernels: windows around a camera and the projection of a
block of voxel centres into a view (OpenCV camera frame, nearest pixel with centres at integers,
z-depth; the conventions of :mod:`acejax.render.camera`)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from acejax.mapping.state import MapSpec


def window_start(centre_cell: jax.Array, half: int, size: tuple[int, int],
                 shape: tuple[int, int]) -> jax.Array:
    """Lower corner i32 [2] of a window of ``size`` centred (2h+1 cells) on ``centre_cell``,
    clamped into the grid exactly as ``lax.dynamic_slice`` would."""
    hi = jnp.array([shape[0] - size[0], shape[1] - size[1]], jnp.int32)
    return jnp.clip(centre_cell - half, 0, hi)


def project_block(spec: MapSpec, origin, start_xy, ks, K, T_c2w, wx, wy, image_hw,
                  z_first: bool = False):
    """Project the voxel centres of a block into a view.

    Block voxels [start_x + a, start_y + b, ks[c]] for a < wx, b < wy; ``image_hw`` = (H, W).
    Returns, each [wx, wy, len(ks)] (or [len(ks), wx, wy] when ``z_first``, for reductions
    over z): z f32 (camera-frame z-depth), pixel i32 (flat index v·W + u of the nearest pixel,
    pixel (u, v) = (floor(u + 1/2), floor(v + 1/2)); 0 where outside), in_image bool (in front
    of the camera and on the image), d2 f32 (squared distance to the camera centre).
    """
    H, W = image_hw
    s = spec.voxel_m
    px = origin[0] + (start_xy[0] + jnp.arange(wx, dtype=jnp.float32) + 0.5) * s
    py = origin[1] + (start_xy[1] + jnp.arange(wy, dtype=jnp.float32) + 0.5) * s
    pz = origin[2] + (ks.astype(jnp.float32) + 0.5) * s
    t = T_c2w[:3, 3]
    R = T_c2w[:3, :3]
    dx, dy, dz = px - t[0], py - t[1], pz - t[2]
    if z_first:
        dx, dy, dz = dx[None, :, None], dy[None, None, :], dz[:, None, None]
    else:
        dx, dy, dz = dx[:, None, None], dy[None, :, None], dz[None, None, :]
    # camera frame = Rᵀ (p − t); each axis is a sum of three separable terms
    xc = R[0, 0] * dx + R[1, 0] * dy + R[2, 0] * dz
    yc = R[0, 1] * dx + R[1, 1] * dy + R[2, 1] * dz
    zc = R[0, 2] * dx + R[1, 2] * dy + R[2, 2] * dz
    front = zc > 1e-6
    inv = 1.0 / jnp.where(front, zc, 1.0)
    u = (K[0, 0] * xc + K[0, 1] * yc) * inv + (K[0, 2] + 0.5)
    v = (K[1, 0] * xc + K[1, 1] * yc) * inv + (K[1, 2] + 0.5)
    in_image = front & (u >= 0) & (u < W) & (v >= 0) & (v < H)
    # u, v ≥ 0 where used, so truncation is floor
    pixel = jnp.where(in_image, v.astype(jnp.int32) * W + u.astype(jnp.int32), 0)
    d2 = dx * dx + dy * dy + dz * dz
    return zc, pixel, in_image, d2


def as_views(obs, caller: str):
    """(depth f32 [V, H, W], K f32 [V, 3, 3], T_c2w f32 [V, 4, 4]) of one slot's observation;
    ValueError naming ``caller`` and the shapes otherwise."""
    depth = jnp.asarray(obs.depth, jnp.float32)
    K = jnp.asarray(obs.K, jnp.float32)
    T = jnp.asarray(obs.T_c2w, jnp.float32)
    if depth.ndim != 3 or K.shape != (depth.shape[0], 3, 3) or T.shape != (depth.shape[0], 4, 4):
        raise ValueError(f"{caller}: obs.depth must be [V, H, W] with obs.K [V, 3, 3] and "
                         f"obs.T_c2w [V, 4, 4] (one slot; vmap for a batch); got "
                         f"{depth.shape}, {K.shape}, {T.shape}")
    return depth, K, T
