"""Warp kernel: one primary ray per pixel of many pinhole views against BVH meshes
(``wp.Mesh`` + ``wp.mesh_query_ray``), exposed to JAX through ``warp.jax_kernel``.

Views may look at different meshes: view n casts into the mesh of scene ``view_scene[n]``.
Mesh ids are 64-bit pointers, which JAX's default 32-bit mode cannot carry as an array, so they
travel as pairs of uint32 ``(hi, lo)`` and the kernel rebuilds ``(hi << 32) | lo``.
Rays have unit camera-frame z, so the hit parameter ``t`` is the z-depth. The hit's barycentric
weights ``(u, v)`` of its face's corners 0 and 1 (corner 2 weighs ``1 - u - v``) come back too,
for texture look-ups on the JAX side (``acejax.render.mesh``).
"""

from __future__ import annotations

import functools

import warp as wp


@wp.kernel
def raycast_views(
    mesh_ids: wp.array2d(dtype=wp.uint32),  # [S, 2]: (hi, lo) 32-bit halves of wp.Mesh.id
    view_scene: wp.array(dtype=wp.int32),  # [N]: scene of each view
    T_c2w: wp.array(dtype=wp.mat44),  # [N]: camera-to-world, OpenCV camera frame
    intr: wp.array(dtype=wp.vec4),  # [N]: (fx, fy, cx, cy) in pixels
    max_t: float,  # farthest z-depth searched, metres
    depth: wp.array3d(dtype=wp.float32),  # [N, H, W] out: z-depth, 0 where no hit
    face: wp.array3d(dtype=wp.int32),  # [N, H, W] out: face index in its mesh, -1 where none
    normal: wp.array3d(dtype=wp.vec3),  # [N, H, W] out: unit face normal (winding order)
    bary: wp.array3d(dtype=wp.vec2),  # [N, H, W] out: barycentric weights of corners 0, 1
):
    n, v, u = wp.tid()
    s = view_scene[n]
    mesh = (wp.uint64(mesh_ids[s, 0]) << wp.uint64(32)) | wp.uint64(mesh_ids[s, 1])
    k = intr[n]
    T = T_c2w[n]
    x = (float(u) - k[2]) / k[0]
    y = (float(v) - k[3]) / k[1]
    origin = wp.vec3(T[0, 3], T[1, 3], T[2, 3])
    ray = wp.vec3(T[0, 0] * x + T[0, 1] * y + T[0, 2],
                  T[1, 0] * x + T[1, 1] * y + T[1, 2],
                  T[2, 0] * x + T[2, 1] * y + T[2, 2])
    q = wp.mesh_query_ray(mesh, origin, ray, max_t)
    if q.result:
        depth[n, v, u] = q.t
        face[n, v, u] = q.face
        normal[n, v, u] = q.normal
        bary[n, v, u] = wp.vec2(q.u, q.v)
    else:
        depth[n, v, u] = 0.0
        face[n, v, u] = -1
        normal[n, v, u] = wp.vec3(0.0, 0.0, 0.0)
        bary[n, v, u] = wp.vec2(0.0, 0.0)


@functools.cache
def raycast_views_jax():
    """``raycast_views`` as a JAX-callable (``warp.jax_kernel``); call it as
    ``f(mesh_ids, view_scene, T_c2w, intr, max_t, launch_dims=(N, H, W))`` → (depth, face,
    normal, bary). Under ``jax.vmap`` every input is broadcast and the batch folds into N."""
    return wp.jax_kernel(raycast_views, num_outputs=4, vmap_method="broadcast_all")
