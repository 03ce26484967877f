"""The batched evaluation loop: B slots, continuous batching, checkpoints and durable results.

One decision step for all running slots (paper Algorithm 1, batched):

    device  observe    render V views, TSDF/2-D maps, coverage C_t, frontiers with κ
    device  remember   detect, object memory O_t, snapshot memory S_t; keys needing ℓ
    host    think      each slot's agent: evidence probing, then (when its last frontier
                       decision is done) r/h/ℓ of its frontiers, in VLM rounds shared by all
                       slots (one queue call per round)
    device  decide     Eq. 17 for the decisions that closed, then Eq. 15-31 and the argmax
                       for the slots deciding anew
    device  navigate   along the ground-truth shortest path, ≤ step length
    host    finish     metrics of stopped (sub)tasks, records, refill freed slots

The host boundary is crossed with numpy arrays once per phase. A slot that finishes takes the
next job at once (``device.select`` on the freed slots); idle slots at the end compute but are
masked. Every finished
job is appended to ``episodes.jsonl``; device and host state are checkpointed every N steps,
and a resumed run skips the jobs already recorded, so no job is lost or repeated.

Records carry what the analyses need (acejax.run.accounting): per episode how each request was
answered and the tokens paid; per answer or subtask the stop reason ("commit": the agent
stopped on its own evidence, "budget", "no_frontier") and the probing funnel; per frontier
decision its inputs and scores, ``end_pos`` (H_t's p_e, Eq. 25), ``evidence`` (its Eq. 17
feedback; None when the (sub)task ended while it was open) and ``steps`` it lasted.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from acejax.config import ACEConfig, SimConfig
from acejax.eval.metrics import (OFFICIAL_RULES, PAPER_RULE, SuccessRule, llm_match,
                                 path_efficiency, success)
from acejax.mapping.state import MapState, init_map
from acejax.memory.objects import ObjectMemory
from acejax.memory.snapshots import SnapshotMemory
from acejax.perception.detector import LABELS, detector_scene
from acejax.perception.errors import RequestError
from acejax.perception.queue import VLMQueue
from acejax.perception.render_keys import RenderKey
from acejax.policy.decision import (FrontierInputs, decide_batch, place_type_requests_batch,
                                    record_outcome_batch, reset_slots)
from acejax.policy.params import ACEParams
from acejax.run import device
from acejax.run.accounting import JobAccount, PaidLog
from acejax.run.agent import APPROACH_POINT, DONE, SlotAgent, SlotView, StepPlan
from acejax.run.bank import SceneBank
from acejax.run.checkpoint import Checkpoints
from acejax.run.goal_fields import GoalFields
from acejax.run.jobs import Job
from acejax.run.oracle import oracle_hint
from acejax.run.phases import NO_CLOCK, PhaseClock, NoClock
from acejax.run.progress import RunProgress
from acejax.run.records import RecordWriter, read_run_records
from acejax.run.sharding import slot_sharding
from acejax.tasks.navigation import instance_id_of

log = logging.getLogger(__name__)


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class SlotsState:
    """Device state of B slots (every leaf has a leading B)."""

    pose: jax.Array  # f32 [B, 3] (x, y, yaw)
    scene: jax.Array  # i32 [B]
    maps: MapState
    status: object  # FrontierStatus [B] (R_t)
    history: object  # History [B] (H_t)
    objects: ObjectMemory
    snapshots: SnapshotMemory
    params: ACEParams


@dataclass
class RunSettings:
    batch: int = 8
    budget_eqa: int = 50  # decision steps per EQA question (3D-Mem's protocol)
    budget_goal: int = 50  # decision steps per navigation (sub)task
    checkpoint_every: int = 10  # steps
    record_decisions: bool = True
    progress: bool = True
    devices: int | None = None  # shard the slots over this many local devices (None: one)


@dataclass
class _Slot:
    """Host bookkeeping of one running job (JSON-serialisable but for ``field``)."""

    job: Job
    agent: SlotAgent
    t: int = 0  # decision step of the current (sub)task
    path_m: float = 0.0  # walked in the current (sub)task
    walked_last: float = 0.0  # walked by the last navigate
    decision_m: float = 0.0  # walked executing the open frontier decision (H_t, Eq. 25)
    remaining: float = math.inf  # geodesic metres left to the last navigation target
    start_xy: list = field(default_factory=list)  # where the current (sub)task started
    trajectory: list = field(default_factory=list)
    sub_from: int = 0  # index in trajectory of the current (sub)task's first position
    decisions: list = field(default_factory=list)
    account: JobAccount | None = None
    shortest_m: float | None = None
    field: np.ndarray | None = None  # geodesic metres to the (sub)task's goal view points

    def to_json(self) -> dict:
        return {"job": self.job.job_id, "agent": self.agent.to_json(), "t": self.t,
                "path_m": self.path_m, "walked_last": self.walked_last,
                "decision_m": self.decision_m,
                "remaining": None if not math.isfinite(self.remaining) else self.remaining,
                "start_xy": self.start_xy, "trajectory": self.trajectory,
                "sub_from": self.sub_from,
                "decisions": self.decisions, "account": self.account.to_json(),
                "shortest_m": self.shortest_m}


def batch_bucket(batch: int, devices: int | None = None) -> int:
    """The compile bucket of a batch size: the next power of two (a multiple of ``devices``
    when the slots are sharded over a number of devices that is not one)."""
    b = 1 << max(int(batch) - 1, 0).bit_length()
    d = devices or 1
    return b if b % d == 0 else -(-int(batch) // d) * d


def _r(x, nd: int = 5):
    """Round floats for records (results are compared bit-for-bit across runs)."""
    if isinstance(x, (list, tuple)):
        return [_r(v, nd) for v in x]
    if isinstance(x, (float, np.floating)):
        v = float(x)
        return round(v, nd) if math.isfinite(v) else (None if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.ndarray):
        return _r(x.tolist(), nd)
    return x


class Evaluator:
    """Runs ``jobs`` (each naming one of ``configs``) through B slots with ``queue``."""

    def __init__(self, jobs: list[Job], configs: list[ACEConfig], queue: VLMQueue,
                 bank: SceneBank, sim: SimConfig, out_dir, settings: RunSettings = RunSettings(),
                 clock: PhaseClock | NoClock = NO_CLOCK):
        ids = [j.job_id for j in jobs]
        if len(set(ids)) != len(ids):
            raise ValueError("jobs: job ids must be unique")
        self.jobs = {j.job_id: j for j in jobs}
        self.order = ids
        self.configs = configs
        self.shard = slot_sharding(settings.devices, settings.batch)  # slot axis over devices
        bank = bank.placed(self.shard.replicated)  # scene data on every device
        self.queue, self.bank, self.sim, self.settings = queue, bank, sim, settings
        self.clock = clock  # seconds per phase (acejax.run.phases; bench run)
        self.out = Path(out_dir)
        self.out.mkdir(parents=True, exist_ok=True)
        # B slots compute, the first ``capacity`` take jobs: B is the batch rounded up to its
        # compile bucket, so a run at a new batch size reuses the bucket's programs.
        self.capacity = settings.batch
        self.B = batch_bucket(settings.batch, settings.devices)
        self.labels = self.shard.replicate(detector_scene([s.house for s in bank.scenes]))
        self.slots: list[_Slot | None] = [None] * self.B
        self.cursor = 0
        self.global_step = 0
        self.slot_steps = 0  # occupied slots summed over this process's steps
        self.done_ids: set[str] = set()
        self.state = self.shard.place(self._blank_state([0] * self.B, [0] * self.B))
        # Navigation fields per slot, kept while the slot's target (x, y, radius, scene) stays:
        # a decision is walked over several steps, and a field costs more than the walk.
        nx, ny = self.bank.reachable.shape[1:]
        self._nav_fields = self.shard.place(jnp.full((self.B, nx, ny), jnp.inf, jnp.float32))
        self._nav_key = np.full((self.B, 4), np.nan)
        self.goal_fields = GoalFields(self.bank.reachable, sim.map.voxel_m)

    # ------------------------------------------------------------------ state

    def _blank_state(self, scene_idx, config_idx) -> SlotsState:
        B = self.B
        lo = self.bank.bounds_lo[np.asarray(scene_idx)]
        hi = self.bank.bounds_hi[np.asarray(scene_idx)]
        status, history, objects, snapshots = device.empty_memories(B)
        return SlotsState(
            pose=jax.device_put(np.zeros((B, 3), np.float32)),
            scene=jax.device_put(np.asarray(scene_idx, np.int32)),
            maps=init_map((lo, hi), self.sim.map), status=status, history=history,
            objects=objects, snapshots=snapshots,
            params=ACEParams.from_configs([self.configs[c] for c in config_idx], self.sim.map))

    def _scene_of(self, job: Job) -> int:
        return self.bank.index[job.scene]

    # ------------------------------------------------------------------ jobs

    def _next_job(self) -> Job | None:
        while self.cursor < len(self.order):
            job = self.jobs[self.order[self.cursor]]
            self.cursor += 1
            if job.job_id not in self.done_ids:
                return job
        return None

    def _fill(self, free: list[int]) -> None:
        """Put the next jobs into the free slots (one refill for all of them)."""
        fresh = np.zeros(self.B, bool)
        scene_idx = np.asarray(self.state.scene).copy()
        config_idx = [0] * self.B
        pose = np.asarray(self.state.pose).copy()
        for b in free:
            self._nav_key[b] = np.nan  # a field is exact only along the walk it was made for
            job = self._next_job() if b < self.capacity else None
            if job is None:
                self.slots[b] = None
                continue
            scene = self.bank[job.scene]
            xy = scene.snap(job.start_xy)
            agent = SlotAgent(job, self.configs[job.config_index], self.sim.camera)
            self.slots[b] = _Slot(job, agent, start_xy=[float(xy[0]), float(xy[1])],
                                  trajectory=[[_r(float(xy[0]), 3), _r(float(xy[1]), 3)]],
                                  account=JobAccount(job.task))
            fresh[b] = True
            scene_idx[b] = self._scene_of(job)
            config_idx[b] = job.config_index
            pose[b] = [xy[0], xy[1], job.start_yaw]
        if not fresh.any():
            return
        blank = self._blank_state(scene_idx, config_idx)
        blank = SlotsState(pose=jnp.asarray(pose, jnp.float32), scene=blank.scene,
                           maps=blank.maps, status=blank.status, history=blank.history,
                           objects=blank.objects, snapshots=blank.snapshots, params=blank.params)
        self.state = device.select(jnp.asarray(fresh), blank, self.state)
        self.state = self.shard.place(self.state)
        self._start_subtasks([int(b) for b in np.flatnonzero(fresh)])

    def _goal_ids(self, slot: _Slot) -> list[int]:
        if slot.job.answer_oriented:
            return [int(i) for i in slot.job.question.evidence_ids]
        return [instance_id_of(n) for n in slot.job.goals[slot.agent.subtask].instance_ids]

    def _start_subtasks(self, bs: list[int]) -> None:
        """Geodesic fields to the (sub)tasks' goal view points of slots ``bs`` (those not yet
        known in one device call, acejax.run.goal_fields): L* now, success at the stop."""
        if not bs:
            return
        ids = {b: self._goal_ids(self.slots[b]) for b in bs}
        fields = self.goal_fields.get([
            (self._scene_of(self.slots[b].job),
             self.bank[self.slots[b].job.scene].view_point_cells(ids[b])) for b in bs])
        for b, field in zip(bs, fields):
            slot = self.slots[b]
            slot.field = field
            d = self._field_at(slot, slot.start_xy)
            slot.shortest_m = d if math.isfinite(d) else None
            if slot.agent.config.control == "oracle":  # the upper bound reads ground truth
                slot.agent.oracle = oracle_hint(self.bank[slot.job.scene], slot.field, ids[b],
                                                slot.start_xy, self.sim.camera,
                                                slot.job.answer_oriented)
            if slot.job.answer_oriented and slot.job.question.reference_path_m is not None:
                slot.shortest_m = float(slot.job.question.reference_path_m)

    def _field_at(self, slot: _Slot, xy) -> float:
        c = self.bank[slot.job.scene].nav.spec.to_cell(np.asarray(xy, np.float32))
        return float(slot.field[c[0], c[1]])

    # ------------------------------------------------------------------ VLM rounds

    def _run_rounds(self, gens: dict, fallback=None) -> dict:
        """Drive the slots' generators in lockstep; each round is one queue call. A slot whose
        agent cannot form a valid request (RequestError) gets ``fallback`` (called with its
        slot index) instead: logged and counted under ``vlm["request_errors"]``, so one bad
        state never ends the batch."""
        with self.clock.phase("think"):
            return self._rounds(gens, fallback)

    def _rounds(self, gens: dict, fallback) -> dict:
        results, asks = {}, {}

        def advance(b, send):
            try:
                asks[b] = gens[b].send(send)
            except StopIteration as stop:
                results[b] = stop.value
                asks.pop(b, None)
            except RequestError as e:
                slot = self.slots[b]
                slot.account.count_request_error()
                log.warning("%s step %d: %s; falling back", slot.job.job_id, slot.t, e)
                results[b] = fallback(b) if fallback else None
                asks.pop(b, None)

        for b in list(gens):
            advance(b, None)
        while asks:
            order = sorted(asks)
            flat = [r for b in order for r in asks[b]]
            resps = self.queue.answer(flat)
            k = 0
            for b in order:
                n = len(asks[b])
                mine = resps[k:k + n]
                k += n
                for resp in mine:
                    self.slots[b].account.count(self._paid.settle(self.slots[b].job.job_id, resp))
                advance(b, mine)
        return results

    # ------------------------------------------------------------------ one step

    def _views(self, obs, fr, need_place, active) -> dict[int, SlotView]:
        cam = self.sim.camera
        pose = np.asarray(self.state.pose)
        depth = np.asarray(obs.depth)
        T = np.asarray(obs.T_c2w)
        K = np.asarray(obs.K)[0, 0]
        valid, centroid = np.asarray(fr.valid), np.asarray(fr.centroid)
        need = np.asarray(need_place)
        ob = self.state.objects
        o_valid, o_label = np.asarray(ob.valid), np.asarray(ob.label)
        o_pos, o_conf = np.asarray(ob.position), np.asarray(ob.confidence)
        sn = self.state.snapshots
        s_valid, s_xy, s_yaw = np.asarray(sn.valid), np.asarray(sn.xy), np.asarray(sn.yaw)
        s_step, s_assigned = np.asarray(sn.step), np.asarray(sn.assigned)
        det_valid, det_label = self._last_det
        out = {}
        for b in active:
            slot = self.slots[b]
            scene, src = slot.job.scene, cam.source_size
            yaws = pose[b, 2] + np.arange(cam.views) * (2 * math.pi / cam.views)
            view_keys = [RenderKey.from_pose(scene, pose[b, :2], y, cam, width=src, height=src)
                         for y in yaws]
            snaps, new = [], []
            for k in np.flatnonzero(s_valid[b]):
                key = RenderKey.from_pose(scene, s_xy[b, k], float(s_yaw[b, k]), cam,
                                          width=src, height=src)
                snaps.append((key, [int(i) for i in np.flatnonzero(s_assigned[b, k])]))
                new.append(bool(s_step[b, k] == slot.t))
            labels = [LABELS[l] if v and l >= 0 else None for v, l in zip(o_valid[b], o_label[b])]
            detected = [LABELS[l] for v, l in zip(det_valid[b].ravel(), det_label[b].ravel())
                        if v and l >= 0]
            out[b] = SlotView(
                step=slot.t, pose=pose[b], view_keys=view_keys, depth=depth[b], K=K, T_c2w=T[b],
                frontier_valid=valid[b], frontier_centroid=centroid[b], need_place=need[b],
                snapshots=snaps, new_snapshot=new, object_valid=o_valid[b], object_label=labels,
                object_position=o_pos[b], object_confidence=o_conf[b], detected=detected,
                remaining_m=slot.remaining, walked_m=slot.walked_last)
        return out

    def step(self) -> None:
        """One decision step of every running slot."""
        clock = self.clock
        active = [b for b in range(self.B) if self.slots[b] is not None]
        self.slot_steps += len(active)
        st = self.state
        t = jnp.asarray([s.t if s else 0 for s in self.slots], jnp.int32)
        cov = st.params.coverage_range_m
        with clock.phase("observe"):
            obs, maps, fr = clock.ready(device.observe(self.bank.geometry, st.maps, st.scene,
                                                       st.pose, cov, self.sim.camera))
        with clock.phase("remember"):
            objects, snapshots, det = clock.ready(device.remember(
                self.labels, st.objects, st.snapshots, obs, st.scene, st.pose, t,
                self.sim.camera.views))
            need_place = clock.ready(place_type_requests_batch(
                st.params, st.status, fr.valid, fr.centroid, fr.direction, t))
        self.state = st = SlotsState(st.pose, st.scene, maps, st.status, st.history, objects,
                                     snapshots, st.params)
        with clock.phase("host"):
            self._last_det = (np.asarray(det.valid), np.asarray(det.label))
            views = self._views(obs, fr, need_place, active)
            for b in active:
                self.slots[b].account.new_step()
        plans: dict[int, StepPlan] = self._run_rounds(
            {b: self.slots[b].agent.think(views[b]) for b in active}, fallback=self._blind_plan)

        with clock.phase("decide"):
            dec = self._decide(plans, fr, t, active)
        with clock.phase("host"):
            moves = self._targets(plans, fr, dec, active)
        with clock.phase("navigate"):
            pose, walked_now, remaining = clock.ready(self._navigate(*moves[:3]))
        with clock.phase("host"):
            self._after_move(plans, moves, pose, walked_now, remaining, active)
            self._finish(moves[3], views)
        self.global_step += 1

    def _decide(self, plans: dict, fr, t, active):
        """Eq. 17 for the decisions that closed at this step (Algorithm 1 lines 10-13), then
        Eq. 15-31 and the argmax for the slots that explore anew (lines 14-22)."""
        st = self.state
        B = self.B
        closing = np.array([b in plans and plans[b].decisive is not None for b in range(B)])
        decisive = np.array([bool(plans[b].decisive) if closing[b] else False for b in range(B)])
        decision_m = np.array([s.decision_m if s else 0.0 for s in self.slots], np.float32)
        closed = record_outcome_batch(st.status, st.history, st.pose[:, :2],
                                      jnp.asarray(decision_m), jnp.asarray(decisive))
        status, history = device.select(jnp.asarray(closing), closed, (st.status, st.history))
        pose_np = np.asarray(st.pose)
        for b in np.flatnonzero(closing):
            self._close_decision(self.slots[b], pose_np[b], bool(decisive[b]) or plans[b].stop
                                 or plans[b].target is not None)

        # Lines 14-22 (Eq. 15-31) for the slots that explore and have no decision going on.
        explore = np.zeros(B, bool)
        M = fr.valid.shape[1]
        r, h = np.zeros((B, M), np.float32), np.zeros((B, M), np.float32)
        place = np.full((B, M), -1, np.int32)
        ext = np.full(B, -1, np.int32)
        for b in active:
            p = plans[b]
            if not p.stop and p.target is None and p.follow is None:
                explore[b] = True
                r[b], h[b], place[b], ext[b] = p.r, p.h, p.place, p.external_choice
        inputs = FrontierInputs(valid=fr.valid & jnp.asarray(explore)[:, None],
                                centroid=fr.centroid, direction=fr.direction,
                                next_pos=fr.target_xy, r=jnp.asarray(r), h=jnp.asarray(h),
                                place=jnp.asarray(place), kappa=fr.kappa)
        decided = decide_batch(st.params, status, history, inputs, st.pose[:, :2], t,
                               jnp.asarray(ext))
        status, history = device.select(jnp.asarray(explore), decided[:2], (status, history))
        dec = self.clock.ready(decided[2])
        self.state = SlotsState(st.pose, st.scene, st.maps, status, history, st.objects,
                                st.snapshots, st.params)
        return dec

    def _targets(self, plans: dict, fr, dec, active):
        """Each active slot's move of this step from its plan or its new frontier decision:
        (goal f32 [B, 2], radius f32 [B], moving bool [B], stops {slot: StepPlan})."""
        B = self.B
        chosen = np.asarray(dec.chosen)
        none = np.asarray(dec.none_selectable)
        target_xy = np.asarray(fr.target_xy)
        centroid = np.asarray(fr.centroid)
        goal = np.zeros((B, 2), np.float32)
        radius = np.zeros(B, np.float32)
        moving = np.zeros(B, bool)
        stops: dict[int, StepPlan] = {}
        dec_np = jax.tree_util.tree_map(np.asarray, dec) if self.settings.record_decisions else None
        for b in active:
            slot, p = self.slots[b], plans[b]
            slot.account.on_plan(p.stop, p.target is not None and slot.agent.phase == APPROACH_POINT)
            if p.stop:
                stops[b] = p
            elif p.target is not None:
                goal[b], radius[b], moving[b] = p.target, p.radius, True
            elif p.follow is not None:
                goal[b], moving[b] = p.follow, True
                if slot.decisions and slot.agent.pending:
                    slot.decisions[-1]["steps"] += 1
            elif not none[b]:
                goal[b], moving[b] = target_xy[b, chosen[b]], True
                slot.agent.begin_decision(centroid[b, chosen[b]], target_xy[b, chosen[b]])
                slot.decision_m = 0.0
                rec = self._decision_record(dec_np, b, slot.agent.subtask) if dec_np is not None \
                    else {"subtask": slot.agent.subtask}
                slot.decisions.append({**rec, "steps": 1})
            else:
                stops[b] = StepPlan(stop=True)  # nothing left to explore
        return goal, radius, moving, stops

    def _after_move(self, plans: dict, moves, pose, walked_now, remaining, active) -> None:
        """Paths, trajectories, step counts and budget stops after navigate."""
        _, _, moving, stops = moves
        st = self.state
        self.state = SlotsState(pose, st.scene, st.maps, st.status, st.history, st.objects,
                                st.snapshots, st.params)
        pose_np, walked_np, rem_np = np.asarray(pose), np.asarray(walked_now), np.asarray(remaining)
        for b in active:
            slot = self.slots[b]
            slot.walked_last = float(walked_np[b])
            slot.path_m += float(walked_np[b])
            slot.decision_m += float(walked_np[b]) if slot.agent.pending else 0.0
            slot.remaining = float(rem_np[b]) if moving[b] else math.inf
            if walked_np[b] > 0:
                slot.trajectory.append([_r(float(pose_np[b, 0]), 3), _r(float(pose_np[b, 1]), 3)])
            slot.t += int(plans[b].observed)
            if b not in stops and slot.t >= self._budget(slot):
                stops[b] = StepPlan(stop=True)

    def _blind_plan(self, b: int) -> StepPlan:
        """A step without VLM input (r = h = 0, ℓ unknown): the device still decides by κ,
        rejection and the history penalty; an open decision closes without evidence."""
        M = self.sim.map.max_frontiers
        a = self.slots[b].agent
        decisive = a.close_decision() if a.pending else None
        return StepPlan(decisive=decisive, r=np.zeros(M, np.float32), h=np.zeros(M, np.float32),
                        place=np.full(M, -1, np.int32))

    def _navigate(self, goal: np.ndarray, radius: np.ndarray, moving: np.ndarray):
        """device.navigate with the fields of unchanged targets reused: only slots whose
        target changed get a new field (gathered into a power-of-two batch, so a run compiles
        at most log2(B) + 1 sizes). goal f32 [B, 2], radius f32 [B], moving bool [B]."""
        st, cell_m = self.state, self.sim.map.voxel_m
        key = np.concatenate([goal, radius[:, None], np.asarray(st.scene)[:, None]], 1)
        rows = np.flatnonzero(moving & ~np.all(key == self._nav_key, 1))
        if len(rows):
            n = 1 << int(math.ceil(math.log2(len(rows))))
            idx = np.concatenate([rows, np.full(n - len(rows), rows[0])]).astype(np.int32)
            new = device.target_fields(self.bank.reachable,
                                       *device.slot_rows(idx, st.scene, st.maps.origin, st.pose),
                                       goal[idx], radius[idx], cell_m=cell_m)
            self._nav_fields = device.put_rows(self._nav_fields, idx, new)
            self._nav_key[rows] = key[rows]
        return device.walk_fields(self._nav_fields, st.maps.origin[:, :2], st.pose, moving,
                                  cell_m=cell_m,
                                  step_length_m=self.sim.step_length_m)

    @staticmethod
    def _close_decision(slot: _Slot, xy, evidence: bool | None) -> None:
        """H_t's end of the slot's last frontier decision (Eq. 25) and its Eq. 17 feedback."""
        if slot.decisions and "end_pos" not in slot.decisions[-1]:
            slot.decisions[-1]["end_pos"] = [_r(float(xy[0]), 3), _r(float(xy[1]), 3)]
            slot.decisions[-1]["evidence"] = evidence

    def _decision_record(self, d, b: int, subtask: int) -> dict:
        v = np.flatnonzero(d.valid[b])
        return {"subtask": subtask, "step": int(d.step[b]), "pos": _r(d.agent_pos[b], 3),
                "chosen": int(d.chosen[b]), "chosen_key": int(d.chosen_key[b]),
                "frontiers": v.tolist(), "key": d.key[b][v].tolist(), "r": _r(d.r[b][v], 4),
                "h": _r(d.h[b][v], 4), "r_tilde": _r(d.r_tilde[b][v], 4),
                "kappa": _r(d.kappa[b][v], 4), "z": d.z[b][v].tolist(),
                "place": d.place[b][v].tolist(), "rejected": d.rejected[b][v].tolist(),
                "u": _r(d.u[b][v], 4), "u_base": _r(d.u_base[b][v], 4),
                "p_prog": _r(d.p_prog[b][v], 4), "chi": _r(float(d.chi[b]), 4),
                "prog_active": bool(d.prog_active[b]), "path_m": _r(float(d.path_m[b]), 3)}

    # ------------------------------------------------------------------ finishing

    def _finish(self, stops: dict[int, StepPlan], views: dict[int, SlotView]) -> None:
        if not stops:
            return
        eqa = {b: p for b, p in stops.items() if self.slots[b].job.answer_oriented}
        # Answers for questions stopped without one, then the LLM-Match judge.
        need = {b: self.slots[b].agent.final_answer(views[b]) for b, p in eqa.items() if not p.answer}
        answers = {b: p.answer for b, p in eqa.items()}
        answers.update(self._run_rounds(need, fallback=lambda b: ""))
        scores = self._run_rounds({b: self.slots[b].agent.judge(answers[b]) for b in eqa},
                                  fallback=lambda b: 1)
        freed, subtask_reset, next_subtask = [], np.zeros(self.B, bool), []
        pose = np.asarray(self.state.pose)
        for b in sorted(stops):
            slot = self.slots[b]
            if slot.agent.pending:  # the (sub)task ended while a decision was being executed
                self._close_decision(slot, pose[b], None)
            if slot.job.answer_oriented:
                self._record(slot, {"prediction": answers[b], "llm_score": scores[b]})
                freed.append(b)
                continue
            slot.agent.outcomes.append(self._subtask_outcome(slot, b))
            if slot.agent.subtask + 1 < len(slot.job.goals):
                # GOAT: the next subtask starts where this one stopped; memories persist,
                # R_t and H_t belong to the old goal and are cleared.
                slot.agent.next_subtask()
                xy = pose[b, :2]
                slot.t, slot.path_m, slot.remaining, slot.decision_m = 0, 0.0, math.inf, 0.0
                slot.start_xy = [float(xy[0]), float(xy[1])]
                slot.sub_from = len(slot.trajectory) - 1  # its last position: this start
                subtask_reset[b] = True
                next_subtask.append(b)
            else:
                self._record(slot, {})
                freed.append(b)
        self._start_subtasks(next_subtask)
        if subtask_reset.any():
            status, history = reset_slots(self.state.status, self.state.history,
                                          jnp.asarray(subtask_reset))
            st = self.state
            self.state = SlotsState(st.pose, st.scene, st.maps, status, history, st.objects,
                                    st.snapshots, st.params)
        for b in freed:
            self.slots[b] = None
        if freed:
            self._fill(freed)

    def _budget(self, slot: _Slot) -> int:
        """Decision steps of the slot's (sub)task."""
        return self.settings.budget_eqa if slot.job.answer_oriented else self.settings.budget_goal

    def _stop_reason(self, slot: _Slot) -> str:
        if slot.agent.phase == DONE:
            return "commit"
        return "budget" if slot.t >= self._budget(slot) else "no_frontier"

    def _subtask_outcome(self, slot: _Slot, b: int) -> dict:
        """Success by the paper's rule (``success``, ``spl``) and by the benchmark's own
        (``success_official``, ``spl_official``): both only where the agent stopped, never
        at the budget's end (acejax.eval.metrics)."""
        xy = np.asarray(self.state.pose)[b, :2]
        d = self._field_at(slot, xy)
        stop = self._stop_reason(slot)
        paper = SuccessRule("paper", self.sim.success_distance_m, PAPER_RULE.inclusive)
        ok = {k: bool(success(d, stop != "budget", rule)[()])
              for k, rule in (("", paper), ("_official", OFFICIAL_RULES[slot.job.task]))}
        g = slot.job.goals[slot.agent.subtask]
        shortest = slot.shortest_m
        eff = float(path_efficiency(slot.path_m, shortest)) if shortest is not None else 0.0
        # the nearest the agent came to a goal view point during the subtask (§VI-A.2's
        # "passes near the target"; every position it stood on, its stop included)
        closest = min([d] + [self._field_at(slot, p) for p in slot.trajectory[slot.sub_from:]])
        return {"category": g.category, "goal_type": g.goal_type, "success": ok[""],
                "spl": _r(ok[""] * eff), "success_official": ok["_official"],
                "spl_official": _r(ok["_official"] * eff), "distance_m": _r(d, 3),
                "closest_m": _r(closest, 3),
                "path_m": _r(slot.path_m, 3), "shortest_m": _r(shortest, 3), "steps": slot.t,
                "stop": stop, "funnel": slot.account.take_funnel()}

    def _record(self, slot: _Slot, extra: dict) -> None:
        job = slot.job
        rec = {"job_id": job.job_id, "config": job.config_name, "config_index": job.config_index,
               "task": job.task, "episode_id": job.episode_id, "scene": job.scene,
               "trajectory": slot.trajectory, "decisions": slot.decisions,
               **slot.account.record_fields()}
        if job.answer_oriented:
            q = job.question
            score = int(extra["llm_score"])
            eff = float(path_efficiency(slot.path_m, slot.shortest_m)) if slot.shortest_m is not None else 0.0
            rec.update({"question": q.question, "category": q.category, "answer_key": q.answer,
                        "prediction": extra["prediction"], "llm_score": score,
                        "llm_match": _r(float(llm_match(score))),
                        "llm_match_spl": _r(float(llm_match(score)) * eff),
                        "path_m": _r(slot.path_m, 3), "shortest_m": _r(slot.shortest_m, 3),
                        "steps": slot.t, "stop": self._stop_reason(slot),
                        "funnel": slot.account.take_funnel()})
        else:
            subs = slot.agent.outcomes
            rec.update({"subtasks": subs,
                        "sr": _r(float(np.mean([s["success"] for s in subs]))),
                        "spl": _r(float(np.mean([s["spl"] for s in subs]))),
                        "sr_official": _r(float(np.mean([s["success_official"] for s in subs]))),
                        "spl_official": _r(float(np.mean([s["spl_official"] for s in subs]))),
                        "steps": int(sum(s["steps"] for s in subs))})
        self._writer.append(rec)
        self.done_ids.add(job.job_id)
        self._finished += 1

    # ------------------------------------------------------------------ run

    def _host_state(self) -> dict:
        return {"cursor": self.cursor, "global_step": self.global_step,
                "slots": [s.to_json() if s else None for s in self.slots],
                "paid_offset": self._paid.offset()}

    def _restore(self, ck: Checkpoints) -> None:
        like = self.state
        dev, host = ck.restore(like)
        self.state = self.shard.place(dev)
        self.cursor, self.global_step = host["cursor"], host["global_step"]
        self._paid.replay_from(host.get("paid_offset", self._paid.offset()))
        freed, shortest = [], {}
        for b, d in enumerate(host["slots"]):
            if d is None or d["job"] in self.done_ids:
                self.slots[b] = None  # finished after the checkpoint: recorded already
                freed.append(b)
                continue
            job = self.jobs[d["job"]]
            agent = SlotAgent.from_json(d["agent"], job, self.configs[job.config_index],
                                        self.sim.camera)
            slot = _Slot(job, agent, t=d["t"], path_m=d["path_m"], walked_last=d["walked_last"],
                         decision_m=d["decision_m"],
                         remaining=math.inf if d["remaining"] is None else d["remaining"],
                         start_xy=d["start_xy"], trajectory=d["trajectory"],
                         sub_from=d.get("sub_from", 0), decisions=d["decisions"],
                         account=JobAccount.from_json(d["account"]))
            self.slots[b] = slot
            shortest[b] = d["shortest_m"]
        self._start_subtasks(list(shortest))
        for b, d in shortest.items():  # L* as the subtask began, not from the resumed pose
            self.slots[b].shortest_m = d
        if freed:
            self._fill(freed)

    def run(self, resume: bool = False) -> list[dict]:
        """Run every job not yet in ``episodes.jsonl``; returns all records."""
        path = self.out / "episodes.jsonl"
        if not resume and path.exists() and path.stat().st_size > 0:
            raise FileExistsError(f"{path} exists: pass resume=True (--resume) to continue it, "
                                  "or choose another output folder")
        self.done_ids = {r["job_id"] for r in read_run_records(path, self.jobs)}
        self._finished = len(self.done_ids)
        ck = Checkpoints(self.out / "checkpoints")
        self._writer = RecordWriter(path)
        self._paid = PaidLog(self.out / "paid.jsonl", fresh=not resume)
        bar = RunProgress(len(self.jobs), self._finished, self.queue.totals) \
            if self.settings.progress else None
        try:
            if resume and ck.latest_step() is not None:
                self._restore(ck)
            else:
                if resume:  # killed before its first checkpoint: every paid request is replayed
                    self._paid.replay_from(0)
                self._fill(list(range(self.capacity)))
            while any(s is not None for s in self.slots):
                self.step()
                if bar is not None:
                    bar.update(self._finished, self.global_step)
                if self.settings.checkpoint_every and self.global_step % self.settings.checkpoint_every == 0:
                    with self.clock.phase("host"):
                        ck.save(self.global_step, self.state, self._host_state())
        finally:
            if bar is not None:
                bar.close()
            self._writer.close()
            self._paid.close()
            ck.close()
        return read_run_records(path, self.jobs)
