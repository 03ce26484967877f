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

import numpy as np

from acejax.config import PLACE_TYPES
from acejax.perception.images import PROMPT_SIZE
from acejax.perception.regions import GRID, N_CELLS
from acejax.perception.render_keys import RenderKeyError, parse_key
from acejax.perception.simulated import priors
from acejax.perception.simulated.noise import (COLOR_NEIGHBOURS, SimPreset, confusable_with,
                                               confusion_probability, detail_factor,
                                               front_door_probability, perceived_depth_scale,
                                               recognition_probability, rng_for, uniform_for)
from acejax.world.types import House

FAR_DEPTH_M = 3.5  # beyond the coverage range (Eq. 21): space not yet inspected up close
STRUCTURE = ("floor", "wall", "ceiling")
SUPPORT_DEPTH_STEP_M = 0.25  # an object rests on what lies just below it in the image, no
#                              farther than this behind it (else it is seen in front of it)
SUPPORT_MIN_SHARE = 0.5  # ... along at least half of the object's lower outline
_DEPTH_QUANTILES = np.linspace(0.0, 1.0, 33)


@dataclass(frozen=True, eq=False)
class VisibleInstances:
    """Per-instance statistics of one image (n visible instances, rows sorted by id).

    key: the image's render key; source_key: the same camera without crop (keys the noise);
    scene: its scene id; shape: (h, w) pixels; focal_px: focal length of this image in pixels.
    ids [n] int32; count [n] int64 pixels; bbox [n, 4] int32 (x0, y0, x1, y1), inclusive;
    cells [n, 9] int32 pixels per grid cell (cells of image-normalised coordinates, as
    ``regions.image_point_cell``); anchor [n, 2] int32 (x, y), the instance's pixel nearest
    its pixels' centroid; depth [n] float32 mean z-depth (m); facing [n] float32 mean |cos|
    between the viewing ray and the surface normal over the instance's pixels (1 = seen
    face-on); rests_on [n] int32 row of the visible instance it visibly rests on (-1: none);
    no_hit: share of pixels with no surface; depth_quantiles [33] float32 quantiles of the hit
    pixels' depths (for perceived open space); source_scale: see ``RenderedView``.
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
    depth_quantiles: np.ndarray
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

    def far_fraction(self, depth_scale: float = 1.0) -> float:
        """Share of pixels showing open space: no surface, or a surface farther than
        ``FAR_DEPTH_M`` once depths are scaled by ``depth_scale`` (a perceived depth)."""
        q = self.depth_quantiles
        if q.size == 0 or self.no_hit >= 1.0:
            return float(self.no_hit)
        beyond = 1.0 - float(np.interp(FAR_DEPTH_M / depth_scale, q, _DEPTH_QUANTILES,
                                       left=0.0, right=1.0))
        return float(self.no_hit + (1.0 - self.no_hit) * beyond)


@lru_cache(maxsize=16)
def _pixel_grids(h: int, w: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flat x, y and grid cell (of image-normalised coordinates) of every pixel."""
    ys, xs = np.divmod(np.arange(h * w, dtype=np.int64), w)
    u = xs / max(w - 1, 1)
    v = ys / max(h - 1, 1)
    cell = (np.minimum((v * GRID).astype(np.int64), GRID - 1) * GRID
            + np.minimum((u * GRID).astype(np.int64), GRID - 1))
    for a in (xs, ys, cell):
        a.setflags(write=False)
    return xs, ys, cell


def _facing(instance: np.ndarray, depth: np.ndarray, K: np.ndarray) -> np.ndarray:
    """[h, w] |cos| between each pixel's viewing ray and the surface normal, from the depth
    buffer's back-projected neighbours (NaN where the right or lower neighbour is another
    instance or no surface). Evaluated at the pixels where it is defined only, with the
    float64 operations of the whole-image formula in the same order (same values)."""
    h, w = depth.shape
    z = depth.astype(np.float64)
    same = ((instance[:-1, :-1] >= 0) & (instance[:-1, 1:] == instance[:-1, :-1])
            & (instance[1:, :-1] == instance[:-1, :-1]) & (z[:-1, :-1] > 0))
    ii, jj = np.nonzero(same)
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]

    def point(i, j):  # back-projected pixel (i, j): camera-frame x, y, z
        zz = z[i, j]
        return ((j.astype(np.float64) - cx) * zz / fx, (i.astype(np.float64) - cy) * zz / fy, zz)

    p, right, down = point(ii, jj), point(ii, jj + 1), point(ii + 1, jj)
    du = [right[k] - p[k] for k in range(3)]
    dv = [down[k] - p[k] for k in range(3)]
    n = (du[1] * dv[2] - du[2] * dv[1], du[2] * dv[0] - du[0] * dv[2],
         du[0] * dv[1] - du[1] * dv[0])
    dot = n[0] * p[0] + n[1] * p[1] + n[2] * p[2]
    norms = (np.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
             * np.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]))
    out = np.full((h, w), np.nan)
    out[ii, jj] = np.abs(dot) / np.maximum(norms, 1e-12)
    return out


def _rests_on(instance: np.ndarray, depth: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """[n] row of the visible instance each one rests on, from the image alone: along the
    lower outline of an instance (pixels whose lower neighbour belongs to another), the
    instance met just below, no more than ``SUPPORT_DEPTH_STEP_M`` farther, on at least
    ``SUPPORT_MIN_SHARE`` of the outline; -1 otherwise."""
    n = ids.shape[0]
    out = np.full(n, -1, np.int32)
    if n == 0:
        return out
    cur, below = instance[:-1, :], instance[1:, :]
    edge = (cur >= 0) & (below != cur)
    a = cur[edge].astype(np.int64)
    if a.size == 0:
        return out
    b = below[edge].astype(np.int64)
    step = depth[1:, :][edge] - depth[:-1, :][edge]
    rows_a = np.searchsorted(ids, a)
    outline = np.bincount(rows_a, minlength=n)
    ok = (b >= 0) & (np.abs(step) <= SUPPORT_DEPTH_STEP_M)
    if not np.any(ok):
        return out
    ra, rb = rows_a[ok], np.searchsorted(ids, b[ok])
    pair = np.bincount(ra * n + rb, minlength=n * n).reshape(n, n)
    best = np.argmax(pair, axis=1)
    share = pair[np.arange(n), best] / np.maximum(outline, 1)
    keep = (share >= SUPPORT_MIN_SHARE) & (pair[np.arange(n), best] > 0)
    out[keep] = best[keep]
    return out


def visible_instances(key: str, scene: str, instance: np.ndarray, depth: np.ndarray,
                      source_scale: float = 1.0) -> VisibleInstances:
    """Statistics of an image from its instance [h, w] int32 and depth [h, w] float32 (and
    its render key, for the focal length and the source view)."""
    h, w = instance.shape
    try:
        rk = parse_key(key)
        K = rk.K(h, w)
        source_key = replace(rk, crop=None).encode()
    except RenderKeyError:  # an image named by its content digest: no camera known
        K = np.array([[w / 2.0, 0, (w - 1) / 2.0], [0, w / 2.0, (h - 1) / 2.0], [0, 0, 1]])
        source_key = key
    ids_flat = instance.reshape(-1)
    d_flat = depth.reshape(-1)
    hit = d_flat > 0.0
    no_hit = float(np.mean(~hit)) if d_flat.size else 1.0
    quant = (np.quantile(d_flat[hit], _DEPTH_QUANTILES).astype(np.float32) if np.any(hit)
             else np.zeros((0,), np.float32))
    sel = np.flatnonzero(ids_flat >= 0)
    if sel.size == 0:
        z = np.zeros((0,), np.int64)
        return VisibleInstances(key, source_key, scene, (h, w), float(K[0, 0]),
                                z.astype(np.int32), z, np.zeros((0, 4), np.int32),
                                np.zeros((0, N_CELLS), np.int32), np.zeros((0, 2), np.int32),
                                np.zeros((0,), np.float32), np.zeros((0,), np.float32),
                                np.zeros((0,), np.int32), no_hit, quant, source_scale)
    # Instance ids are small non-negative ints: per-id reductions by bincount / ufunc.at on
    # an id-indexed table (no sorting), then keep the ids that occur.
    iv = ids_flat[sel].astype(np.int64)
    m = int(iv.max()) + 1
    gx, gy, gcell = _pixel_grids(h, w)
    xs, ys, cell = gx[sel], gy[sel], gcell[sel]
    count_all = np.bincount(iv, minlength=m)
    ids = np.flatnonzero(count_all)
    count = count_all[ids]
    big = np.iinfo(np.int64).max
    x0 = np.full(m, big, np.int64)
    y0 = np.full(m, big, np.int64)
    x1 = np.full(m, -1, np.int64)
    y1 = np.full(m, -1, np.int64)
    np.minimum.at(x0, iv, xs)
    np.minimum.at(y0, iv, ys)
    np.maximum.at(x1, iv, xs)
    np.maximum.at(y1, iv, ys)
    bbox = np.stack([x0[ids], y0[ids], x1[ids], y1[ids]], 1)
    cells = np.bincount(iv * N_CELLS + cell, minlength=m * N_CELLS).reshape(m, N_CELLS)[ids]
    safe = np.maximum(count_all, 1)
    cx = np.bincount(iv, weights=xs, minlength=m) / safe
    cy = np.bincount(iv, weights=ys, minlength=m) / safe
    dist = (xs - cx[iv]) ** 2 + (ys - cy[iv]) ** 2
    dmin = np.full(m, np.inf)
    np.minimum.at(dmin, iv, dist)
    near = np.flatnonzero(dist <= dmin[iv])  # per instance: nearest pixel, ties by raster order
    first = np.full(m, big, np.int64)
    np.minimum.at(first, iv[near], near)
    pick = first[ids]
    anchor = np.stack([xs[pick], ys[pick]], 1)
    dmean = (np.bincount(iv, weights=d_flat[sel], minlength=m) / safe)[ids]
    cos = _facing(instance, depth, K).reshape(-1)[sel]
    valid = np.isfinite(cos)
    n_cos = np.bincount(iv[valid], minlength=m)[ids]
    s_cos = np.bincount(iv[valid], weights=cos[valid], minlength=m)[ids]
    facing = np.where(n_cos > 0, s_cos / np.maximum(n_cos, 1), 1.0)
    ids32 = ids.astype(np.int32)
    return VisibleInstances(key, source_key, scene, (h, w), float(K[0, 0]), ids32,
                            count.astype(np.int64), bbox.astype(np.int32),
                            cells.astype(np.int32), anchor.astype(np.int32),
                            dmean.astype(np.float32), facing.astype(np.float32),
                            _rests_on(instance, depth, ids32), no_hit, quant,
                            float(source_scale))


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
    depth_scale = perceived_depth_scale(p, seed, vis.source_key)
    areas = vis.effective_area()
    seen_area = areas * detail_factor(vis.depth * depth_scale, vis.facing)
    p_cat = recognition_probability(seen_area, p.a50_px, p.slope, p.p_max)
    p_col = recognition_probability(seen_area, p.a50_px * p.color_factor, p.slope, p.p_max)
    p_st = recognition_probability(seen_area, p.a50_px * p.state_factor, p.slope, p.p_max)
    c_cat = confusion_probability(seen_area, p.a50_px, p.slope, p.confusion_max)
    c_col = confusion_probability(seen_area, p.a50_px * p.color_factor, p.slope,
                                  p.color_confusion_max)
    size_m = np.sqrt(vis.count.astype(np.float64)) * vis.depth * depth_scale / vis.focal_px
    attrs = [table.attributes(int(i)) for i in vis.ids]
    out = []
    for r in range(vis.n):
        iid, a = int(vis.ids[r]), attrs[r]
        common = dict(size_m=float(size_m[r]), rests_on=int(vis.rests_on[r]))
        if a.category in STRUCTURE:
            out.append(Percept(r, iid, float(areas[r]), True, a.category, None, None, True,
                               **common))
            continue
        u = uniform_for(seed, p.name, vis.source_key, iid, "see")
        if u >= p_cat[r]:
            out.append(Percept(r, iid, float(areas[r]), False, None, None, None, False,
                               **common))
            continue
        g = rng_for(seed, p.name, vis.source_key, iid, "read")
        label = a.category
        alts = confusable_with(a.category)
        if alts and g.random() < c_cat[r]:
            label = _pick(alts, g.random())
        color = None
        if u < p_col[r] and a.color:
            color = a.color
            nb = COLOR_NEIGHBOURS.get(color, ())
            if nb and g.random() < c_col[r]:
                color = _pick(nb, g.random())
        state = a.state if (u < p_st[r] and a.state) else None
        out.append(Percept(r, iid, float(areas[r]), True, label, color, state, False, **common))
    return _judge_front_doors(vis, out, p, seed)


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
        typ = np.array([priors.typicality(pc.label, t) for t in ROOM_TYPES])
        if np.ptp(typ) <= 0:
            continue  # found everywhere alike: says nothing of the room
        evidence = True
        lr = np.clip(np.log((typ + _EPS) / (typ.mean() + _EPS)), -2.0, 2.0)
        for t, v in zip(ROOM_TYPES, lr):
            logits[t] += float(v)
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
