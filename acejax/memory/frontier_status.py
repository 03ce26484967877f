"""Frontier status memory R_t (paper Eq. 16-17; Algorithm 1 lines 10-13, 15, 22).

R_t maps a persistent frontier key c (Eq. 15, ``acejax.memory.frontier_keys``) to its place type
ℓ^c and stale count z^c. Here it is a fixed-capacity table of K entries per slot with a ``valid``
mask; each entry also keeps the step it was last seen and the r, h scores of the frontier that
last refreshed it (the first frontier, by index, carrying the key at that step), so a driver may
reuse them. Entries unseen for more than ``status_lifetime`` steps are evicted (the paper's
20-step lifetime of the frontier feedback cache); a new key that finds the table full is not
stored and is counted in ``overflow``.

The pending key c⋆ (Algorithm 1) lives here too: ``set_pending`` records the key of the chosen
frontier, ``stale_update`` applies Eq. 17 to it once the outcome is known and clears it.

All functions are pure jnp for one slot; vmap them for a batch.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import jax
import jax.numpy as jnp

from acejax.memory.frontier_keys import NO_KEY

DEFAULT_CAPACITY = 128
NO_PLACE = -1  # place-type index meaning "unknown / none"


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class FrontierStatus:
    """R_t of one slot (shapes below) or of a batch (leading axis B on every leaf)."""

    valid: jax.Array  # [K] bool, entry in use
    key: jax.Array  # [K] int32, Eq. 15 code (NO_KEY where not valid)
    place: jax.Array  # [K] int32, ℓ^c: index into PLACE_TYPES, from the first-appearing frontier
    stale: jax.Array  # [K] int32, z^c (Eq. 17)
    last_seen: jax.Array  # [K] int32, step at which a frontier with this key last appeared
    r: jax.Array  # [K] float32, r of the frontier that last refreshed the entry
    h: jax.Array  # [K] float32, h of the same frontier
    pending: jax.Array  # [] int32, c⋆; NO_KEY means ∅
    overflow: jax.Array  # [] int32, new keys not stored because the table was full (cumulative)
    evicted: jax.Array  # [] int32, entries removed by the lifetime rule (cumulative)

    @staticmethod
    def empty(capacity: int = DEFAULT_CAPACITY, batch: int | None = None) -> "FrontierStatus":
        """An empty table; ``batch`` adds a leading axis B."""
        lead = () if batch is None else (batch,)
        k = lead + (capacity,)
        return FrontierStatus(
            valid=jnp.zeros(k, bool), key=jnp.full(k, NO_KEY, jnp.int32),
            place=jnp.full(k, NO_PLACE, jnp.int32), stale=jnp.zeros(k, jnp.int32),
            last_seen=jnp.zeros(k, jnp.int32), r=jnp.zeros(k, jnp.float32),
            h=jnp.zeros(k, jnp.float32), pending=jnp.full(lead, NO_KEY, jnp.int32),
            overflow=jnp.zeros(lead, jnp.int32), evicted=jnp.zeros(lead, jnp.int32))

    @property
    def capacity(self) -> int:
        return self.key.shape[-1]


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class FrontierLookup:
    """What R_t says about each of one slot's M frontiers at this step (all [M])."""

    known: jax.Array  # bool, the key had an entry before this step's insertions
    inserted: jax.Array  # bool, this frontier created the entry at this step
    stored: jax.Array  # bool, the key has an entry now (False: invalid frontier or overflow)
    index: jax.Array  # int32, entry index in the table (meaningful where ``stored``)
    place: jax.Array  # int32, ℓ^c; the frontier's own ℓ where not ``stored``
    stale: jax.Array  # int32, z^c; 0 where not ``stored``


def lookup(status: FrontierStatus, keys: jax.Array) -> tuple[jax.Array, jax.Array]:
    """keys [M] int32 → (found [M] bool, entry index [M] int32; 0 where not found)."""
    match = status.valid[None, :] & (status.key[None, :] == keys[:, None]) & (keys[:, None] >= 0)
    return match.any(axis=1), jnp.argmax(match, axis=1).astype(jnp.int32)


def first_occurrence(keys: jax.Array) -> jax.Array:
    """keys [M] → bool [M]: a real key (>= 0) not carried by any lower-index frontier, so that
    several frontiers sharing a key at one step resolve to the first by index."""
    m = keys.shape[0]
    earlier = jnp.tril(jnp.ones((m, m), bool), k=-1)  # [i, j]: j < i
    dup = ((keys[:, None] == keys[None, :]) & earlier).any(axis=1)
    return (keys >= 0) & ~dup


def evict_expired(status: FrontierStatus, step: jax.Array, lifetime: jax.Array) -> FrontierStatus:
    """Drop entries unseen for more than ``lifetime`` steps: step - last_seen > lifetime.

    An entry last seen at step s survives a lookup at step s + lifetime and is gone at
    s + lifetime + 1, i.e. after ``lifetime`` consecutive steps without its key.
    """
    expired = status.valid & (step - status.last_seen > lifetime)
    return replace(
        status, valid=status.valid & ~expired, key=jnp.where(expired, NO_KEY, status.key),
        place=jnp.where(expired, NO_PLACE, status.place),
        stale=jnp.where(expired, 0, status.stale),
        evicted=status.evicted + expired.sum(dtype=jnp.int32))


def place_type_needed(status: FrontierStatus, keys: jax.Array, step: jax.Array,
                      lifetime: jax.Array) -> jax.Array:
    """bool [M]: frontiers whose place type ℓ will be stored at this step (first appearance of
    a key after eviction), i.e. the only ones a driver must ask the VLM for ℓ (Eq. 16). Where
    the table is full the key is not stored; this mask still marks it (ℓ is then used as is)."""
    found, _ = lookup(evict_expired(status, step, lifetime), keys)
    return first_occurrence(keys) & ~found


def observe(status: FrontierStatus, keys: jax.Array, place: jax.Array, r: jax.Array,
            h: jax.Array, step: jax.Array) -> tuple[FrontierStatus, FrontierLookup]:
    """Insert first-appearing keys, refresh the entries of keys seen now, retrieve (ℓ^c, z^c)
    (Eq. 16; Algorithm 1 line 15). Call after ``evict_expired``.

    keys [M] int32 (NO_KEY for invalid frontiers), place [M] int32 (ℓ of each frontier's view;
    read only where the frontier creates an entry, or where its key cannot be stored),
    r, h [M] float32, step [] int32. New entries take free table slots in ascending order, in
    ascending frontier order, with z = 0.
    """
    k = status.capacity
    m = keys.shape[0]
    found, _ = lookup(status, keys)
    new = first_occurrence(keys) & ~found
    free = jnp.nonzero(~status.valid, size=m, fill_value=k)[0]  # lowest free entries
    rank = jnp.cumsum(new) - 1
    target = jnp.where(new, free[jnp.clip(rank, 0, m - 1)], k)
    inserted = new & (target < k)
    tgt = jnp.where(inserted, target, k)  # k: out of range, dropped by the scatters
    valid = status.valid.at[tgt].set(True, mode="drop")
    key = status.key.at[tgt].set(keys, mode="drop")
    place_t = status.place.at[tgt].set(place, mode="drop")
    stale = status.stale.at[tgt].set(0, mode="drop")

    # Refresh every entry whose key appears now, from the first frontier carrying it.
    seen = valid[:, None] & (key[:, None] == keys[None, :]) & (keys[None, :] >= 0)  # [K, M]
    hit = seen.any(axis=1)
    first = jnp.argmax(seen, axis=1)
    new_status = FrontierStatus(
        valid=valid, key=key, place=place_t, stale=stale,
        last_seen=jnp.where(hit, step, status.last_seen),
        r=jnp.where(hit, r[first], status.r), h=jnp.where(hit, h[first], status.h),
        pending=status.pending,
        overflow=status.overflow + (new & ~inserted).sum(dtype=jnp.int32),
        evicted=status.evicted)
    stored, index = lookup(new_status, keys)
    out = FrontierLookup(
        known=found, inserted=inserted, stored=stored, index=index,
        place=jnp.where(stored, place_t[index], place),
        stale=jnp.where(stored, stale[index], 0))
    return new_status, out


def set_pending(status: FrontierStatus, key: jax.Array) -> FrontierStatus:
    """c⋆ ← key (Algorithm 1 line 22); NO_KEY when nothing was chosen."""
    return replace(status, pending=jnp.asarray(key, jnp.int32))


def stale_update(status: FrontierStatus, decisive: jax.Array) -> FrontierStatus:
    """Eq. 17 for the pending key c⋆, then c⋆ ← ∅ (Algorithm 1 lines 10-13).

    decisive [] bool: the executed frontier revealed decisive evidence → z = 0, else z + 1.
    No-op when c⋆ = ∅ or when c⋆ has no entry (it overflowed the table).
    """
    hit = status.valid & (status.key == status.pending) & (status.pending >= 0)
    z = jnp.where(decisive, 0, status.stale + 1)
    return replace(status, stale=jnp.where(hit, z, status.stale),
                    pending=jnp.full_like(status.pending, NO_KEY))
