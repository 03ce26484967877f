"""Warp BVH renderer for triangle meshes, callable from JAX (composes with ``jit`` and ``vmap``).

Host side: :func:`pack_meshes` builds one ``wp.Mesh`` (a BVH) per scene and returns the
device-side :class:`MeshScene` pytree: mesh ids plus per-face instance ids, colours and
texture coordinates of all scenes concatenated, and one texel atlas of all their texture
images. The ``wp.Mesh`` objects stay alive in a module registry until :func:`release_meshes`,
because the pytree only holds their ids (raw pointers).

Device side: :func:`render_mesh` launches ``kernels.mesh_raycast.raycast_views`` through
``warp.jax_kernel`` for all B·V views at once. Untextured faces are shaded exactly like the box
renderer (``acejax.render.shading``), so a box scene and its triangulation render the same
picture. A textured face shows its texel (nearest, :mod:`acejax.world.texture`) at the hit's
UV as it is, unlit: scan textures carry the light they were photographed under (as Habitat
shows HM3D), and lighting them again would darken them twice.

The texture look-up is a JAX gather after the kernel, not part of it: ``jax_kernel``'s
``broadcast_all`` vmap rule copies every input once per batch element, which is free for the
[S, 2] mesh ids but would copy the whole texel atlas (hundreds of MB for a scan) per slot.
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
from acejax.world.mesh import UNCOLOURED_RGB
from acejax.world.texture import MeshTexture, texel_rowcol
from acejax.world.types import BoxSet
from kernels.mesh_raycast import raycast_views_jax

MAX_DEPTH_M = 1.0e6  # the ray cast searches this far; scenes are far smaller
MAX_TEXELS = 2**31 - 1  # texel offsets are int32 on the device


@dataclass(frozen=True)
class TriangleMesh:
    """A host-side triangle mesh with per-face labels.

    vertices:      [Nv, 3] float32 world metres (z up).
    faces:         [Nf, 3] int32 vertex indices.
    face_instance: [Nf] int32 instance id per face (-1: unlabelled).
    face_rgb:      [Nf, 3] uint8 base colour per face.
    texture:       textures of its faces (``acejax.world.texture.MeshTexture``), or None.
    """

    vertices: np.ndarray
    faces: np.ndarray
    face_instance: np.ndarray
    face_rgb: np.ndarray
    texture: MeshTexture | None = None


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class MeshScene:
    """S meshes on the device, by id, with their face labels concatenated (F faces in all) and
    the texture images of all of them in one flat atlas (I images, T texels; I, T >= 1: a bank
    without textures holds one unused texel).

    mesh_ids:      [S, 2] uint32, (hi, lo) halves of each scene's ``wp.Mesh.id``.
    face_offset:   [S] int32, index of scene s's first face in the concatenated arrays.
    face_instance: [F] int32 instance id per face.
    face_rgb:      [F, 3] uint8 base colour per face (untextured faces).
    face_image:    [F] int32 atlas image per face, -1: untextured.
    face_uv:       [F, 3, 2] float32 corner UVs (glTF convention, ``acejax.world.texture``).
    image_info:    [I, 3] int32 (first texel in ``texels``, width, height) per image.
    texels:        [T, 3] uint8 every image's texels, row-major, one image after the other.
    """

    mesh_ids: jax.Array
    face_offset: jax.Array
    face_instance: jax.Array
    face_rgb: jax.Array
    face_image: jax.Array
    face_uv: jax.Array
    image_info: jax.Array
    texels: jax.Array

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
    t = getattr(m, "texture", None)
    if t is not None:
        if np.asarray(t.face_image).shape != (nf,):
            raise SceneError(f"{name}.texture.face_image: expected shape ({nf},), got "
                             f"{np.asarray(t.face_image).shape}")
        if np.asarray(t.face_uv).shape != (nf, 3, 2):
            raise SceneError(f"{name}.texture.face_uv: expected shape ({nf}, 3, 2), got "
                             f"{np.asarray(t.face_uv).shape}")
        fi = np.asarray(t.face_image)
        if fi.max(initial=-1) >= len(t.images) or fi.min(initial=0) < -1:
            raise SceneError(f"{name}.texture.face_image: image index out of range "
                             f"[-1, {len(t.images)})")
        for k, im in enumerate(t.images):
            if im.ndim != 3 or im.shape[2] != 3 or im.dtype != np.uint8 or im.size == 0:
                raise SceneError(f"{name}.texture.images[{k}]: expected [h>0, w>0, 3] uint8, "
                                 f"got {im.shape} {im.dtype}")


def default_warp_device() -> str:
    """The Warp device matching JAX's default backend ("cpu" or "cuda:0")."""
    return "cpu" if jax.default_backend() == "cpu" else "cuda:0"


def pack_meshes(meshes: list[TriangleMesh], device: str | None = None) -> MeshScene:
    """Build a BVH per mesh on Warp ``device`` (default: JAX's backend) and pack them into one
    ``MeshScene`` (scene s = ``meshes[s]``). Call :func:`release_meshes` when done.

    Any object with the fields of :class:`TriangleMesh` will do (e.g. the
    ``acejax.world.mesh.SceneMesh`` of a loaded GLB/PLY/OBJ); a ``face_rgb`` of None renders as
    ``UNCOLOURED_RGB``, a missing ``texture`` as untextured."""
    if len(meshes) == 0:
        raise SceneError("pack_meshes: meshes is empty")
    for s, m in enumerate(meshes):
        _check_mesh(m, f"meshes[{s}]")
    device = device or default_warp_device()
    ids, offsets, inst, rgb = [], [], [], []
    total = 0
    atlas = _pack_textures(meshes)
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
                     face_rgb=jnp.asarray(np.concatenate(rgb)),
                     **{k: jnp.asarray(a) for k, a in atlas.items()})


def _pack_textures(meshes) -> dict[str, np.ndarray]:
    """face_image, face_uv, image_info, texels of :class:`MeshScene` for ``meshes`` (every
    image once, in mesh order; image indices made global). Meshes that share their images
    (the levels of one scan) share them in the atlas too."""
    face_image, face_uv, info, texels = [], [], [], []
    n_images = n_texels = 0
    first: dict[int, int] = {}  # id of a mesh's image list -> its first global image index
    for m in meshes:
        t, nf = getattr(m, "texture", None), len(m.faces)
        if t is None:
            face_image.append(np.full(nf, -1, np.int32))
            face_uv.append(np.zeros((nf, 3, 2), np.float32))
            continue
        if id(t.images) not in first:
            first[id(t.images)] = n_images
            for im in t.images:
                h, w = im.shape[:2]
                info.append([n_texels, w, h])
                texels.append(np.ascontiguousarray(im, np.uint8).reshape(-1, 3))
                n_texels += h * w
            n_images += len(t.images)
        fi = np.asarray(t.face_image, np.int32)
        face_image.append(np.where(fi >= 0, fi + first[id(t.images)], -1).astype(np.int32))
        face_uv.append(np.asarray(t.face_uv, np.float32))
    if n_texels > MAX_TEXELS:
        raise SceneError(f"pack_meshes: the scenes' textures hold {n_texels} texels, more than "
                         f"{MAX_TEXELS} (int32 offsets on the device); run fewer textured scans "
                         "at once (split the episode files) or downscale their textures")
    if not info:  # static shapes need one image; no face refers to it
        info, texels = [[0, 1, 1]], [np.zeros((1, 3), np.uint8)]
    return dict(face_image=np.concatenate(face_image), face_uv=np.concatenate(face_uv, 0),
                image_info=np.asarray(info, np.int32), texels=np.concatenate(texels, 0))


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
    depth, face, normal, bary = raycast_views_jax()(
        scene.mesh_ids, view_scene, T, intr, MAX_DEPTH_M, launch_dims=(N, height, width))
    hit = face >= 0
    gface = jnp.where(hit, face + scene.face_offset[view_scene][:, None, None], 0)
    # Orient the winding normal towards the camera, as the box renderer does.
    ray = jax.vmap(lambda k, t: pixel_rays(k, width, height) @ t[:3, :3].T)(K, T)
    facing = jnp.sum(normal * ray, -1, keepdims=True) > 0
    normal = jnp.where(facing, -normal, normal)
    rgb = shade(scene.face_rgb[gface], normal, depth, hit)
    image = jnp.where(hit, scene.face_image[gface], -1)
    rgb = jnp.where((image >= 0)[..., None], _texels_at(scene, gface, image, bary), rgb)
    instance = jnp.where(hit, scene.face_instance[gface], -1)
    unflat = lambda a: a.reshape((B, V) + a.shape[1:])
    return Obs(rgb=unflat(rgb), depth=unflat(depth), instance=unflat(instance), K=unflat(K),
               T_c2w=unflat(T))


def _texels_at(scene: MeshScene, gface: jax.Array, image: jax.Array,
               bary: jax.Array) -> jax.Array:
    """[..., 3] uint8 nearest texel of faces ``gface`` [...] of atlas images ``image`` [...]
    (-1 anywhere: a texel of image 0 that the caller discards) at barycentric weights ``bary``
    [..., 2] of corners 0 and 1. The weights are clipped into the triangle first: a hit on an
    edge may come back a rounding error outside it, and its UV would then wrap to the far side
    of an atlas whose region touches the image border."""
    w = jnp.stack([bary[..., 0], bary[..., 1], 1.0 - bary[..., 0] - bary[..., 1]], -1)
    w = jnp.clip(w, 0.0, 1.0)
    w = w / jnp.sum(w, -1, keepdims=True)
    uv = jnp.einsum("...k,...kc->...c", w, scene.face_uv[gface])
    first, width, height = jnp.moveaxis(scene.image_info[jnp.maximum(image, 0)], -1, 0)
    row, col = texel_rowcol(uv, width, height, xp=jnp)
    return scene.texels[first + row * width + col]
