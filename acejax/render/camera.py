"""Pinhole camera of the agent: intrinsics, poses, projection and back-projection.

Conventions (fixed for the whole package):
- World frame: z up, metres; agent pose (x, y, yaw), yaw about +z from +x.
- Camera frame: OpenCV (x right, y down, z forward). ``T_c2w`` is 4x4 camera-to-world.
- Pixel (u, v) = (column, row); pixel centres sit at integer coordinates, so the principal
  point is ((W-1)/2, (H-1)/2) and the paper's Eq. 12, ū = u·(W-1), maps [0, 1] onto centres.
- Depth is z-depth along the optical axis (Eq. 13: D·K⁻¹[u, v, 1]ᵀ), 0 where no surface is hit.

All functions are pure jnp and broadcast over leading axes.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

from acejax.config import CameraConfig


def intrinsics(width: int, height: int, hfov_deg: float) -> jnp.ndarray:
    """K [3, 3] for square pixels with the given horizontal field of view."""
    f = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
    return jnp.array(
        [[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]],
        dtype=jnp.float32,
    )


def camera_intrinsics(cam: CameraConfig) -> jnp.ndarray:
    """K [3, 3] of ``cam``."""
    return intrinsics(cam.width, cam.height, cam.hfov_deg)


def camera_pose(xy: jnp.ndarray, yaw: jnp.ndarray, height_m: float, tilt_deg: float) -> jnp.ndarray:
    """Camera-to-world pose [..., 4, 4] of a camera at ``xy`` [..., 2], ``height_m`` above the
    floor, facing ``yaw`` [...] (radians), pitched by ``tilt_deg`` (negative looks down)."""
    xy = jnp.asarray(xy, jnp.float32)
    yaw = jnp.asarray(yaw, jnp.float32)
    tilt = math.radians(tilt_deg)
    ct, st = math.cos(tilt), math.sin(tilt)
    cy, sy = jnp.cos(yaw), jnp.sin(yaw)
    zero = jnp.zeros_like(yaw)
    forward = jnp.stack([ct * cy, ct * sy, jnp.full_like(yaw, st)], -1)
    right = jnp.stack([sy, -cy, zero], -1)
    down = jnp.cross(forward, right)  # right x down = forward (right-handed)
    rot = jnp.stack([right, down, forward], -1)  # columns are the camera axes in world
    t = jnp.concatenate([xy, jnp.full(yaw.shape + (1,), height_m, jnp.float32)], -1)
    top = jnp.concatenate([rot, t[..., :, None]], -1)
    bottom = jnp.broadcast_to(jnp.array([0.0, 0.0, 0.0, 1.0], jnp.float32), top.shape[:-2] + (1, 4))
    return jnp.concatenate([top, bottom], -2)


def panorama_yaws(yaw: jnp.ndarray, views: int) -> jnp.ndarray:
    """Yaws [..., V] of the panoramic capture: ``views`` directions evenly spaced from ``yaw``,
    yaw + k·(2π/V) rounded once, as a fused multiply-add gives it.

    Written as ``yaw + k * c`` in the graph, XLA contracts it into an FMA in some programs and
    rounds the product first in others (it moved view 3 of 4 by an ulp between the 1- and
    2-device programs of tests/run/sharded_check.py). Here the exact product k·c_f32 is split
    on the host into hi + lo (both exact in f32) and added with an error-free two-sum, which
    has no product to contract: the same bits in every program, and those of the FMA that the
    batched programs computed (the published records)."""
    c = np.float32(2.0 * math.pi / views)
    exact = np.arange(views, dtype=np.float64) * np.float64(c)  # k·c_f32, exact in f64
    hi = exact.astype(np.float32)
    lo = (exact - hi.astype(np.float64)).astype(np.float32)  # a few bits: exact
    yaw = jnp.asarray(yaw, jnp.float32)[..., None]
    s = yaw + hi
    b = s - yaw  # TwoSum (Knuth): s + t == yaw + hi exactly
    t = (yaw - (s - b)) + (hi - b)
    return s + (t + lo)


def pixel_rays(K: jnp.ndarray, width: int, height: int) -> jnp.ndarray:
    """Camera-frame ray directions [H, W, 3] with z = 1 (so depth scales them to points)."""
    v, u = jnp.meshgrid(jnp.arange(height, dtype=jnp.float32),
                        jnp.arange(width, dtype=jnp.float32), indexing="ij")
    x = (u - K[0, 2]) / K[0, 0]
    y = (v - K[1, 2]) / K[1, 1]
    return jnp.stack([x, y, jnp.ones_like(x)], -1)


def backproject(u: jnp.ndarray, v: jnp.ndarray, depth: jnp.ndarray, K: jnp.ndarray,
                T_c2w: jnp.ndarray) -> jnp.ndarray:
    """World points [..., 3] of pixels (u, v) [...] at z-depth ``depth`` [...] (Eq. 13):
    z = T_c2w · [D·K⁻¹[u, v, 1]ᵀ; 1], dehomogenised. ``K`` [..., 3, 3], ``T_c2w`` [..., 4, 4]."""
    uv1 = jnp.stack([u, v, jnp.ones_like(u)], -1).astype(jnp.float32)
    p_cam = depth[..., None] * jnp.einsum("...ij,...j->...i", jnp.linalg.inv(K), uv1)
    return jnp.einsum("...ij,...j->...i", T_c2w[..., :3, :3], p_cam) + T_c2w[..., :3, 3]


def project(points: jnp.ndarray, K: jnp.ndarray, T_c2w: jnp.ndarray):
    """Inverse of :func:`backproject`: world points [..., 3] → (u, v, depth), each [...]."""
    R = T_c2w[..., :3, :3]
    t = T_c2w[..., :3, 3]
    p_cam = jnp.einsum("...ji,...j->...i", R, points - t)  # Rᵀ (p - t)
    z = p_cam[..., 2]
    uvw = jnp.einsum("...ij,...j->...i", K, p_cam)
    safe = jnp.where(jnp.abs(z) > 1e-9, z, 1e-9)
    return uvw[..., 0] / safe, uvw[..., 1] / safe, z


def normalized_to_pixel(u_n: jnp.ndarray, v_n: jnp.ndarray, width: int, height: int):
    """Eq. 12: normalised image point (u, v) ∈ [0, 1]² → pixel (u(W-1), v(H-1))."""
    return u_n * (width - 1), v_n * (height - 1)
