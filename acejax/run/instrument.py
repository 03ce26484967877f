"""An Evaluator whose records also carry what cost attribution and the behaviour analyses need.

:class:`InstrumentedEvaluator` runs exactly the loop of :class:`acejax.run.driver.Evaluator`
(same slots, requests, decisions and results) and adds fields to each record:

per episode
    ``vlm_sources``  {kind: {"sent", "cache_hits", "deduped"}}: how this episode's requests were
                     answered. A request identical to one asked earlier in the run (cache) or in
                     the same step by a slot listed before it (dedupe) is *saved*; the first
                     asker pays. Fallbacks count as sent (they were sent and failed).
    ``vlm_tokens``   [input, output] tokens of the requests this episode paid for.
per answer (EQA record) or goal subtask (``subtasks[i]``)
    ``stop``         "commit" (the agent stopped on its own evidence), "budget" (the step
                     budget ran out) or "no_frontier" (nothing left to explore).
    ``funnel``       evidence-probing counters (see ``FUNNEL_KEYS``): for goals the EVP funnel
                     of §VI-A.2 (recall attempts → positive proposals → navigation cues →
                     close-range verified → terminal) and the object path; for questions the
                     region funnel (screens → proposed cells → Crop⁺ checks → passed).
per frontier decision (``decisions[i]``)
    ``end_pos``      p_e (m): where the agent stood when the decision was closed (H_t's end,
                     Eq. 25), i.e. after executing it.
    ``evidence``     the Eq. 17 feedback as the agent saw it: the observation right after the
                     move produced candidate evidence (probing proposed a region or point, or
                     the agent approached / committed). None when the episode ended first.

The hooks are the driver's own methods (``_run_rounds``, ``_subtask_outcome``, ``_record``,
``_host_state``, ``_restore``), extended, never replaced; per-job counters travel in the
checkpoint's host state, so a resumed run attributes every request exactly once.
"""

from __future__ import annotations

import numpy as np

from acejax.run.agent import APPROACH_POINT, DONE, SlotAgent, StepPlan
from acejax.run.driver import Evaluator

GOAL_FUNNEL = ("recall", "positive", "cues", "verify", "verified", "terminal",
               "object_select", "object_chosen", "object_verify", "object_confirmed",
               "object_terminal")
ANSWER_FUNNEL = ("screens", "cells", "crop_checks", "crops_passed")
FUNNEL_KEYS = {"eqa": ANSWER_FUNNEL, "ovon": GOAL_FUNNEL, "goat": GOAL_FUNNEL}
SOURCES = ("sent", "cache_hits", "deduped")


def _source(resp) -> str:
    if resp.deduped:
        return "deduped"
    return "cache_hits" if resp.source == "cache" else "sent"


class _ExtendingWriter:
    """Passes records to ``writer`` with ``extra`` fields added (same single durable line)."""

    def __init__(self, writer, extra: dict):
        self.writer, self.extra = writer, extra

    def append(self, record: dict) -> None:
        self.writer.append({**record, **self.extra})


class InstrumentedEvaluator(Evaluator):
    """:class:`Evaluator` with the extra record fields of the module docstring."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._inst: dict[str, dict] = {}

    # ------------------------------------------------------------------ per-job counters

    def _job_state(self, job) -> dict:
        st = self._inst.get(job.job_id)
        if st is None:
            st = {"sources": {}, "tokens": [0, 0], "funnel": self._fresh_funnel(job.task)}
            self._inst[job.job_id] = st
        return st

    @staticmethod
    def _fresh_funnel(task: str) -> dict:
        return {k: 0 for k in FUNNEL_KEYS[task]}

    def _count(self, st: dict, resps, seen: dict) -> None:
        f = st["funnel"]
        for resp in resps:
            src = st["sources"].setdefault(resp.kind, {s: 0 for s in SOURCES})
            src[_source(resp)] += 1
            st["tokens"][0] += int(resp.tokens_in)
            st["tokens"][1] += int(resp.tokens_out)
            v, kind = resp.value, resp.kind
            seen[kind] = seen.get(kind, 0) + 1
            if kind in ("visual_point", "bbox_localize"):
                f["recall"] += 1
                f["positive"] += SlotAgent._proposal_uv(v) is not None
            elif kind == "point_verify":
                f["verify"] += 1
                f["verified"] += bool(v.get("verified"))
                seen["point_verified"] = bool(v.get("verified"))
            elif kind == "object_select":
                f["object_select"] += 1
                f["object_chosen"] += int(v.get("choice", -1)) >= 0
            elif kind == "object_verify":
                f["object_verify"] += 1
                f["object_confirmed"] += v.get("decision") == "confirm"
                seen["object_confirmed"] = v.get("decision") == "confirm"
            elif kind == "region_screen":
                f["screens"] += 1
                f["cells"] += len(v.get("cells") or ())
            elif kind == "crop_verify":
                f["crop_checks"] += 1
                f["crops_passed"] += bool(v.get("sufficient") and v.get("answer"))

    def _tap(self, b: int, gen):
        """Forwards ``gen``'s request rounds unchanged, counting each response for slot ``b``;
        a StepPlan it returns closes the slot's pending decision (Eq. 17 feedback)."""
        slot = self.slots[b]
        st = self._job_state(slot.job)
        pending = slot.agent.pending
        seen: dict = {}
        try:
            asks = gen.send(None)
            while True:
                resps = yield asks
                self._count(st, resps, seen)
                asks = gen.send(resps)
        except StopIteration as stop:
            value = stop.value
        if isinstance(value, StepPlan):
            self._on_plan(slot, st, value, pending, seen)
        return value

    def _on_plan(self, slot, st: dict, plan: StepPlan, pending: bool, seen: dict) -> None:
        f = st["funnel"]
        if not slot.job.answer_oriented:
            if plan.target is not None and slot.agent.phase == APPROACH_POINT and (
                    seen.get("visual_point") or seen.get("bbox_localize")):
                f["cues"] += 1  # this step's proposal became the approach target
            if plan.stop and seen.get("point_verified"):
                f["terminal"] += 1
            if plan.stop and seen.get("object_confirmed"):
                f["object_terminal"] += 1
        if pending and slot.decisions and "evidence" not in slot.decisions[-1]:
            slot.decisions[-1]["evidence"] = bool(plan.stop or plan.target is not None
                                                  or plan.decisive)

    def _run_rounds(self, gens: dict) -> dict:
        return super()._run_rounds({b: self._tap(b, g) for b, g in gens.items()})

    # ------------------------------------------------------------------ closing decisions

    def step(self) -> None:
        pose = np.asarray(self.state.pose)
        for b, slot in enumerate(self.slots):
            if slot is not None and slot.agent.pending and slot.decisions:
                self._close_decision(slot, pose[b])
        super().step()

    @staticmethod
    def _close_decision(slot, xy) -> None:
        d = slot.decisions[-1]
        if "end_pos" not in d:
            d["end_pos"] = [round(float(xy[0]), 3), round(float(xy[1]), 3)]

    def _stop_reason(self, slot) -> str:
        if slot.agent.phase == DONE:
            return "commit"
        budget = self.settings.budget_eqa if slot.job.answer_oriented else self.settings.budget_goal
        return "budget" if slot.t >= budget else "no_frontier"

    def _slot_index(self, slot) -> int:
        return next(b for b, s in enumerate(self.slots) if s is slot)

    def _subtask_outcome(self, slot, b: int) -> dict:
        out = super()._subtask_outcome(slot, b)
        if slot.agent.pending and slot.decisions:
            self._close_decision(slot, np.asarray(self.state.pose)[b])
        st = self._job_state(slot.job)
        out["stop"] = self._stop_reason(slot)
        out["funnel"] = st["funnel"]
        st["funnel"] = self._fresh_funnel(slot.job.task)
        return out

    def _record(self, slot, extra: dict) -> None:
        st = self._job_state(slot.job)
        fields = {"vlm_sources": {k: st["sources"][k] for k in sorted(st["sources"])},
                  "vlm_tokens": list(st["tokens"])}
        if slot.job.answer_oriented:
            if slot.agent.pending and slot.decisions:
                self._close_decision(slot, np.asarray(self.state.pose)[self._slot_index(slot)])
            fields["stop"] = self._stop_reason(slot)
            fields["funnel"] = st["funnel"]
        writer = self._writer
        self._writer = _ExtendingWriter(writer, fields)
        try:
            super()._record(slot, extra)
        finally:
            self._writer = writer
        self._inst.pop(slot.job.job_id, None)

    # ------------------------------------------------------------------ checkpoints

    def _host_state(self) -> dict:
        host = super()._host_state()
        running = {s.job.job_id for s in self.slots if s is not None}
        host["instrument"] = {j: st for j, st in self._inst.items() if j in running}
        return host

    def _restore(self, ck) -> None:
        _, host = ck.restore(self.state)
        self._inst = {j: st for j, st in host.get("instrument", {}).items()
                      if j not in self.done_ids}
        super()._restore(ck)


def record_tokens(record: dict) -> tuple[int, int]:
    """(input, output) tokens an instrumented record paid for; (0, 0) without the field."""
    t = record.get("vlm_tokens") or (0, 0)
    return int(t[0]), int(t[1])


def record_sources(record: dict) -> dict[str, int] | None:
    """{"requests", "sent", "cache_hits", "deduped"} summed over kinds, or None for a record
    of a plain (uninstrumented) run."""
    src = record.get("vlm_sources")
    if src is None:
        return None
    out = {s: int(sum(v.get(s, 0) for v in src.values())) for s in SOURCES}
    out["requests"] = out["sent"] + out["cache_hits"] + out["deduped"]
    return out
