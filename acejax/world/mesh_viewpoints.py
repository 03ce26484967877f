"""Goal view points of a mesh's instances (ground truth), by the rule of
:mod:`acejax.world.viewpoints`: a reachable cell whose centre lies within ``radius_m`` (1.0 m) of
the instance's footprint (the xy projection of its faces) and from which the camera
(``camera_height_m`` above the cell centre, in the level's frame: floor at z = 0) has a clear
line of sight to one of the instance's target points.

Target points are the centroids of the instance's largest faces, of its highest face and of
the face nearest its centre: points on its surface, so a sight line is clear when the first
surface it meets (the level's own floor excepted, as floors are for boxes) is the instance
itself (``kernels.segment_visibility``, a Warp BVH query on the CPU).
"""

from __future__ import annotations

import numpy as np
import warp as wp

from acejax.world.mesh_raster import near_mask, triangles, unit_normals
from acejax.world.navgrid import NavGrid
from kernels.segment_visibility import segments_clear

MAX_TARGETS = 6  # largest faces used as targets (plus the highest and the central face)


class SightMesh:
    """A level mesh's BVH (Warp, CPU) with the per-face data line-of-sight queries need.

    vertices [V, 3], faces [F, 3] in the level's frame; face_instance [F] int32;
    see_through [F] bool (faces that never block a sight line: the level's floor)."""

    def __init__(self, vertices, faces, face_instance, see_through, device: str = "cpu"):
        self.vertices = np.asarray(vertices, np.float32)
        self.faces = np.asarray(faces, np.int32)
        self.face_instance = np.asarray(face_instance, np.int32)
        self.mesh = wp.Mesh(points=wp.array(self.vertices, dtype=wp.vec3, device=device),
                            indices=wp.array(self.faces.reshape(-1), dtype=wp.int32,
                                             device=device))
        self._inst = wp.array(self.face_instance, dtype=wp.int32, device=device)
        self._see = wp.array(np.asarray(see_through, np.int32), dtype=wp.int32, device=device)
        order = np.argsort(self.face_instance, kind="stable")
        ids, first = np.unique(self.face_instance[order], return_index=True)
        self._faces_of = dict(zip(ids.tolist(), np.split(order, first[1:])))

    def faces_of(self, instance_id: int) -> np.ndarray:
        """Face rows [n] of ``instance_id`` (empty when it has none)."""
        return self._faces_of.get(int(instance_id), np.zeros(0, np.int64))

    def clear(self, p0, p1, target) -> np.ndarray:
        return segments_clear(self.mesh, self._inst, self._see, p0, p1, target)


def target_points(tri: np.ndarray) -> np.ndarray:
    """Line-of-sight targets [T, 3] on an instance made of triangles tri [n, 3, 3]."""
    _, area = unit_normals(tri)
    centroid = tri.mean(1)
    order = np.argsort(-area, kind="stable")[:MAX_TARGETS]
    top = int(np.argmax(tri[..., 2].max(1)))
    mid = int(np.argmin(np.sum((centroid - centroid.mean(0)) ** 2, 1)))
    pick = list(dict.fromkeys(order.tolist() + [top, mid]))
    return centroid[pick]


def mesh_object_view_points(sight: SightMesh, instance_id: int, nav: NavGrid,
                            radius_m: float = 1.0, camera_height_m: float = 1.5,
                            reachable_only: bool = True) -> np.ndarray:
    """Cells [M, 2] int32 from which ``instance_id`` is seen (see the module docstring)."""
    rows = sight.faces_of(instance_id)
    if not len(rows):
        return np.zeros((0, 2), np.int32)
    tri = triangles(sight.vertices, sight.faces[rows])
    stand = nav.reachable if reachable_only else nav.navigable
    near = near_mask(nav.spec, tri, np.full(len(tri), 3, np.int64), radius_m, strict=False)
    ii, jj = np.nonzero(near & stand)
    if not len(ii):
        return np.zeros((0, 2), np.int32)
    xy = nav.spec.to_world(np.stack([ii, jj], 1)).astype(np.float64)
    cams = np.concatenate([xy, np.full((len(xy), 1), camera_height_m)], 1)
    targets = target_points(tri)
    P, T = len(cams), len(targets)
    ok = sight.clear(np.repeat(cams, T, 0), np.tile(targets, (P, 1)),
                     np.full(P * T, int(instance_id), np.int32)).reshape(P, T).any(1)
    return np.stack([ii[ok], jj[ok]], 1).astype(np.int32)
