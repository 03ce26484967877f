"""Device side of one batched decision step: observe (render + map), remember (detect, object
and snapshot memories), move, and refill finished slots.

Everything here is pure, batched over B slots, jit-compiled once per run configuration; the
host driver (acejax.run.driver) calls these between its VLM rounds. The navigable grids live on
the agent's map grid (acejax.run.bank), so a target is a map cell.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp

from acejax.config import CameraConfig
from acejax.mapping.frontiers import Frontiers
from acejax.memory.objects import ObjectMemory
from acejax.memory.objects import update as update_objects
from acejax.memory.snapshots import SnapshotMemory
from acejax.memory.snapshots import update as update_snapshots
from acejax.perception.detector import DetectorScene, detect_views, view_ids
from acejax.mapping.state import MapState
from acejax.mapping.step import map_step
from acejax.render.box import render_boxes
from acejax.render.camera import camera_intrinsics, panorama_yaws
from acejax.render.renderer import panorama_poses
from acejax.render.types import BoxScene, Obs
from acejax.run.navigate import heading, max_moves_for, walk
from acejax.run.sharding import per_slot, slot_mesh
from acejax.world.geodesic import distance_field


def observe(boxes: BoxScene, maps: MapState, scene_idx: jax.Array, pose: jax.Array,
            coverage_range_m: jax.Array, cam: CameraConfig) -> tuple[Obs, MapState, Frontiers]:
    """Capture the panorama at each slot's pose and update its map (Algorithm 1 lines 3-5).

    boxes: the run's scenes; maps: MapState [B] (donated); scene_idx i32 [B]; pose f32 [B, 3]
    (x, y, yaw); coverage_range_m f32 [B] (per-slot, Eq. 21). Returns Obs [B, V], the updated
    maps and Frontiers [B, M] with κ (Eq. 22). Slot arrays split over a mesh's "slots" axis
    (acejax.run.sharding) are processed per device and stay split.
    """
    return _observe(boxes, maps, scene_idx, pose, coverage_range_m, cam, slot_mesh(pose))


@partial(jax.jit, static_argnames=("cam", "mesh"), donate_argnums=(1,))
def _observe(boxes, maps, scene_idx, pose, coverage_range_m, cam, mesh):
    def body(boxes, maps, scene_idx, pose, coverage_range_m):
        T = panorama_poses(pose, cam)
        obs = render_boxes(boxes, scene_idx, T, camera_intrinsics(cam), cam.width, cam.height)
        maps, fr = jax.vmap(map_step)(maps, obs, pose, coverage_range_m)
        return obs, maps, fr

    return per_slot(body, mesh, shared=(0,))(boxes, maps, scene_idx, pose, coverage_range_m)


def _target_sources(reachable: jax.Array, origin_xy: jax.Array, cell_m: float,
                    target_xy: jax.Array, radius_m: jax.Array) -> jax.Array:
    """bool [nx, ny]: reachable cells whose centre is within ``radius_m`` of ``target_xy``,
    or, when none is, the reachable cell nearest to it (so a target inside furniture still
    has a goal)."""
    nx, ny = reachable.shape
    ii, jj = jnp.meshgrid(jnp.arange(nx), jnp.arange(ny), indexing="ij")
    cx = origin_xy[0] + (ii + 0.5) * cell_m
    cy = origin_xy[1] + (jj + 0.5) * cell_m
    d2 = (cx - target_xy[0]) ** 2 + (cy - target_xy[1]) ** 2
    d2 = jnp.where(reachable, d2, jnp.inf)
    near = d2 <= radius_m ** 2
    nearest = (d2 == jnp.min(d2)) & jnp.isfinite(d2)
    return jnp.where(jnp.any(near), near, nearest)


def navigate(reachable: jax.Array, scene_idx: jax.Array, origin_xy: jax.Array, pose: jax.Array,
             target_xy: jax.Array, radius_m: jax.Array, active: jax.Array, cell_m: float,
             step_length_m: float):
    """Move each active slot along the ground-truth shortest path towards its target.

    reachable bool [S, nx, ny]; scene_idx i32 [B]; origin_xy f32 [B, 2] map grid origins;
    pose f32 [B, 3]; target_xy f32 [B, 2]; radius_m f32 [B] (arrive within this distance of the
    target); active bool [B]. Returns (pose' [B, 3], walked m [B], remaining m [B]: geodesic
    distance still to go after the move, +inf when the target is unreachable). Sharded slots
    run per device (each device's distance-field loop stops when its own slots converge).
    """
    return _navigate(reachable, scene_idx, origin_xy, pose, target_xy, radius_m, active,
                     cell_m, step_length_m, slot_mesh(pose))


@partial(jax.jit, static_argnames=("cell_m", "step_length_m", "mesh"))
def _navigate(reachable, scene_idx, origin_xy, pose, target_xy, radius_m, active, cell_m,
              step_length_m, mesh):
    moves = max_moves_for(step_length_m, cell_m)

    def one(reachable, s, origin, p, target, radius, on):
        free = reachable[s]
        field = distance_field(free, _target_sources(free, origin, cell_m, target, radius), cell_m)
        cell = jnp.floor((p[:2] - origin) / cell_m).astype(jnp.int32)
        end, walked = walk(field, cell, cell_m, jnp.float32(step_length_m), moves)
        moved = on & (walked > 0)
        xy = jnp.where(moved, origin + (end.astype(jnp.float32) + 0.5) * cell_m, p[:2])
        yaw = heading(p[:2], xy, p[2])
        remaining = field[jnp.where(moved, end, cell)[0], jnp.where(moved, end, cell)[1]]
        return jnp.concatenate([xy, yaw[None]]), jnp.where(moved, walked, 0.0), remaining

    batched = jax.vmap(one, in_axes=(None, 0, 0, 0, 0, 0, 0))
    return per_slot(batched, mesh, shared=(0,))(reachable, scene_idx, origin_xy, pose,
                                                 target_xy, radius_m, active)


@partial(jax.jit, static_argnames=("cell_m",))
def geodesic_to(reachable: jax.Array, scene_idx: jax.Array, sources: jax.Array, cell_m: float):
    """Distance fields f32 [B, nx, ny] (m) to per-slot source cell masks bool [B, nx, ny] on
    each slot's scene (for L* and the success distance of the metrics)."""
    return jax.vmap(lambda s, src: distance_field(reachable[s], src, cell_m))(scene_idx, sources)


def remember(labels: DetectorScene, objects: ObjectMemory, snapshots: SnapshotMemory, obs: Obs,
             scene_idx: jax.Array, pose: jax.Array, step: jax.Array, views: int):
    """Detect objects in the step's views, fuse them into O_t (Eq. 3) and rebuild S_t by set
    cover (Algorithm 1 lines 3-4). obs [B, V]; step i32 [B]. Returns (objects, snapshots,
    detections [B, V]). Sharded slots run per device."""
    return _remember(labels, objects, snapshots, obs, scene_idx, pose, step, views,
                     slot_mesh(pose))


@partial(jax.jit, static_argnames=("views", "mesh"), donate_argnums=(1, 2))
def _remember(labels, objects, snapshots, obs, scene_idx, pose, step, views, mesh):
    def body(labels, objects, snapshots, obs, scene_idx, pose, step):
        vid = view_ids(jnp.broadcast_to(scene_idx[:, None], obs.T_c2w.shape[:2]), obs.T_c2w)
        det = detect_views(labels, scene_idx, obs.instance, vid)
        H, W = obs.depth.shape[-2:]

        def one(mem, snap, d, depth, K, T, p, t):
            mem, assigned = update_objects(mem, d, depth, K, T, t)
            xy = jnp.broadcast_to(p[:2], (views, 2))
            yaw = panorama_yaws(p[2], views)
            area = d.area.astype(jnp.float32) / float(H * W)
            snap = update_snapshots(snap, mem, assigned, area, xy, yaw, T, t)
            return mem, snap

        objects, snapshots = jax.vmap(one)(objects, snapshots, det, obs.depth, obs.K,
                                           obs.T_c2w, pose, step)
        return objects, snapshots, det

    return per_slot(body, mesh, shared=(0,))(labels, objects, snapshots, obs, scene_idx, pose,
                                             step)


@jax.jit
def refill(old, fresh_values, fresh: jax.Array):
    """Slots where ``fresh`` [B] is True take ``fresh_values`` (a state pytree of the same
    structure, leaves with a leading B); the others keep ``old`` (continuous batching)."""
    def pick(new, cur):
        return jnp.where(fresh.reshape((-1,) + (1,) * (cur.ndim - 1)), new, cur)

    return jax.tree_util.tree_map(pick, fresh_values, old)
