"""The one interface of every renderer, and the agent's panoramic capture built on it.

A renderer is a function ``(scene, scene_idx [B], T_c2w [B, V, 4, 4], K, width, height) ->
Obs[B, V]``: ``acejax.render.box.render_boxes`` (box scenes, pure JAX) and
``acejax.render.mesh.render_mesh`` (triangle meshes, Warp) both are.
"""

from __future__ import annotations

from typing import Any, Protocol

import jax
import jax.numpy as jnp

from acejax.config import CameraConfig
from acejax.render.camera import camera_intrinsics, camera_pose, panorama_yaws
from acejax.render.types import Obs


class Renderer(Protocol):
    def __call__(self, scene: Any, scene_idx: jax.Array, T_c2w: jax.Array, K: jax.Array,
                 width: int, height: int) -> Obs:
        """Render views T_c2w [B, V, 4, 4] of scenes scene_idx [B] with intrinsics K [3, 3]
        or [B, V, 3, 3] at width × height pixels."""
        ...


def check_render_args(scene_idx, T_c2w, K, width: int, height: int) -> None:
    """Raise ValueError naming the argument when shapes do not follow the Renderer contract
    (shapes are static, so this runs once per trace)."""
    if jnp.ndim(T_c2w) != 4 or tuple(jnp.shape(T_c2w)[-2:]) != (4, 4):
        raise ValueError(f"T_c2w: expected shape [B, V, 4, 4], got {jnp.shape(T_c2w)}")
    B, V = jnp.shape(T_c2w)[:2]
    if tuple(jnp.shape(scene_idx)) != (B,):
        raise ValueError(f"scene_idx: expected shape ({B},) for T_c2w {jnp.shape(T_c2w)}, got "
                         f"{jnp.shape(scene_idx)}")
    if tuple(jnp.shape(K)) not in ((3, 3), (B, V, 3, 3)):
        raise ValueError(f"K: expected shape (3, 3) or ({B}, {V}, 3, 3), got {jnp.shape(K)}")
    if int(width) < 1 or int(height) < 1:
        raise ValueError(f"width/height: must be >= 1, got {width}x{height}")


def panorama_poses(poses_xy_yaw: jax.Array, cam: CameraConfig) -> jax.Array:
    """Camera-to-world poses [B, V, 4, 4] of the panoramic capture of ``cam.views`` views from
    agent poses [B, 3] (x, y, yaw) or [B, 2] (x, y; yaw 0), camera ``cam.height_m`` above the
    floor and pitched by ``cam.tilt_deg``."""
    poses = jnp.asarray(poses_xy_yaw, jnp.float32)
    if poses.ndim != 2 or poses.shape[1] not in (2, 3):
        raise ValueError(f"poses_xy_yaw: expected shape [B, 2] or [B, 3], got {poses.shape}")
    yaw = poses[:, 2] if poses.shape[1] == 3 else jnp.zeros(poses.shape[:1], jnp.float32)
    yaws = panorama_yaws(yaw, cam.views)  # [B, V]
    xy = jnp.broadcast_to(poses[:, None, :2], yaws.shape + (2,))
    return camera_pose(xy, yaws, cam.height_m, cam.tilt_deg)


def render_panorama(renderer: Renderer, scene, poses_xy_yaw: jax.Array, cam: CameraConfig,
                    scene_idx: jax.Array | None = None) -> Obs:
    """Obs [B, V] of the panoramic capture (``cam.views`` yaws evenly spaced from each pose's
    yaw) at poses [B, 2|3]. ``scene_idx`` [B] picks each slot's scene; it may be omitted when
    ``scene`` holds a single scene."""
    B = jnp.shape(poses_xy_yaw)[0]
    if scene_idx is None:
        if scene.num_scenes != 1:
            raise ValueError(f"scene_idx: required when the scene holds {scene.num_scenes} scenes")
        scene_idx = jnp.zeros((B,), jnp.int32)
    T = panorama_poses(poses_xy_yaw, cam)
    return renderer(scene, jnp.asarray(scene_idx, jnp.int32), T, camera_intrinsics(cam),
                    cam.width, cam.height)
