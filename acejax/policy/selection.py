"""Regulated utility and frontier choice (paper Eq. 26, 31 and Algorithm 1 line 22).

Pure jnp for one slot.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def regulated_utility(u_base: jax.Array, rejected: jax.Array, p_prog: jax.Array,
                      w_prog: jax.Array) -> jax.Array:
    """Eq. 31 with Eq. 26: U = -∞ if R = 1, else U_base - w_prog · P_prog. All [M] but w_prog []."""
    return jnp.where(rejected, -jnp.inf, u_base - w_prog * p_prog)


def select(u: jax.Array, valid: jax.Array) -> tuple[jax.Array, jax.Array]:
    """argmax of U over selectable frontiers: valid, not rejected (U > -∞) and not NaN.

    Ties go to the lowest index. Returns (index [] int32, none_selectable [] bool); index is -1
    when nothing is selectable, and the caller decides what to do then.
    """
    selectable = valid & (u > -jnp.inf) & ~jnp.isnan(u)
    none = ~selectable.any()
    idx = jnp.argmax(jnp.where(selectable, u, -jnp.inf)).astype(jnp.int32)
    return jnp.where(none, -1, idx), none
