"""Prospective frontier prioritization (paper §IV-C, Eq. 18-20).

r (Eq. 18, reactive task cue) and h (Eq. 19, active hidden space) are VLM scores in [0, 1] that
arrive as arrays; this module combines them into the base utility. Pure jnp, broadcasting.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def base_utility(r: jax.Array, h: jax.Array, alpha: jax.Array, gamma: jax.Array,
                 ahs: jax.Array) -> jax.Array:
    """Eq. 20: U_base = α r + (1 - r)^γ h; with the AHS switch off, h is dropped: U_base = α r.

    r, h [M] in [0, 1]; alpha, gamma [] float; ahs [] bool. Returns [M] float32.
    (1 - r)^γ follows jnp.power, so r = 1 gives 0 for γ > 0 and 1 for γ = 0.
    """
    r = jnp.asarray(r, jnp.float32)
    h = jnp.asarray(h, jnp.float32)
    hidden = jnp.power(1.0 - r, jnp.asarray(gamma, jnp.float32)) * h
    return alpha * r + jnp.where(ahs, hidden, 0.0)
