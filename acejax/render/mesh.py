"""Warp BVH renderer for triangle meshes, callable from JAX (composes with ``jit`` and ``vmap``).

Host side: :func:`pack_meshes` builds one ``wp.Mesh`` (a BVH) per scene and returns the
device-side :class:`MeshScene` pytree: mesh ids plus per-face instance ids and colours of all
scenes concatenated. The ``wp.Mesh`` objects stay alive in a module registry until
:func:`release_meshes`, because the pytree only holds their ids (raw pointers).

Device side: :func:`render_mesh` launches ``kernels.mesh_raycast.raycast_views`` through
``warp.jax_kernel`` for all B·V views at once and shades the hits exactly like the box renderer
(``acejax.render.shading``), so a box scene and its triangulation render the same picture.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np
import warp as wp

from acejax.render.camera import pixel_rays
from acejax.render.renderer import check_render_args
from acejax.render.shading import shade
from acejax.render.types import Obs, SceneError
from acejax.world.types import BoxSet
from kernels.mesh_raycast import raycast_views_jax

MAX_DEPTH_M = 1.0e6  # the ray cast searches this far; scenes are far smaller
UNCOLOURED_RGB = (160, 160, 160)  # base colour of meshes that carry no face colours


@dataclass(frozen=True)
class TriangleMesh:
    """A host-side triangle mesh with per-face labels.

    vertices:      [Nv, 3] float32 world metres (z up).
    faces:         [Nf, 3] int32 vertex indices.
    face_instance: [Nf] int32 instance id per face (-1: unlabelled).
    face_rgb:      [Nf, 3] uint8 base colour per face.
    """

    vertices: np.ndarray
    faces: np.ndarray
    face_instance: np.ndarray
    face_rgb: np.ndarray


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class MeshScene:
    """S meshes on the device, by id, with their face labels concatenated (F faces in all).

    mesh_ids:      [S, 2] uint32, (hi, lo) halves of each scene's ``wp.Mesh.id``.
    face_offset:   [S] int32, index of scene s's first face in the concatenated arrays.
    face_instance: [F] int32 instance id per face.
    face_rgb:      [F, 3] uint8 base colour per face.
    """

    mesh_ids: jax.Array
    face_offset: jax.Array
    face_instance: jax.Array
    face_rgb: jax.Array

    @property
    def num_scenes(self) -> int:
        return int(self.mesh_ids.shape[0])


_LIVE: dict[int, wp.Mesh] = {}  # mesh id -> wp.Mesh kept alive for the kernels
_IN_FLIGHT: dict[int, list[jax.Array]] = {}  # mesh id -> outputs of renders not yet finished
_LIVE_LOCK = threading.Lock()


def _check_mesh(m: TriangleMesh, name: str) -> None:
    v, f = np.asarray(m.vertices), np.asarray(m.faces)
    if v.ndim != 2 or v.shape[1] != 3 or v.shape[0] == 0:
        raise SceneError(f"{name}.vertices: expected shape [Nv>0, 3], got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise SceneError(f"{name}.vertices: non-finite coordinates")
    if f.ndim != 2 or f.shape[1] != 3 or f.shape[0] == 0:
        raise SceneError(f"{name}.faces: expected shape [Nf>0, 3], got {f.shape}")
    if f.min() < 0 or f.max() >= v.shape[0]:
        raise SceneError(f"{name}.faces: vertex index out of range [0, {v.shape[0]})")
    nf = f.shape[0]
    if np.asarray(m.face_instance).shape != (nf,):
        raise SceneError(f"{name}.face_instance: expected shape ({nf},), got "
                         f"{np.asarray(m.face_instance).shape}")
    if m.face_rgb is not None and np.asarray(m.face_rgb).shape != (nf, 3):
        raise SceneError(f"{name}.face_rgb: expected shape ({nf}, 3), got "
                         f"{np.asarray(m.face_rgb).shape}")


def default_warp_device() -> str:
    """The Warp device matching JAX's default backend ("cpu" or "cuda:0")."""
    return "cpu" if jax.default_backend() == "cpu" else "cuda:0"


def pack_meshes(meshes: list[TriangleMesh], device: str | None = None) -> MeshScene:
    """Build a BVH per mesh on Warp ``device`` (default: JAX's backend) and pack them into one
    ``MeshScene`` (scene s = ``meshes[s]``). Call :func:`release_meshes` when done.

    Any object with the four fields of :class:`TriangleMesh` will do (e.g. the
    ``acejax.world.mesh.SceneMesh`` of a loaded GLB/PLY/OBJ); a ``face_rgb`` of None renders as
    ``UNCOLOURED_RGB``."""
    if len(meshes) == 0:
        raise SceneError("pack_meshes: meshes is empty")
    for s, m in enumerate(meshes):
        _check_mesh(m, f"meshes[{s}]")
    device = device or default_warp_device()
    ids, offsets, inst, rgb = [], [], [], []
    total = 0
    for m in meshes:
        points = wp.array(np.asarray(m.vertices, np.float32), dtype=wp.vec3, device=device)
        indices = wp.array(np.asarray(m.faces, np.int32).reshape(-1), dtype=wp.int32,
                           device=device)
        mesh = wp.Mesh(points=points, indices=indices, bvh_constructor="sah")
        with _LIVE_LOCK:
            _LIVE[int(mesh.id)] = mesh
        ids.append([(int(mesh.id) >> 32) & 0xFFFFFFFF, int(mesh.id) & 0xFFFFFFFF])
        offsets.append(total)
        total += len(m.faces)
        inst.append(np.asarray(m.face_instance, np.int32))
        rgb.append(np.full((len(m.faces), 3), UNCOLOURED_RGB, np.uint8) if m.face_rgb is None
                   else np.asarray(m.face_rgb, np.uint8))
    return MeshScene(mesh_ids=jnp.asarray(np.array(ids, np.uint32)),
                     face_offset=jnp.asarray(np.array(offsets, np.int32)),
                     face_instance=jnp.asarray(np.concatenate(inst)),
                     face_rgb=jnp.asarray(np.concatenate(rgb)))


def _ids(scene: MeshScene) -> list[int]:
    return [(int(hi) << 32) | int(lo) for hi, lo in np.asarray(scene.mesh_ids).tolist()]


def release_meshes(scene: MeshScene) -> None:
    """Free the ``wp.Mesh`` objects of ``scene``; it must not be rendered afterwards.

    JAX dispatches asynchronously, so a render may still be running: this waits for every
    eager :func:`render_mesh` call on these meshes to finish first. Renders traced inside an
    outer ``jax.jit`` cannot be tracked; block on their results before releasing."""
    ids = _ids(scene)
    with _LIVE_LOCK:
        pending = [a for i in ids for a in _IN_FLIGHT.pop(i, [])]
    jax.block_until_ready(pending)
    with _LIVE_LOCK:
        for i in ids:
            _LIVE.pop(i, None)


def boxes_to_mesh(boxes: BoxSet) -> TriangleMesh:
    """Triangulate axis-aligned boxes: 8 vertices and 12 outward-wound triangles per box, each
    face labelled with its box's instance id and colour."""
    lo, hi = np.asarray(boxes.lo, np.float32), np.asarray(boxes.hi, np.float32)
    n = lo.shape[0]
    corner = np.array([[(i >> 0) & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], bool)
    vertices = np.where(corner[None], hi[:, None, :], lo[:, None, :]).reshape(-1, 3)
    # corner index = x + 2y + 4z; two triangles per side, counter-clockwise seen from outside
    quads = np.array([[0, 2, 3, 1], [4, 5, 7, 6],  # z-, z+
                      [0, 1, 5, 4], [2, 6, 7, 3],  # y-, y+
                      [0, 4, 6, 2], [1, 3, 7, 5]])  # x-, x+
    tris = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    faces = (tris[None] + 8 * np.arange(n)[:, None, None]).reshape(-1, 3).astype(np.int32)
    return TriangleMesh(vertices=vertices.astype(np.float32), faces=faces,
                        face_instance=np.repeat(np.asarray(boxes.instance, np.int32), 12),
                        face_rgb=np.repeat(np.asarray(boxes.rgb, np.uint8), 12, axis=0))


def render_mesh(scene: MeshScene, scene_idx: jax.Array, T_c2w: jax.Array, K: jax.Array,
                width: int, height: int) -> Obs:
    """Render B×V views of mesh scenes (same contract as ``render_boxes``); jit-compiled.

    scene: S packed meshes; scene_idx [B] int32; T_c2w [B, V, 4, 4]; K [3, 3] or [B, V, 3, 3].
    Returns Obs with rgb [B, V, H, W, 3], depth/instance [B, V, H, W], K, T_c2w.
    """
    check_render_args(scene_idx, T_c2w, K, width, height)
    obs = _render_mesh(scene, scene_idx, T_c2w, K, width, height)
    if not isinstance(obs.depth, jax.core.Tracer):  # eager call: remember it until it is done
        with _LIVE_LOCK:
            for i in _ids(scene):
                running = [a for a in _IN_FLIGHT.get(i, []) if not a.is_ready()]
                _IN_FLIGHT[i] = running + [obs.depth]
    return obs


@partial(jax.jit, static_argnames=("width", "height"))
def _render_mesh(scene: MeshScene, scene_idx: jax.Array, T_c2w: jax.Array, K: jax.Array,
                 width: int, height: int) -> Obs:
    B, V = T_c2w.shape[:2]
    N = B * V
    K = jnp.broadcast_to(jnp.asarray(K, jnp.float32), (B, V, 3, 3)).reshape(N, 3, 3)
    T = T_c2w.astype(jnp.float32).reshape(N, 4, 4)
    view_scene = jnp.repeat(jnp.asarray(scene_idx, jnp.int32), V)
    intr = jnp.stack([K[:, 0, 0], K[:, 1, 1], K[:, 0, 2], K[:, 1, 2]], -1)
    depth, face, normal = raycast_views_jax()(scene.mesh_ids, view_scene, T, intr, MAX_DEPTH_M,
                                              launch_dims=(N, height, width))
    hit = face >= 0
    gface = jnp.where(hit, face + scene.face_offset[view_scene][:, None, None], 0)
    # Orient the winding normal towards the camera, as the box renderer does.
    ray = jax.vmap(lambda k, t: pixel_rays(k, width, height) @ t[:3, :3].T)(K, T)
    facing = jnp.sum(normal * ray, -1, keepdims=True) > 0
    normal = jnp.where(facing, -normal, normal)
    rgb = shade(scene.face_rgb[gface], normal, depth, hit)
    instance = jnp.where(hit, scene.face_instance[gface], -1)
    unflat = lambda a: a.reshape((B, V) + a.shape[1:])
    return Obs(rgb=unflat(rgb), depth=unflat(depth), instance=unflat(instance), K=unflat(K),
               T_c2w=unflat(T))
