"""Device side of one batched decision step: observe (render + map), remember (detect, object
and snapshot memories), move, and refill finished slots.

Everything here is pure, batched over B slots, jit-compiled once per run configuration; the
host driver (acejax.run.driver) calls these between its VLM rounds. The navigable grids live on
the agent's map grid (acejax.run.bank), so a target is a map cell.

Sharded runs (acejax.run.sharding): given slot arrays split over a mesh's "slots" axis and
shared data replicated on it, every step computes each device's slots on that device and
returns them split the same way. ``observe``, ``remember`` and ``target_fields`` do so under
``per_slot`` (shard_map), since GSPMD would gather their batch; the others are plain jit.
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
from acejax.policy.decision import new_state
from acejax.programs import program
from acejax.mapping.state import MapState
from acejax.mapping.step import map_step
from acejax.render.box import render_boxes
from acejax.render.camera import camera_intrinsics, panorama_yaws
from acejax.render.renderer import panorama_poses
from acejax.render.types import BoxScene, Obs
from acejax.run.navigate import heading, max_moves_for, walk
from acejax.run.sharding import mesh_of, per_slot, slot_mesh, split_rows
from acejax.world.geodesic import distance_field


def render(scene, scene_idx: jax.Array, T_c2w: jax.Array, K: jax.Array,
           width: int, height: int) -> Obs:
    """The renderer of ``scene``'s type: boxes (pure JAX) or triangle meshes (Warp BVH). The
    choice is made on the pytree's type, i.e. once per trace. The agent's maps and detector
    read depth and instance only, so the box renderer skips shading (``rgb`` is empty)."""
    if isinstance(scene, BoxScene):
        return render_boxes(scene, scene_idx, T_c2w, K, width, height, rgb=False)
    from acejax.render.mesh import render_mesh  # Warp, imported only for mesh scenes
    return render_mesh(scene, scene_idx, T_c2w, K, width, height)


def observe(geometry, maps: MapState, scene_idx: jax.Array,
            pose: jax.Array, coverage_range_m: jax.Array,
            cam: CameraConfig) -> tuple[Obs, MapState, Frontiers]:
    """Capture the panorama at each slot's pose and update its map (Algorithm 1 lines 3-5).

    geometry: the run's scenes (``SceneBank.geometry``: BoxScene or MeshScene); maps: MapState
    [B] (donated); scene_idx i32 [B]; pose f32 [B, 3] (x, y, yaw); coverage_range_m f32 [B]
    (per-slot, Eq. 21). Returns Obs [B, V], the updated maps and Frontiers [B, M] with κ
    (Eq. 22).
    """
    return _observe(geometry, maps, scene_idx, pose, coverage_range_m, cam, slot_mesh(pose))


@program(static_argnames=("cam", "mesh"), donate_argnums=(1,))
def _observe(geometry, maps, scene_idx, pose, coverage_range_m, cam, mesh):
    def body(geometry, maps, scene_idx, pose, coverage_range_m):
        T = panorama_poses(pose, cam)
        obs = render(geometry, scene_idx, T, camera_intrinsics(cam), cam.width, cam.height)
        maps, fr = jax.vmap(map_step)(maps, obs, pose, coverage_range_m)
        return obs, maps, fr

    return per_slot(body, mesh, shared=(0,))(geometry, maps, scene_idx, pose, coverage_range_m)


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
    # A tolerance, not ==: XLA may evaluate d2 once inside the min's fusion and once for the
    # comparison with different rounding, and then no cell equals the minimum (seen under
    # jit(vmap) on the CPU for B >= 2: no sources, so no slot moved).
    lowest = jnp.min(d2)
    nearest = (d2 <= lowest + 1e-6 * (1.0 + lowest)) & jnp.isfinite(d2)
    return jnp.where(jnp.any(near), near, nearest)


def target_fields(reachable: jax.Array, scene_idx: jax.Array, origin_xy: jax.Array,
                  pose: jax.Array, target_xy: jax.Array, radius_m: jax.Array, cell_m: float):
    """Geodesic fields f32 [n, nx, ny] (m) to each row's target: the reachable cells within
    ``radius_m`` [n] of ``target_xy`` [n, 2] on scene ``scene_idx`` [n]. Exact wherever a walk
    from ``pose`` [n, 3] towards the target reads them (``distance_field(exact_at=...)``;
    everywhere with the CPU's line passes) — also from any later pose on that walk, so a slot
    keeps its field while its target stays.

    With ``reachable`` replicated over a mesh (a sharded run), the n rows are split over its
    devices (padded to a multiple of their number), instead of every device computing all."""
    mesh = mesh_of(reachable)
    rows = (scene_idx, origin_xy, pose, target_xy, radius_m)
    if mesh is None:
        return _target_fields(reachable, *rows, cell_m, None)
    n = scene_idx.shape[0]
    return _target_fields(reachable, *split_rows(rows, mesh), cell_m, mesh)[:n]


@program(static_argnames=("cell_m", "mesh"))
def _target_fields(reachable, scene_idx, origin_xy, pose, target_xy, radius_m, cell_m, mesh):
    def one(reachable, s, origin, p, target, radius):
        free = reachable[s]
        cell = jnp.floor((p[:2] - origin) / cell_m).astype(jnp.int32)
        return distance_field(free, _target_sources(free, origin, cell_m, target, radius), cell_m,
                              exact_at=cell)

    batched = jax.vmap(one, in_axes=(None, 0, 0, 0, 0, 0))
    return per_slot(batched, mesh, shared=(0,))(reachable, scene_idx, origin_xy, pose,
                                                 target_xy, radius_m)


@partial(jax.jit, static_argnames="batch")
def empty_memories(batch: int):
    """R_t, H_t (:func:`acejax.policy.decision.new_state`) and the object and snapshot
    memories of ``batch`` empty slots: one program, where their zeros would compile and
    dispatch some twenty eager ones at every refill."""
    status, history = new_state(batch)
    return status, history, ObjectMemory.empty(batch=batch), SnapshotMemory.empty(batch=batch)


@jax.jit
def slot_rows(rows: jax.Array, scene_idx: jax.Array, origin: jax.Array, pose: jax.Array):
    """Rows ``rows`` i32 [n] of the slots' scene i32 [B], map origin xy (of f32 [B, 3]) and
    pose f32 [B, 3], as :func:`target_fields` takes them: one program per n, where eager
    indexing compiles a handful."""
    return scene_idx[rows], origin[rows, :2], pose[rows]


@jax.jit
def put_rows(fields: jax.Array, rows: jax.Array, new: jax.Array) -> jax.Array:
    """``fields`` [B, ...] with rows ``rows`` [n] replaced by ``new`` [n, ...] (a repeated row
    index must carry the same value)."""
    return fields.at[rows].set(new)


@partial(jax.jit, static_argnames=("cell_m", "step_length_m"))
def walk_fields(fields: jax.Array, origin_xy: jax.Array, pose: jax.Array, active: jax.Array,
                cell_m: float, step_length_m: float):
    """Move each active slot down its field f32 [B, nx, ny] (:func:`target_fields`) by at most
    ``step_length_m`` of shortest path. origin_xy f32 [B, 2] map grid origins; pose f32 [B, 3];
    active bool [B]. Returns (pose' [B, 3], walked m [B], remaining m [B]: geodesic distance
    still to go after the move, +inf when the target is unreachable)."""
    moves = max_moves_for(step_length_m, cell_m)

    def one(field, origin, p, on):
        cell = jnp.floor((p[:2] - origin) / cell_m).astype(jnp.int32)
        end, walked = walk(field, cell, cell_m, jnp.float32(step_length_m), moves)
        moved = on & (walked > 0)
        xy = jnp.where(moved, origin + (end.astype(jnp.float32) + 0.5) * cell_m, p[:2])
        yaw = heading(p[:2], xy, p[2])
        at = jnp.where(moved, end, cell)
        return jnp.concatenate([xy, yaw[None]]), jnp.where(moved, walked, 0.0), field[at[0], at[1]]

    return jax.vmap(one)(fields, origin_xy, pose, active)


def navigate(reachable: jax.Array, scene_idx: jax.Array, origin_xy: jax.Array, pose: jax.Array,
             target_xy: jax.Array, radius_m: jax.Array, active: jax.Array, cell_m: float,
             step_length_m: float):
    """Move each active slot along the ground-truth shortest path towards its target: the
    fields of :func:`target_fields`, then :func:`walk_fields` (same arguments as theirs, B
    rows). The driver keeps fields between steps instead and recomputes only new targets."""
    fields = target_fields(reachable, scene_idx, origin_xy, pose, target_xy, radius_m, cell_m)
    return walk_fields(fields, origin_xy, pose, active, cell_m, step_length_m)


@program(static_argnames=("cell_m",))
def geodesic_to(reachable: jax.Array, scene_idx: jax.Array, sources: jax.Array, cell_m: float):
    """Distance fields f32 [B, nx, ny] (m) to per-slot source cell masks bool [B, nx, ny] on
    each slot's scene (for L* and the success distance of the metrics)."""
    return jax.vmap(lambda s, src: distance_field(reachable[s], src, cell_m))(scene_idx, sources)


def remember(labels: DetectorScene, objects: ObjectMemory, snapshots: SnapshotMemory, obs: Obs,
             scene_idx: jax.Array, pose: jax.Array, step: jax.Array, views: int):
    """Detect objects in the step's views, fuse them into O_t (Eq. 3) and rebuild S_t by set
    cover (Algorithm 1 lines 3-4). obs [B, V]; step i32 [B]. Returns (objects, snapshots,
    detections [B, V])."""
    return _remember(labels, objects, snapshots, obs, scene_idx, pose, step, views,
                     slot_mesh(pose))


@program(static_argnames=("views", "mesh"), donate_argnums=(1, 2))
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
def select(mask: jax.Array, new, old):
    """Per slot, ``new`` where ``mask`` [B] is True, else ``old`` (pytrees of one structure,
    leaves with a leading B): continuous batching's refill, and state updates that apply to
    some slots of a step only."""
    def pick(n, o):
        return jnp.where(mask.reshape((-1,) + (1,) * (o.ndim - 1)), n, o)

    return jax.tree_util.tree_map(pick, new, old)
