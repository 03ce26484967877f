"""The host half of one slot's decision step (paper Algorithm 1): evidence probing and frontier
scoring through VLM requests.

Each step the driver hands every running slot a :class:`SlotView` (numpy copies of what the
device computed: views, frontiers, memories) and runs the slot's :meth:`SlotAgent.think`
generator: it yields lists of typed VLM requests and receives their responses, so all slots'
requests of one round go to the queue together. It returns a :class:`StepPlan`: stop (with an
answer), approach a located target, or explore a frontier chosen on the device from the r, h
and ℓ it gathered.

Probing per configuration (ACEConfig switches; paper §IV-A and §V-E):

- answer-oriented, DP: region screening of every snapshot (Eq. 7) → Crop⁺ verification of
  each proposed cell (Eq. 8) → arbitration when several crops pass; "DP w/o verify" answers
  from the screened crops directly;
- goal-oriented, DP (EVPLV): object-snapshot selection (Eq. 9) → approach → close-range
  verification (Eq. 10: confirm / switch / reject); when no object is selected, evidential
  visual points (Eq. 11-13; bbox localisation for "ACE w. bbox") → approach → point
  verification (Eq. 14); "EVPLV w/o verify" stops on arrival instead of verifying;
- goal-oriented, no DP ("w/o EVPLV"): the object-level probing and its verification as above,
  without visual points (§VI-A.2: without EVPLV a target the detector missed cannot be
  established as verified object evidence);
- answer-oriented without DP, and Baseline-2 on both task types: a sufficiency check over the
  snapshots (goal tasks then approach the nearest detected object of the goal category and stop
  on arrival); Baseline-1: one holistic choice among snapshots and frontiers.

Eq. 17's feedback (did the executed frontier reveal decisive evidence, §IV-B): stopping on, or
approaching, evidence; for questions with DP also screened cells on a snapshot new at a step of
the decision, or crops that passed verification; for questions without region screening (no DP,
the baselines) the decision's new snapshots screened once when it closes
(:meth:`SlotAgent._screen_feedback`); for goals the auxiliary frontier-evidence request.

The controls (``ACEConfig.control``) bypass probing: ``blind`` stops at once without looking
(zero steps; a question is answered by the normal final-answer request with no image);
``oracle`` walks to the nearest goal view point that the driver hands it
(:class:`acejax.run.oracle.OracleHint`) and stops there (a question: the final answer from
the evidence views of the hint).

A frontier decision is executed until it is done (Algorithm 1 line 23: the frontier-guided
action): the agent keeps walking to the chosen frontier's navigable target while that frontier
persists (a frontier of the new map lies within ``COMMIT_MATCH_M`` of its centroid), and decides
again once it arrives, cannot move, the frontier is revealed away, or probing finds evidence.
Centroid and target stay those of the decision: re-targeting to the updated frontier each step
lets the target jump across a wall and the agent chase it around the house. Only then is the
decision closed with its Eq. 17 feedback (evidence seen at any step of it) and H_t's end
position (Eq. 25). ``ACEConfig.commit_frontier = False`` decides at every step instead.

Agent state between steps is plain data (:meth:`to_json` / :meth:`from_json`) so a run can be
checkpointed between any two steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import jax
import numpy as np

from acejax.config import ACEConfig, CameraConfig, PLACE_TYPES
from acejax.perception.images import ImageRef
from acejax.perception.kinds import (AnswerArbitrationRequest, BBoxRequest, CropVerifyRequest,
                                     FinalAnswerRequest, FrontierEvidenceRequest,
                                     HiddenSpaceRequest, HolisticChoiceRequest, LLMMatchRequest,
                                     ObjectCandidate, ObjectSelectRequest, ObjectVerifyRequest,
                                     PlaceTypeRequest, PointVerifyRequest, RegionScreenRequest,
                                     SufficiencyRequest, Task, TaskCueRequest, VisualPointRequest)
from acejax.perception.regions import cell_point_to_image
from acejax.perception.render_keys import RenderKey
from acejax.render.camera import backproject, project
from acejax.run.jobs import Job

EXPLORE, APPROACH_OBJECT, APPROACH_POINT, DONE = "explore", "approach_object", "approach_point", "done"
ORACLE_WALK = "oracle_walk"  # the oracle control on its way to the nearest goal view point
MAX_OBJECT_CANDIDATES = 16
APPROACH_RADIUS_M = 0.8  # stop this close to a located target (success needs ≤ 1.0 m)
VERIFY_FAN_DEG = 45.0  # close-range views: facing the target and ± this
COMMIT_MATCH_M = 1.0  # the executed frontier persists while one of the new map is this close
ARRIVED_M = 1e-3  # geodesic metres left at which a target counts as reached
# One compiled program: called eagerly, project dispatched a dozen small ops per object crop
# (several ms each, thousands a run); same bits as the eager call.
_project = jax.jit(project)


@dataclass
class SlotView:
    """What the host sees of one slot after the device's observe step (numpy, one slot).

    step: decision step t of the current (sub)task; pose [3] (x, y, yaw).
    view_keys: the V panorama views as render keys; depth [V, H, W], K [3, 3], T_c2w [V, 4, 4].
    frontier_*: [M] rows: valid mask, centroid [M, 2] (m); need_place [M]: keys new to R_t
    (ℓ needed).
    snapshots: (render key, object rows it represents) per valid snapshot, oldest first;
    new_snapshot [n]: the snapshot's view was taken at this step.
    objects: valid [L], label names [L] (None where invalid), position [L, 3], confidence [L].
    detected: categories detected in this step's views.
    remaining_m: geodesic metres left to the last navigation target (inf: none/unreachable).
    walked_m: metres the last navigation moved.
    """

    step: int
    pose: np.ndarray
    view_keys: list
    depth: np.ndarray
    K: np.ndarray
    T_c2w: np.ndarray
    frontier_valid: np.ndarray
    frontier_centroid: np.ndarray
    need_place: np.ndarray
    snapshots: list
    new_snapshot: list
    object_valid: np.ndarray
    object_label: list
    object_position: np.ndarray
    object_confidence: np.ndarray
    detected: list
    remaining_m: float
    walked_m: float


@dataclass
class StepPlan:
    """The slot's decision for this step.

    stop: end the (sub)task here (answer: the EQA answer).
    target: (x, y) to approach instead of exploring (None: explore a frontier).
    follow: (x, y) of the executed frontier decision, which goes on this step (no new one).
    radius: stop within this many metres of ``target``.
    decisive: the Eq. 17 feedback of the frontier decision that closes at this step; None while
        it goes on or when none pends.
    r, h, place: frontier inputs [M] for the device's decision (place: PLACE_TYPES index, -1).
    external_choice: Baseline-1's frontier pick (-1 none).
    observed: False when the plan was made without this step's observation (the blind
        control), so the step does not count.
    """

    stop: bool = False
    answer: str = ""
    target: tuple[float, float] | None = None
    radius: float = APPROACH_RADIUS_M
    follow: tuple[float, float] | None = None
    decisive: bool | None = None
    r: np.ndarray | None = None
    h: np.ndarray | None = None
    place: np.ndarray | None = None
    external_choice: int = -1
    observed: bool = True


def proposal_uv(value: dict) -> tuple[float, float] | None:
    """Normalised image point (u, v) of a visual-point or bbox reply (Eq. 11-12), or None
    when it proposes nothing."""
    if "bbox" in value:
        if not value["found"] or value.get("bbox") is None:
            return None
        x0, y0, x1, y1 = value["bbox"]
        return ((x0 + x1) / 2.0, (y0 + y1) / 2.0)
    if not value["found"] or value.get("cell") is None or value.get("point") is None:
        return None
    u, v = cell_point_to_image(value["cell"], value["point"][0], value["point"][1])
    return (float(u), float(v))


def _goal_task(goal, scene: str, camera: CameraConfig) -> Task:
    structured = {"category": goal.category, "goal_type": goal.goal_type}
    if goal.goal_type == "description":
        return Task("description", goal.description, structured=structured)
    if goal.goal_type == "image" and goal.image_pose is not None:
        (x, y, z), yaw = goal.image_pose
        key = RenderKey(scene, x, y, z, math.degrees(yaw), 0.0, goal.image_hfov or 90.0,
                        camera.source_size, camera.source_size)
        return Task("image", "", image=ImageRef(render_key=key.encode()), structured=structured)
    return Task("object", goal.category, structured=structured)


def _question_task(job: Job) -> Task:
    s = dict(job.question.structured) if job.question.structured else None
    if s is not None:  # the simulated VLM reads the descriptor, never the answer key
        s = {k: v for k, v in s.items() if k not in ("answer", "evidence_instance_ids",
                                                     "anchor_instance_ids")}
    return Task("question", job.question.question, structured=s)


class SlotAgent:
    """One running job's host state and per-step logic."""

    def __init__(self, job: Job, config: ACEConfig, camera: CameraConfig):
        self.job, self.config, self.camera = job, config, camera
        self.subtask = 0
        self.phase = EXPLORE
        self.target: list[float] | None = None  # approach target (x, y, z)
        self.locked: int | None = None  # object-memory row of a locked object
        self.proposal: dict | None = None  # visual point proposal (view key, image point)
        self.rejected: list[int] = []  # object rows rejected by verification
        self.pending = False  # a frontier decision is open (awaits its Eq. 17 feedback)
        self.commit: list[float] | None = None  # executed frontier: centroid x, y, target x, y
        self.evidence_seen = False  # decisive evidence at some step of the open decision
        self.fresh: list[str] = []  # snapshots new during the open decision (Eq. 17, no DP)
        self.oracle = None  # OracleHint of the current (sub)task (oracle control; the driver's)
        self.answer = ""
        self.stuck = 0
        self.outcomes: list[dict] = []  # finished subtasks (goal) or the answer (EQA)

    # ------------------------------------------------------------------ state

    def to_json(self) -> dict:
        return {"job": self.job.job_id, "subtask": self.subtask, "phase": self.phase,
                "target": self.target, "locked": self.locked, "proposal": self.proposal,
                "rejected": self.rejected, "pending": self.pending, "commit": self.commit,
                "evidence_seen": self.evidence_seen, "fresh": self.fresh, "answer": self.answer,
                "stuck": self.stuck, "outcomes": self.outcomes}

    @classmethod
    def from_json(cls, d: dict, job: Job, config: ACEConfig, camera: CameraConfig) -> "SlotAgent":
        a = cls(job, config, camera)
        for k in ("subtask", "phase", "target", "locked", "proposal", "rejected", "pending",
                  "commit", "evidence_seen", "fresh", "answer", "stuck", "outcomes"):
            setattr(a, k, d[k])
        return a

    # ------------------------------------------------------------------ decisions

    def begin_decision(self, centroid, target) -> None:
        """The device chose a frontier (centroid [2] and navigable target [2], m): the
        decision opens (c⋆ is set)."""
        self.pending, self.evidence_seen, self.fresh = True, False, []
        self.commit = ([float(centroid[0]), float(centroid[1]), float(target[0]), float(target[1])]
                       if self.config.commit_frontier else None)

    def close_decision(self) -> bool:
        """Eq. 17's feedback for the open decision, which closes now."""
        decisive = self.evidence_seen
        self.pending, self.commit, self.evidence_seen, self.fresh = False, None, False, []
        return decisive

    def next_subtask(self) -> None:
        """GOAT: the next goal starts where this one stopped; memories persist on the device,
        the probing state and the open decision belong to the old goal."""
        self.subtask += 1
        self.phase, self.target, self.locked, self.proposal, self.rejected = EXPLORE, None, None, None, []
        self.pending, self.commit, self.evidence_seen, self.fresh = False, None, False, []
        self.oracle = None

    def _follow(self, v: SlotView) -> tuple[float, float] | None:
        """The executed frontier's navigable target if its decision goes on, else None (it
        ends: arrived, could not move, or no frontier of the new map lies within
        COMMIT_MATCH_M of it — revealed, merged or split away)."""
        c, self.commit = self.commit, None
        if c is None or not self.pending or v.remaining_m <= ARRIVED_M or v.walked_m <= 0:
            return None
        valid = np.asarray(v.frontier_valid, bool)
        d = np.linalg.norm(v.frontier_centroid - np.asarray(c[:2], np.float32), axis=1)
        if not np.any(valid & (d <= COMMIT_MATCH_M)):
            return None
        self.commit = c
        return c[2], c[3]

    # ------------------------------------------------------------------ helpers

    @property
    def task(self) -> Task:
        if self.job.answer_oriented:
            return _question_task(self.job)
        return _goal_task(self.job.goals[self.subtask], self.job.scene, self.camera)

    @property
    def goal_category(self) -> str | None:
        return None if self.job.answer_oriented else self.job.goals[self.subtask].category

    def _key(self, xy, yaw) -> RenderKey:
        s = self.camera.source_size
        return RenderKey.from_pose(self.job.scene, xy, yaw, self.camera, width=s, height=s)

    def _image(self, key: RenderKey) -> ImageRef:
        return ImageRef(render_key=key.encode())

    def _snapshot_images(self, v: SlotView) -> list[ImageRef]:
        return [self._image(k) for k, _ in v.snapshots]

    def _view_images(self, v: SlotView) -> list[ImageRef]:
        return [self._image(k) for k in v.view_keys]

    def _frontier_keys(self, v: SlotView) -> list[tuple[int, RenderKey]]:
        out = []
        for i in np.flatnonzero(v.frontier_valid):
            d = v.frontier_centroid[i] - v.pose[:2]
            yaw = math.atan2(d[1], d[0]) if np.linalg.norm(d) > 1e-6 else float(v.pose[2])
            out.append((int(i), self._key(v.pose[:2], yaw)))
        return out

    def _facing_keys(self, v: SlotView, target_xy) -> list[RenderKey]:
        d = np.asarray(target_xy[:2]) - v.pose[:2]
        yaw = math.atan2(d[1], d[0]) if np.linalg.norm(d) > 1e-6 else float(v.pose[2])
        fan = math.radians(VERIFY_FAN_DEG)
        return [self._key(v.pose[:2], yaw + k * fan) for k in (0, -1, 1)]

    def _object_crop(self, key: RenderKey, position) -> ImageRef:
        """A crop of ``key``'s image around the projection of a 3-D object position."""
        K = np.asarray(key.K(key.height, key.width))
        u, v, z = (float(a) for a in _project(np.asarray(position, np.float32), K, key.T_c2w()))
        if z <= 0.05 or not (0 <= u < key.width and 0 <= v < key.height):
            return self._image(key)
        half = max(0.08, min(0.3, 0.6 / z))  # about 0.6 m of object, as a share of the image
        cx, cy = u / key.width, v / key.height
        box = (max(0.0, cx - half), max(0.0, cy - half), min(1.0, cx + half), min(1.0, cy + half))
        return self._image(key.crop_around(box, margin=0.0))

    def _snapshot_of_object(self, v: SlotView, row: int) -> int | None:
        for k, (_, rows) in enumerate(v.snapshots):
            if row in rows:
                return k
        return None

    def _offered_objects(self, v: SlotView) -> list[int]:
        """Rows of the objects a selection may offer: not rejected, shown in a snapshot, the
        ``MAX_OBJECT_CANDIDATES`` most confident first."""
        rows = [int(i) for i in np.flatnonzero(v.object_valid) if int(i) not in self.rejected
                and self._snapshot_of_object(v, int(i)) is not None]
        return sorted(rows, key=lambda i: -float(v.object_confidence[i]))[:MAX_OBJECT_CANDIDATES]

    def _candidate(self, v: SlotView, row: int) -> ObjectCandidate:
        k = self._snapshot_of_object(v, row)
        crop = None if k is None else self._object_crop(v.snapshots[k][0], v.object_position[row])
        return ObjectCandidate(v.object_label[row], snapshot=k, crop=crop)

    def _approach(self, target_xyz, phase: str) -> StepPlan:
        self.phase, self.target, self.stuck = phase, [float(t) for t in target_xyz], 0
        self.commit = None
        return StepPlan(target=(self.target[0], self.target[1]))

    def _stop(self, answer: str = "") -> StepPlan:
        self.phase, self.answer = DONE, answer
        return StepPlan(stop=True, answer=answer)

    def _matching_object(self, v: SlotView) -> int | None:
        """The nearest detected object labelled with the goal category (baselines)."""
        rows = [i for i in np.flatnonzero(v.object_valid)
                if v.object_label[i] == self.goal_category and int(i) not in self.rejected]
        if not rows:
            return None
        d = [np.linalg.norm(v.object_position[i][:2] - v.pose[:2]) for i in rows]
        return int(rows[int(np.argmin(d))])

    # ------------------------------------------------------------------ the step

    def think(self, v: SlotView):
        """Generator: yields lists of requests, receives their responses, returns StepPlan."""
        cfg = self.config
        if cfg.control != "none":
            return self._control_step(v)
        follow = self._follow(v)
        if self.phase in (APPROACH_OBJECT, APPROACH_POINT):
            plan = yield from self._approach_step(v)
            if plan is not None:
                return plan
        if self.job.answer_oriented:
            plan, decisive = yield from self._probe_answer(v, closing=follow is None)
        else:
            plan, decisive = yield from self._probe_goal(v, closing=follow is None)
        self.evidence_seen |= bool(decisive)
        if plan is not None and (plan.stop or plan.target is not None):
            # Eq. 17: the executed frontier led to evidence worth stopping for or approaching.
            plan.decisive = self.close_decision() if self.pending else None
            return plan
        if follow is not None:
            return StepPlan(follow=follow)
        external = plan.external_choice if plan is not None else -1
        r, h, place = yield from self._score_frontiers(v, cfg.baseline != "holistic")
        return StepPlan(decisive=self.close_decision() if self.pending else None, r=r, h=h,
                        place=place, external_choice=external)

    # controls ----------------------------------------------------------------

    def _control_step(self, v: SlotView) -> StepPlan:
        """``blind``: stop where it starts, without looking. ``oracle``: walk to the hint's
        goal view point (exactly: radius 0) and stop on arrival, when it cannot move on, or at
        once when no view point is reachable."""
        if self.config.control == "blind":
            plan = self._stop()
            plan.observed = False
            return plan
        target = None if self.oracle is None else self.oracle.target
        if target is None:
            return self._stop()
        if self.phase == ORACLE_WALK and (v.remaining_m <= ARRIVED_M or v.walked_m <= 0):
            return self._stop()
        if np.linalg.norm(np.asarray(v.pose[:2], np.float64) - target) <= ARRIVED_M:
            return self._stop()  # it starts on the view point
        self.phase, self.target = ORACLE_WALK, [float(target[0]), float(target[1])]
        return StepPlan(target=(self.target[0], self.target[1]), radius=0.0)

    # answer-oriented (EQA) -------------------------------------------------

    def _probe_answer(self, v: SlotView, closing: bool):
        """Answer probing; ``closing``: the open decision ends at this step (Eq. 17)."""
        cfg, task = self.config, self.task
        snaps = self._snapshot_images(v) or self._view_images(v)
        if self.pending and (cfg.baseline != "ace" or not cfg.dp):  # for _screen_feedback
            self.fresh += [k.encode() for (k, _), new in zip(v.snapshots, v.new_snapshot) if new]
        if cfg.baseline == "holistic":
            fronts = [self._image(k) for _, k in self._frontier_keys(v)]
            (resp,) = yield [HolisticChoiceRequest(task, snapshots=tuple(snaps), frontiers=tuple(fronts))]
            if resp.value["choice"] == "snapshot":
                return self._stop(resp.value.get("answer") or ""), True
            idx = [i for i, _ in self._frontier_keys(v)]
            k = resp.value["index"]
            return (StepPlan(external_choice=idx[k] if 0 <= k < len(idx) else -1),
                    (yield from self._screen_feedback(closing)))
        if cfg.baseline == "separated" or not cfg.dp:
            (resp,) = yield [SufficiencyRequest(task, views=tuple(snaps))]
            if resp.value["sufficient"]:
                answer = resp.value.get("answer") or ""
                if not answer:
                    (fa,) = yield [FinalAnswerRequest(task, views=tuple(snaps))]
                    answer = fa.value["answer"]
                return self._stop(answer), True
            return None, (yield from self._screen_feedback(closing))
        # DP: Eq. 7 region screening over S_t.
        keys = [k for k, _ in v.snapshots] or list(v.view_keys)
        new = v.new_snapshot if v.snapshots else [True] * len(keys)
        screens = yield [RegionScreenRequest(task, snapshot=self._image(k)) for k in keys]
        proposals = [(keys[s], c) for s, resp in enumerate(screens) for c in resp.value["cells"]]
        decisive = any(new[s] and resp.value["cells"] for s, resp in enumerate(screens))
        if not proposals:
            return None, decisive
        crops = [self._image(k.crop_plus(c)) for k, c in proposals]
        if not cfg.dp_verify:  # "DP w/o verify": localization alone commits
            (fa,) = yield [FinalAnswerRequest(task, views=tuple(crops[:3]))]
            return self._stop(fa.value["answer"]), True
        # Eq. 8: Crop⁺ verification.
        checks = yield [CropVerifyRequest(task, crop=c) for c in crops]
        verified = [(crops[i], r.value["answer"]) for i, r in enumerate(checks)
                    if r.value["sufficient"] and r.value.get("answer")]
        if not verified:
            return None, decisive
        if len(verified) == 1:
            return self._stop(verified[0][1]), True
        (arb,) = yield [AnswerArbitrationRequest(task, answers=tuple(a for _, a in verified),
                                                 crops=tuple(c for c, _ in verified))]
        if arb.value["consistent"] and arb.value.get("answer"):
            return self._stop(arb.value["answer"]), True
        return None, True

    def _screen_feedback(self, closing: bool):
        """Eq. 17 for the answer-oriented rows without DP (no DP, Baseline-2, Baseline-1). §IV-B: a
        frontier revealed decisive evidence if the snapshots it newly acquired expose a
        question-relevant region or pass verification. These rows' verification is the
        sufficiency check (Baseline-1: the holistic choice of a snapshot), which stops the agent
        when it passes (feedback True); the other half is read as in the DP rows:
        the region screening of Eq. 7 over the snapshots new during the decision, asked once,
        when the decision closes, and used for this feedback only (never to stop). False when
        the decision acquired no new snapshot."""
        if not (self.pending and closing):
            return None
        keys = list(dict.fromkeys(self.fresh))
        if not keys:
            return False
        screens = yield [RegionScreenRequest(self.task, snapshot=ImageRef(render_key=k))
                         for k in keys]
        return any(resp.value["cells"] for resp in screens)

    # goal-oriented (OVON, GOAT) --------------------------------------------

    def _probe_goal(self, v: SlotView, closing: bool):
        """Goal evidence probing; ``closing``: the open decision ends at this step, so its
        Eq. 17 feedback is asked for."""
        cfg, task = self.config, self.task
        if cfg.baseline == "holistic":
            snaps = self._snapshot_images(v)
            fidx = self._frontier_keys(v)
            fronts = [self._image(k) for _, k in fidx]
            if not snaps and not fronts:
                return None, None
            # 3D-Mem's "Snapshot i, Object j": the snapshots' objects are offered with them
            # (the same candidate budget as Eq. 9's), and a chosen snapshot names the object
            # to walk to.
            rows = self._offered_objects(v)
            objects = tuple(self._candidate(v, i) for i in rows)
            (resp,) = yield [HolisticChoiceRequest(task, snapshots=tuple(snaps),
                                                   frontiers=tuple(fronts), objects=objects)]
            k = resp.value["index"]
            if resp.value["choice"] == "snapshot":
                j = resp.value.get("object")
                if j is not None and 0 <= j < len(rows):
                    return self._approach(v.object_position[rows[j]], APPROACH_OBJECT), True
                return None, False
            return (StepPlan(external_choice=fidx[k][0] if 0 <= k < len(fidx) else -1),
                    (yield from self._frontier_feedback(v, closing)))
        if cfg.baseline == "separated":
            (resp,) = yield [SufficiencyRequest(task, views=tuple(self._view_images(v)))]
            if resp.value["sufficient"]:
                row = self._matching_object(v)
                if row is not None:
                    self.locked = row
                    return self._approach(v.object_position[row], APPROACH_OBJECT), True
            return None, (yield from self._frontier_feedback(v, closing))
        # Eq. 9 object-snapshot selection over O_t and S_t (EVPLV, and "w/o EVPLV" too).
        # Eq. 9 pairs an object with a snapshot showing it; objects S_t's set cover left out
        # (snapshot capacity) cannot be offered.
        rows = self._offered_objects(v)
        if rows and v.snapshots:
            cands = [self._candidate(v, i) for i in rows]
            (sel,) = yield [ObjectSelectRequest(task, snapshots=tuple(self._snapshot_images(v)),
                                                candidates=tuple(cands))]
            k = sel.value["choice"]
            if 0 <= k < len(rows):
                self.locked = rows[k]
                return self._approach(v.object_position[rows[k]], APPROACH_OBJECT), True
        if not cfg.dp:  # "w/o EVPLV": no detector-independent recovery
            return None, (yield from self._frontier_feedback(v, closing))
        # Eq. 11-13: evidential visual point (or a bbox centre for "ACE w. bbox").
        views = list(v.view_keys)
        if cfg.bbox:
            resps = yield [BBoxRequest(task, view=self._image(k)) for k in views]
        else:
            resps = yield [VisualPointRequest(task, view=self._image(k)) for k in views]
        for j, resp in enumerate(resps):
            uv = proposal_uv(resp.value)
            if uv is None:
                continue
            world = self._backproject(v, j, uv)
            if world is None:
                continue
            self.proposal = {"view": views[j].encode(), "uv": [float(uv[0]), float(uv[1])]}
            return self._approach(world, APPROACH_POINT), True
        return None, (yield from self._frontier_feedback(v, closing))

    def _backproject(self, v: SlotView, view: int, uv) -> np.ndarray | None:
        """Eq. 12-13 at the depth of view ``view``; None where the pixel has no depth."""
        H, W = v.depth.shape[1:]
        u, vv = uv[0] * (W - 1), uv[1] * (H - 1)  # Eq. 12
        d = float(v.depth[view, int(round(vv)), int(round(u))])
        if d <= 0:
            return None
        p = backproject(np.float32(u), np.float32(vv), np.float32(d), v.K, v.T_c2w[view])
        return np.asarray(p, np.float64)

    def _frontier_feedback(self, v: SlotView, closing: bool):
        """Eq. 17 for goal tasks: did the executed frontier reveal target-related evidence
        (asked once, when its decision closes)."""
        if not (self.pending and closing):
            return None
        (resp,) = yield [FrontierEvidenceRequest(self.task, views=tuple(self._view_images(v)),
                                                 detected=tuple(sorted(set(v.detected))))]
        return bool(resp.value["useful"])

    def _approach_step(self, v: SlotView):
        """Approaching a located object or point: verify on arrival (Eq. 10, 14)."""
        cfg = self.config
        arrived = v.remaining_m <= 1e-3
        if not arrived and math.isfinite(v.remaining_m):
            self.stuck = 0
            return StepPlan(target=(self.target[0], self.target[1]))
        if not arrived:  # unreachable target: give it up
            self.stuck += 1
        verify = cfg.baseline == "ace" and cfg.dp_verify
        if arrived and not verify:
            return self._stop()
        if not arrived:
            return self._reject()
        views = tuple(self._image(k) for k in self._facing_keys(v, self.target))
        if self.phase == APPROACH_OBJECT:
            locked = self.locked
            near = [int(i) for i in np.flatnonzero(v.object_valid)
                    if int(i) != locked and int(i) not in self.rejected
                    and np.linalg.norm(v.object_position[i][:2] - np.asarray(self.target[:2])) < 2.0]
            near = near[:8]
            (resp,) = yield [ObjectVerifyRequest(
                self.task, views=views, locked=self._candidate(v, locked),
                nearby=tuple(self._candidate(v, i) for i in near))]
            decision = resp.value["decision"]
            if decision == "confirm":
                return self._stop()
            if decision == "switch" and resp.value.get("switch_to") is not None \
                    and resp.value["switch_to"] < len(near):
                self.locked = near[resp.value["switch_to"]]
                return self._approach(v.object_position[self.locked], APPROACH_OBJECT)
            return self._reject()
        prop = self.proposal or {}
        proposal = ImageRef(render_key=prop["view"]) if prop else None
        (resp,) = yield [PointVerifyRequest(self.task, views=views, proposal=proposal,
                                            proposal_point=tuple(prop["uv"]) if prop else None)]
        if resp.value["verified"]:
            return self._stop()
        return self._reject()

    def _reject(self):
        if self.phase == APPROACH_OBJECT and self.locked is not None:
            self.rejected.append(int(self.locked))
        self.phase, self.target, self.locked, self.proposal = EXPLORE, None, None, None
        return None

    # frontier scoring (Eq. 18-19, ℓ for Eq. 16) -----------------------------

    def _score_frontiers(self, v: SlotView, want_r: bool):
        cfg, task = self.config, self.task
        m = v.frontier_valid.shape[0]
        r, h = np.zeros(m, np.float32), np.zeros(m, np.float32)
        place = np.full(m, -1, np.int32)
        keys = self._frontier_keys(v)
        want_h = cfg.baseline == "ace" and cfg.ahs
        want_place = cfg.baseline == "ace" and cfg.vfr
        reqs, slots = [], []
        for i, k in keys:
            img = self._image(k)
            if want_r:
                reqs.append(TaskCueRequest(task, view=img)); slots.append(("r", i))
            if want_h:
                reqs.append(HiddenSpaceRequest(view=img)); slots.append(("h", i))
            if want_place and v.need_place[i]:
                reqs.append(PlaceTypeRequest(view=img)); slots.append(("place", i))
        resps = (yield reqs) if reqs else []
        for (what, i), resp in zip(slots, resps):
            if what == "r":
                r[i] = resp.value["score"]
            elif what == "h":
                h[i] = resp.value["score"]
            else:
                place[i] = PLACE_TYPES.index(resp.value["place"])
        return r, h, place

    # ------------------------------------------------------------------ end

    def final_answer(self, v: SlotView):
        """Generator: the answer when the agent stopped without one (the budget ended, nothing
        is left to explore, or a control stopped)."""
        (fa,) = yield [FinalAnswerRequest(self.task, views=tuple(self._answer_views(v)))]
        return fa.value["answer"]

    def _answer_views(self, v: SlotView) -> list[ImageRef]:
        """The final answer's views: the latest snapshots (the current views without any); for
        the controls what they were given: nothing (blind) or the evidence views (oracle)."""
        if self.config.control == "blind":
            return []
        if self.config.control == "oracle":
            return [ImageRef(render_key=k) for k in (self.oracle.views if self.oracle else ())]
        return self._snapshot_images(v)[-3:] or self._view_images(v)

    def judge(self, prediction: str):
        """Generator: LLM-Match score (1-5) of ``prediction`` (OpenEQA protocol)."""
        q = self.job.question
        (resp,) = yield [LLMMatchRequest(question=q.question, answer=q.answer,
                                         prediction=prediction or "(no answer)",
                                         extra_answers=tuple(q.extra_answers))]
        return int(resp.value["score"])
