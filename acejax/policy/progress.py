"""History-aware low-progress penalization (paper §IV-D.2, Eq. 26-30).

Inputs are the recent window of H_t (``acejax.memory.history.recent``: rows newest first, mask a
prefix), the planned next reachable position q_i of every frontier and the agent position p_t.
Pure jnp for one slot.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

PROGRESS_EPS = 1e-6  # ε of Eq. 29 (metres)


def proximity(a: jax.Array, b: jax.Array, radius: jax.Array) -> jax.Array:
    """Eq. 27: φ_R(a, b) = exp(-‖a - b‖² / R²); a, b [..., D] (m), radius [] (m) → [...]."""
    d2 = jnp.sum(jnp.square(jnp.asarray(a, jnp.float32) - jnp.asarray(b, jnp.float32)), axis=-1)
    return jnp.exp(-d2 / jnp.square(radius))


def window_progress(start: jax.Array, end: jax.Array,
                    mask: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Eq. 28 over the window W = {η_m, …, η_n}: L = Σ ‖p_j^e - p_j^s‖, Δ = ‖p_n^e - p_m^s‖.

    start, end [W, D] newest first, mask [W] bool prefix. Returns (L, Δ) [] float32 (m);
    both 0 for an empty window.
    """
    seg = jnp.linalg.norm(end - start, axis=-1)
    length = jnp.sum(jnp.where(mask, seg, 0.0))
    n = mask.sum()
    oldest = jnp.maximum(n - 1, 0)
    disp = jnp.linalg.norm(end[0] - start[oldest])
    return length, jnp.where(n > 0, disp, 0.0)


def low_progress_score(length: jax.Array, displacement: jax.Array, n: jax.Array,
                       beta: jax.Array) -> jax.Array:
    """Eq. 29: χ = [1 - (Δ / (L + ε)) / β] clipped to [0, 1]; n [] decisions in the window.

    An empty window (n = 0) has no evidence of low progress: χ = 0.
    """
    chi = jnp.clip(1.0 - (displacement / (length + PROGRESS_EPS)) / beta, 0.0, 1.0)
    return jnp.where(n > 0, chi, 0.0)


def progress_penalty(chi: jax.Array, q: jax.Array, end: jax.Array, mask: jax.Array,
                     agent_pos: jax.Array, radius: jax.Array) -> jax.Array:
    """Eq. 30: P_prog^i = χ · max(max_{η_j ∈ W} φ_R(q_i, p_j^e), φ_R(q_i, p_t)).

    chi [], q [M, D] next reachable positions, end [W, D] window end positions, mask [W],
    agent_pos [D] (all m), radius []. Returns [M] float32. With an empty window only the
    current-position term remains.
    """
    near_end = proximity(q[:, None, :], end[None, :, :], radius)  # [M, W]
    near_end = jnp.max(jnp.where(mask[None, :], near_end, 0.0), axis=1)  # φ > 0, so 0 is neutral
    near_now = proximity(q, agent_pos[None, :], radius)
    return chi * jnp.maximum(near_end, near_now)
