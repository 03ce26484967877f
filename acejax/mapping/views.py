"""Frontier-facing views I(F): camera poses at the agent turned towards each frontier."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from acejax.config import CameraConfig
from acejax.mapping.frontiers import Frontiers
from acejax.render.camera import camera_pose


def frontier_view_poses(frontiers: Frontiers, agent_pose: jax.Array,
                        camera: CameraConfig = CameraConfig()):
    """Camera poses facing each frontier from the agent, for rendering I(F) (one slot).

    agent_pose: f32 [3] (x, y, yaw). Returns (T_c2w f32 [M, 4, 4], yaw f32 [M]): the agent's
    camera (height and tilt of ``camera``) yawed towards the centroid f; an invalid frontier, or
    one whose centroid sits on the agent, keeps the agent's yaw.
    """
    agent_pose = jnp.asarray(agent_pose, jnp.float32)
    rel = frontiers.centroid - agent_pose[:2]
    facing = frontiers.valid & (jnp.linalg.norm(rel, axis=-1) > 1e-6)
    yaw = jnp.where(facing, jnp.arctan2(rel[:, 1], rel[:, 0]), agent_pose[2])
    xy = jnp.broadcast_to(agent_pose[:2], rel.shape)
    return camera_pose(xy, yaw, camera.height_m, camera.tilt_deg), yaw
