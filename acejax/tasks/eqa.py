"""EQA questions generated from a procedural house's ground truth (A-EQA-like).

Seven categories as in A-EQA (``episodes.EQA_CATEGORIES``), mixed as in the 184-question
split (:data:`AEQA_184_COUNTS`). Every question names its target by a *descriptor* that picks
exactly one instance of the house (category + room, colour + support, ...), or, for
functional questions, a category of which any instance answers it.

Structured form (``EQAQuestion.structured``; the simulated VLM reads ``target``, ``ask`` and
``state_query`` — never ``answer`` or the evidence ids)::

    {
      "type":   "recognition" | "attribute" | "state" | "localization" | "spatial"
                | "functional" | "knowledge",
      "category": the A-EQA category,
      "target": {                       # how the asked-about object is recognised
        "category": str | None,         #   its category (None: to be recognised)
        "color":    str | None,         #   its colour name (vocab.COLORS)
        "room":     str | None,         #   the type of the room it is in
        "support":  str | None,         #   the category it stands on
        "above":    str | None,         #   the category it hangs above
        "furniture": bool,              #   a large piece of furniture
        "entrance": bool                #   the house's front door
      },
      "ask": "category" | "color" | "state" | "location" | "use" | "electric",
      "state_query": str | None,        # ask == "state": the state asked about (yes/no)
      "answer": str,                    # the answer key (also EQAQuestion.answer)
      "evidence_instance_ids": [int],   # instances that show the answer
      "anchor_instance_ids": [int]      # instances the descriptor refers to (support, ...)
    }

Answers: "category" → the category name; "color" → the colour name; "state" → "yes"/"no";
"location" → "on the <support> in the <room>" or "in the <room>"; "use" → :data:`USES` of the
category; "electric" → "yes"/"no" (:data:`ELECTRIC`).

An answerable question's evidence object has at least one goal view point (a reachable cell
within 1 m with line of sight, ``acejax.world.viewpoints``); the reference path length is the
geodesic distance from the start to the nearest view point of the evidence
(``acejax.world.geodesic``). Everything is deterministic in (house, seed).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Callable, Mapping, Sequence

import jax.numpy as jnp
import numpy as np

from acejax.tasks.episodes import EQA_CATEGORIES, EQAQuestion
from acejax.world import vocab
from acejax.world.geodesic import distance_fields
from acejax.world.navgrid import NavGrid, navgrid
from acejax.world.types import House
from acejax.world.viewpoints import object_view_points

# Category mix of A-EQA's 184-question split (aeqa_questions-184.json).
AEQA_184_COUNTS: dict[str, int] = {
    "object localization": 35,
    "attribute recognition": 33,
    "world knowledge": 28,
    "object state recognition": 27,
    "object recognition": 25,
    "spatial understanding": 19,
    "functional reasoning": 17,
}
QUESTION_TYPES = {
    "object recognition": "recognition",
    "attribute recognition": "attribute",
    "object state recognition": "state",
    "object localization": "localization",
    "spatial understanding": "spatial",
    "functional reasoning": "functional",
    "world knowledge": "knowledge",
}

# What each category is for (world knowledge shared by the answer key and the simulated VLM).
USES: dict[str, str] = {
    "bed": "sleeping", "nightstand": "keeping things by the bed", "wardrobe": "storing clothes",
    "dresser": "storing clothes", "sofa": "sitting", "armchair": "sitting",
    "coffee table": "putting drinks on", "tv stand": "holding the tv",
    "dining table": "eating meals", "chair": "sitting", "desk": "working",
    "office chair": "sitting at a desk", "bookshelf": "storing books",
    "cabinet": "storing things", "counter": "preparing food", "refrigerator": "keeping food cold",
    "stove": "cooking", "sink": "washing", "dishwasher": "washing dishes",
    "washing machine": "washing clothes", "toilet": "going to the toilet",
    "bathtub": "taking a bath", "shower": "taking a shower", "shelf": "storing things",
    "shoe rack": "storing shoes", "coat rack": "hanging coats", "bench": "sitting",
    "trash can": "throwing away rubbish", "floor lamp": "lighting", "potted plant": "decoration",
    "rug": "covering the floor", "radiator": "heating the room", "piano": "playing music",
    "ottoman": "resting your feet", "fireplace": "heating the room", "stool": "sitting",
    "laundry basket": "holding dirty laundry", "window": "letting light in",
    "curtain": "blocking light", "picture": "decoration", "mirror": "checking your appearance",
    "clock": "telling the time", "towel": "drying yourself", "tv": "watching shows",
    "pillow": "resting your head", "cup": "drinking", "mug": "drinking hot drinks",
    "bowl": "eating soup or cereal", "plate": "eating food", "bottle": "holding liquid",
    "book": "reading", "remote": "controlling the tv", "laptop": "computing",
    "monitor": "displaying a computer screen", "keyboard": "typing",
    "microwave": "heating food", "toaster": "toasting bread", "kettle": "boiling water",
    "coffee machine": "making coffee", "pot": "cooking", "vase": "holding flowers",
    "plant": "decoration", "lamp": "lighting", "candle": "lighting", "box": "storing things",
    "basket": "storing things", "soap": "washing hands", "toilet paper": "wiping",
    "shoes": "wearing on your feet", "stuffed animal": "playing",
}
# Clear-cut answers to "is it an electrical appliance?" (ambiguous categories are not asked).
ELECTRIC: dict[str, bool] = {
    **{c: True for c in ("tv", "lamp", "floor lamp", "laptop", "monitor", "microwave", "toaster",
                         "kettle", "coffee machine", "refrigerator", "dishwasher",
                         "washing machine", "stove")},
    **{c: False for c in ("sofa", "bed", "chair", "armchair", "bookshelf", "cabinet", "dresser",
                          "coffee table", "dining table", "desk", "rug", "pillow", "vase",
                          "plant", "potted plant", "book", "cup", "mug", "bowl", "plate",
                          "bottle", "towel", "curtain", "picture", "basket", "box", "bench",
                          "stool", "ottoman", "wardrobe", "nightstand", "shelf", "shoe rack",
                          "coat rack", "bathtub", "toilet", "sink", "trash can", "candle",
                          "soap", "mirror", "laundry basket")},
}
# Functional questions: what one wants to do -> the category that serves it.
FUNCTIONS: dict[str, str] = {
    "sleep": "bed", "wash my hands": "sink", "take a bath": "bathtub",
    "take a shower": "shower", "keep my food cold": "refrigerator",
    "heat up leftovers": "microwave", "make toast": "toaster", "boil water for tea": "kettle",
    "make a coffee": "coffee machine", "cook a meal": "stove",
    "wash the dishes without doing it by hand": "dishwasher",
    "wash my clothes": "washing machine", "check my appearance": "mirror",
    "throw away rubbish": "trash can", "hang my coat": "coat rack",
    "put my shoes away": "shoe rack", "find a book to read": "bookshelf",
    "work on my laptop at a proper desk": "desk", "watch a movie": "tv",
    "play some music": "piano", "warm up by a fire": "fireplace",
    "put my dirty clothes": "laundry basket", "check the time": "clock",
    "eat dinner with my family": "dining table", "store my clothes": "wardrobe",
}
STATE_PHRASES: dict[str, str] = {"on": "turned on", "off": "turned off", "open": "open",
                                 "closed": "closed", "up": "up", "down": "down"}

_LARGE = set(vocab.LARGE_CATEGORIES)
_SMALL = set(vocab.SMALL_CATEGORIES)


class EQAGenerationError(ValueError):
    """Bad arguments to the EQA generator (the message names the argument)."""


def aeqa_category_counts(n: int) -> dict[str, int]:
    """Questions per category for ``n`` questions in A-EQA-184's proportions (largest
    remainder; ties broken by the order of ``AEQA_184_COUNTS``)."""
    if n < 0:
        raise EQAGenerationError(f"n={n}: must be >= 0")
    total = sum(AEQA_184_COUNTS.values())
    exact = {c: n * k / total for c, k in AEQA_184_COUNTS.items()}
    counts = {c: int(v) for c, v in exact.items()}
    order = sorted(AEQA_184_COUNTS, key=lambda c: (-(exact[c] - counts[c]),
                                                   list(AEQA_184_COUNTS).index(c)))
    for c in order[: n - sum(counts.values())]:
        counts[c] += 1
    return {c: counts[c] for c in EQA_CATEGORIES}


def _target(**kw) -> dict:
    t = {"category": None, "color": None, "room": None, "support": None, "above": None,
         "furniture": False, "entrance": False}
    t.update(kw)
    return t


class _HouseFacts:
    """Ground truth of one house in the form the question templates need."""

    def __init__(self, house: House):
        self.house = house
        rooms = {r.id: r.type for r in house.rooms}
        self.objects = [o for o in house.objects if o.room_id in rooms]
        self.room = {o.id: rooms[o.room_id] for o in self.objects}
        self.inst = {o.id: o for o in house.instances}
        self.support_cat = {o.id: (self.inst[o.support_id].category if o.support_id >= 0
                                   and o.support_id in self.inst else None)
                            for o in self.objects}
        ent = (house.extras or {}).get("entrance", {}) or {}
        self.entrance_door = int(ent.get("door", -1)) if isinstance(ent, dict) else -1

    def count(self, pred) -> int:
        return sum(1 for o in self.objects if pred(o))


def _phrase_room(room: str) -> str:
    return f"the {room}"


def _candidates(f: _HouseFacts, category: str) -> list[dict]:
    """Every question of ``category`` the house supports (unique descriptors only)."""
    out: list[dict] = []
    kind = QUESTION_TYPES[category]
    add = lambda **q: out.append({"type": kind, "category": category, "anchors": [], **q})
    for o in f.objects:
        room, sup = f.room[o.id], f.support_cat[o.id]
        cat, col = o.category, o.color_name
        uniq_cat_room = f.count(lambda x: x.category == cat and f.room[x.id] == room) == 1
        uniq_col_sup = sup is not None and col and f.count(
            lambda x: x.color_name == col and f.support_cat[x.id] == sup
            and f.room[x.id] == room) == 1
        if kind == "attribute" and col and uniq_cat_room and cat != "rug":
            add(text=f"What color is the {cat} in {_phrase_room(room)}?",
                target=_target(category=cat, room=room), ask="color", answer=col,
                evidence=[o.id])
        elif kind in ("recognition", "knowledge") and uniq_col_sup:
            s_id = o.support_id
            if kind == "recognition":
                add(text=f"What is the {col} object on the {sup} in {_phrase_room(room)}?",
                    target=_target(color=col, support=sup, room=room), ask="category",
                    answer=cat, evidence=[o.id], anchors=[s_id])
            elif cat in USES:
                add(text=f"What can the {col} object on the {sup} in {_phrase_room(room)} "
                         "be used for?",
                    target=_target(color=col, support=sup, room=room), ask="use",
                    answer=USES[cat], evidence=[o.id], anchors=[s_id])
        if kind == "recognition" and cat in _LARGE and col and f.count(
                lambda x: x.category in _LARGE and x.color_name == col
                and f.room[x.id] == room) == 1:
            add(text=f"What is the {col} piece of furniture in {_phrase_room(room)}?",
                target=_target(color=col, room=room, furniture=True), ask="category",
                answer=cat, evidence=[o.id])
        if kind == "knowledge" and cat in ELECTRIC:
            # The object is named by what it looks like, not by its category: the answer
            # needs both recognising it and knowing what it is.
            elec = "yes" if ELECTRIC[cat] else "no"
            if uniq_col_sup:
                add(text=f"Is the {col} object on the {sup} in {_phrase_room(room)} an "
                         "electrical appliance?",
                    target=_target(color=col, support=sup, room=room), ask="electric",
                    answer=elec, evidence=[o.id], anchors=[o.support_id])
            elif cat in _LARGE and col and f.count(
                    lambda x: x.category in _LARGE and x.color_name == col
                    and f.room[x.id] == room) == 1:
                add(text=f"Is the {col} piece of furniture in {_phrase_room(room)} an "
                         "electrical appliance?",
                    target=_target(color=col, room=room, furniture=True), ask="electric",
                    answer=elec, evidence=[o.id])
        if kind == "state" and o.state and uniq_cat_room and cat != "door":
            states = vocab.CATEGORIES[cat].states
            for s in states:
                noun = "toilet seat" if cat == "toilet" else cat
                add(text=f"Is the {noun} in {_phrase_room(room)} {STATE_PHRASES[s]}?",
                    target=_target(category=cat, room=room), ask="state", state_query=s,
                    answer="yes" if o.state == s else "no", evidence=[o.id])
        if kind == "localization":
            uniq_cat = f.count(lambda x: x.category == cat) == 1
            uniq_col_cat = col and f.count(lambda x: x.category == cat
                                           and x.color_name == col) == 1
            if uniq_cat or uniq_col_cat:
                name = cat if uniq_cat else f"{col} {cat}"
                tgt = _target(category=cat, color=None if uniq_cat else col)
                if sup is not None:
                    ans, extra = f"on the {sup} in the {room}", (f"on the {sup}",
                                                                 f"in the {room}")
                    anchors = [o.support_id]
                else:
                    ans, extra, anchors = f"in the {room}", (), []
                add(text=f"Where is the {name}?", target=tgt, ask="location", answer=ans,
                    extra=extra, evidence=[o.id], anchors=anchors)
        if kind == "spatial":
            on_it = [x for x in f.objects if x.support_id == o.id]
            if len(on_it) == 1 and uniq_cat_room:
                x = on_it[0]
                add(text=f"What is on the {cat} in {_phrase_room(room)}?",
                    target=_target(support=cat, room=room), ask="category", answer=x.category,
                    evidence=[x.id], anchors=[o.id])
            above = _hanging_above(f, o) if cat in _LARGE and uniq_cat_room else []
            if len(above) == 1:
                x = above[0]
                add(text=f"What is hanging on the wall above the {cat} in "
                         f"{_phrase_room(room)}?",
                    target=_target(above=cat, room=room), ask="category", answer=x.category,
                    evidence=[x.id], anchors=[o.id])
    if kind == "state" and f.entrance_door >= 0:
        d = f.inst[f.entrance_door]
        for s in ("open", "closed"):
            add(text=f"Is the front door {s}?", target=_target(category="door", entrance=True),
                ask="state", state_query=s, answer="yes" if d.state == s else "no",
                evidence=[d.id])
    if kind == "functional":
        present = {o.category for o in f.objects}
        for want, cat in FUNCTIONS.items():
            if cat in present:
                ids = [o.id for o in f.objects if o.category == cat]
                extra = tuple(sorted({f"the {cat} in the {f.room[i]}" for i in ids}))
                add(text=f"Where can I {want}?", target=_target(category=cat), ask="category",
                    answer=cat, extra=extra, evidence=ids)
    return out


def _hanging_above(f: _HouseFacts, furniture) -> list:
    """Wall-mounted objects of the same room hanging over ``furniture``'s footprint edge."""
    b = f.house.boxes
    fid = np.asarray(furniture.box_ids, np.int64)
    flo, fhi = b.lo[fid].min(0), b.hi[fid].max(0)
    out = []
    for x in f.objects:
        c = vocab.CATEGORIES.get(x.category)
        if c is None or c.placement != vocab.WALL_MOUNT or x.room_id != furniture.room_id:
            continue
        if x.category in ("curtain", "window"):
            continue
        xid = np.asarray(x.box_ids, np.int64)
        xlo, xhi = b.lo[xid].min(0), b.hi[xid].max(0)
        over = np.minimum(xhi[:2], fhi[:2] + 0.3) - np.maximum(xlo[:2], flo[:2] - 0.3)
        if np.all(over > 0) and xlo[2] >= fhi[2]:
            out.append(x)
    return out


def _answer_group(q: dict) -> tuple[str, float]:
    """(group, weight) for interleaving: yes/no answers alternate, and open answers ("use")
    come as often as both yes/no groups together."""
    if q["answer"] in ("yes", "no"):
        return f"{q['ask']}:{q['answer']}", 1.0
    return q["ask"], 2.0


def _interleave(cands: list[dict], rng: np.random.Generator) -> list[dict]:
    """Candidates in a seeded random order, round-robin over answer groups so yes/no
    questions are balanced (a house with many "no" candidates does not make "no" the
    majority answer)."""
    order = rng.permutation(len(cands))
    rank: dict[str, int] = {}
    keyed = []
    for pos, k in enumerate(order):
        g, w = _answer_group(cands[int(k)])
        r = rank.get(g, 0)
        rank[g] = r + 1
        keyed.append(((r + 0.5) / w, pos, cands[int(k)]))
    return [q for _, _, q in sorted(keyed, key=lambda t: (t[0], t[1]))]


def _pad_to(n: int, m: int = 64) -> int:
    return -(-n // m) * m


def reference_paths(house: House, nav: NavGrid, evidence: Sequence[Sequence[int]],
                    view_cells: Mapping[int, np.ndarray]) -> list[float | None]:
    """Geodesic metres from the start to the nearest view point of each evidence set (None
    when unreachable). One distance field from the start serves all (geodesics are
    symmetric); the grid is padded to multiples of 64 cells so houses share one program."""
    nx, ny = nav.spec.shape
    free = np.zeros((_pad_to(nx), _pad_to(ny)), bool)
    free[:nx, :ny] = nav.reachable
    src = np.zeros((1,) + free.shape, bool)
    src[0, nav.start_cell[0], nav.start_cell[1]] = True
    field = np.asarray(distance_fields(jnp.asarray(free), jnp.asarray(src), nav.spec.cell_m))[0]
    out = []
    for ids in evidence:
        cells = [view_cells[i] for i in ids if len(view_cells.get(i, ())) > 0]
        if not cells:
            out.append(None)
            continue
        c = np.concatenate(cells, 0)
        d = float(np.min(field[c[:, 0], c[:, 1]]))
        out.append(d if np.isfinite(d) else None)
    return out


def generate_questions(house: House, scene_id: str, counts: Mapping[str, int], seed: int = 0,
                       *, nav: NavGrid | None = None, with_paths: bool = True,
                       id_prefix: str | None = None) -> list[EQAQuestion]:
    """Up to ``counts[category]`` answerable questions per A-EQA category about ``house``.

    Candidates are drawn in a seeded random order; a candidate is kept when its evidence
    objects have view points, at most one question per evidence object. Fewer are returned
    when the house supports fewer (the suite builder takes the rest from other houses).
    ``with_paths`` computes the reference path length (else it stays None).
    """
    bad = [c for c in counts if c not in EQA_CATEGORIES]
    if bad:
        raise EQAGenerationError(f"counts: unknown categories {bad}; known: {EQA_CATEGORIES}")
    if any(int(v) < 0 for v in counts.values()):
        raise EQAGenerationError(f"counts: negative count in {dict(counts)}")
    nav = nav or navgrid(house)
    f = _HouseFacts(house)
    vp_cache: dict[int, np.ndarray] = {}

    def view_cells(i: int) -> np.ndarray:
        if i not in vp_cache:
            vp_cache[i] = object_view_points(house, i, nav)
        return vp_cache[i]

    used: set[int] = set()
    picked: list[dict] = []
    for category in EQA_CATEGORIES:
        want = int(counts.get(category, 0))
        if want == 0:
            continue
        cands = _candidates(f, category)
        # One stream per category: asking for more of one category leaves the others' draws.
        rng = np.random.default_rng([int(seed), int(house.seed), EQA_CATEGORIES.index(category)])
        got = 0
        for q in _interleave(cands, rng):
            if got >= want:
                break
            if q["type"] != "functional" and set(q["evidence"]) & used:
                continue
            if not any(len(view_cells(i)) for i in q["evidence"]):
                continue
            if q["type"] == "functional" and any(p["text"] == q["text"] for p in picked):
                continue
            used.update(q["evidence"] if q["type"] != "functional" else ())
            picked.append(q)
            got += 1
    prefix = id_prefix or f"{scene_id}-s{int(seed)}"
    paths = (reference_paths(house, nav, [q["evidence"] for q in picked],
                             {i: view_cells(i) for q in picked for i in q["evidence"]})
             if with_paths and picked else [None] * len(picked))
    start = np.array([float(house.start_xy[0]), float(house.start_xy[1]), 0.0], np.float32)
    out = []
    for k, (q, path) in enumerate(zip(picked, paths)):
        structured = {"type": q["type"], "category": q["category"], "target": q["target"],
                      "ask": q["ask"], "state_query": q.get("state_query"),
                      "answer": q["answer"],
                      "evidence_instance_ids": [int(i) for i in q["evidence"]],
                      "anchor_instance_ids": [int(i) for i in q["anchors"]]}
        out.append(EQAQuestion(
            question_id=f"{prefix}-q{k:03d}", scene_id=scene_id, question=q["text"],
            answer=q["answer"], category=q["category"], start_position=start.copy(),
            start_yaw=float(house.start_yaw), extra_answers=tuple(q.get("extra", ())),
            structured=structured, evidence_ids=tuple(str(i) for i in q["evidence"]),
            reference_path_m=path))
    return out


def generate_suite(houses: Mapping[str, House], n: int, seed: int = 0, *,
                   counts: Mapping[str, int] | None = None, with_paths: bool = True,
                   navs: Mapping[str, NavGrid] | None = None,
                   progress: Callable[[str], None] | None = None) -> list[EQAQuestion]:
    """``n`` questions over ``houses`` (scene id -> House) in A-EQA-184's category mix (or
    ``counts``): each category's quota is spread evenly over the houses, and what a house
    cannot supply is asked of the next ones. Raises :class:`EQAGenerationError` when the
    houses together cannot supply the quota."""
    if not houses:
        raise EQAGenerationError("houses: empty")
    want = dict(counts) if counts is not None else aeqa_category_counts(n)
    ids = list(houses)
    per_house: dict[str, dict[str, int]] = {s: {} for s in ids}
    for c, k in want.items():
        for j in range(int(k)):
            s = ids[j % len(ids)]
            per_house[s][c] = per_house[s].get(c, 0) + 1
    result: dict[str, list[EQAQuestion]] = {}
    missing = {c: 0 for c in want}
    for s in ids:
        qs = generate_questions(houses[s], s, per_house[s], seed, with_paths=False,
                                nav=(navs or {}).get(s))
        result[s] = qs
        got = {c: sum(q.category == c for q in qs) for c in want}
        for c in want:
            missing[c] += per_house[s].get(c, 0) - got[c]
        if progress:
            progress(s)
    # Ask the houses again for what some could not supply (larger quotas, new draws).
    for s in ids:
        if not any(missing.values()):
            break
        have = {c: sum(q.category == c for q in result[s]) for c in want}
        ask = {c: have[c] + missing[c] for c in want if missing[c] > 0 or have[c]}
        qs = generate_questions(houses[s], s, {**have, **ask}, seed, with_paths=False,
                                nav=(navs or {}).get(s))
        got = {c: sum(q.category == c for q in qs) for c in want}
        for c in want:
            missing[c] -= got[c] - have[c]
        result[s] = qs
    short = {c: k for c, k in missing.items() if k > 0}
    if short:
        raise EQAGenerationError(f"houses {ids}: cannot supply {short} more questions")
    out = []
    for s in ids:
        qs = result[s]
        if with_paths and qs:
            nav = (navs or {}).get(s) or navgrid(houses[s])
            cells = {int(i): object_view_points(houses[s], int(i), nav)
                     for q in qs for i in q.evidence_ids}
            paths = reference_paths(houses[s], nav, [[int(i) for i in q.evidence_ids]
                                                     for q in qs], cells)
            qs = [replace(q, reference_path_m=p) for q, p in zip(qs, paths)]
        out.extend(qs)
    return out
