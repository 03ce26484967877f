"""Request kinds: one typed request and one reply schema per VLM use in the paper.

==================  ==========================================================  ===========
kind                what the VLM is asked                                        paper
==================  ==========================================================  ===========
region_screen       which 3x3 cells of a snapshot may hold question evidence     Eq. 7
crop_verify         does the enlarged crop suffice, and the answer               Eq. 8
answer_arbitrate    are the verified crops' answers consistent; final answer     §IV-A
object_select       which object-snapshot candidate matches the goal             Eq. 9
object_verify       close range: confirm / switch to a nearby one / reject       Eq. 10
visual_point        grid cell + normalised point of the goal in an observation   Eq. 11
point_verify        close range: is the goal at the projected point; new point   Eq. 14
task_cue            reactive task-cue score r in [0, 1] of a frontier view       Eq. 18
hidden_space        hidden-space score h in [0, 1] of a frontier view            Eq. 19
place_type          place type l of a frontier view (config.PLACE_TYPES)         Eq. 16
frontier_evidence   did the frontier reveal useful goal evidence                 Eq. 17
holistic_choice     Baseline-1: one option among snapshots and frontiers         §V-E
sufficiency         Baseline-2: do the observations suffice                      §V-E
final_answer        answer the question from the given views                     §V-A
bbox_localize       "ACE w. bbox": goal bounding box in an observation           §VI-A
llm_match           LLM-Match judge score 1-5 (OpenEQA protocol)                 §V-A
==================  ==========================================================  ===========

Conventions: indices are 0-based; grid cells are 0-8 row-major from the top left
(:mod:`acejax.perception.regions`); points and boxes are normalised to [0, 1]. Requests whose
question/goal is fixed by the task take a :class:`Task`; its ``structured`` form travels to
backends that answer from it (the simulated VLM) and is ignored by the OpenAI backend.

Each kind has a conservative *fallback* used when no valid reply could be obtained (the
queue marks it unreliable): nothing found, nothing sufficient, scores 0, reject, place type
"unknown" (never suppressible, Eq. 24), judge score 1. Fallbacks may use sentinel values a
model reply may not (index -1, empty answer).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from typing import Any, Callable, ClassVar, Mapping

from acejax.config import PLACE_TYPES
from acejax.perception.backend import Decoding
from acejax.perception.errors import RequestError
from acejax.perception.images import ImageRef, Overlay
from acejax.perception.regions import N_CELLS
from acejax.perception.schemas import Field, Schema, extract_json, fail

TASK_KINDS = ("question", "object", "description", "image")
GOAL_KINDS = ("object", "description", "image")
VERIFY_DECISIONS = ("confirm", "switch", "reject")
HOLISTIC_CHOICES = ("snapshot", "frontier")


def _json_values(name: str, value: Any) -> None:
    try:
        json.dumps(value, allow_nan=False)
    except (TypeError, ValueError) as e:
        raise RequestError(f"{name}: must hold JSON values only ({e})") from None


@dataclass(frozen=True, eq=False)
class Task:
    """The question or navigation goal a request is about.

    kind: "question" (EQA), "object" (category goal), "description" (language goal) or
        "image" (image goal).
    text: the question, the category, or the description ("" allowed for image goals).
    image: the goal image (image goals only).
    structured: the task's structured form (JSON values: answer key, target category,
        instance id, ...) for backends that answer from it; never sent to a real VLM.
    """

    kind: str
    text: str = ""
    image: ImageRef | None = None
    structured: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        if self.kind not in TASK_KINDS:
            raise RequestError(f"Task.kind={self.kind!r}: one of {TASK_KINDS}")
        if not isinstance(self.text, str):
            raise RequestError("Task.text: must be a string")
        if self.kind != "image" and not self.text.strip():
            raise RequestError(f"Task.text: empty for a {self.kind!r} task")
        if (self.kind == "image") != (self.image is not None):
            raise RequestError("Task.image: required for image goals and only for them")
        if self.structured is not None:
            _json_values("Task.structured", self.structured)

    @property
    def is_question(self) -> bool:
        return self.kind == "question"

    def prompt_line(self, fragments: Mapping[str, str]) -> str:
        return fragments[f"task.{self.kind}"].replace("$text", self.text.strip()).strip()

    def goal_images(self) -> tuple[ImageRef, ...]:
        return (self.image.with_caption("Goal image"),) if self.image is not None else ()


def _need_question(name: str, task: Task) -> None:
    if not isinstance(task, Task) or not task.is_question:
        raise RequestError(f"{name}.task: needs a question task")


def _need_goal(name: str, task: Task) -> None:
    if not isinstance(task, Task) or task.kind not in GOAL_KINDS:
        raise RequestError(f"{name}.task: needs a navigation-goal task ({GOAL_KINDS})")


def _need_task(name: str, task: Task) -> None:
    if not isinstance(task, Task):
        raise RequestError(f"{name}.task: needs a Task")


def _need_images(name: str, images, *, min_count: int = 1) -> tuple[ImageRef, ...]:
    images = tuple(images)
    if len(images) < min_count or not all(isinstance(i, ImageRef) for i in images):
        raise RequestError(f"{name}: needs at least {min_count} ImageRef(s)")
    return images


def _quoted(s: str) -> str:
    return json.dumps(" ".join(str(s).split()), ensure_ascii=False)


def _grid(image: ImageRef) -> ImageRef:
    return image.with_overlay(Overlay(grid=True, point=image.overlay.point,
                                      box=image.overlay.box))


class KindRequest:
    """Behaviour shared by the typed requests (each also defines ``kind`` and fields)."""

    kind: ClassVar[str]
    task: Task | None

    def images(self) -> tuple[ImageRef, ...]:
        """Images in sending order, captioned (and overlaid) for this kind."""
        raise NotImplementedError

    def placeholders(self, fragments: Mapping[str, str]) -> dict[str, str]:
        """Values of the prompt file's $placeholders."""
        return {"task": self.task.prompt_line(fragments)}

    def context(self) -> dict[str, Any]:
        """What reply validation needs to know about the request (option counts)."""
        return {}


# --------------------------------------------------------------------------- requests


@dataclass(frozen=True, eq=False)
class RegionScreenRequest(KindRequest):
    """Eq. 7, G_loc^ans: which cells r in 0..8 of snapshot S_k may hold question evidence.
    Reply ``{"cells": [int, ...]}`` (empty: none)."""

    kind: ClassVar[str] = "region_screen"
    task: Task
    snapshot: ImageRef

    def __post_init__(self):
        _need_question("RegionScreenRequest", self.task)
        _need_images("RegionScreenRequest.snapshot", (self.snapshot,))

    def images(self):
        return (_grid(self.snapshot).with_caption("Snapshot (3x3 grid, cells 0-8)"),)


@dataclass(frozen=True, eq=False)
class CropVerifyRequest(KindRequest):
    """Eq. 8, G_ver^ans on Crop+(S_k, r_k): is the crop sufficient, and the answer a_k.
    Reply ``{"sufficient": bool, "answer": str}``."""

    kind: ClassVar[str] = "crop_verify"
    task: Task
    crop: ImageRef

    def __post_init__(self):
        _need_question("CropVerifyRequest", self.task)
        _need_images("CropVerifyRequest.crop", (self.crop,))

    def images(self):
        return (self.crop.with_caption("Enlarged crop"),)


@dataclass(frozen=True, eq=False)
class AnswerArbitrationRequest(KindRequest):
    """Arbitration over verified crops (§IV-A): are the answers consistent; the committed
    answer and the supporting candidates. Reply
    ``{"consistent": bool, "answer": str, "support": [int, ...]}``."""

    kind: ClassVar[str] = "answer_arbitrate"
    task: Task
    answers: tuple[str, ...]
    crops: tuple[ImageRef, ...]

    def __post_init__(self):
        _need_question("AnswerArbitrationRequest", self.task)
        crops = _need_images("AnswerArbitrationRequest.crops", self.crops)
        answers = tuple(self.answers)
        if len(answers) != len(crops) or not all(isinstance(a, str) for a in answers):
            raise RequestError("AnswerArbitrationRequest.answers: one string per crop")
        object.__setattr__(self, "crops", crops)
        object.__setattr__(self, "answers", answers)

    def images(self):
        return tuple(c.with_caption(f"Candidate {i}") for i, c in enumerate(self.crops))

    def placeholders(self, fragments):
        lines = [f"Candidate {i}: answer {_quoted(a)}" for i, a in enumerate(self.answers)]
        return {**super().placeholders(fragments), "candidates": "\n".join(lines)}

    def context(self):
        return {"n_candidates": len(self.crops)}


@dataclass(frozen=True, eq=False)
class ObjectCandidate:
    """An object proposal: its detector label, the snapshot it is seen in (object_select), and
    optionally a crop of it."""

    label: str
    snapshot: int | None = None
    crop: ImageRef | None = None

    def __post_init__(self):
        if not isinstance(self.label, str) or not self.label.strip():
            raise RequestError("ObjectCandidate.label: needs a non-empty string")
        if self.crop is not None and not isinstance(self.crop, ImageRef):
            raise RequestError("ObjectCandidate.crop: needs an ImageRef or None")


@dataclass(frozen=True, eq=False)
class ObjectSelectRequest(KindRequest):
    """Eq. 9, G_loc^obj: which object-snapshot pair (S_k, o_j) matches the goal. Reply
    ``{"choice": int}``, the candidate index, or -1 for none."""

    kind: ClassVar[str] = "object_select"
    task: Task
    snapshots: tuple[ImageRef, ...]
    candidates: tuple[ObjectCandidate, ...]

    def __post_init__(self):
        _need_goal("ObjectSelectRequest", self.task)
        snaps = _need_images("ObjectSelectRequest.snapshots", self.snapshots)
        cands = tuple(self.candidates)
        if not cands or not all(isinstance(c, ObjectCandidate) for c in cands):
            raise RequestError("ObjectSelectRequest.candidates: needs ObjectCandidate(s)")
        for j, c in enumerate(cands):
            if c.snapshot is None or not 0 <= c.snapshot < len(snaps):
                raise RequestError(f"ObjectSelectRequest.candidates[{j}].snapshot="
                                   f"{c.snapshot!r}: needs an index into snapshots")
        object.__setattr__(self, "snapshots", snaps)
        object.__setattr__(self, "candidates", cands)

    def images(self):
        out = list(self.task.goal_images())
        out += [s.with_caption(f"Snapshot {k}") for k, s in enumerate(self.snapshots)]
        out += [c.crop.with_caption(f"Candidate {j} crop")
                for j, c in enumerate(self.candidates) if c.crop is not None]
        return tuple(out)

    def placeholders(self, fragments):
        lines = []
        for j, c in enumerate(self.candidates):
            crop = f" (crop: image \"Candidate {j} crop\")" if c.crop is not None else ""
            lines.append(f"Candidate {j}: {_quoted(c.label)} in Snapshot {c.snapshot}{crop}")
        return {**super().placeholders(fragments), "candidates": "\n".join(lines),
                "last": str(len(self.candidates) - 1)}

    def context(self):
        return {"n_candidates": len(self.candidates)}


@dataclass(frozen=True, eq=False)
class ObjectVerifyRequest(KindRequest):
    """Eq. 10, G_ver^obj from close-range views: confirm the locked object, switch to a nearby
    candidate, or reject. Reply ``{"decision": "confirm"|"switch"|"reject", "switch_to": int}``
    (``switch_to`` indexes ``nearby``; only with "switch")."""

    kind: ClassVar[str] = "object_verify"
    task: Task
    views: tuple[ImageRef, ...]
    locked: ObjectCandidate
    nearby: tuple[ObjectCandidate, ...] = ()

    def __post_init__(self):
        _need_goal("ObjectVerifyRequest", self.task)
        views = _need_images("ObjectVerifyRequest.views", self.views)
        if not isinstance(self.locked, ObjectCandidate):
            raise RequestError("ObjectVerifyRequest.locked: needs an ObjectCandidate")
        nearby = tuple(self.nearby)
        if not all(isinstance(c, ObjectCandidate) for c in nearby):
            raise RequestError("ObjectVerifyRequest.nearby: needs ObjectCandidate(s)")
        object.__setattr__(self, "views", views)
        object.__setattr__(self, "nearby", nearby)

    def images(self):
        out = list(self.task.goal_images())
        out += [v.with_caption(f"Close-range view {i}") for i, v in enumerate(self.views)]
        if self.locked.crop is not None:
            out.append(self.locked.crop.with_caption("Locked candidate crop"))
        out += [c.crop.with_caption(f"Nearby candidate {k} crop")
                for k, c in enumerate(self.nearby) if c.crop is not None]
        return tuple(out)

    def placeholders(self, fragments):
        if self.nearby:
            lines = "\n".join(f"Nearby candidate {k}: {_quoted(c.label)}"
                              for k, c in enumerate(self.nearby))
        else:
            lines = fragments["none_nearby"]
        return {**super().placeholders(fragments), "locked": _quoted(self.locked.label),
                "nearby": lines}

    def context(self):
        return {"n_nearby": len(self.nearby)}


@dataclass(frozen=True, eq=False)
class VisualPointRequest(KindRequest):
    """Eq. 11, G_loc^vp: the goal's grid cell r_k and a point inside it. Reply
    ``{"found": bool, "cell": int, "point": [x, y]}``; (x, y) are normalised *within the
    cell* (``regions.cell_point_to_image`` gives the image point u_k for Eq. 12)."""

    kind: ClassVar[str] = "visual_point"
    task: Task
    view: ImageRef

    def __post_init__(self):
        _need_goal("VisualPointRequest", self.task)
        _need_images("VisualPointRequest.view", (self.view,))

    def images(self):
        return self.task.goal_images() + (
            _grid(self.view).with_caption("Observation (3x3 grid, cells 0-8)"),)


@dataclass(frozen=True, eq=False)
class PointVerifyRequest(KindRequest):
    """Eq. 14, G_ver^vp after navigating to the projected point z_k: is the goal in the
    close-range views, and where (accepted point ũ_k). ``proposal`` is the earlier view I_k,
    shown with the proposed point ``proposal_point`` (image-normalised u_k) marked. Reply
    ``{"verified": bool, "image": int, "cell": int, "point": [x, y]}``."""

    kind: ClassVar[str] = "point_verify"
    task: Task
    views: tuple[ImageRef, ...]
    proposal: ImageRef | None = None
    proposal_point: tuple[float, float] | None = None

    def __post_init__(self):
        _need_goal("PointVerifyRequest", self.task)
        object.__setattr__(self, "views", _need_images("PointVerifyRequest.views", self.views))
        if (self.proposal is None) != (self.proposal_point is None):
            raise RequestError("PointVerifyRequest: give proposal and proposal_point together")
        if self.proposal is not None:
            _need_images("PointVerifyRequest.proposal", (self.proposal,))
            Overlay(point=self.proposal_point)  # validates the point

    def images(self):
        out = list(self.task.goal_images())
        if self.proposal is not None:
            out.append(self.proposal.with_overlay(Overlay(point=self.proposal_point))
                       .with_caption("Earlier view with the proposed point"))
        out += [_grid(v).with_caption(f"Close-range view {i} (3x3 grid, cells 0-8)")
                for i, v in enumerate(self.views)]
        return tuple(out)

    def placeholders(self, fragments):
        note = fragments["proposal_shown" if self.proposal is not None else "proposal_absent"]
        return {**super().placeholders(fragments), "proposal": note,
                "last": str(len(self.views) - 1)}

    def context(self):
        return {"n_views": len(self.views)}


@dataclass(frozen=True, eq=False)
class TaskCueRequest(KindRequest):
    """Eq. 18, G_r(q, I(F)): reactive task-cue score. Reply ``{"score": r}``, r in [0, 1]."""

    kind: ClassVar[str] = "task_cue"
    task: Task
    view: ImageRef

    def __post_init__(self):
        _need_task("TaskCueRequest", self.task)
        _need_images("TaskCueRequest.view", (self.view,))

    def images(self):
        return self.task.goal_images() + (self.view.with_caption("Frontier view"),)


@dataclass(frozen=True, eq=False)
class HiddenSpaceRequest(KindRequest):
    """Eq. 19, G_h(I(F)): hidden-space score, task-independent. Reply ``{"score": h}``."""

    kind: ClassVar[str] = "hidden_space"
    view: ImageRef
    task: None = field(default=None, init=False)

    def __post_init__(self):
        _need_images("HiddenSpaceRequest.view", (self.view,))

    def images(self):
        return (self.view.with_caption("Frontier view"),)

    def placeholders(self, fragments):
        return {}


@dataclass(frozen=True, eq=False)
class PlaceTypeRequest(KindRequest):
    """Eq. 16, the place type l^c of a frontier's first view, one of config.PLACE_TYPES.
    Reply ``{"place": str}``."""

    kind: ClassVar[str] = "place_type"
    view: ImageRef
    task: None = field(default=None, init=False)

    def __post_init__(self):
        _need_images("PlaceTypeRequest.view", (self.view,))

    def images(self):
        return (self.view.with_caption("Frontier view"),)

    def placeholders(self, fragments):
        return {"choices": ", ".join(_quoted(p) for p in PLACE_TYPES)}


@dataclass(frozen=True, eq=False)
class FrontierEvidenceRequest(KindRequest):
    """Eq. 17 (goal-oriented tasks): after executing a frontier, did the new views reveal
    useful target evidence, given the detected categories. Reply ``{"useful": bool}``."""

    kind: ClassVar[str] = "frontier_evidence"
    task: Task
    views: tuple[ImageRef, ...]
    detected: tuple[str, ...] = ()

    def __post_init__(self):
        _need_goal("FrontierEvidenceRequest", self.task)
        object.__setattr__(self, "views",
                           _need_images("FrontierEvidenceRequest.views", self.views))
        det = tuple(self.detected)
        if not all(isinstance(d, str) for d in det):
            raise RequestError("FrontierEvidenceRequest.detected: needs strings")
        object.__setattr__(self, "detected", det)

    def images(self):
        return self.task.goal_images() + tuple(
            v.with_caption(f"New view {i}") for i, v in enumerate(self.views))

    def placeholders(self, fragments):
        det = ", ".join(_quoted(d) for d in sorted(set(self.detected))) or fragments["none"]
        return {**super().placeholders(fragments), "detected": det}


@dataclass(frozen=True, eq=False)
class HolisticChoiceRequest(KindRequest):
    """Baseline-1 (§V-E): snapshots and frontier views in one context; the VLM picks one
    executable option. Reply ``{"choice": "snapshot"|"frontier", "index": int,
    "answer": str, "object": int|None}`` (answer for questions when a snapshot is chosen).

    For goal tasks the snapshots' detected objects are listed too (``objects``, each with the
    snapshot it is in, its detector label and a crop), and choosing a snapshot names one of
    them (``object``, an index into ``objects`` within that snapshot): the object the agent
    then walks to, as 3D-Mem's "Snapshot i, Object j" choice on which Baseline-1 is built."""

    kind: ClassVar[str] = "holistic_choice"
    task: Task
    snapshots: tuple[ImageRef, ...] = ()
    frontiers: tuple[ImageRef, ...] = ()
    objects: tuple[ObjectCandidate, ...] = ()

    def __post_init__(self):
        _need_task("HolisticChoiceRequest", self.task)
        snaps = _need_images("HolisticChoiceRequest.snapshots", self.snapshots, min_count=0)
        fronts = _need_images("HolisticChoiceRequest.frontiers", self.frontiers, min_count=0)
        if not snaps and not fronts:
            raise RequestError("HolisticChoiceRequest: needs at least one snapshot or frontier")
        objs = tuple(self.objects)
        if objs and self.task.is_question:
            raise RequestError("HolisticChoiceRequest.objects: for goal tasks only")
        for j, c in enumerate(objs):
            if not isinstance(c, ObjectCandidate):
                raise RequestError(f"HolisticChoiceRequest.objects[{j}]: needs an "
                                   "ObjectCandidate")
            if c.snapshot is None or not 0 <= c.snapshot < len(snaps):
                raise RequestError(f"HolisticChoiceRequest.objects[{j}].snapshot="
                                   f"{c.snapshot!r}: needs an index into snapshots")
        object.__setattr__(self, "snapshots", snaps)
        object.__setattr__(self, "frontiers", fronts)
        object.__setattr__(self, "objects", objs)

    def images(self):
        return (self.task.goal_images()
                + tuple(s.with_caption(f"Snapshot {k}") for k, s in enumerate(self.snapshots))
                + tuple(c.crop.with_caption(f"Object {j} crop")
                        for j, c in enumerate(self.objects) if c.crop is not None)
                + tuple(f.with_caption(f"Frontier {i}") for i, f in enumerate(self.frontiers)))

    def placeholders(self, fragments):
        rule = fragments["answer_rule.question" if self.task.is_question else "answer_rule.goal"]
        objects = ""  # empty without objects, so question prompts read as they always did
        if self.objects:
            lines = []
            for j, c in enumerate(self.objects):
                crop = f" (crop: image \"Object {j} crop\")" if c.crop is not None else ""
                lines.append(f"Object {j}: {_quoted(c.label)} in Snapshot {c.snapshot}{crop}")
            objects = "\n\n" + fragments["object_rule.holistic"] + "\n" + "\n".join(lines)
        return {**super().placeholders(fragments), "n_snapshots": str(len(self.snapshots)),
                "n_frontiers": str(len(self.frontiers)), "answer_rule": rule,
                "objects": objects}

    def context(self):
        return {"n_snapshots": len(self.snapshots), "n_frontiers": len(self.frontiers),
                "question": self.task.is_question,
                "object_snapshots": tuple(c.snapshot for c in self.objects)}


@dataclass(frozen=True, eq=False)
class SufficiencyRequest(KindRequest):
    """Baseline-2 (§V-E): do the current observations give task-sufficient support. Reply
    ``{"sufficient": bool, "image": int, "answer": str}``; ``image`` is the view that shows
    the evidence, ``answer`` the answer (questions)."""

    kind: ClassVar[str] = "sufficiency"
    task: Task
    views: tuple[ImageRef, ...]

    def __post_init__(self):
        _need_task("SufficiencyRequest", self.task)
        object.__setattr__(self, "views", _need_images("SufficiencyRequest.views", self.views))

    def images(self):
        return self.task.goal_images() + tuple(
            v.with_caption(f"View {i}") for i, v in enumerate(self.views))

    def placeholders(self, fragments):
        rule = fragments["answer_rule.question" if self.task.is_question else "answer_rule.goal"]
        return {**super().placeholders(fragments), "last": str(len(self.views) - 1),
                "answer_rule": rule}

    def context(self):
        return {"n_views": len(self.views), "question": self.task.is_question}


@dataclass(frozen=True, eq=False)
class FinalAnswerRequest(KindRequest):
    """The final answer to a question from the given views (none: a blind answer). Reply
    ``{"answer": str}``."""

    kind: ClassVar[str] = "final_answer"
    task: Task
    views: tuple[ImageRef, ...] = ()

    def __post_init__(self):
        _need_question("FinalAnswerRequest", self.task)
        object.__setattr__(self, "views",
                           _need_images("FinalAnswerRequest.views", self.views, min_count=0))

    def images(self):
        return tuple(v.with_caption(f"View {i}") for i, v in enumerate(self.views))

    def placeholders(self, fragments):
        # One text however many views there are: the blind control is this request with none,
        # and nothing may tell it apart from the sighted request but the missing images.
        return {**super().placeholders(fragments), "views": fragments["views_note"]}


@dataclass(frozen=True, eq=False)
class BBoxRequest(KindRequest):
    """"ACE w. bbox" (§VI-A): a bounding box of the goal instead of a visual point. Reply
    ``{"found": bool, "bbox": [x0, y0, x1, y1]}``, normalised image coordinates."""

    kind: ClassVar[str] = "bbox_localize"
    task: Task
    view: ImageRef

    def __post_init__(self):
        _need_goal("BBoxRequest", self.task)
        _need_images("BBoxRequest.view", (self.view,))

    def images(self):
        return self.task.goal_images() + (self.view.with_caption("Observation"),)


@dataclass(frozen=True, eq=False)
class LLMMatchRequest(KindRequest):
    """LLM-Match judge (OpenEQA protocol): score 1-5 of ``prediction`` against the reference
    ``answer`` (and ``extra_answers``). Reply ``{"score": int}``; with the official OpenEQA
    prompt file the reply "Your mark: N" is accepted too."""

    kind: ClassVar[str] = "llm_match"
    question: str
    answer: str
    prediction: str
    extra_answers: tuple[str, ...] = ()
    task: None = field(default=None, init=False)

    def __post_init__(self):
        for name in ("question", "answer", "prediction"):
            if not isinstance(getattr(self, name), str):
                raise RequestError(f"LLMMatchRequest.{name}: needs a string")
        extra = tuple(self.extra_answers)
        if not all(isinstance(a, str) for a in extra):
            raise RequestError("LLMMatchRequest.extra_answers: needs strings")
        object.__setattr__(self, "extra_answers", extra)

    def images(self):
        return ()

    def placeholders(self, fragments):
        extra = ("\n".join(f"- {_quoted(a)}" for a in self.extra_answers)
                 if self.extra_answers else fragments["none"])
        return {"question": _quoted(self.question), "answer": _quoted(self.answer),
                "prediction": _quoted(self.prediction), "extra_answers": extra}


# --------------------------------------------------------------------------- schemas


def _nonempty_answer(v, path="$.answer"):
    if not v.get("answer"):
        fail(path, "an answer is required here")


def _index(v, name, n, path=None):
    i = v.get(name)
    if i is None:
        fail(path or f"$.{name}", "required here")
    if n is not None and not 0 <= i < n:
        fail(path or f"$.{name}", f"{i} is not an index in 0..{n - 1}")


def _check_crop(v, ctx):
    if v["sufficient"]:
        _nonempty_answer(v)


def _check_arbitrate(v, ctx):
    if v["consistent"]:
        _nonempty_answer(v)
        if not v["support"]:
            fail("$.support", "list the supporting candidates")
    n = ctx.get("n_candidates")
    for k, i in enumerate(v["support"]):
        if n is not None and i >= n:
            fail(f"$.support[{k}]", f"{i} is not a candidate index in 0..{n - 1}")


def _check_select(v, ctx):
    n = ctx.get("n_candidates")
    if n is not None and v["choice"] >= n:
        fail("$.choice", f"{v['choice']} is not -1 or a candidate index in 0..{n - 1}")


def _check_object_verify(v, ctx):
    if v["decision"] == "switch":
        n = ctx.get("n_nearby")
        if n == 0:
            fail("$.decision", "there is no nearby candidate to switch to")
        _index(v, "switch_to", n)
    else:
        v["switch_to"] = None


def _check_point(v, ctx, flag):
    if v[flag]:
        if v["cell"] is None:
            fail("$.cell", "required when the goal is found")
        if v["point"] is None:
            fail("$.point", "required when the goal is found")
    else:
        v["cell"] = v["point"] = None


def _check_visual_point(v, ctx):
    _check_point(v, ctx, "found")


def _check_point_verify(v, ctx):
    _check_point(v, ctx, "verified")
    if v["verified"]:
        n = ctx.get("n_views")
        if v["image"] is None and n == 1:
            v["image"] = 0
        _index(v, "image", n)
    else:
        v["image"] = None


def _check_holistic(v, ctx):
    n = ctx.get("n_snapshots" if v["choice"] == "snapshot" else "n_frontiers")
    if n == 0:
        fail("$.choice", f"no {v['choice']} was offered")
    _index(v, "index", n)
    if v["choice"] == "snapshot" and ctx.get("question"):
        _nonempty_answer(v)
    owners = ctx.get("object_snapshots") or ()
    if v["choice"] == "snapshot" and owners:
        _index(v, "object", len(owners))
        if owners[v["object"]] != v["index"]:
            fail("$.object", f"object {v['object']} is in Snapshot {owners[v['object']]}, "
                             f"not in Snapshot {v['index']}")
    else:
        v["object"] = None


def _check_sufficiency(v, ctx):
    if v["sufficient"]:
        n = ctx.get("n_views")
        if v["image"] is None and n == 1:
            v["image"] = 0
        _index(v, "image", n)
        if ctx.get("question"):
            _nonempty_answer(v)
    else:
        v["image"] = None


def _check_bbox(v, ctx):
    if v["found"]:
        b = v["bbox"]
        if b is None:
            fail("$.bbox", "required when the goal is found")
        if not (b[0] < b[2] and b[1] < b[3]):
            fail("$.bbox", "need x0 < x1 and y0 < y1")
    else:
        v["bbox"] = None


_CELL = Field("int", lo=0, hi=N_CELLS - 1, doc="grid cell, 0-8 row-major from the top left")
_OPT_CELL = Field("int", required=False, nullable=True, lo=0, hi=N_CELLS - 1)
_UNIT = Field("number", lo=0.0, hi=1.0)
_OPT_POINT = Field("list", required=False, nullable=True, item=_UNIT, min_len=2, max_len=2,
                   doc="(x, y) normalised within the cell")
_ANSWER = Field("string", required=False, default="")
_OPT_INDEX = Field("int", required=False, nullable=True, lo=0)

SCHEMAS: dict[str, Schema] = {s.kind: s for s in (
    Schema("region_screen", {"cells": Field("list", item=_CELL, max_len=N_CELLS, unique=True)}),
    Schema("crop_verify", {"sufficient": Field("bool"), "answer": _ANSWER}, _check_crop),
    Schema("answer_arbitrate", {"consistent": Field("bool"), "answer": _ANSWER,
                                "support": Field("list", required=False, default=[],
                                                 item=Field("int", lo=0), unique=True)},
           _check_arbitrate),
    Schema("object_select", {"choice": Field("int", lo=-1)}, _check_select),
    Schema("object_verify", {"decision": Field("enum", choices=VERIFY_DECISIONS),
                             "switch_to": _OPT_INDEX}, _check_object_verify),
    Schema("visual_point", {"found": Field("bool"), "cell": _OPT_CELL, "point": _OPT_POINT},
           _check_visual_point),
    Schema("point_verify", {"verified": Field("bool"), "image": _OPT_INDEX, "cell": _OPT_CELL,
                            "point": _OPT_POINT}, _check_point_verify),
    Schema("task_cue", {"score": _UNIT}),
    Schema("hidden_space", {"score": _UNIT}),
    Schema("place_type", {"place": Field("enum", choices=PLACE_TYPES)}),
    Schema("frontier_evidence", {"useful": Field("bool")}),
    Schema("holistic_choice", {"choice": Field("enum", choices=HOLISTIC_CHOICES),
                               "index": Field("int", lo=0), "answer": _ANSWER,
                               "object": Field("int", required=False, nullable=True, lo=0)},
           _check_holistic),
    Schema("sufficiency", {"sufficient": Field("bool"), "image": _OPT_INDEX, "answer": _ANSWER},
           _check_sufficiency),
    Schema("final_answer", {"answer": Field("string", nonempty=True)}),
    Schema("bbox_localize", {"found": Field("bool"),
                             "bbox": Field("list", required=False, nullable=True, item=_UNIT,
                                           min_len=4, max_len=4)}, _check_bbox),
    Schema("llm_match", {"score": Field("int", lo=1, hi=5)}),
)}


# --------------------------------------------------------------------------- registry


def _holistic_fallback(req) -> dict:
    # Keep exploring (frontier 0) rather than commit to an answer no valid reply supported.
    if req is not None and not req.frontiers:
        return {"choice": "frontier", "index": -1, "answer": "", "object": None}
    return {"choice": "frontier", "index": 0, "answer": "", "object": None}


@dataclass(frozen=True)
class KindSpec:
    """Everything the package knows about one kind."""

    name: str
    request: type
    schema: Schema
    placeholders: tuple[str, ...]
    decoding: Decoding
    fallback: Callable[[Any], dict]
    paper: str


def _spec(req_type, placeholders, max_tokens, fallback, paper, **decoding) -> KindSpec:
    value = fallback if callable(fallback) else (lambda _req, _v=fallback: json.loads(
        json.dumps(_v)))
    return KindSpec(req_type.kind, req_type, SCHEMAS[req_type.kind], tuple(placeholders),
                    Decoding(max_tokens=max_tokens, **decoding), value, paper)


KINDS: dict[str, KindSpec] = {k.name: k for k in (
    _spec(RegionScreenRequest, ["task"], 64, {"cells": []}, "Eq. 7"),
    _spec(CropVerifyRequest, ["task"], 128, {"sufficient": False, "answer": ""}, "Eq. 8"),
    _spec(AnswerArbitrationRequest, ["task", "candidates"], 128,
          {"consistent": False, "answer": "", "support": []}, "§IV-A arbitration"),
    _spec(ObjectSelectRequest, ["task", "candidates", "last"], 32, {"choice": -1}, "Eq. 9"),
    _spec(ObjectVerifyRequest, ["task", "locked", "nearby"], 48,
          {"decision": "reject", "switch_to": None}, "Eq. 10"),
    _spec(VisualPointRequest, ["task"], 64, {"found": False, "cell": None, "point": None},
          "Eq. 11"),
    _spec(PointVerifyRequest, ["task", "proposal", "last"], 80,
          {"verified": False, "image": None, "cell": None, "point": None}, "Eq. 14"),
    _spec(TaskCueRequest, ["task"], 24, {"score": 0.0}, "Eq. 18"),
    _spec(HiddenSpaceRequest, [], 24, {"score": 0.0}, "Eq. 19"),
    _spec(PlaceTypeRequest, ["choices"], 24, {"place": "unknown"}, "Eq. 16"),
    _spec(FrontierEvidenceRequest, ["task", "detected"], 24, {"useful": False}, "Eq. 17"),
    _spec(HolisticChoiceRequest, ["task", "n_snapshots", "n_frontiers", "answer_rule", "objects"],
          128,
          _holistic_fallback, "Baseline-1"),
    _spec(SufficiencyRequest, ["task", "last", "answer_rule"], 128,
          {"sufficient": False, "image": None, "answer": ""}, "Baseline-2"),
    _spec(FinalAnswerRequest, ["task", "views"], 128, {"answer": ""}, "final answer"),
    _spec(BBoxRequest, ["task"], 64, {"found": False, "bbox": None}, "ACE w. bbox"),
    # OpenEQA's LLM-Match decoding: temperature 0.2, seed 1234, at most 32 tokens.
    _spec(LLMMatchRequest, ["question", "answer", "extra_answers", "prediction"], 32,
          {"score": 1}, "LLM-Match", temperature=0.2, seed=1234),
)}


def kind_spec(kind: str) -> KindSpec:
    try:
        return KINDS[kind]
    except KeyError:
        raise RequestError(f"unknown request kind {kind!r}; known: {sorted(KINDS)}") from None


def validate_reply(kind: str, obj: Any, context: Mapping[str, Any] | None = None) -> dict:
    """Validate a decoded reply object against ``kind``'s schema (see ``schemas``)."""
    return kind_spec(kind).schema.validate(obj, context)


_MARK = re.compile(r"your mark\s*:\s*([0-9]+)", re.IGNORECASE)


def parse_reply(kind: str, text: str, context: Mapping[str, Any] | None = None) -> dict:
    """Extract the JSON object of a reply (whole text or a fenced block) and validate it.
    ``context`` is the request's ``context()`` (option counts). Raises :class:`ReplyError`."""
    spec = kind_spec(kind)
    if kind == "llm_match":
        # The official OpenEQA judge prompt asks for "Your mark: N" (or a bare digit).
        s = text.strip() if isinstance(text, str) else ""
        m = _MARK.search(s)
        if s.isdigit() or m:
            return spec.schema.validate({"score": int(s if s.isdigit() else m.group(1))})
    return spec.schema.validate(extract_json(kind, text), context)


def fallback_value(kind: str, request: Any = None) -> dict:
    """The conservative answer used when no valid reply was obtained (a fresh dict)."""
    return kind_spec(kind).fallback(request)
