"""Visual frontier rejection (paper §IV-D.1, Eq. 23-24).

κ (Eq. 22) comes from the mapping stage (coverage of the frontier's mask m(F) by C_t); z and ℓ
come from the frontier status memory R_t. Pure jnp, broadcasting.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def effective_task_cue(r: jax.Array, z: jax.Array, delta: jax.Array,
                       rho_min: jax.Array) -> jax.Array:
    """Eq. 23: r̃ = r · max(ρ_min, 1 - δ z). r [M] float, z [M] int stale counts → [M] float32."""
    z = jnp.asarray(z, jnp.float32)
    return jnp.asarray(r, jnp.float32) * jnp.maximum(rho_min, 1.0 - delta * z)


def in_place_set(place: jax.Array, mask: jax.Array) -> jax.Array:
    """ℓ ∈ P: place [M] int32 indices into PLACE_TYPES (negative = unknown), mask [P] bool →
    [M] bool; an unknown or out-of-range place type is in no set."""
    p = mask.shape[-1]
    ok = (place >= 0) & (place < p)
    return ok & mask[jnp.clip(place, 0, p - 1)]


def visual_rejection(z: jax.Array, kappa: jax.Array, r_tilde: jax.Array, place: jax.Array,
                     n_z: jax.Array, psi_cov: jax.Array, psi_task: jax.Array,
                     suppressible: jax.Array) -> jax.Array:
    """Eq. 24: R = I(z ≥ N_z)·I(κ ≥ ψ_cov)·I(r̃ < ψ_task)·I(ℓ ∈ P_sup), as bool [M].

    z [M] int, kappa [M] float in [0, 1], r_tilde [M] float (Eq. 23), place [M] int32;
    thresholds [] per slot, suppressible [P] bool (P_sup over PLACE_TYPES).
    """
    return ((z >= n_z) & (kappa >= psi_cov) & (r_tilde < psi_task)
            & in_place_set(place, suppressible))
