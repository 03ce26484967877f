"""Snapshot memory S_t: representative views that together cover the observed objects (paper
§III, following 3D-Mem; Algorithm 1 line 4).

A snapshot is a camera pose (re-rendered on demand through a render key, never stored as
pixels) with the set of object-memory entries it shows. At every update the candidates are
the stored snapshots and the step's new views; S_t is rebuilt by greedy set cover over the
objects they show: repeatedly take the candidate that shows the most objects not yet covered
(ties: the one showing them larger, then the older one), assign those objects to it, until
every shown object is covered or the capacity K is reached. Each object is assigned to exactly
one snapshot (its representative view, the pair (S_k, o_j) of Eq. 9); a snapshot also records
every object it shows. Objects left uncovered for lack of capacity are counted.

Pure jnp for one slot (K snapshots, L object entries; ``valid`` masks); vmap for a batch.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp

from acejax.memory.objects import ObjectMemory

DEFAULT_CAPACITY = 32


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class SnapshotMemory:
    """S_t of one slot (shapes below) or a batch (leading B on every leaf).

    valid [K] bool; xy [K, 2] float32 camera position (m); yaw [K] float32 (rad); T_c2w
    [K, 4, 4] float32; step [K] int32 (when the view was taken); sees [K, L] bool objects the
    view shows; weight [K, L] float32 share of the image each shown object covers; assigned
    [K, L] bool objects this snapshot represents (disjoint across snapshots); uncovered []
    int32 objects shown by some candidate but not covered at the last update; overflow []
    int32 cumulative sum of ``uncovered``.
    """

    valid: jax.Array
    xy: jax.Array
    yaw: jax.Array
    T_c2w: jax.Array
    step: jax.Array
    sees: jax.Array
    weight: jax.Array
    assigned: jax.Array
    uncovered: jax.Array
    overflow: jax.Array

    @staticmethod
    def empty(capacity: int = DEFAULT_CAPACITY, n_objects: int = 256,
              batch: int | None = None) -> "SnapshotMemory":
        lead = () if batch is None else (batch,)
        k = lead + (capacity,)
        kl = k + (n_objects,)
        return SnapshotMemory(
            valid=jnp.zeros(k, bool), xy=jnp.zeros(k + (2,), jnp.float32),
            yaw=jnp.zeros(k, jnp.float32),
            T_c2w=jnp.broadcast_to(jnp.eye(4, dtype=jnp.float32), k + (4, 4)),
            step=jnp.zeros(k, jnp.int32), sees=jnp.zeros(kl, bool),
            weight=jnp.zeros(kl, jnp.float32), assigned=jnp.zeros(kl, bool),
            uncovered=jnp.zeros(lead, jnp.int32), overflow=jnp.zeros(lead, jnp.int32))

    @property
    def capacity(self) -> int:
        return self.valid.shape[-1]


def view_objects(assigned: jax.Array, area_frac: jax.Array, n_objects: int):
    """Per view, the objects it shows: assigned [V, D] int32 object index of each detection
    (-1 none), area_frac [V, D] share of the image per detection → (sees [V, L] bool, weight
    [V, L] float32, the largest share when several detections join one object)."""
    V, D = assigned.shape
    ok = assigned >= 0
    idx = jnp.where(ok, assigned, n_objects)
    rows = jnp.broadcast_to(jnp.arange(V)[:, None], (V, D))
    sees = jnp.zeros((V, n_objects + 1), bool).at[rows, idx].set(True)[:, :n_objects]
    weight = jnp.zeros((V, n_objects + 1), jnp.float32).at[rows, idx].max(
        jnp.where(ok, area_frac, 0.0))[:, :n_objects]
    return sees, weight


def greedy_cover(sees: jax.Array, weight: jax.Array, valid: jax.Array, capacity: int):
    """Greedy set cover of the objects shown by C candidates (sees [C, L], weight [C, L],
    valid [C]) with at most ``capacity`` picks.

    Returns (chosen [C] bool, assigned [C, L] bool: objects each chosen candidate covers,
    order [C] int32: pick rank of each candidate, capacity where not chosen)."""
    C, L = sees.shape
    sees = sees & valid[:, None]

    def body(k, carry):
        covered, chosen, assigned, order = carry
        new = sees & ~covered[None, :]
        n_new = jnp.sum(new, axis=1).astype(jnp.float32)
        w_new = jnp.sum(jnp.where(new, weight, 0.0), axis=1)
        score = jnp.where(valid & ~chosen & (n_new > 0), n_new + w_new / (1.0 + w_new), -1.0)
        pick = jnp.argmax(score)  # ties: the lower index (stored snapshots come first)
        ok = score[pick] > 0
        chosen = chosen.at[pick].set(chosen[pick] | ok)
        assigned = assigned.at[pick].set(jnp.where(ok, new[pick], assigned[pick]))
        order = order.at[pick].set(jnp.where(ok, k, order[pick]))
        covered = covered | (ok & new[pick])
        return covered, chosen, assigned, order

    init = (jnp.zeros((L,), bool), jnp.zeros((C,), bool), jnp.zeros((C, L), bool),
            jnp.full((C,), capacity, jnp.int32))
    _, chosen, assigned, order = jax.lax.fori_loop(0, capacity, body, init)
    return chosen, assigned, order


def update(snap: SnapshotMemory, objects: ObjectMemory, assigned: jax.Array,
           area_frac: jax.Array, xy: jax.Array, yaw: jax.Array, T_c2w: jax.Array,
           step) -> SnapshotMemory:
    """Rebuild S_t from the stored snapshots and this step's V views.

    assigned [V, D] int32: object entry of each detection (``objects.update``); area_frac
    [V, D]: detection area / image area; xy [V, 2], yaw [V], T_c2w [V, 4, 4]: the views'
    camera poses. Only objects still valid in ``objects`` are covered. Chosen candidates keep
    their relative order (stored snapshots first), compacted into the K slots."""
    K, L = snap.capacity, snap.sees.shape[-1]
    V = assigned.shape[0]
    v_sees, v_weight = view_objects(assigned, area_frac, L)
    alive = objects.valid[None, :]
    c_sees = jnp.concatenate([snap.sees & snap.valid[:, None], v_sees], 0) & alive
    c_weight = jnp.concatenate([snap.weight, v_weight], 0)
    c_valid = jnp.concatenate([snap.valid, jnp.any(v_sees, axis=1)], 0)
    chosen, c_assigned, _ = greedy_cover(c_sees, c_weight, c_valid, K)
    # Compact chosen candidates, in candidate order, into the first slots.
    rank = jnp.cumsum(chosen) - 1
    dest = jnp.where(chosen, rank, K)  # K: dropped
    step = jnp.asarray(step, jnp.int32)

    def place(cand, fill):  # candidate rows -> the K slots
        out = jnp.full((K + 1,) + cand.shape[1:], fill, cand.dtype)
        return out.at[dest].set(cand)[:K]

    def gather(stored, new, fill):
        return place(jnp.concatenate([stored, new], 0), fill)

    shown = jnp.any(c_sees, axis=0)
    uncovered = jnp.sum(shown & ~jnp.any(c_assigned, axis=0)).astype(jnp.int32)
    return SnapshotMemory(
        valid=gather(snap.valid, jnp.ones((V,), bool), False),
        xy=gather(snap.xy, jnp.asarray(xy, jnp.float32), 0.0),
        yaw=gather(snap.yaw, jnp.asarray(yaw, jnp.float32), 0.0),
        T_c2w=gather(snap.T_c2w, jnp.asarray(T_c2w, jnp.float32), 0.0),
        step=gather(snap.step, jnp.full((V,), step), 0),
        sees=place(c_sees, False), weight=place(c_weight, 0.0),
        assigned=place(c_assigned, False),
        uncovered=uncovered, overflow=snap.overflow + uncovered)
