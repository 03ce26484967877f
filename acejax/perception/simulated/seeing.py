"""What one image shows the simulated VLM, and what the VLM makes of it.

:class:`VisibleInstances` is built from an image's instance-id and depth buffers only (the
buffers of exactly the pixels the VLM is shown): which instances cover how many pixels, where,
how far, at what angle, and which visible instance each one visibly rests on. Nothing else of
the scene enters it.

:func:`perceive` turns the visible instances into :class:`Percept`\\ s (recognised or not, the
category named, maybe a look-alike, the colour and state read or not, its apparent size) with
the error model of :mod:`.noise`, reading a house's instance attributes through
:class:`SceneTable` for the visible ids alone. :func:`perceive_place` judges the room type from
the recognised content and common sense (:mod:`.priors`), never from the scene's room labels.

Every draw is keyed by (seed, preset, *source view*, instance): the source view is the camera
of the image with any crop removed, so Crop+ of a view re-draws nothing, while a new view draws
anew with its own pixels, distance and angle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Sequence

import jax
import numpy as np

from acejax.config import PLACE_TYPES
from acejax.perception.images import PROMPT_SIZE
from acejax.perception.render_keys import RenderKeyError, parse_key
from acejax.perception.simulated import pixels, priors
from acejax.perception.simulated.noise import (COLOR_NEIGHBOURS, SimPreset, confusable_with,
                                               confusion_probability, detail_factor,
                                               front_door_probability, perceived_depth_scale,
                                               recognition_probability, rng_for, seed_for,
                                               stable_hasher, uniform_for, uniform_streams)
from acejax.world.types import House

FAR_DEPTH_M = 3.5  # beyond the coverage range (Eq. 21): space not yet inspected up close
STRUCTURE = ("floor", "wall", "ceiling")


@dataclass(frozen=True, eq=False)
class VisibleInstances:
    """Per-instance statistics of one image (n visible instances, rows sorted by id).

    key: the image's render key; source_key: the same camera without crop (keys the noise);
    scene: its scene id; shape: (h, w) pixels; focal_px: focal length of this image in pixels.
    ids [n] int32; count [n] int64 pixels; bbox [n, 4] int32 (x0, y0, x1, y1), inclusive;
    cells [n, 9] int32 pixels per grid cell (cells of image-normalised coordinates, as
    ``regions.image_point_cell``); anchor [n, 2] int32 (x, y), the instance's pixel nearest
    its pixels' centroid (rounded to a pixel); depth [n] float32 mean z-depth (m, of depths
    in centimetres); facing [n] float32 mean |cos| between the viewing ray and the surface
    normal over the instance's pixels (1 = seen face-on; in 1/1024); rests_on [n] int32 row of
    the visible instance it visibly rests on (-1: none); no_hit: share of pixels with no
    surface; far_share: share of pixels showing open space, no surface or one farther than
    ``FAR_DEPTH_M`` at the image's perceived depth scale; source_scale: see ``RenderedView``.
    Counted on the device by :func:`acejax.perception.simulated.pixels.image_statistics`.
    """

    key: str
    source_key: str
    scene: str
    shape: tuple[int, int]
    focal_px: float
    ids: np.ndarray
    count: np.ndarray
    bbox: np.ndarray
    cells: np.ndarray
    anchor: np.ndarray
    depth: np.ndarray
    facing: np.ndarray
    rests_on: np.ndarray
    no_hit: float
    far_share: float
    source_scale: float = 1.0

    @property
    def n(self) -> int:
        return int(self.ids.shape[0])

    def effective_area(self) -> np.ndarray:
        """[n] pixels at the reference 360² prompt size, counting only detail the source has
        (a scaled-up coarse source adds pixels but no information)."""
        h, w = self.shape
        ref = (PROMPT_SIZE / max(h, w)) ** 2
        return self.count.astype(np.float64) * ref * min(1.0, self.source_scale) ** 2

    def row(self, instance_id: int) -> int:
        """Row of a visible instance, -1 if it is not visible."""
        i = int(np.searchsorted(self.ids, instance_id))
        return i if i < self.n and self.ids[i] == instance_id else -1

    def normalized_point(self, row: int, dx: float = 0.0, dy: float = 0.0):
        """Image-normalised (u, v) of the row's anchor pixel moved by (dx, dy) pixels."""
        h, w = self.shape
        x = float(np.clip(self.anchor[row, 0] + dx, 0, w - 1))
        y = float(np.clip(self.anchor[row, 1] + dy, 0, h - 1))
        return x / max(w - 1, 1), y / max(h - 1, 1)


def statistics_ids(max_id: int) -> int:
    """Id slots of the statistics for instance ids up to ``max_id``: a power of two (so few
    programs compile), at least 64."""
    return max(64, 1 << int(max_id).bit_length())


def source_key(key: str) -> str:
    """The camera of a render key without its crop (keys the perception noise); an image named
    by its content digest is its own source."""
    try:
        return replace(parse_key(key), crop=None).encode()
    except RenderKeyError:
        return key


def source_of(key: str, h: int, w: int) -> tuple[np.ndarray, str]:
    """(intrinsics [3, 3] of the image at h x w, :func:`source_key`) of a render key; an image
    named by its content digest has no known camera (a 90° one is assumed)."""
    try:
        K = parse_key(key).K(h, w)
    except RenderKeyError:
        K = np.array([[w / 2.0, 0, (w - 1) / 2.0], [0, w / 2.0, (h - 1) / 2.0], [0, 0, 1]])
    return K, source_key(key)


def from_statistics(key: str, scene: str, shape: tuple[int, int], K: np.ndarray,
                    source_key: str, stats: dict, source_scale: float = 1.0) -> VisibleInstances:
    """The VisibleInstances of one image from its row of :func:`.pixels.image_statistics`
    (host numpy arrays)."""
    h, w = shape
    count = np.asarray(stats["count"])
    ids = np.flatnonzero(count > 0)
    c = count[ids].astype(np.int64)
    fn = np.asarray(stats["facing_n"])[ids]
    fq = np.asarray(stats["facing_q"])[ids]
    facing = np.where(fn > 0, fq / np.maximum(fn, 1) / pixels.FACING_UNITS, 1.0)
    depth = np.asarray(stats["depth_cm"])[ids] / np.maximum(c, 1) / pixels.DEPTH_UNITS_PER_M
    support = np.asarray(stats["rests_on"])[ids]
    rows = np.where(support >= 0, np.searchsorted(ids, np.maximum(support, 0)), -1)
    P = float(h * w)
    return VisibleInstances(key, source_key, scene, (h, w), float(K[0, 0]), ids.astype(np.int32),
                            c, np.asarray(stats["bbox"])[ids].astype(np.int32),
                            np.asarray(stats["cells"])[ids].astype(np.int32),
                            np.asarray(stats["anchor"])[ids].astype(np.int32),
                            depth.astype(np.float32), facing.astype(np.float32),
                            rows.astype(np.int32), float(stats["no_hit"]) / P,
                            float(stats["far"]) / P, float(source_scale))


def visible_instances(key: str, scene: str, instance: np.ndarray, depth: np.ndarray,
                      source_scale: float = 1.0,
                      depth_scale: float = 1.0) -> VisibleInstances:
    """Statistics of one image from its instance [h, w] int32 and depth [h, w] float32 (and
    its render key, for the focal length and the source view); ``depth_scale``: the perceived
    depth scale open space is judged at. The batch path is :meth:`SimulatedVLM.see_many`;
    this is the same computation for a batch of one."""
    h, w = instance.shape
    K, source_key = source_of(key, h, w)
    far = np.float32(FAR_DEPTH_M / depth_scale)
    n_ids = statistics_ids(max(int(instance.max(initial=-1)), 0))
    stats = jax.tree.map(lambda a: np.asarray(a)[0], pixels.image_statistics(
        instance[None].astype(np.int32), depth[None].astype(np.float32),
        np.asarray(K, np.float32)[None], np.asarray([far], np.float32), n_ids=n_ids))
    return from_statistics(key, scene, (h, w), K, source_key, stats, source_scale)


@dataclass(frozen=True)
class Attributes:
    """What a visible instance looks like: category, colour name, state ("" if none)."""

    category: str
    color: str
    state: str


class SceneTable:
    """The look of a house's instances, read by id: the only door from the simulated VLM to
    the scene, opened for the ids of the image at hand (:func:`perceive`). Rooms, supports,
    identities and entrances are not in it: those the VLM must see."""

    def __init__(self, house: House):
        self._attrs = [Attributes(o.category, o.color_name or "", o.state or "")
                       for o in house.instances]

    def attributes(self, instance_id: int) -> Attributes:
        return self._attrs[int(instance_id)]


@dataclass(frozen=True)
class Percept:
    """The VLM's reading of one visible instance.

    row: row in ``VisibleInstances``; instance: its id (a handle into this image only);
    area: effective pixels (360² scale). recognized: the category was named; label: the
    category named (None if not recognised; maybe a look-alike); color, state: as read (None
    where not readable). structure: floor, wall or ceiling. size_m: apparent extent (m,
    perceived depth x sqrt(pixels) / focal). rests_on: row of the visible instance it is seen
    resting on (-1). front_door: a door judged to be the house's entrance.
    """

    row: int
    instance: int
    area: float
    recognized: bool
    label: str | None
    color: str | None
    state: str | None
    structure: bool
    size_m: float = 0.0
    rests_on: int = -1
    front_door: bool = False


def _pick(options, u: float):
    return options[min(int(u * len(options)), len(options) - 1)]


_ENTRANCE_FIXTURES = ("shoe rack", "coat rack", "shoes")


def perceive(vis: VisibleInstances, table: SceneTable, p: SimPreset, seed: int) -> list[Percept]:
    """Percepts of every visible instance of ``vis`` (rows in order)."""
    return perceive_many([vis], [table], p, seed)[0]


def perceive_many(views: Sequence[VisibleInstances], tables: Sequence[SceneTable],
                  p: SimPreset, seed: int) -> list[list[Percept]]:
    """:func:`perceive` of each view (``tables[i]``: the house of ``views[i]``). Each recognised
    instance reads its label and colour from its own stream, ``rng_for(..., iid, "read")``;
    the streams of all the views' recognised instances are drawn in one array call."""
    firsts = [_recognise(vis, table, p, seed) for vis, table in zip(views, tables)]
    seeds = [seed_for(iid, "read", base=f.view) for f in firsts for _, iid, _ in f.seen]
    draws = iter(uniform_streams(seeds, _READ_DRAWS).tolist())
    return [_judge_front_doors(vis, _read(f, draws), p, seed) for vis, f in zip(views, firsts)]


_READ_DRAWS = 4  # a label's look-alike test and pick, a colour's neighbour test and pick


@dataclass(frozen=True)
class _Recognised:
    """What :func:`_recognise` leaves for :func:`_read`: the percepts so far (None for the
    recognised, still unread), (row, id, u) of the recognised, the attributes and the
    Percept fields (area, size_m, rests_on) of every row, and the confusion and attribute
    probabilities per row."""

    out: list
    seen: list
    attrs: list
    common: list
    view: object  # the sha256 state every draw of the view starts from
    p_col: np.ndarray
    p_st: np.ndarray
    c_cat: np.ndarray
    c_col: np.ndarray


def _recognise(vis: VisibleInstances, table: SceneTable, p: SimPreset, seed: int) -> _Recognised:
    """Which visible instances are recognised: one uniform per (view, instance) below p_cat."""
    depth_scale = perceived_depth_scale(p, seed, vis.source_key)
    areas = vis.effective_area()
    seen_area = areas * detail_factor(vis.depth * depth_scale, vis.facing)
    p_cat = recognition_probability(seen_area, p.a50_px, p.slope, p.p_max)
    size_m = np.sqrt(vis.count.astype(np.float64)) * vis.depth * depth_scale / vis.focal_px
    attrs = [table.attributes(int(i)) for i in vis.ids]
    view = stable_hasher(seed, p.name, vis.source_key)  # the parts every draw here starts with
    common = list(zip(areas.tolist(), size_m.tolist(), vis.rests_on.tolist()))
    out, seen = [], []
    for r, iid in enumerate(vis.ids.tolist()):
        a, (area, size, rests_on) = attrs[r], common[r]
        if a.category in STRUCTURE:
            out.append(Percept(r, iid, area, True, a.category, None, None, True, size, rests_on))
            continue
        u = uniform_for(iid, "see", base=view)
        if u < p_cat[r]:
            seen.append((r, iid, u))
            out.append(None)
        else:
            out.append(Percept(r, iid, area, False, None, None, None, False, size, rests_on))
    return _Recognised(
        out, seen, attrs, common, view,
        p_col=recognition_probability(seen_area, p.a50_px * p.color_factor, p.slope, p.p_max),
        p_st=recognition_probability(seen_area, p.a50_px * p.state_factor, p.slope, p.p_max),
        c_cat=confusion_probability(seen_area, p.a50_px, p.slope, p.confusion_max),
        c_col=confusion_probability(seen_area, p.a50_px * p.color_factor, p.slope,
                                    p.color_confusion_max))


def _read(f: _Recognised, draws) -> list[Percept]:
    """Fill ``f.out``: the recognised instances' label (maybe a look-alike), colour (maybe a
    neighbour) and state, each instance from its own stream of ``draws``, taken in order as
    its Generator's ``random()`` calls would be."""
    out = f.out
    for r, iid, u in f.seen:
        g, a = iter(next(draws)), f.attrs[r]
        label = a.category
        alts = confusable_with(a.category)
        if alts and next(g) < f.c_cat[r]:
            label = _pick(alts, next(g))
        color = None
        if u < f.p_col[r] and a.color:
            color = a.color
            nb = COLOR_NEIGHBOURS.get(color, ())
            if nb and next(g) < f.c_col[r]:
                color = _pick(nb, next(g))
        state = a.state if (u < f.p_st[r] and a.state) else None
        area, size, rests_on = f.common[r]
        out[r] = Percept(r, iid, area, True, label, color, state, False, size, rests_on)
    return out


def _judge_front_doors(vis: VisibleInstances, percepts: list[Percept], p: SimPreset,
                       seed: int) -> list[Percept]:
    """Mark the doors the VLM takes for the front door: from what the image shows around
    them (the outside through an open door, entrance fixtures), with the error model's
    chance (:func:`.noise.front_door_probability`) — so a hallway door may be taken for it,
    and a closed front door in a bare hall may not be."""
    fixtures = any(pc.recognized and pc.label in _ENTRANCE_FIXTURES for pc in percepts)
    outside = vis.no_hit >= 0.01
    out = []
    for pc in percepts:
        if pc.recognized and pc.label == "door":
            prob = front_door_probability(p, outside and pc.state == "open", fixtures)
            u = uniform_for(seed, p.name, vis.source_key, pc.instance, "front door")
            if u < prob:
                pc = Percept(**{**pc.__dict__, "front_door": True})
        out.append(pc)
    return out


ROOM_TYPES = priors.ROOMS
_PLACE_CANDIDATES = ROOM_TYPES + ("entrance",)
_EPS = 0.02  # a room type never rules an object out entirely
_ENTRANCE_EVIDENCE = 2.0  # log-odds for "entrance" from a front door or entrance fixtures


@dataclass(frozen=True)
class PlaceReading:
    """place: the place type named (config.PLACE_TYPES); q: room type -> belief (softmax of
    the content evidence, no noise; empty when the image shows nothing room-typical)."""

    place: str
    q: dict
    noisy: dict = None  # room type -> evidence logit with this view's noise (None: no evidence)


@lru_cache(maxsize=None)
def _room_evidence(label: str) -> tuple[float, ...] | None:
    """Log-likelihood ratio per room type (ROOM_TYPES order) of seeing ``label``, clipped to
    ±2; None for a label found everywhere alike."""
    typ = np.array([priors.typicality(label, t) for t in ROOM_TYPES])
    if np.ptp(typ) <= 0:
        return None
    return tuple(float(v) for v in np.clip(np.log((typ + _EPS) / (typ.mean() + _EPS)), -2.0, 2.0))


def perceive_place(vis: VisibleInstances, percepts: list[Percept], p: SimPreset,
                   seed: int) -> PlaceReading:
    """The room type an image shows, from the objects and fixtures recognised in it and
    common sense of where they are found (:mod:`.priors`; naive-Bayes evidence), with the
    preset's Gumbel noise on the evidence as the confusion model; "unknown" when nothing
    room-typical is recognised."""
    logits = {t: 0.0 for t in _PLACE_CANDIDATES}
    evidence = False
    for pc in percepts:
        if pc.structure or not pc.recognized or pc.label is None:
            continue
        if pc.front_door or pc.label in _ENTRANCE_FIXTURES:
            logits["entrance"] += _ENTRANCE_EVIDENCE
            evidence = True
        if pc.label == "door":
            continue
        lr = _room_evidence(pc.label)
        if lr is None:
            continue  # found everywhere alike: says nothing of the room
        evidence = True
        for t, v in zip(ROOM_TYPES, lr):
            logits[t] += v
    if not evidence:
        return PlaceReading("unknown", {})
    names = list(_PLACE_CANDIDATES)
    lv = np.array([logits[t] for t in names])
    q = np.exp(lv - lv.max())
    q /= q.sum()
    g = rng_for(seed, p.name, vis.source_key, "place")
    noisy = lv + p.place_temperature * -np.log(-np.log(g.uniform(1e-12, 1.0, len(names))))
    place = names[int(np.argmax(noisy))]
    assert place in PLACE_TYPES
    return PlaceReading(place, {t: float(v) for t, v in zip(names, q)},
                        {t: float(v) for t, v in zip(names, noisy)})


def room_of_views(readings) -> str | None:
    """The room type several images of one request show together (None: no evidence): the
    sum of their noisy evidence over room types, as a VLM shown several views of a room
    judges it from all of them ("entrance" is a place, not a room: not named here)."""
    total: dict[str, float] = {}
    for r in readings:
        for t, v in (r.noisy or {}).items():
            if t in ROOM_TYPES:
                total[t] = total.get(t, 0.0) + v
    if not total:
        return None
    return max(ROOM_TYPES, key=lambda t: (total.get(t, -np.inf), -ROOM_TYPES.index(t)))


def point_jitter(vis: VisibleInstances, row: int, p: SimPreset, seed: int, salt: str):
    """Pixel offset (dx, dy) of a pointed location: Gaussian, σ = jitter · object radius."""
    radius = math.sqrt(float(vis.count[row]) / math.pi)
    g = rng_for(seed, p.name, vis.key, int(vis.ids[row]), "point", salt)
    return tuple(float(v) for v in g.normal(0.0, p.point_jitter * radius, 2))
