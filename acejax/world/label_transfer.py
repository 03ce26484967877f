"""Per-face instance labels of a scan's semantic mesh moved onto its textured render mesh.

Why transfer labels rather than ray-cast both meshes: a scan such as HM3D comes as a textured
mesh (``.basis.glb``, what a person sees) and a semantic mesh (``.semantic.glb``, the same
surface coloured by instance). Rendering RGB from one ray cast and depth/instances from
another aligns the images only where the two meshes' geometry agrees to the last bit; with one
ray cast into the textured mesh, whose faces carry the semantic mesh's labels, every pixel's
colour, depth and instance come from the same hit, so they are aligned pixel for pixel by
construction, at the cost of one ray cast, not two. The level (navigable grid, view points,
floors) is then built on the textured mesh's geometry too, so renders and ground truth share
one surface.

The rule: a render face takes the label of the semantic faces closest to four points of it
(its centroid and the points halfway between the centroid and each corner), by majority with
the centroid breaking ties; a point with no semantic face within ``max_dist_m`` votes -1
(unlabelled). Faces whose points disagree (a render face spanning two instances of a
semantic mesh triangulated differently) and faces left unlabelled are counted and reported in
one warning naming the files.
"""

from __future__ import annotations

import logging

import numpy as np

from acejax.world.mesh import SceneMesh

log = logging.getLogger(__name__)

MAX_DIST_M = 0.02  # farther than this from the semantic surface: not the same surface
# barycentric weights of the sample points: the centroid, then halfway to each corner
SAMPLES = np.concatenate([np.full((1, 3), 1 / 3), 0.5 * np.eye(3) + 0.5 / 3]).astype(np.float32)


def transfer_labels(render: SceneMesh, labelled: SceneMesh,
                    max_dist_m: float = MAX_DIST_M) -> SceneMesh:
    """``render`` (geometry, colours, texture) with per-face instance ids taken from
    ``labelled`` (same frame) and ``labelled``'s instance table (module docstring)."""
    from kernels.mesh_closest import closest_faces

    # float32 as Warp queries them: a 3 M-face scan's points take 144 MB, not twice that
    tri = render.vertices.astype(np.float32)[render.faces]  # [F, 3, 3]
    pts = np.einsum("sk,fkc->fsc", SAMPLES, tri)  # [F, 4, 3]
    del tri
    hit = closest_faces(labelled.vertices, labelled.faces, pts.reshape(-1, 3), max_dist_m)
    votes = np.where(hit >= 0, labelled.face_instance[np.maximum(hit, 0)], -1)
    votes = votes.reshape(-1, len(SAMPLES))
    labels = _majority(votes)
    mixed = int(np.sum(np.any(votes != votes[:, :1], 1)))
    unlabelled = int(np.sum((labels < 0) & np.all(hit.reshape(votes.shape) < 0, 1)))
    if mixed or unlabelled:
        log.warning("%s <- %s: of %d faces, %d lie across instances of the semantic mesh "
                    "(labelled by majority) and %d are farther than %.3f m from it "
                    "(unlabelled)", render.source or "<render mesh>",
                    labelled.source or "<semantic mesh>", len(labels), mixed, unlabelled,
                    max_dist_m)
    return SceneMesh(render.vertices, render.faces, labels.astype(np.int32), render.face_rgb,
                     dict(labelled.instances), render.source, render.texture)


def _majority(votes: np.ndarray) -> np.ndarray:
    """[F] the most frequent value of each row of ``votes`` [F, S]; ties go to column 0."""
    count = np.sum(votes[:, :, None] == votes[:, None, :], 2)  # [F, S]: votes like column s
    best = count.max(1, keepdims=True)
    pick = np.where(count[:, :1] == best, 0, np.argmax(count, 1)[:, None])
    return np.take_along_axis(votes, pick, 1)[:, 0]
