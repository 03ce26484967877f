"""The simulated, scene-grounded VLM: a :class:`~acejax.perception.backend.Backend` that answers
every request kind of :mod:`acejax.perception.kinds` from the images it is given.

What it reads
-------------
- The images of the request, by render key (:mod:`acejax.perception.render_keys`): rendered
  at prompt resolution (360², ``images.prompt_shape``) *with* their instance-id and depth
  buffers, the ids of exactly the pixels shown. Each image becomes a
  :class:`~acejax.perception.simulated.seeing.VisibleInstances`, counted where it was
  rendered: all images of a round in one device call per image shape
  (:mod:`~acejax.perception.simulated.pixels`, integer statistics, so batching changes no
  reply); the house's instance table
  (:class:`~acejax.perception.simulated.seeing.SceneTable`: category, colour and state, the
  look of an instance) is read only for ids in it. Rooms, supports, identities across images
  and the front door are not read: they are judged from the pixels (room from the recognised
  content, "on" from the image's outlines and depth, identity from appearance, the front
  door from its surroundings). An image given as raw pixels has no instance
  buffer: the simulated VLM sees nothing in it (counted in ``stats["opaque_images"]``), so the
  episode loop should name images by render keys.
- The task's structured form (``request.task``): for questions the ``target`` descriptor,
  ``ask`` and ``state_query`` of :mod:`acejax.tasks.eqa` — never ``answer`` or the evidence ids;
  for navigation goals ``target_category`` (or ``category``/``target``), optionally ``color``,
  ``room``, ``support`` (description goals) — never instance ids. An image goal's target is
  what the goal image shows (its largest object, as perceived). Without a structured form an
  object goal's category is the task text, a description's is the longest category name in it.
- The typed request's option lists (candidate labels, proposed answers) and the judge's
  strings — text a real VLM reads in its prompt.

How it answers
--------------
Each visible instance is perceived with the laws of :mod:`acejax.perception.simulated.noise`
(recognition logistic in log apparent area with detail lost at grazing angles and distance,
colour and state needing more pixels, look-alike categories, neighbouring colour names, a
per-view depth-scale error), and each image's place type is judged from the objects and
fixtures recognised through common-sense priors (:mod:`.priors`) and a Gumbel confusion
(:func:`~acejax.perception.simulated.seeing.perceive_place`). An object *matches* the target
when it is recognised with the target's category and the descriptor's colour, support (seen
resting on a recognised object of that category), hanging-above relation (in the image) and
room (not contradicted by the image) agree. Then per kind:

==================  ======================================================================
region_screen       cells holding pixels of objects that may be the target (look-alikes
                    included) or, failing that, its support/anchor; at most 3, most first
crop_verify         sufficient iff a match shows the asked attribute; else, with the
                    preset's overclaim rate when a match is seen, a prior guess
answer_arbitrate    consistent iff more than half the answers agree (judge's equivalence)
object_select       the candidate whose crop's main object (or label, without a crop)
                    matches, the largest in view; -1 if none
object_verify       confirm if a close-range view shows a match that looks like the locked
                    object (category, colour, size, support: look-alikes pass), switch to a
                    nearby candidate matched that way, else reject
visual_point        the largest match's pixel nearest its centroid, jittered (preset)
point_verify        as visual_point over the close-range views (the best view)
task_cue (r)        0.75-0.95 when the target is matched (higher when larger); 0.55 when its
                    support/anchor is; else 0.5 x the context cue: the most telling
                    object in view or the room the image reads as (common-sense
                    priors); + noise
hidden_space (h)    0.55 x open space (share of pixels beyond 3.5 m at the perceived depth
                    scale, or no hit, saturating at 25 %) + 0.45 x doorway evidence (open
                    doors count fully, closed 0.6); + noise
place_type (l)      the judged place type ("unknown" without room-typical objects)
frontier_evidence   useful iff a new view matches the goal
holistic_choice     a snapshot that answers the question (largest), or for a goal the listed
                    object that looks like it (as object_select) and its snapshot; else the
                    frontier with the highest r + h/2
sufficiency         as crop_verify (questions) or "a view matches" (goals), over the views
final_answer        the best readable answer over the views (a location in the room the views
                    show together), else a common-sense guess from the question alone (the
                    blind answer: zero views take the same path)
bbox_localize       the largest match's bounding box, edges jittered
llm_match           normalised answer match (:mod:`acejax.perception.simulated.judge`)
==================  ======================================================================

It never claims an object that is not in the image: every positive answer rests on a visible
instance whose perceived category is the target's (or, in screening, a look-alike of it).
All noise is a deterministic function of (seed, preset, source view, instance) for perception
(a crop of a view re-draws nothing) and of (seed, preset, request content) for scores, so a
repeated request gets the same reply. Every parameter of the error model is in :mod:`.noise`.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import jax
import numpy as np

from acejax.perception.backend import Backend, Completion, Repair, VLMRequest
from acejax.perception.errors import BackendError
from acejax.perception.images import PROMPT_SIZE, ImageRef
from acejax.perception.regions import GRID, image_point_cell
from acejax.perception.render_keys import SceneRenderer, parse_key
from acejax.perception.simulated import priors
from acejax.perception.simulated.judge import grade, same_answer
from acejax.perception.simulated.noise import (SimPreset, could_be_taken_for,
                                               perceived_depth_scale, preset,
                                               recognition_probability, rng_for)
from acejax.perception.simulated.pixels import image_statistics
from acejax.perception.simulated.seeing import (FAR_DEPTH_M, Percept, PlaceReading,
                                                SceneTable, VisibleInstances, from_statistics,
                                                perceive_many, perceive_place, point_jitter,
                                                room_of_views, source_key, statistics_ids,
                                                visible_instances)
from acejax.tasks.eqa import ELECTRIC, USES
from acejax.world import vocab

# 4: Baseline-1's goal-task holistic choice names one of the listed snapshot objects (3D-Mem's
# "Snapshot i, Object j"); every other reply is as in 3.
SIM_VERSION = 4
_IMAGE_TOKENS = 255  # a 360² image at "high" detail: one 512 tile (170) + the overview (85)


@dataclass(frozen=True)
class Seen:
    """One image as the simulated VLM sees it: its statistics, percepts and place reading,
    and nothing of the scene beyond them."""

    vis: VisibleInstances
    percepts: tuple[Percept, ...]
    place: PlaceReading
    depth_scale: float = 1.0

    def resting_on(self, pc: Percept) -> Percept | None:
        """The percept ``pc`` is seen resting on (None if none is seen)."""
        return self.percepts[pc.rests_on] if pc.rests_on >= 0 else None


# Two percepts look like the same object when their apparent sizes differ by less than this
# factor (noise.py, "Identity and relations").
SAME_SIZE_FACTOR = 1.5


def look_alike(a: Percept, sa: Seen, b: Percept, sb: Seen) -> bool:
    """Whether percept ``a`` of image ``sa`` and ``b`` of ``sb`` look like one object: same
    category named, colours not contradicting, apparent sizes within SAME_SIZE_FACTOR, and
    the same kind of support when both are seen resting on something. No instance identity:
    look-alikes are confused."""
    if not (a.recognized and b.recognized) or a.label is None or a.label != b.label:
        return False
    if a.color is not None and b.color is not None and a.color != b.color:
        return False
    if a.size_m > 0 and b.size_m > 0 and max(a.size_m, b.size_m) > SAME_SIZE_FACTOR * min(
            a.size_m, b.size_m):
        return False
    ra, rb = sa.resting_on(a), sb.resting_on(b)
    if ra is not None and rb is not None and ra.recognized and rb.recognized and (
            ra.label != rb.label):
        return False
    return True


@dataclass(frozen=True)
class Target:
    """What a request is about, as the model understands the task (see the module doc)."""

    category: str | None = None
    color: str | None = None
    room: str | None = None
    support: str | None = None
    above: str | None = None
    furniture: bool = False
    entrance: bool = False
    ask: str | None = None  # questions only
    state_query: str | None = None

    @property
    def anchor(self) -> str | None:
        return self.support or self.above


def _longest_name(text: str, names) -> str | None:
    t = f" {text.lower()} "
    hits = [n for n in names if f" {n} " in t or f" {n}s " in t]
    return max(hits, key=len) if hits else None


def _first_name(text: str, names) -> str | None:
    """The vocabulary name that starts earliest in ``text`` (the longest among those)."""
    t = f" {text} "
    hits = [(t.find(f" {n} "), -len(n), n) for n in names if f" {n} " in t]
    return min(hits)[2] if hits else None


_DESC_TAIL = re.compile(r" (?:on|in) the | \(")


def _parse_description(text: str) -> dict:
    """What a goal description says: "the red cup on the counter in the kitchen (open)" ->
    category "cup", color "red", support "counter", room "kitchen" (names the vocabulary
    knows; the head noun phrase before "on the" / "in the" holds category and colour)."""
    t = " ".join(text.lower().replace(",", " ").split())
    head = _DESC_TAIL.split(t, maxsplit=1)[0]
    out = {"category": _first_name(head, vocab.CATEGORY_NAMES),
           "color": _first_name(head, vocab.COLORS)}
    m = re.search(r" on the (.+?)(?= in the | \(|$)", t)
    if m and m.group(1).strip() in vocab.CATEGORIES:
        out["support"] = m.group(1).strip()
    m = re.search(r" in the (.+?)(?= on the | \(|$)", t)
    if m and m.group(1).strip() in vocab.ROOM_TYPES:
        out["room"] = m.group(1).strip()
    return {k: v for k, v in out.items() if v}


def _str_or_none(v) -> str | None:
    return v if isinstance(v, str) and v.strip() else None


def _target_from_dict(d: Mapping[str, Any], **extra) -> Target:
    return Target(category=_str_or_none(d.get("category") or d.get("target_category")),
                  color=_str_or_none(d.get("color")), room=_str_or_none(d.get("room")),
                  support=_str_or_none(d.get("support")), above=_str_or_none(d.get("above")),
                  furniture=bool(d.get("furniture", False)),
                  entrance=bool(d.get("entrance", False)), **extra)


def _above(a: VisibleInstances, ra: int, rb: int) -> bool:
    """Instance row ``ra`` hangs above row ``rb`` in the image: its box ends above b's top
    (with a tenth of b's height of slack) and the two overlap in columns."""
    ax0, ay0, ax1, ay1 = a.bbox[ra]
    bx0, by0, bx1, by1 = a.bbox[rb]
    overlap = min(ax1, bx1) - max(ax0, bx0)
    return ay1 <= by0 + 0.1 * (by1 - by0) and overlap >= 0.3 * min(ax1 - ax0, bx1 - bx0)


class SimulatedVLM(Backend):
    """Scene-grounded VLM stand-in (see the module docstring).

    Args:
        renderer: the :class:`SceneRenderer` holding the houses named by render keys.
        strength: a preset name ("strong", "medium", "weak") or a :class:`SimPreset`.
        seed: seed of all noise.
        prompt_size: prompt resolution (the paper's 360).
        cache_size: perceived images kept (LRU of small summaries).
    """

    # Images rendered per device call on a CPU, so one call's tables come over while the next
    # renders (and what is left over in unpadded power-of-two calls); an accelerator takes the
    # renderer's largest batch, padded.
    CPU_RENDER_CHUNK = 16
    MATCH_MEMO = 1 << 18  # remembered (image, target) matchings before the memo starts over
    in_process = True

    def __init__(self, renderer: SceneRenderer, strength: str | SimPreset = "strong",
                 seed: int = 0, *, prompt_size: int = PROMPT_SIZE, cache_size: int = 4096):
        self.renderer = renderer
        self.preset = preset(strength)
        self.seed = int(seed)
        self.prompt_size = int(prompt_size)
        self.model = f"simulated-{self.preset.name}"
        self.cache_size = int(cache_size)
        self._seen: OrderedDict[str, Seen] = OrderedDict()
        self._tables: dict[str, SceneTable] = {}
        self._digests: dict[str, str] = {}
        self._matched: dict[tuple, tuple[Percept, ...]] = {}  # (image key, target, loose)
        self.stats = {"images_perceived": 0, "opaque_images": 0, "requests": 0}
        self._n_ids: int | None = None  # id slots of the pixel statistics

    def __repr__(self) -> str:
        return f"SimulatedVLM(preset={self.preset.name!r}, seed={self.seed})"

    # ----------------------------------------------------------------- backend API

    def identity(self) -> dict:
        return {"backend": "simulated-vlm", "model": self.model, "version": SIM_VERSION,
                "preset": self.preset.identity(), "seed": self.seed,
                "prompt_size": self.prompt_size}

    def key_extra(self, request: VLMRequest) -> Any:
        scenes = sorted({parse_key(im.render_key).scene for im in request.images
                         if im.render_key is not None})
        return {"task": request.task, "scenes": {s: self.scene_digest(s) for s in scenes}}

    async def prepare(self, requests: Sequence[VLMRequest]) -> None:
        self.see_many([im for r in requests for im in r.images])

    async def complete(self, request: VLMRequest, *, repair: Repair | None = None,
                       timeout_s: float | None = None) -> Completion:
        value = self.answer(request)
        text = json.dumps(value)
        tokens_in = (len(request.prompt) + len(request.system or "")) // 4 + \
            _IMAGE_TOKENS * len(request.images)
        return Completion(text, tokens_in, len(text) // 4 + 1)

    # ----------------------------------------------------------------- perception

    def scene_digest(self, scene: str) -> str:
        """sha256 of a scene's boxes, instance attributes and (mesh scenes) mesh digest
        (enters content keys)."""
        if scene not in self._digests:
            h = self.renderer.house(scene)
            d = hashlib.sha256()
            for a in (h.boxes.lo, h.boxes.hi, h.boxes.instance):
                d.update(np.ascontiguousarray(a).tobytes())
            d.update(json.dumps([(o.category, o.color_name, o.state, o.room_id, o.support_id)
                                 for o in h.instances]).encode())
            # mesh scenes: their boxes are only instance bounds, the mesh is fingerprinted
            # here (empty for procedural houses, whose digests stay as they were)
            d.update(str((h.extras or {}).get("geometry_digest", "")).encode())
            self._digests[scene] = d.hexdigest()[:16]
        return self._digests[scene]

    def _table(self, scene: str) -> SceneTable:
        if scene not in self._tables:
            self._tables[scene] = SceneTable(self.renderer.house(scene))
        return self._tables[scene]

    def _statistics(self, keys: list[str]) -> list[VisibleInstances]:
        """Pixel statistics of render keys, counted where they were rendered: one device call
        per image shape and chunk of images (:func:`.pixels.image_statistics`); only the
        per-instance tables come to the host, while the next chunk renders. In order."""
        if self._n_ids is None:  # every instance id the renderer can draw is below n_ids
            geom = self.renderer.scene
            drawn = geom.instance if hasattr(geom, "instance") else geom.face_instance
            self._n_ids = statistics_ids(int(np.max(np.asarray(drawn), initial=0)))
        out: list[VisibleInstances | None] = [None] * len(keys)
        pending = []

        def collect(rows, stats, Ks, scales, shape):
            stats = jax.device_get(stats)
            for j, i in enumerate(rows):
                k = keys[i]
                out[i] = from_statistics(k, parse_key(k).scene, shape, Ks[j], source_key(k),
                                         {f: v[j] for f, v in stats.items()}, scales[j])

        cpu = jax.default_backend() == "cpu"
        for rows, inst, depth, K, scales in self.renderer.render_on_device(
                keys, self.prompt_size, chunk=self.CPU_RENDER_CHUNK if cpu else None, pad=not cpu):
            far = np.zeros(inst.shape[0], np.float32)
            for j, i in enumerate(rows):
                far[j] = FAR_DEPTH_M / perceived_depth_scale(self.preset, self.seed,
                                                             source_key(keys[i]))
            stats = image_statistics(inst, depth, K, far, n_ids=self._n_ids)
            if pending:  # this chunk is dispatched: bring the last one's tables over meanwhile
                collect(*pending.pop())
            pending.append((rows, stats, K, scales, tuple(inst.shape[1:])))
        while pending:
            collect(*pending.pop())
        return out

    def see_many(self, images: Sequence[ImageRef]) -> list[Seen]:
        """Perceive images (rendering every uncached render key in batches)."""
        keys = [parse_key(im.render_key).encode() for im in images if im.render_key]
        todo = list(dict.fromkeys(k for k in keys if k not in self._seen))
        if todo:
            views = self._statistics(todo)
            percepts = perceive_many(views, [self._table(v.scene) for v in views], self.preset,
                                     self.seed)
            for k, vis, pcs in zip(todo, views, percepts):
                place = perceive_place(vis, pcs, self.preset, self.seed)
                scale = perceived_depth_scale(self.preset, self.seed, vis.source_key)
                self._remember(k, Seen(vis, tuple(pcs), place, scale))
                self.stats["images_perceived"] += 1
        return [self.see(im) for im in images]

    def _remember(self, key: str, seen: Seen) -> None:
        self._seen[key] = seen
        self._seen.move_to_end(key)
        while len(self._seen) > self.cache_size:
            self._seen.popitem(last=False)

    def see(self, image: ImageRef) -> Seen:
        """How the simulated VLM sees one image."""
        if image.render_key is None:
            self.stats["opaque_images"] += 1
            empty = visible_instances(image.digest, "", np.full((1, 1), -1, np.int32),
                                      np.zeros((1, 1), np.float32))
            return Seen(empty, (), PlaceReading("unknown", {}))
        k = parse_key(image.render_key).encode()
        seen = self._seen.get(k)
        if seen is None:
            return self.see_many([image])[0]
        self._seen.move_to_end(k)
        return seen

    # ----------------------------------------------------------------- the task

    def target(self, task) -> Target:
        """The task as the model understands it (never reads answers or instance ids)."""
        if task is None:
            return Target()
        s = dict(task.structured or {})
        if task.kind == "question":
            t = s.get("target")
            if isinstance(t, Mapping):
                return _target_from_dict(t, ask=_str_or_none(s.get("ask")),
                                         state_query=_str_or_none(s.get("state_query")))
            return Target(category=_longest_name(task.text, vocab.CATEGORY_NAMES))
        if task.kind == "image":
            if task.image is not None and task.image.render_key is not None:
                main = self._main_object(self.see(task.image))
                if main is None:
                    return Target()
                return Target(category=main.label, color=main.color)
        t = s.get("target")
        if isinstance(t, Mapping):
            return _target_from_dict(t)
        cat = _str_or_none(s.get("target_category") or s.get("category")
                           or (t if isinstance(t, str) else None))
        if task.kind == "description":
            said = _parse_description(task.text)
            pick = lambda k: _str_or_none(s.get(k)) or said.get(k)
            return Target(category=cat or said.get("category"), color=pick("color"),
                          room=pick("room"), support=pick("support"))
        return Target(category=cat or (task.text.strip().lower() or None))

    @staticmethod
    def _main_object(seen: Seen) -> Percept | None:
        """The object an image is about (an object crop or a goal image is centred on it):
        the one covering most of the central grid cell, a quarter of its whole area added so
        a big object just off-centre still wins over a sliver; None if not recognised."""
        objs = [p for p in seen.percepts if not p.structure]
        if not objs:
            return None
        score = lambda p: (float(seen.vis.cells[p.row, 4]) + 0.25 * float(seen.vis.count[p.row]),
                           -p.instance)
        best = max(objs, key=score)
        return best if best.recognized else None

    def _support_ok(self, seen: Seen, pc: Percept, want: str, loose: bool) -> bool:
        sp = seen.resting_on(pc)
        if sp is None or not sp.recognized or sp.label is None:
            return False
        return sp.label == want or (loose and could_be_taken_for(want, sp.label))

    def matches(self, seen: Seen, pc: Percept, t: Target, loose: bool = False) -> bool:
        """Is visible percept ``pc`` the target? ``loose`` (screening) also accepts
        look-alikes of the category and unread colours."""
        if pc.structure or not pc.recognized or pc.label is None:
            return False
        if t.category is not None and not (pc.label == t.category or (
                loose and could_be_taken_for(t.category, pc.label))):
            return False
        if t.furniture and not priors.is_furniture(pc.label):
            return False
        if t.entrance and not pc.front_door:
            return False
        if t.color is not None and pc.color != t.color and not (loose and pc.color is None):
            return False
        if t.room is not None and seen.place.q:
            q = seen.place.q
            if q.get(t.room, 0.0) < 0.1 * max(q.values()):
                return False  # the image clearly shows another kind of room
        if t.support is not None and not self._support_ok(seen, pc, t.support, loose):
            return False
        if t.above is not None:
            below = [o for o in seen.percepts if o.recognized and not o.structure
                     and o.label == t.above and o.instance != pc.instance]
            if not any(_above(seen.vis, pc.row, o.row) for o in below):
                return False
        return True

    def _matches(self, seen: Seen, t: Target, loose: bool = False) -> tuple[Percept, ...]:
        """Matching percepts, largest first (remembered per image and target: the same
        snapshots are screened for the same question at step after step)."""
        if t.category is None and t.color is None and t.anchor is None and not t.entrance:
            return ()
        memo = (seen.vis.key, t, loose)
        m = self._matched.get(memo)
        if m is None:
            m = tuple(sorted((p for p in seen.percepts if self.matches(seen, p, t, loose)),
                             key=lambda p: (-p.area, p.instance)))
            if len(self._matched) >= self.MATCH_MEMO:
                self._matched.clear()
            self._matched[memo] = m
        return m

    def read_answer(self, seen: Seen, pc: Percept, t: Target,
                    room: str | None = None) -> str | None:
        """The answer to question ``t`` that percept ``pc`` shows, or None if not readable;
        ``room``: the room type the request's images show together (default: this image's)."""
        ask = t.ask or "category"
        if ask == "category":
            return pc.label
        if ask == "color":
            return pc.color
        if ask == "state":
            if pc.state is None:
                return None
            if t.state_query:
                return "yes" if pc.state == t.state_query else "no"
            return pc.state
        if ask == "location":
            place = room if room is not None else room_of_views([seen.place])
            sp = seen.resting_on(pc)
            if sp is not None and sp.recognized and not sp.structure:
                return f"on the {sp.label}" + (f" in the {place}" if place else "")
            return f"in the {place}" if place else None
        if ask == "use":
            return USES.get(pc.label)
        if ask == "electric":
            e = ELECTRIC.get(pc.label)
            return None if e is None else ("yes" if e else "no")
        return None

    def guess(self, t: Target) -> str:
        """A blind answer from common sense (:mod:`.priors`): what a model says without
        visual support, from the task text alone."""
        ask = t.ask or "category"
        cat = t.category or priors.likely_category(
            t.room, on_something=t.support is not None, on_wall=t.above is not None,
            furniture=t.furniture)
        if ask == "color":
            return priors.likely_color(cat)
        if ask == "state":
            usual = priors.likely_state(cat)
            if t.state_query:
                return priors.DEFAULT_YES_NO if usual is None else (
                    "yes" if t.state_query == usual else "no")
            return usual or priors.DEFAULT_YES_NO
        if ask == "location":
            return f"in the {priors.likely_room(cat)}"
        if ask == "use":
            return USES.get(cat, priors.FALLBACK_USE)
        if ask == "electric":
            return "yes" if ELECTRIC.get(cat, False) else "no"
        return cat

    # ----------------------------------------------------------------- helpers

    def _request_rng(self, request: VLMRequest, *salt) -> np.random.Generator:
        material = json.dumps({"k": request.key_material(), "t": request.task},
                              sort_keys=True, default=str)
        return rng_for(self.seed, self.preset.name, material, *salt)

    def _score(self, value: float, rng: np.random.Generator) -> float:
        v = value + rng.normal(0.0, self.preset.score_noise)
        return float(np.clip(np.round(np.clip(v, 0.0, 1.0) * 20.0) / 20.0, 0.0, 1.0))

    def _point(self, seen: Seen, pc: Percept, salt: str) -> tuple[int, list[float], tuple]:
        """(cell, point within the cell, image point) of a pointed location on ``pc``."""
        dx, dy = point_jitter(seen.vis, pc.row, self.preset, self.seed, salt)
        u, v = seen.vis.normalized_point(pc.row, dx, dy)
        cell = int(image_point_cell(u, v))
        row, col = divmod(cell, GRID)
        x = float(np.clip(u * GRID - col, 0.0, 1.0))
        y = float(np.clip(v * GRID - row, 0.0, 1.0))
        return cell, [round(x, 4), round(y, 4)], (u, v)

    def cue_score(self, seen: Seen, t: Target) -> float:
        """r before noise (Eq. 18): 0.75-0.95 when the target is matched (more when larger);
        0.55 when its support/anchor is recognised; else 0.5 x the context cue: the stronger
        of the most telling object recognised (the common-sense co-occurrence of the target
        with it, :func:`.priors.cooccurrence`) and the room the image reads as (its belief q
        over room types weighting the target's typicality there); when the question names a
        room, the belief that the image shows one. Many weak cues do not add up to a strong
        one: a cluttered view of the wrong room stays low."""
        m = self._matches(seen, t)
        if m:
            p = self.preset
            q = recognition_probability(m[0].area, p.a50_px, p.slope, p.p_max) / p.p_max
            return 0.75 + 0.2 * float(q)
        objs = [o for o in seen.percepts if o.recognized and not o.structure and o.label]
        if t.anchor is not None and any(o.label == t.anchor for o in objs):
            return 0.55
        want = [c for c in (t.category, t.anchor) if c is not None]
        rooms = {r: q for r, q in seen.place.q.items() if r in priors.ROOMS}
        cues = [0.0]
        for c in want:
            cues += [priors.cooccurrence(c, o.label) for o in objs if o.label != c]
            cues.append(sum(q * priors.typicality(c, r) for r, q in rooms.items()))
        if t.room is not None:
            cues.append(seen.place.q.get(t.room, 0.0))
        return 0.5 * max(cues)

    def hidden_score(self, seen: Seen) -> float:
        """h before noise (Eq. 19): 0.55 x open space (the share of pixels showing no surface
        or one farther than 3.5 m at the perceived depth scale, saturating at 25 %) + 0.45 x
        doorways (the area of recognised doors, open ones fully, closed ones at 0.6,
        saturating at 4 % of the image)."""
        open_depth = min(1.0, seen.vis.far_share / 0.25)
        doors = 0.0
        for pc in seen.percepts:
            if pc.recognized and pc.label == "door":
                doors += (1.0 if pc.state == "open" else 0.6) * pc.area
        door_sig = min(1.0, doors / (0.04 * PROMPT_SIZE * PROMPT_SIZE))
        return 0.55 * open_depth + 0.45 * door_sig

    def _answerable(self, seen: Seen, t: Target, room: str | None = None):
        """(percept, answer) of the largest match whose answer is readable, else (largest
        match or None, None)."""
        m = self._matches(seen, t)
        for pc in m:
            a = self.read_answer(seen, pc, t, room)
            if a:
                return pc, a
        return (m[0] if m else None), None

    def _claim(self, seen: Seen, t: Target, rng,
               room: str | None = None) -> tuple[bool, str, float]:
        """(sufficient, answer, area) for one image of a question (``room``: as read from
        all of the request's images)."""
        pc, a = self._answerable(seen, t, room)
        if a is not None:
            return True, a, pc.area
        if pc is not None and rng.random() < self.preset.overclaim:
            return True, self.guess(t), pc.area
        return False, "", 0.0

    # ----------------------------------------------------------------- kinds

    def answer(self, request: VLMRequest) -> dict:
        """The reply value of ``request`` (a dict that satisfies its kind's schema)."""
        spec = request.spec
        if spec is None:
            raise BackendError(f"simulated VLM: request of kind {request.kind!r} has no typed "
                               "spec (build requests through PromptLibrary)", retryable=False)
        handler = getattr(self, f"_k_{request.kind}", None)
        if handler is None:
            raise BackendError(f"simulated VLM: unknown kind {request.kind!r}", retryable=False)
        self.stats["requests"] += 1
        self.see_many(request.images)  # render what prepare() did not, in one batch
        return handler(spec, request)

    def _k_region_screen(self, spec, request):
        seen = self.see(spec.snapshot)
        t = self.target(spec.task)
        rel = self._matches(seen, t, loose=True)
        if not rel and t.anchor is not None:
            rel = [o for o in seen.percepts if o.recognized and not o.structure and (
                o.label == t.anchor or could_be_taken_for(t.anchor, o.label))]
        mass = np.zeros(seen.vis.cells.shape[1], np.float64)
        for pc in rel:
            c = seen.vis.cells[pc.row].astype(np.float64)
            keep = c >= max(0.15 * c.sum(), 20.0)
            mass += np.where(keep, c, 0.0)
        order = [int(k) for k in np.argsort(-mass, kind="stable") if mass[k] > 0]
        return {"cells": order[:3]}

    def _k_crop_verify(self, spec, request):
        ok, a, _ = self._claim(self.see(spec.crop), self.target(spec.task),
                               self._request_rng(request, "claim"))
        return {"sufficient": ok, "answer": a if ok else ""}

    def _k_answer_arbitrate(self, spec, request):
        answers = list(spec.answers)
        groups: list[list[int]] = []
        for i, a in enumerate(answers):
            if not a.strip():
                continue
            for g in groups:
                if same_answer(answers[g[0]], a):
                    g.append(i)
                    break
            else:
                groups.append([i])
        if groups:
            best = max(groups, key=lambda g: (len(g), -g[0]))
            if 2 * len(best) > len(answers):
                return {"consistent": True, "answer": answers[best[0]].strip(),
                        "support": sorted(best)}
        return {"consistent": False, "answer": "", "support": []}

    def _k_object_select(self, spec, request):
        return {"choice": self._best_candidate(spec.snapshots, spec.candidates,
                                               self.target(spec.task))}

    def _best_candidate(self, snapshots, candidates, t: Target) -> int:
        """The candidate object that looks most like the target (largest matching area of
        its crop's main object; without a crop, its label against the target's category and
        the snapshot it is in), or -1 when none does."""
        best, best_area = -1, 0.0
        for j, cand in enumerate(candidates):
            area = 0.0
            if cand.crop is not None:
                seen = self.see(cand.crop)
                main = self._main_object(seen)
                if main is not None and self.matches(seen, main, t):
                    area = main.area
            elif t.category is not None and cand.label.strip().lower() == t.category:
                m = self._matches(self.see(snapshots[cand.snapshot]), t)
                area = m[0].area if m else 0.0
            if area > best_area:
                best, best_area = j, area
        return best

    def _look_of(self, cand) -> tuple[Percept, Seen] | None:
        """The object a candidate's crop is about, as it looks (None without a crop or when
        its main object is not recognised)."""
        if cand.crop is None:
            return None
        seen = self.see(cand.crop)
        main = self._main_object(seen)
        return None if main is None else (main, seen)

    def _k_object_verify(self, spec, request):
        t = self.target(spec.task)
        views = [self.see(v) for v in spec.views]

        def matched_area(look):
            """Largest area of a close-range percept that matches the target and looks like
            the candidate (appearance only: a look-alike passes for it)."""
            pc0, seen0 = look
            best = 0.0
            for seen in views:
                for pc in self._matches(seen, t):
                    if look_alike(pc0, seen0, pc, seen):
                        best = max(best, pc.area)
            return best

        any_match = max((m[0].area for s in views for m in [self._matches(s, t)] if m),
                        default=0.0)
        locked = self._look_of(spec.locked)
        if locked is not None:
            if matched_area(locked) > 0:
                return {"decision": "confirm", "switch_to": None}
        elif any_match > 0 and spec.locked.label.strip().lower() == t.category:
            return {"decision": "confirm", "switch_to": None}
        best, best_area = None, 0.0
        for k, nb in enumerate(spec.nearby):
            look = self._look_of(nb)
            if look is not None:
                area = matched_area(look)
            else:
                area = any_match if nb.label.strip().lower() == t.category else 0.0
            if area > best_area:
                best, best_area = k, area
        if best is not None:
            return {"decision": "switch", "switch_to": best}
        return {"decision": "reject", "switch_to": None}

    def _k_visual_point(self, spec, request):
        seen = self.see(spec.view)
        m = self._matches(seen, self.target(spec.task))
        if not m:
            return {"found": False, "cell": None, "point": None}
        cell, point, _ = self._point(seen, m[0], "visual_point")
        return {"found": True, "cell": cell, "point": point}

    def _k_point_verify(self, spec, request):
        t = self.target(spec.task)
        best = None
        for i, v in enumerate(spec.views):
            seen = self.see(v)
            m = self._matches(seen, t)
            if m and (best is None or m[0].area > best[2].area):
                best = (i, seen, m[0])
        if best is None:
            return {"verified": False, "image": None, "cell": None, "point": None}
        i, seen, pc = best
        cell, point, _ = self._point(seen, pc, "point_verify")
        return {"verified": True, "image": i, "cell": cell, "point": point}

    def _k_task_cue(self, spec, request):
        r = self.cue_score(self.see(spec.view), self.target(spec.task))
        return {"score": self._score(r, self._request_rng(request, "r"))}

    def _k_hidden_space(self, spec, request):
        h = self.hidden_score(self.see(spec.view))
        return {"score": self._score(h, self._request_rng(request, "h"))}

    def _k_place_type(self, spec, request):
        return {"place": self.see(spec.view).place.place}

    def _k_frontier_evidence(self, spec, request):
        t = self.target(spec.task)
        return {"useful": any(self._matches(self.see(v), t) for v in spec.views)}

    def _best_claim(self, images, t: Target, question: bool, rng):
        """(index, area, answer) of the image with the largest claim, None if none claims:
        for a question a readable (or overclaimed) answer, the room read from all the images
        together; for a goal a match."""
        room = room_of_views([self.see(v).place for v in images]) if question else None
        best = None
        for i, v in enumerate(images):
            seen = self.see(v)
            if question:
                ok, a, area = self._claim(seen, t, rng, room)
            else:
                m = self._matches(seen, t)
                ok, a, area = bool(m), "", (m[0].area if m else 0.0)
            if ok and (best is None or area > best[1]):
                best = (i, area, a)
        return best

    def _k_holistic_choice(self, spec, request):
        t = self.target(spec.task)
        question = spec.task.is_question
        if question:
            best = self._best_claim(spec.snapshots, t, question,
                                    self._request_rng(request, "claim"))
            if best is not None:
                return {"choice": "snapshot", "index": best[0], "answer": best[2]}
        else:
            # A goal's snapshot is chosen through the listed object it shows, by the same
            # reading of the crops as Eq. 9's object selection.
            j = self._best_candidate(spec.snapshots, spec.objects, t)
            if j >= 0:
                return {"choice": "snapshot", "index": spec.objects[j].snapshot, "object": j,
                        "answer": ""}
        if spec.frontiers:
            scores = []
            for i, f in enumerate(spec.frontiers):
                seen = self.see(f)
                g = self._request_rng(request, "frontier", i)
                scores.append(self._score(self.cue_score(seen, t), g)
                              + 0.5 * self._score(self.hidden_score(seen), g))
            return {"choice": "frontier", "index": int(np.argmax(scores)), "answer": ""}
        if question or not spec.objects:
            return {"choice": "snapshot", "index": 0,
                    "answer": self.guess(t) if question else ""}
        # nothing left to explore and no object read as the goal: the most confident one
        return {"choice": "snapshot", "index": spec.objects[0].snapshot, "object": 0,
                "answer": ""}

    def _k_sufficiency(self, spec, request):
        t = self.target(spec.task)
        best = self._best_claim(spec.views, t, spec.task.is_question,
                                self._request_rng(request, "claim"))
        if best is None:
            return {"sufficient": False, "image": None, "answer": ""}
        return {"sufficient": True, "image": best[0], "answer": best[2]}

    def _k_final_answer(self, spec, request):
        t = self.target(spec.task)
        room = room_of_views([self.see(v).place for v in spec.views])
        best = None
        for v in spec.views:
            seen = self.see(v)
            pc, a = self._answerable(seen, t, room)
            if a is not None and (best is None or pc.area > best[0]):
                best = (pc.area, a)
        return {"answer": best[1] if best is not None else self.guess(t)}

    def _k_bbox_localize(self, spec, request):
        seen = self.see(spec.view)
        m = self._matches(seen, self.target(spec.task))
        if not m:
            return {"found": False, "bbox": None}
        pc = m[0]
        h, w = seen.vis.shape
        x0, y0, x1, y1 = (float(v) for v in seen.vis.bbox[pc.row])
        radius = math.sqrt(float(seen.vis.count[pc.row]) / math.pi)
        g = rng_for(self.seed, self.preset.name, seen.vis.key, pc.instance, "bbox")
        j = g.normal(0.0, self.preset.point_jitter * radius, 4)
        x0, x1 = sorted((x0 + j[0], x1 + j[2]))
        y0, y1 = sorted((y0 + j[1], y1 + j[3]))
        x0, x1 = np.clip([x0, max(x1, x0 + 1.0)], 0, w - 1) / max(w - 1, 1)
        y0, y1 = np.clip([y0, max(y1, y0 + 1.0)], 0, h - 1) / max(h - 1, 1)
        if not (x0 < x1 and y0 < y1):  # a box squeezed against the image edge
            x0, x1 = min(x0, 1.0 - 1e-3), max(x1, min(x0, 1.0 - 1e-3) + 1e-3)
            y0, y1 = min(y0, 1.0 - 1e-3), max(y1, min(y0, 1.0 - 1e-3) + 1e-3)
        return {"found": True, "bbox": [round(float(x0), 4), round(float(y0), 4),
                                        round(float(x1), 4), round(float(y1), 4)]}

    def _k_llm_match(self, spec, request):
        return {"score": grade(spec.prediction, spec.answer, spec.extra_answers)}
