"""Warp kernel: line of sight along segments through a BVH mesh (``wp.mesh_query_ray``).

Segment n runs from ``p0[n]`` to ``p1[n]`` and looks for instance ``target[n]``. It is *clear*
when the first surface it meets, skipping faces marked ``see_through`` (the floor the target
stands on, which a sight line may graze), belongs to the target, or when nothing
is met before the segment's end (``end_slack_m`` short of it: a target point on the surface
itself). Host-side use (numpy in, numpy out) for ground-truth view points.
"""

from __future__ import annotations

import numpy as np
import warp as wp

MAX_SKIPS = 16  # see-through faces skipped per segment before giving up (counts as blocked)


@wp.kernel
def segment_clear(
    mesh: wp.uint64,
    face_instance: wp.array(dtype=wp.int32),  # [F]
    see_through: wp.array(dtype=wp.int32),  # [F] 1: never blocks
    p0: wp.array(dtype=wp.vec3),  # [N]
    p1: wp.array(dtype=wp.vec3),  # [N]
    target: wp.array(dtype=wp.int32),  # [N]
    end_slack_m: float,
    clear: wp.array(dtype=wp.int32),  # [N] out: 1 clear, 0 blocked
):
    n = wp.tid()
    d = p1[n] - p0[n]
    length = wp.length(d)
    clear[n] = 1
    if length <= end_slack_m:
        return
    d = d / length
    o = p0[n]
    travelled = float(0.0)
    for _ in range(MAX_SKIPS):
        q = wp.mesh_query_ray(mesh, o, d, length - travelled)
        if not q.result:
            return
        if travelled + q.t >= length - end_slack_m:
            return
        inst = face_instance[q.face]
        if inst == target[n]:
            return
        if see_through[q.face] == 0:
            clear[n] = 0
            return
        step = q.t + 1.0e-4
        o = o + d * step
        travelled = travelled + step
    clear[n] = 0


def segments_clear(mesh: wp.Mesh, face_instance: np.ndarray, see_through: np.ndarray,
                   p0: np.ndarray, p1: np.ndarray, target: np.ndarray,
                   end_slack_m: float = 0.01) -> np.ndarray:
    """[N] bool: line of sight along segments p0 -> p1 [N, 3] to instances target [N] in
    ``mesh`` (a ``wp.Mesh`` on the CPU or a GPU) with per-face instance ids and see-through
    flags [F] (numpy, or ``wp.array`` int32 on the mesh's device to skip the copy)."""
    n = len(p0)
    if n == 0:
        return np.zeros(0, bool)
    dev = mesh.device
    out = wp.zeros(n, dtype=wp.int32, device=dev)
    wp.launch(segment_clear, dim=n, device=dev, inputs=[
        mesh.id, _int_array(face_instance, dev), _int_array(see_through, dev),
        wp.array(np.asarray(p0, np.float32), dtype=wp.vec3, device=dev),
        wp.array(np.asarray(p1, np.float32), dtype=wp.vec3, device=dev),
        wp.array(np.asarray(target, np.int32), dtype=wp.int32, device=dev),
        float(end_slack_m), out])
    return out.numpy().astype(bool)


def _int_array(a, device) -> wp.array:
    if isinstance(a, wp.array):
        return a
    return wp.array(np.asarray(a, np.int32), dtype=wp.int32, device=device)
