"""History memory H_t (paper Eq. 25; Algorithm 1 lines 22-24).

H_t = {(p_s, p_e)}: start and end positions of past frontier-driven decisions. Eq. 28-30 only
read the most recent |W| decisions, so H_t keeps a ring buffer of the last ``MAX_WINDOW`` of them
(|W| is per-slot data, at most MAX_WINDOW) plus the total count and the accumulated
frontier-driven path length that gates the low-progress penalty (§V-A: after 10.0 m).

A decision is opened by ``begin`` (start = agent position when the frontier is chosen) and closed
by ``append`` once it has been executed (end position, path travelled). Pure jnp for one slot.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import jax
import jax.numpy as jnp

MAX_WINDOW = 16


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class History:
    """H_t of one slot (shapes below; D = 2 for xy) or of a batch (leading axis B)."""

    start: jax.Array  # [W, D] float32, p_s of the decision stored in each ring entry (m)
    end: jax.Array  # [W, D] float32, p_e (m)
    count: jax.Array  # [] int32, decisions appended so far; decision n sits at entry n % W
    path_m: jax.Array  # [] float32, accumulated frontier-driven path length (m)
    pending: jax.Array  # [] bool, a chosen frontier is being executed
    pending_start: jax.Array  # [D] float32, its p_s

    @staticmethod
    def empty(capacity: int = MAX_WINDOW, dim: int = 2, batch: int | None = None) -> "History":
        lead = () if batch is None else (batch,)
        return History(
            start=jnp.zeros(lead + (capacity, dim), jnp.float32),
            end=jnp.zeros(lead + (capacity, dim), jnp.float32),
            count=jnp.zeros(lead, jnp.int32), path_m=jnp.zeros(lead, jnp.float32),
            pending=jnp.zeros(lead, bool), pending_start=jnp.zeros(lead + (dim,), jnp.float32))

    @property
    def capacity(self) -> int:
        return self.start.shape[-2]


def begin(history: History, start: jax.Array, active: jax.Array) -> History:
    """Open a decision at position ``start`` [D] where ``active`` [] bool (a frontier was
    chosen)."""
    return replace(history, pending=jnp.asarray(active, bool),
                   pending_start=jnp.where(active, jnp.asarray(start, jnp.float32),
                                           history.pending_start))


def append(history: History, end: jax.Array, path_m: jax.Array) -> History:
    """H_{t+1} = H_t ∪ {(p_s, p_e)} (Algorithm 1 line 24) for the open decision, adding
    ``path_m`` [] (metres actually travelled while executing it) to the frontier-driven path.
    No-op when no decision is open."""
    p = history.pending
    slot = jnp.mod(history.count, history.capacity)
    end = jnp.asarray(end, jnp.float32)
    return replace(
        history,
        start=history.start.at[slot].set(jnp.where(p, history.pending_start, history.start[slot])),
        end=history.end.at[slot].set(jnp.where(p, end, history.end[slot])),
        count=history.count + p.astype(jnp.int32),
        path_m=history.path_m + jnp.where(p, jnp.asarray(path_m, jnp.float32), 0.0),
        pending=jnp.zeros_like(p))


def recent(history: History, window: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """The window W_t of the last min(window, count) decisions, newest first.

    Returns start [W, D], end [W, D] and mask [W] bool, where row k is the k-th most recent
    decision and mask is True for k < min(window, count, W) (a prefix).
    """
    w = history.capacity
    k = jnp.arange(w)
    idx = jnp.mod(history.count - 1 - k, w)
    n = jnp.minimum(jnp.minimum(window, history.count), w)
    return history.start[idx], history.end[idx], k < n
