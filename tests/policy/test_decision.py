import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from acejax.config import PLACE_TYPES, ACEConfig
from acejax.memory import history as hist
from acejax.memory.frontier_status import FrontierStatus
from acejax.policy.decision import (FrontierInputs, decide, decide_batch, new_state,
                                    place_type_requests, record_outcome, record_outcome_batch,
                                    reset_slots)
from acejax.policy.params import ACEParams

BEDROOM = PLACE_TYPES.index("bedroom")
HALLWAY = PLACE_TYPES.index("hallway")
M = 4

decide1 = jax.jit(decide)
record1 = jax.jit(record_outcome)


def frontiers(r, h, kappa=None, place=None, valid=None, centroid=None, next_pos=None):
    n = len(r)
    cen = [(1.2 + 2 * i, 0.2) for i in range(n)] if centroid is None else centroid
    return FrontierInputs(
        valid=jnp.asarray([True] * n if valid is None else valid),
        centroid=jnp.asarray(cen, jnp.float32),
        direction=jnp.tile(jnp.array([[1.0, 0.0]]), (n, 1)),
        next_pos=jnp.asarray(cen if next_pos is None else next_pos, jnp.float32),
        r=jnp.asarray(r, jnp.float32), h=jnp.asarray(h, jnp.float32),
        place=jnp.asarray([BEDROOM] * n if place is None else place, jnp.int32),
        kappa=jnp.asarray([0.0] * n if kappa is None else kappa, jnp.float32))


def fresh():
    return FrontierStatus.empty(16), hist.History.empty()


def params(**kw):
    return ACEParams.from_config(ACEConfig(**kw))


def two_steps(p):
    """Step 0 picks frontier 0 and its outcome is not decisive (z → 1); at step 1 frontier 0
    is well covered (κ = 0.9) with a weak cue (r = 0.3) in a bedroom."""
    s, h = fresh()
    f0 = frontiers(r=[0.5, 0.2, 0.0, 0.9], h=[0.8, 0.5, 0.7, 0.9],
                   valid=[True, True, True, False])
    s, h, d0 = decide1(p, s, h, f0, jnp.zeros(2), jnp.int32(0))
    s, h = record1(s, h, jnp.array([1.0, 0.0]), jnp.float32(1.0), jnp.bool_(False))
    f1 = frontiers(r=[0.3, 0.2, 0.0, 0.9], h=[0.8, 0.5, 0.7, 0.9], kappa=[0.9, 0.9, 0.9, 0.9],
                   place=[HALLWAY] * 4, valid=[True, True, True, False])
    s, h, d1 = decide1(p, s, h, f1, jnp.array([1.0, 0.0]), jnp.int32(1))
    return d0, d1, s, h


def test_place_type_requests_only_for_new_keys():
    p = params()
    s, h = fresh()
    f = frontiers(r=[0.5, 0.2], h=[0.8, 0.5])
    req = place_type_requests(p, s, f.valid, f.centroid, f.direction, jnp.int32(0))
    np.testing.assert_array_equal(req, [True, True])
    s, h, _ = decide1(p, s, h, f, jnp.zeros(2), jnp.int32(0))
    g = frontiers(r=[0.5, 0.2, 0.1], h=[0.8, 0.5, 0.1], valid=[True, True, True])
    req = place_type_requests(p, s, g.valid, g.centroid, g.direction, jnp.int32(1))
    np.testing.assert_array_equal(req, [False, False, True])


def test_first_decision_hand_values():
    d0, _, _, _ = two_steps(params())
    np.testing.assert_allclose(d0.u_base[:3], [1.0, 0.64, 0.7], rtol=1e-6)
    np.testing.assert_allclose(d0.u[:3], [1.0, 0.64, 0.7], rtol=1e-6)
    assert d0.u[3] == -np.inf and int(d0.key[3]) == -1 and int(d0.place[3]) == -1
    assert int(d0.chosen) == 0 and not bool(d0.none_selectable)
    assert int(d0.chosen_key) == int(d0.key[0])
    np.testing.assert_array_equal(d0.inserted, [True, True, True, False])
    np.testing.assert_array_equal(d0.z, [0, 0, 0, 0])
    assert not d0.rejected.any() and not bool(d0.prog_active) and int(d0.window_n) == 0


def test_stale_frontier_in_exhausted_bedroom_is_rejected():
    _, d1, s, h = two_steps(params())
    np.testing.assert_array_equal(d1.known, [True, True, True, False])
    np.testing.assert_array_equal(d1.z, [1, 0, 0, 0])
    # ℓ comes from R_t (bedroom at first appearance), not from this step's hallway label.
    np.testing.assert_array_equal(d1.place[:3], [BEDROOM] * 3)
    np.testing.assert_allclose(d1.r_tilde[:3], [0.3 * 0.65, 0.2, 0.0], rtol=1e-6)
    np.testing.assert_array_equal(d1.rejected, [True, False, False, False])
    assert d1.u[0] == -np.inf
    assert int(d1.chosen) == 2  # 0.7 beats 0.64
    assert int(s.pending) == int(d1.key[2])
    assert bool(h.pending) and int(h.count) == 1
    np.testing.assert_array_equal(h.pending_start, [1.0, 0.0])
    assert float(d1.path_m) == 1.0 and int(d1.window_n) == 1


@pytest.mark.parametrize("kw, chosen, u0", [
    (dict(vfr=False), 0, 1.6 * 0.3 + 0.49 * 0.8),  # no rejection: frontier 0 is back
    (dict(baseline="separated"), 0, 0.3),  # Baseline-2: by r alone, no rejection
    (dict(ahs=False), 1, -np.inf),  # α r only: 0.32 beats 0.0
    (dict(n_z=2), 0, 1.6 * 0.3 + 0.49 * 0.8),  # z = 1 < N_z
    (dict(suppressible=("hallway",)), 0, 1.6 * 0.3 + 0.49 * 0.8),  # bedroom not in P_sup
])
def test_switches_change_the_second_decision(kw, chosen, u0):
    _, d1, _, _ = two_steps(params(**kw))
    assert int(d1.chosen) == chosen
    np.testing.assert_allclose(d1.u[0], u0, rtol=1e-6)


def back_and_forth(n_moves, leg=3.0):
    h = hist.History.empty()
    for k in range(n_moves):
        a, b = ((0.0, 0.0), (leg, 0.0)) if k % 2 == 0 else ((leg, 0.0), (0.0, 0.0))
        h = hist.begin(h, jnp.array(a), jnp.bool_(True))
        h = hist.append(h, jnp.array(b), jnp.float32(leg))
    return h


def penalty_case(p, h):
    s = FrontierStatus.empty(16)
    f = frontiers(r=[0.5, 0.0], h=[0.8, 0.8], centroid=[(0.5, 0.5), (40.0, 0.5)],
                  next_pos=[(0.0, 0.0), (40.0, 0.0)])
    return decide1(p, s, h, f, jnp.zeros(2), jnp.int32(0))[2]


def test_low_progress_penalty_after_activation():
    # Four 3 m legs back and forth: L = 12, Δ = 0 → χ = 1, path 12 m > 10 m.
    d = penalty_case(params(), back_and_forth(4))
    assert float(d.chi) == 1.0 and bool(d.prog_active) and int(d.window_n) == 4
    assert float(d.window_length) == pytest.approx(12.0) and float(d.window_displacement) == 0.0
    # q_0 sits at the agent (φ = 1); q_1 is 37 m from the nearest end: φ ≈ e^-21.4.
    np.testing.assert_allclose(d.p_prog, [1.0, math.exp(-(37.0 ** 2) / 64.0)], rtol=1e-4)
    np.testing.assert_allclose(d.u, [1.0 - 0.3, 0.8 - 0.3 * math.exp(-(37.0 ** 2) / 64.0)],
                               rtol=1e-6)
    assert int(d.chosen) == 1
    d_off = penalty_case(params(hlp=False), back_and_forth(4))
    assert int(d_off.chosen) == 0 and not bool(d_off.prog_active) and not d_off.p_prog.any()


def test_penalty_inactive_until_path_exceeds_activation():
    d = penalty_case(params(), back_and_forth(3))  # 9 m: L = 9, Δ = 3
    assert not bool(d.prog_active) and not d.p_prog.any() and int(d.chosen) == 0
    assert float(d.chi) == pytest.approx(1.0 - (3.0 / 9.0) / 0.35, abs=1e-5)
    # Exactly at the gate is not beyond it.
    d = penalty_case(params(prog_activation_m=9.0), back_and_forth(3))
    assert not bool(d.prog_active)
    d = penalty_case(params(prog_activation_m=8.9), back_and_forth(3))
    assert bool(d.prog_active) and int(d.chosen) == 0  # χ ≈ 0.048: too weak to flip


def test_window_uses_only_the_last_w_decisions():
    # Three 4 m legs forward, then one back: the last two legs (|W| = 2) made no net progress,
    # the last four (|W| = 4) made 8 m of progress over 16 m of path.
    h = hist.History.empty()
    for a, b in [((0, 0), (4, 0)), ((4, 0), (8, 0)), ((8, 0), (12, 0)), ((12, 0), (8, 0))]:
        h = hist.begin(h, jnp.array(a, jnp.float32), jnp.bool_(True))
        h = hist.append(h, jnp.array(b, jnp.float32), jnp.float32(4.0))
    d2 = penalty_case(params(window=2), h)
    d4 = penalty_case(params(window=4), h)
    assert float(d2.window_length) == pytest.approx(8.0) and float(d2.window_displacement) == 0.0
    assert float(d4.window_length) == pytest.approx(16.0)
    assert float(d4.window_displacement) == pytest.approx(8.0)
    assert float(d2.chi) == 1.0 and float(d4.chi) == 0.0


def test_all_rejected_reports_none_and_outcome_is_a_no_op():
    p = params()
    s, h = fresh()
    f = frontiers(r=[0.1, 0.1], h=[0.5, 0.5], kappa=[0.9, 0.9])
    s, h, d = decide1(p, s, h, f, jnp.zeros(2), jnp.int32(0))
    # Make both stale: pick 0, fail; then pick 1, fail.
    s, h = record1(s, h, jnp.array([1.0, 0.0]), jnp.float32(1.0), jnp.bool_(False))
    s, h, d = decide1(p, s, h, f, jnp.zeros(2), jnp.int32(1))
    assert int(d.chosen) == 1
    s, h = record1(s, h, jnp.array([1.0, 0.0]), jnp.float32(1.0), jnp.bool_(False))
    s, h, d = decide1(p, s, h, f, jnp.zeros(2), jnp.int32(2))
    np.testing.assert_array_equal(d.rejected, [True, True])
    assert bool(d.none_selectable) and int(d.chosen) == -1 and int(d.chosen_key) == -1
    assert int(s.pending) == -1 and not bool(h.pending)
    s2, h2 = record1(s, h, jnp.array([5.0, 5.0]), jnp.float32(3.0), jnp.bool_(False))
    for a, b in zip(jax.tree_util.tree_leaves((s, h)), jax.tree_util.tree_leaves((s2, h2))):
        np.testing.assert_array_equal(a, b)
    # No valid frontier at all.
    s, h = fresh()
    f = frontiers(r=[0.5], h=[0.5], valid=[False])
    assert bool(decide1(p, s, h, f, jnp.zeros(2), jnp.int32(0))[2].none_selectable)


def test_decisive_evidence_resets_stale_count():
    p = params()
    s, h = fresh()
    f = frontiers(r=[0.1], h=[0.5], kappa=[0.9])
    s, h, _ = decide1(p, s, h, f, jnp.zeros(2), jnp.int32(0))
    s, h = record1(s, h, jnp.ones(2), jnp.float32(1.0), jnp.bool_(True))
    s, h, d = decide1(p, s, h, f, jnp.zeros(2), jnp.int32(1))
    assert int(d.z[0]) == 0 and not bool(d.rejected[0]) and int(d.chosen) == 0


@pytest.mark.parametrize("ext, chosen", [(1, 1), (-1, -1), (2, -1)])
def test_holistic_baseline_records_the_external_choice(ext, chosen):
    s, h = fresh()
    f = frontiers(r=[0.9, 0.1, 0.5], h=[0.1, 0.1, 0.1], valid=[True, True, False])
    d = decide1(params(baseline="holistic"), s, h, f, jnp.zeros(2), jnp.int32(0),
                jnp.int32(ext))[2]
    assert int(d.chosen) == chosen and bool(d.none_selectable) == (chosen < 0)


# --- sweep equivalence ------------------------------------------------------------------------

SWEEP = [
    ACEConfig(),
    ACEConfig(alpha=0.8, gamma=1.0),
    ACEConfig(alpha=2.5, gamma=3.0, psi_cov=0.2, psi_task=0.6, n_z=2),
    ACEConfig(ahs=False),
    ACEConfig(vfr=False, delta=0.1, rho_min=0.3),
    ACEConfig(hlp=False),
    ACEConfig(baseline="separated"),
    ACEConfig(window=2, beta=0.6, prog_activation_m=3.0, w_prog=1.0, radius_m=3.0),
    ACEConfig(status_lifetime=2, pos_bin_voxels=10, dir_bin_deg=45.0,
              suppressible=("bedroom", "hallway")),
    ACEConfig(baseline="holistic"),
]
T, MF = 10, 6


def scenario(seed=0):
    rng = np.random.default_rng(seed)
    pool = rng.uniform(-4, 4, (8, 2))
    steps = []
    for _ in range(T):
        pick = rng.integers(0, 8, MF)
        cen = pool[pick] + rng.uniform(-0.05, 0.05, (MF, 2))
        ang = pick * 0.7
        steps.append(dict(
            valid=rng.uniform(size=MF) < 0.85,
            centroid=cen.astype(np.float32),
            direction=np.stack([np.cos(ang), np.sin(ang)], -1).astype(np.float32),
            next_pos=(cen * 0.8).astype(np.float32),
            r=rng.beta(1, 3, MF).astype(np.float32), h=rng.uniform(size=MF).astype(np.float32),
            place=rng.choice([BEDROOM, HALLWAY, PLACE_TYPES.index("kitchen")], MF).astype(np.int32),
            kappa=rng.uniform(0.2, 1.0, MF).astype(np.float32),
            decisive=rng.uniform() < 0.2, external=np.int32(rng.integers(-1, MF))))
    return steps


def run_sweep(configs, steps, batched=True):
    """Drive B slots through the scenario; the host loop only forwards outcomes."""
    b = len(configs)
    p = ACEParams.from_configs(configs)
    s, h = new_state(b, capacity=8)
    pos = np.zeros((b, 2), np.float32)
    out = []
    for t, st in enumerate(steps):
        fi = FrontierInputs(**{k: jnp.asarray(np.broadcast_to(st[k], (b,) + st[k].shape))
                               for k in ("valid", "centroid", "direction", "next_pos", "r", "h",
                                         "place", "kappa")})
        ext = jnp.full((b,), st["external"], jnp.int32)
        steps_t = jnp.full((b,), t, jnp.int32)
        if batched:
            s, h, d = decide_batch(p, s, h, fi, jnp.asarray(pos), steps_t, ext)
        else:  # unbatched jit, one slot at a time
            res = [decide1(p.slot(i), jax.tree_util.tree_map(lambda x: x[i], s),
                           jax.tree_util.tree_map(lambda x: x[i], h),
                           jax.tree_util.tree_map(lambda x: x[i], fi), jnp.asarray(pos[i]),
                           steps_t[i], ext[i]) for i in range(b)]
            s, h, d = jax.tree_util.tree_map(lambda *x: jnp.stack(x), *res)
        chosen = np.asarray(d.chosen)
        end = np.where((chosen >= 0)[:, None], st["next_pos"][np.maximum(chosen, 0)], pos)
        path = np.linalg.norm(end - pos, axis=-1).astype(np.float32) * 1.5
        dec = jnp.full((b,), st["decisive"])
        s, h = record_outcome_batch(s, h, jnp.asarray(end), jnp.asarray(path), dec)
        pos = end.astype(np.float32)
        out.append(d)
    return out, s, h


def test_sweep_batch_equals_each_configuration_alone():
    steps = scenario()
    dec_b, s_b, h_b = run_sweep(SWEEP, steps)
    chosen = np.stack([np.asarray(d.chosen) for d in dec_b])  # [T, B]
    assert len({tuple(c) for c in chosen.T}) >= 4  # the configurations really differ
    assert np.stack([np.asarray(d.rejected) for d in dec_b]).any()
    assert np.stack([np.asarray(d.prog_active) for d in dec_b]).any()
    assert np.asarray(s_b.evicted).any()
    for i, cfg in enumerate(SWEEP):
        dec_1, s_1, h_1 = run_sweep([cfg], steps)
        for t in range(T):
            for name in dec_b[t].__dataclass_fields__:
                np.testing.assert_array_equal(getattr(dec_b[t], name)[i],
                                              getattr(dec_1[t], name)[0],
                                              err_msg=f"{cfg} {name} t={t}")
        for a, b in zip(jax.tree_util.tree_leaves((s_b, h_b)),
                        jax.tree_util.tree_leaves((s_1, h_1))):
            np.testing.assert_array_equal(a[i], b[0])


def test_unbatched_jit_matches_the_batch():
    steps = scenario(1)[:4]
    dec_b, s_b, h_b = run_sweep(SWEEP[:4], steps)
    dec_u, s_u, h_u = run_sweep(SWEEP[:4], steps, batched=False)
    for a, b in zip(jax.tree_util.tree_leaves((dec_b, s_b, h_b)),
                    jax.tree_util.tree_leaves((dec_u, s_u, h_u))):
        np.testing.assert_array_equal(a, b)


def test_one_trace_serves_every_configuration():
    traces = []

    def counted(*args):
        traces.append(1)
        return jax.vmap(decide)(*args)

    fn = jax.jit(counted)
    st = scenario(2)[0]
    for cfgs in (SWEEP[:3], SWEEP[3:6], SWEEP[6:9]):
        b = len(cfgs)
        s, h = new_state(b, capacity=8)
        fi = FrontierInputs(**{k: jnp.asarray(np.broadcast_to(st[k], (b,) + st[k].shape))
                               for k in ("valid", "centroid", "direction", "next_pos", "r", "h",
                                         "place", "kappa")})
        fn(ACEParams.from_configs(cfgs), s, h, fi, jnp.zeros((b, 2)), jnp.zeros(b, jnp.int32),
           jnp.full(b, -1, jnp.int32))
    assert len(traces) == 1


def test_reset_slots_empties_only_the_fresh_slots():
    _, s_b, h_b = run_sweep(SWEEP[:3], scenario(3)[:3])
    s2, h2 = reset_slots(s_b, h_b, jnp.array([False, True, False]))
    empty_s, empty_h = new_state(1, capacity=8)
    for new, old, e in zip(jax.tree_util.tree_leaves((s2, h2)),
                           jax.tree_util.tree_leaves((s_b, h_b)),
                           jax.tree_util.tree_leaves((empty_s, empty_h))):
        np.testing.assert_array_equal(np.asarray(new)[[0, 2]], np.asarray(old)[[0, 2]])
        np.testing.assert_array_equal(new[1], e[0])
    assert int(h_b.count[1]) == 3 and bool(s_b.valid[1].any())
