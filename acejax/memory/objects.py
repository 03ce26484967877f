"""Object memory O_t = {o_j = (c_j, z_j, σ_j)} (paper Eq. 3; Algorithm 1 line 4).

Detections of each step's views are fused into persistent 3-D object instances. A detection's
3-D location is the mean of its mask's pixels back-projected with their depth (Eq. 13,
``acejax.render.camera.backproject``), its extent the RMS distance of those points from the
mean. It joins the nearest stored object with the *same label* whose location lies within the
association gate

    gate = clip(gate_scale · (extent_det + extent_obj), gate_min_m, gate_max_m),

(two views of one object see different faces, so their centroids differ by up to about the
object's size; the clip keeps small objects from snapping to neighbours and large ones from
swallowing the room), and otherwise becomes a new object. A joined object's location and
extent are running means over its detections, its confidence σ_j the highest seen. (3D-Mem also
compares CLIP features; labels stand in for them here, so a look-alike label starts a separate
object, as an inconsistent detector would.) Detections are fused one at a time in a fixed order
(views in order, each view's detections largest first), so the result is deterministic; a new
object that finds the memory full is dropped and counted in ``overflow``.

Pure jnp for one slot (fixed capacity L, ``valid`` mask); vmap for a batch.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp

from acejax.perception.detector import Detections
from acejax.render.camera import backproject

DEFAULT_CAPACITY = 256


@dataclass(frozen=True)
class FusionParams:
    """Association settings (static). Distances in metres."""

    gate_scale: float = 1.0
    gate_min_m: float = 0.3
    gate_max_m: float = 1.0
    min_points: int = 3  # a detection with fewer valid depth pixels has no reliable location
    max_depth_m: float = 10.0


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class ObjectMemory:
    """O_t of one slot (shapes below) or a batch (leading B on every leaf).

    valid [L] bool; label [L] int32 (c_j, ``detector.LABELS``); position [L, 3] float32 (z_j,
    world m); extent [L] float32 (m); confidence [L] float32 (σ_j); n_obs [L] int32
    detections fused; first_step, last_step [L] int32; overflow [] int32 (cumulative).
    """

    valid: jax.Array
    label: jax.Array
    position: jax.Array
    extent: jax.Array
    confidence: jax.Array
    n_obs: jax.Array
    first_step: jax.Array
    last_step: jax.Array
    overflow: jax.Array

    @staticmethod
    def empty(capacity: int = DEFAULT_CAPACITY, batch: int | None = None) -> "ObjectMemory":
        lead = () if batch is None else (batch,)
        k = lead + (capacity,)
        return ObjectMemory(
            valid=jnp.zeros(k, bool), label=jnp.full(k, -1, jnp.int32),
            position=jnp.zeros(k + (3,), jnp.float32), extent=jnp.zeros(k, jnp.float32),
            confidence=jnp.zeros(k, jnp.float32), n_obs=jnp.zeros(k, jnp.int32),
            first_step=jnp.zeros(k, jnp.int32), last_step=jnp.zeros(k, jnp.int32),
            overflow=jnp.zeros(lead, jnp.int32))

    @property
    def capacity(self) -> int:
        return self.label.shape[-1]

    @property
    def count(self) -> jax.Array:
        return jnp.sum(self.valid, axis=-1)


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class DetectionPoints:
    """3-D summary of one view's D detections: position [D, 3] (mean of back-projected mask
    pixels, world m), extent [D] (RMS distance of those points from the mean, m), n_points [D]
    int32 (pixels with valid depth), valid [D] bool (a detection with a location)."""

    position: jax.Array
    extent: jax.Array
    n_points: jax.Array
    valid: jax.Array


def detection_points(mask: jax.Array, det_valid: jax.Array, depth: jax.Array, K: jax.Array,
                     T_c2w: jax.Array, params: FusionParams = FusionParams()) -> DetectionPoints:
    """Back-project (Eq. 13) each detection's mask pixels of one view and summarise them.

    mask [H, W] int32 (detection index per pixel, -1 none); det_valid [D]; depth [H, W]
    float32 z-depth (0 = no hit); K [3, 3]; T_c2w [4, 4]."""
    H, W = depth.shape
    D = det_valid.shape[0]
    v, u = jnp.meshgrid(jnp.arange(H, dtype=jnp.float32), jnp.arange(W, dtype=jnp.float32),
                        indexing="ij")
    pts = backproject(u, v, depth, K, T_c2w).reshape(-1, 3)
    d = depth.reshape(-1)
    m = mask.reshape(-1)
    ok = (m >= 0) & (m < D) & (d > 0.0) & (d <= params.max_depth_m)
    seg = jnp.where(ok, m, D)
    n = jax.ops.segment_sum(ok.astype(jnp.int32), seg, num_segments=D + 1)[:D]
    s1 = jax.ops.segment_sum(jnp.where(ok[:, None], pts, 0.0), seg, num_segments=D + 1)[:D]
    s2 = jax.ops.segment_sum(jnp.where(ok, jnp.sum(pts * pts, -1), 0.0), seg,
                             num_segments=D + 1)[:D]
    nf = jnp.maximum(n, 1).astype(jnp.float32)
    mean = s1 / nf[:, None]
    var = jnp.maximum(s2 / nf - jnp.sum(mean * mean, -1), 0.0)
    valid = det_valid & (n >= params.min_points)
    return DetectionPoints(position=jnp.where(valid[:, None], mean, 0.0),
                           extent=jnp.where(valid, jnp.sqrt(var), 0.0), n_points=n, valid=valid)


def fuse(mem: ObjectMemory, label: jax.Array, confidence: jax.Array, position: jax.Array,
         extent: jax.Array, valid: jax.Array, step, params: FusionParams = FusionParams()):
    """Fuse N detections (label [N], confidence [N], position [N, 3], extent [N], valid [N])
    into ``mem`` one at a time, in order. Returns (memory, assigned [N] int32: the object each
    detection joined or created, -1 if invalid or dropped for lack of room)."""
    step = jnp.asarray(step, jnp.int32)

    def one(m: ObjectMemory, det):
        lab, conf, pos, ext, ok = det
        dist = jnp.linalg.norm(m.position - pos, axis=-1)
        gate = jnp.clip(params.gate_scale * (ext + m.extent), params.gate_min_m,
                        params.gate_max_m)
        cand = m.valid & (m.label == lab) & (dist <= gate)
        j = jnp.argmin(jnp.where(cand, dist, jnp.inf)).astype(jnp.int32)
        matched = ok & jnp.any(cand)
        free = jnp.argmin(m.valid).astype(jnp.int32)  # first empty entry
        has_free = ~jnp.all(m.valid)
        insert = ok & ~matched & has_free
        slot = jnp.where(matched, j, free)
        write = matched | insert
        n_old = jnp.where(matched, m.n_obs[slot], 0)
        w_old = n_old.astype(jnp.float32) / (n_old + 1).astype(jnp.float32)
        new_pos = w_old * m.position[slot] + (1.0 - w_old) * pos
        new_ext = w_old * m.extent[slot] + (1.0 - w_old) * ext
        new_conf = jnp.where(matched, jnp.maximum(m.confidence[slot], conf), conf)

        def put(arr, value):
            return arr.at[slot].set(jnp.where(write, value, arr[slot]))

        m = ObjectMemory(
            valid=put(m.valid, True), label=put(m.label, lab),
            position=m.position.at[slot].set(jnp.where(write, new_pos, m.position[slot])),
            extent=put(m.extent, new_ext), confidence=put(m.confidence, new_conf),
            n_obs=put(m.n_obs, n_old + 1),
            first_step=put(m.first_step, jnp.where(matched, m.first_step[slot], step)),
            last_step=put(m.last_step, step),
            overflow=m.overflow + (ok & ~matched & ~has_free).astype(jnp.int32))
        return m, jnp.where(write, slot, -1)

    dets = (jnp.asarray(label, jnp.int32), jnp.asarray(confidence, jnp.float32),
            jnp.asarray(position, jnp.float32), jnp.asarray(extent, jnp.float32),
            jnp.asarray(valid, bool))
    return jax.lax.scan(one, mem, dets)


def update(mem: ObjectMemory, det: Detections, depth: jax.Array, K: jax.Array,
           T_c2w: jax.Array, step, params: FusionParams = FusionParams()):
    """Fuse one step's detections of V views into O_t (Algorithm 1 line 4).

    det: Detections of the V views (leaves [V, D, ...], mask [V, H, W]); depth [V, H, W];
    K [3, 3] or [V, 3, 3]; T_c2w [V, 4, 4]. Returns (memory, assigned [V, D] int32 object
    index per detection, -1 where none) — the per-view object sets the snapshot memory
    covers."""
    V, D = det.valid.shape
    K = jnp.broadcast_to(jnp.asarray(K, jnp.float32), (V, 3, 3))
    pts = jax.vmap(lambda m, ok, d, k, t: detection_points(m, ok, d, k, t, params))(
        det.mask, det.valid, depth, K, T_c2w)
    flat = lambda a: a.reshape((V * D,) + a.shape[2:])
    mem, assigned = fuse(mem, flat(det.label), flat(det.confidence), flat(pts.position),
                         flat(pts.extent), flat(pts.valid), step, params)
    return mem, assigned.reshape(V, D)
