import jax
import jax.numpy as jnp
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from acejax.config import PLACE_TYPES, ACEConfig
from acejax.policy.params import ACEParams
from acejax.policy.rejection import effective_task_cue, in_place_set, visual_rejection

P = ACEParams.from_config(ACEConfig())
BEDROOM = PLACE_TYPES.index("bedroom")
HALLWAY = PLACE_TYPES.index("hallway")


def test_eq23_hand_values():
    r = jnp.array([0.8, 0.8, 0.8, 0.8, 1.0, 0.0])
    z = jnp.array([0, 1, 2, 3, 10, 4])
    # max(0.1, 1 - 0.35 z): 1, 0.65, 0.30, 0.1 (1 - 1.05 < 0.1), 0.1, -
    np.testing.assert_allclose(effective_task_cue(r, z, P.delta, P.rho_min),
                               [0.8, 0.52, 0.24, 0.08, 0.1, 0.0], rtol=1e-6)


def reject(z, kappa, r_tilde, place, params=P):
    return np.asarray(visual_rejection(jnp.asarray(z), jnp.asarray(kappa, jnp.float32),
                                       jnp.asarray(r_tilde, jnp.float32),
                                       jnp.asarray(place, jnp.int32), params.n_z, params.psi_cov,
                                       params.psi_task, params.suppressible))


def test_eq24_hand_cases_and_boundaries():
    got = reject(z=[1, 0, 1, 1, 1, 1, 1, 2],
                 kappa=[0.35, 0.9, 0.34, 0.9, 0.9, 0.9, 0.9, 1.0],
                 r_tilde=[0.1, 0.1, 0.1, 0.35, 0.1, 0.1, 0.0, 0.349],
                 place=[BEDROOM, BEDROOM, BEDROOM, BEDROOM, HALLWAY, -1, 99, BEDROOM])
    # z = N_z and κ = ψ_cov reject (≥); r̃ = ψ_task does not (<); z = 0, a hallway, an unknown
    # or out-of-range place type never reject.
    np.testing.assert_array_equal(got, [True, False, False, False, False, False, False, True])


def test_in_place_set_guards_indices():
    mask = jnp.array([True, False, True])
    np.testing.assert_array_equal(in_place_set(jnp.array([0, 1, 2, 3, -1]), mask),
                                  [True, False, True, False, False])


_reject = jax.jit(visual_rejection)

# XLA on the CPU flushes float32 subnormals to zero, NumPy does not: keep them out.
unit = st.floats(0, 1, width=32, allow_subnormal=False)
rows = st.tuples(st.integers(0, 5), unit, unit, st.integers(-1, len(PLACE_TYPES)))


@settings(max_examples=300, deadline=None)
@given(rows=st.lists(rows, min_size=1, max_size=8),
       n_z=st.integers(0, 4), psi_cov=unit, psi_task=unit,
       sup=st.lists(st.booleans(), min_size=len(PLACE_TYPES), max_size=len(PLACE_TYPES)))
def test_rejection_needs_all_four_conditions(rows, n_z, psi_cov, psi_task, sup):
    z, kappa, rt, place = (np.array(c) for c in zip(*rows))
    kappa = kappa.astype(np.float32)
    rt = rt.astype(np.float32)
    sup = np.array(sup)
    got = np.asarray(_reject(jnp.asarray(z), jnp.asarray(kappa), jnp.asarray(rt),
                             jnp.asarray(place, jnp.int32), jnp.int32(n_z), jnp.float32(psi_cov),
                             jnp.float32(psi_task), jnp.asarray(sup)))
    in_sup = np.array([0 <= p < len(PLACE_TYPES) and sup[p] for p in place], dtype=bool)
    conds = [z >= n_z, kappa >= np.float32(psi_cov), rt < np.float32(psi_task), in_sup]
    np.testing.assert_array_equal(got, np.logical_and.reduce(conds))
    for c in conds:  # any single failed condition is enough to keep a frontier
        assert not got[~c].any()
