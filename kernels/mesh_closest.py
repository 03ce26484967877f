"""Warp kernel: the face of a BVH mesh closest to each query point (``wp.mesh_query_point``),
within a distance. Host-side use (numpy in, numpy out), for moving per-face labels from one
mesh onto another mesh of the same surface (``acejax.world.label_transfer``).
"""

from __future__ import annotations

import numpy as np
import warp as wp


@wp.kernel
def closest_face(
    mesh: wp.uint64,
    points: wp.array(dtype=wp.vec3),  # [N]
    max_dist: float,
    face: wp.array(dtype=wp.int32),  # [N] out: closest face, -1 where none within max_dist
):
    n = wp.tid()
    q = wp.mesh_query_point_no_sign(mesh, points[n], max_dist)
    if q.result:
        face[n] = q.face
    else:
        face[n] = -1


def closest_faces(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray,
                  max_dist: float, device: str = "cpu") -> np.ndarray:
    """[N] int32: the face of the mesh (vertices [V, 3], faces [F, 3]) closest to each point
    [N, 3], -1 where no face lies within ``max_dist`` (same units)."""
    pts = np.asarray(points, np.float32).reshape(-1, 3)
    if not len(pts):
        return np.zeros(0, np.int32)
    mesh = wp.Mesh(points=wp.array(np.asarray(vertices, np.float32), dtype=wp.vec3, device=device),
                   indices=wp.array(np.asarray(faces, np.int32).reshape(-1), dtype=wp.int32,
                                    device=device))
    out = wp.zeros(len(pts), dtype=wp.int32, device=device)
    wp.launch(closest_face, dim=len(pts), device=device,
              inputs=[mesh.id, wp.array(pts, dtype=wp.vec3, device=device), float(max_dist), out])
    return out.numpy()
