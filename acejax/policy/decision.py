"""One frontier decision of ACE (paper Algorithm 1 lines 10-24), for one slot; vmapped for B.

Data flows one way per step:

    status, history ──decide(params, status, history, frontiers, agent_pos, step)──▶
        status', history', Decision          (lines 14-22: keys, R_t lookup, Eq. 20-31, argmax)
    driver executes the chosen frontier, observes, judges "decisive evidence"
    status', history' ──record_outcome(status', history', end_pos, path_m, decisive)──▶
        status'', history''                  (line 24: H_t ∪ {(p_s, p_e)}; lines 10-13: Eq. 17)

``decide`` only reads arrays: the VLM scores r, h and place types ℓ, the coverage ratios κ
(Eq. 22) and the frontier geometry all arrive in ``FrontierInputs``. Baselines and ablations are
per-slot data in ``ACEParams``:

- ``ahs`` off: U_base = α r (h dropped from Eq. 20);
- ``vfr`` off: no rejection (Eq. 24 never fires);
- ``hlp`` off: no penalty (P_prog = 0);
- Baseline-2 ("separated"): frontiers by r alone (U_base = U = r; no h, rejection or penalty);
- Baseline-1 ("holistic"): the VLM picked the option; ``external_choice`` names the frontier it
  picked (-1: it picked none) and ``decide`` only records it (U = r at that frontier, -∞
  elsewhere).

R_t and H_t are maintained identically for every configuration, so the behaviour analyses can
read z, κ and the window for baselines too; only the choice rule differs.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp

from acejax.memory import frontier_status as fs
from acejax.memory import history as hist
from acejax.memory.frontier_keys import NO_KEY, frontier_keys
from acejax.policy.params import BASELINE_ACE, BASELINE_HOLISTIC, ACEParams
from acejax.policy.progress import low_progress_score, progress_penalty, window_progress
from acejax.policy.prospective import base_utility
from acejax.policy.rejection import effective_task_cue, visual_rejection
from acejax.policy.selection import regulated_utility, select


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class FrontierInputs:
    """The M frontier candidates of one slot at one step (leading B when batched).

    Rows where ``valid`` is False are ignored (their values may be anything finite).
    """

    valid: jax.Array  # [M] bool
    centroid: jax.Array  # [M, 2] float32, frontier centroid f in world xy (m), Eq. 15
    direction: jax.Array  # [M, 2] float32, outward direction d (any length), Eq. 15
    next_pos: jax.Array  # [M, 2] float32, q_i: next reachable position planned for it (m), Eq. 30
    r: jax.Array  # [M] float32 in [0, 1], reactive task-cue score, Eq. 18
    h: jax.Array  # [M] float32 in [0, 1], hidden-space score, Eq. 19
    place: jax.Array  # [M] int32, ℓ of its view as an index into PLACE_TYPES (-1 unknown);
    #                   only read where the key is new (``place_type_needed``)
    kappa: jax.Array  # [M] float32 in [0, 1], seen ratio κ, Eq. 22


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class Decision:
    """Everything one decision saw and chose (per slot; leading B when batched).

    Per-frontier fields are [M]; for invalid frontiers key = -1, z = 0, place = -1 and
    r_tilde = u_base = p_prog = 0, u = -∞.
    """

    step: jax.Array  # [] int32
    agent_pos: jax.Array  # [2] float32, p_t = p_s of this decision (m)
    chosen: jax.Array  # [] int32, index of F^{i⋆}; -1 when none_selectable
    none_selectable: jax.Array  # [] bool, every frontier invalid or rejected
    chosen_key: jax.Array  # [] int32, c⋆ (-1 when none)
    valid: jax.Array  # [M] bool
    key: jax.Array  # [M] int32, Eq. 15
    known: jax.Array  # [M] bool, key was in R_t before this step
    inserted: jax.Array  # [M] bool, this frontier created its R_t entry now
    r: jax.Array  # [M] float32, Eq. 18
    h: jax.Array  # [M] float32, Eq. 19
    r_tilde: jax.Array  # [M] float32, Eq. 23
    kappa: jax.Array  # [M] float32, Eq. 22
    z: jax.Array  # [M] int32, stale count from R_t
    place: jax.Array  # [M] int32, ℓ from R_t
    rejected: jax.Array  # [M] bool, Eq. 24 as applied (False where VFR off or a baseline)
    chi: jax.Array  # [] float32, Eq. 29 (computed whether or not the penalty is active)
    window_n: jax.Array  # [] int32, decisions in the window W_t
    window_length: jax.Array  # [] float32, L(W_t), Eq. 28 (m)
    window_displacement: jax.Array  # [] float32, Δ(W_t), Eq. 28 (m)
    path_m: jax.Array  # [] float32, accumulated frontier-driven path before this decision (m)
    prog_active: jax.Array  # [] bool, HLP on, ACE rule and path_m > prog_activation_m
    p_prog: jax.Array  # [M] float32, Eq. 30 as applied (0 where inactive)
    u_base: jax.Array  # [M] float32, Eq. 20 (r for the baselines)
    u: jax.Array  # [M] float32, Eq. 31


def decide(params: ACEParams, status: fs.FrontierStatus, history: hist.History,
           frontiers: FrontierInputs, agent_pos: jax.Array, step: jax.Array,
           external_choice: jax.Array | None = None
           ) -> tuple[fs.FrontierStatus, hist.History, Decision]:
    """Algorithm 1 lines 14-22 for one slot.

    params: one slot's ACEParams; status: R_t with c⋆ already consumed (``record_outcome``);
    history: H_t; frontiers: FrontierInputs [M]; agent_pos [2] p_t (m); step [] int32 (t);
    external_choice [] int32: Baseline-1's VLM pick (read only for holistic slots; None = -1).
    Returns R_t with the frontiers' keys inserted/refreshed and c⋆ set, H_t with the decision
    opened at p_t (when something was chosen), and the Decision record.
    """
    f = frontiers
    valid = jnp.asarray(f.valid, bool)
    m = valid.shape[0]
    step = jnp.asarray(step, jnp.int32)
    agent_pos = jnp.asarray(agent_pos, jnp.float32)
    r = jnp.asarray(f.r, jnp.float32)
    h = jnp.asarray(f.h, jnp.float32)
    kappa = jnp.asarray(f.kappa, jnp.float32)
    ace = params.baseline == BASELINE_ACE

    # Line 15: keys (Eq. 15) and (ℓ, z) from R_t (Eq. 16), after the lifetime eviction.
    keys = frontier_keys(f.centroid, f.direction, valid, params.pos_bin_m, params.dir_bin_deg,
                         params.dir_bins)
    status = fs.evict_expired(status, step, params.status_lifetime)
    status, look = fs.observe(status, keys, jnp.asarray(f.place, jnp.int32), r, h, step)
    z = jnp.where(valid, look.stale, 0)
    place = jnp.where(valid, look.place, fs.NO_PLACE)

    # Line 17: Eq. 20 (Baseline-2 and the holistic record: r alone).
    u_base = jnp.where(ace, base_utility(r, h, params.alpha, params.gamma, params.ahs), r)
    u_base = jnp.where(valid, u_base, 0.0)

    # Line 18: Eq. 23-24.
    r_tilde = jnp.where(valid, effective_task_cue(r, z, params.delta, params.rho_min), 0.0)
    rejected = valid & ace & params.vfr & visual_rejection(
        z, kappa, r_tilde, place, params.n_z, params.psi_cov, params.psi_task,
        params.suppressible)

    # Line 19: Eq. 26-30 over the last |W| decisions, once the frontier path exceeds the gate.
    w_start, w_end, w_mask = hist.recent(history, params.window)
    length, disp = window_progress(w_start, w_end, w_mask)
    n = w_mask.sum(dtype=jnp.int32)
    chi = low_progress_score(length, disp, n, params.beta)
    prog_active = ace & params.hlp & (history.path_m > params.prog_activation_m)
    p_prog = progress_penalty(chi, jnp.asarray(f.next_pos, jnp.float32), w_end, w_mask,
                              agent_pos, params.radius_m)
    p_prog = jnp.where(valid & prog_active, p_prog, 0.0)

    # Line 20: Eq. 31; Baseline-1 keeps only the VLM's pick.
    u = regulated_utility(u_base, rejected, p_prog, params.w_prog)
    ext = jnp.asarray(-1 if external_choice is None else external_choice, jnp.int32)
    u = jnp.where((params.baseline == BASELINE_HOLISTIC) & (jnp.arange(m) != ext), -jnp.inf, u)
    u = jnp.where(valid, u, -jnp.inf)

    # Line 22: argmax, c⋆ and the start of the decision in H_t.
    chosen, none = select(u, valid)
    chosen_key = jnp.where(none, NO_KEY, keys[jnp.maximum(chosen, 0)])
    status = fs.set_pending(status, chosen_key)
    path_before = history.path_m
    history = hist.begin(history, agent_pos, ~none)

    decision = Decision(
        step=step, agent_pos=agent_pos, chosen=chosen, none_selectable=none,
        chosen_key=chosen_key, valid=valid, key=keys, known=look.known & valid, inserted=look.inserted, r=r, h=h, r_tilde=r_tilde,
        kappa=kappa, z=z, place=place, rejected=rejected, chi=chi, window_n=n,
        window_length=length, window_displacement=disp, path_m=path_before,
        prog_active=prog_active, p_prog=p_prog, u_base=u_base, u=u)
    return status, history, decision


def record_outcome(status: fs.FrontierStatus, history: hist.History, end_pos: jax.Array,
                   path_m: jax.Array, decisive: jax.Array
                   ) -> tuple[fs.FrontierStatus, hist.History]:
    """Close the last decision of one slot once it has been executed and observed.

    end_pos [2] p_e (m); path_m [] metres travelled executing it (accumulates towards the
    HLP activation); decisive [] bool: the new observations revealed decisive evidence
    (§IV-B). Appends (p_s, p_e) to H_t (line 24) and applies Eq. 17 to c⋆ (lines 10-13).
    A slot whose last decision chose nothing is left unchanged.
    """
    status = fs.stale_update(status, jnp.asarray(decisive, bool))
    history = hist.append(history, end_pos, path_m)
    return status, history


def place_type_requests(params: ACEParams, status: fs.FrontierStatus, valid: jax.Array,
                        centroid: jax.Array, direction: jax.Array, step: jax.Array) -> jax.Array:
    """bool [M]: the frontiers whose place type ℓ ``decide`` will read at this step (keys new to
    R_t, Eq. 16), so the driver asks the VLM for ℓ only there. Same arguments as the matching
    fields of ``decide``; call it with the status ``decide`` will receive."""
    keys = frontier_keys(centroid, direction, jnp.asarray(valid, bool), params.pos_bin_m,
                         params.dir_bin_deg, params.dir_bins)
    return fs.place_type_needed(status, keys, jnp.asarray(step, jnp.int32),
                                params.status_lifetime)


# Batched entry points: one compiled program for every configuration (leaves carry B).
decide_batch = jax.jit(jax.vmap(decide))
record_outcome_batch = jax.jit(jax.vmap(record_outcome))
place_type_requests_batch = jax.jit(jax.vmap(place_type_requests))


def new_state(batch: int, capacity: int = fs.DEFAULT_CAPACITY
              ) -> tuple[fs.FrontierStatus, hist.History]:
    """Empty R_t and H_t for ``batch`` slots."""
    return fs.FrontierStatus.empty(capacity, batch), hist.History.empty(batch=batch)


@jax.jit
def reset_slots(status: fs.FrontierStatus, history: hist.History, fresh: jax.Array
                ) -> tuple[fs.FrontierStatus, hist.History]:
    """Batched R_t, H_t with the slots where ``fresh`` [B] bool is True emptied (a slot that
    starts a new episode under continuous batching); other slots are untouched."""
    b = fresh.shape[0]
    empty_s = fs.FrontierStatus.empty(status.capacity, b)
    empty_h = hist.History.empty(history.capacity, history.start.shape[-1], b)

    def pick(new, old):
        return jnp.where(fresh.reshape((b,) + (1,) * (old.ndim - 1)), new, old)

    return (jax.tree_util.tree_map(pick, empty_s, status),
            jax.tree_util.tree_map(pick, empty_h, history))
