"""Navigable grid (ground truth): which 0.1 m cells a disc-shaped agent can stand on.

A cell is navigable when its centre lies on a floor box and the agent's disc (radius 0.18 m)
centred there intersects no box that reaches into the body's height band (above the floor, below
the agent's height, 1.5 m) — walkable categories (floor, rugs) excepted. The agent moves on the
8-connected grid; the start's connected component is where an episode can go.

Host-side numpy (built once per scene); the batched geodesic fields over it are in
:mod:`acejax.world.geodesic`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from acejax.world.grid import GridSpec
from acejax.world.types import House
from acejax.world.vocab import WALKABLE_CATEGORIES

EIGHT = np.ones((3, 3), dtype=bool)
FLOOR_TOP_TOL_M = 0.02  # a floor box's top lies within this of z = 0
BODY_BOTTOM_M = 0.02  # boxes entirely below this (a rug, a threshold) never block


@dataclass(frozen=True)
class NavGrid:
    """spec: the grid; floor, navigable, reachable: [nx, ny] bool (reachable = the start's
    8-connected component of navigable); room: [nx, ny] int32 room id of the floor under the
    cell centre (-1 none); start_cell: (i, j)."""

    spec: GridSpec
    floor: np.ndarray
    navigable: np.ndarray
    reachable: np.ndarray
    room: np.ndarray
    start_cell: tuple[int, int]

    @property
    def reachable_area_m2(self) -> float:
        return float(self.reachable.sum()) * self.spec.cell_m ** 2


def _cell_centres(spec: GridSpec) -> tuple[np.ndarray, np.ndarray]:
    xs = spec.origin[0] + (np.arange(spec.shape[0]) + 0.5) * spec.cell_m
    ys = spec.origin[1] + (np.arange(spec.shape[1]) + 0.5) * spec.cell_m
    return xs, ys


def rect_mask(spec: GridSpec, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """[nx, ny] bool: cell centres inside any of the rects lo [K, 2] .. hi [K, 2] (half-open)."""
    xs, ys = _cell_centres(spec)
    out = np.zeros(spec.shape, dtype=bool)
    for a, b in zip(np.asarray(lo), np.asarray(hi)):
        ix = (xs >= a[0]) & (xs < b[0])
        iy = (ys >= a[1]) & (ys < b[1])
        out[np.ix_(ix, iy)] = True
    return out


def disc_blocked(spec: GridSpec, lo: np.ndarray, hi: np.ndarray, radius: float) -> np.ndarray:
    """[nx, ny] bool: cells whose centre is closer than ``radius`` to any rect lo..hi [K, 2]."""
    xs, ys = _cell_centres(spec)
    out = np.zeros(spec.shape, dtype=bool)
    for a, b in zip(np.asarray(lo, np.float64), np.asarray(hi, np.float64)):
        i0 = max(int(np.floor((a[0] - radius - spec.origin[0]) / spec.cell_m)), 0)
        i1 = min(int(np.ceil((b[0] + radius - spec.origin[0]) / spec.cell_m)) + 1, spec.shape[0])
        j0 = max(int(np.floor((a[1] - radius - spec.origin[1]) / spec.cell_m)), 0)
        j1 = min(int(np.ceil((b[1] + radius - spec.origin[1]) / spec.cell_m)) + 1, spec.shape[1])
        if i0 >= i1 or j0 >= j1:
            continue
        dx = np.maximum(np.maximum(a[0] - xs[i0:i1], xs[i0:i1] - b[0]), 0.0)
        dy = np.maximum(np.maximum(a[1] - ys[j0:j1], ys[j0:j1] - b[1]), 0.0)
        out[i0:i1, j0:j1] |= (dx[:, None] ** 2 + dy[None, :] ** 2) < radius ** 2
    return out


def navigable_mask(spec: GridSpec, lo: np.ndarray, hi: np.ndarray, walkable: np.ndarray,
                   is_floor: np.ndarray, radius_m: float = 0.18, height_m: float = 1.5):
    """Floor and navigable masks [nx, ny] from boxes lo, hi [K, 3]; ``walkable`` [K] marks boxes
    that never block (floor, rugs); ``is_floor`` [K] the boxes one can stand on."""
    lo = np.asarray(lo, np.float64)
    hi = np.asarray(hi, np.float64)
    standable = is_floor & (np.abs(hi[:, 2]) <= FLOOR_TOP_TOL_M)
    floor = rect_mask(spec, lo[standable, :2], hi[standable, :2])
    blocking = (~walkable) & (hi[:, 2] > BODY_BOTTOM_M) & (lo[:, 2] < height_m)
    blocked = disc_blocked(spec, lo[blocking, :2], hi[blocking, :2], radius_m)
    return floor, floor & ~blocked


def component_of(mask: np.ndarray, cell: tuple[int, int]) -> np.ndarray:
    """The 8-connected component of ``mask`` containing ``cell`` (empty if the cell is off)."""
    labels, _ = ndimage.label(mask, structure=EIGHT)
    lab = labels[cell[0], cell[1]]
    if lab == 0:
        return np.zeros_like(mask)
    return labels == lab


def house_box_masks(house: House) -> tuple[np.ndarray, np.ndarray]:
    """(walkable [K], is_floor [K]) of the house's boxes."""
    cats = np.array([inst.category for inst in house.instances])
    box_cat = cats[house.boxes.instance]
    walkable = np.isin(box_cat, np.array(WALKABLE_CATEGORIES))
    return walkable, box_cat == "floor"


def room_mask(spec: GridSpec, house: House) -> np.ndarray:
    """[nx, ny] int32: room id of the floor box under each cell centre (-1 none)."""
    out = np.full(spec.shape, -1, np.int32)
    for inst in house.instances:
        if inst.category != "floor":
            continue
        ids = np.asarray(inst.box_ids, dtype=np.int64)
        m = rect_mask(spec, house.boxes.lo[ids, :2], house.boxes.hi[ids, :2])
        out[m] = inst.room_id
    return out


def navgrid(house: House, radius_m: float = 0.18, height_m: float = 1.5, cell_m: float = 0.1,
            spec: GridSpec | None = None) -> NavGrid:
    """The navigable grid of ``house`` (default grid: the house bounds plus a 0.5 m margin)."""
    spec = spec or house.nav_grid_spec(cell_m)
    walkable, is_floor = house_box_masks(house)
    floor, nav = navigable_mask(spec, house.boxes.lo, house.boxes.hi, walkable, is_floor,
                                radius_m, height_m)
    start = tuple(int(v) for v in spec.to_cell(house.start_xy))
    if not (spec.contains(np.array(start)) and nav[start]):
        raise ValueError(f"house seed={house.seed}: start {house.start_xy.tolist()} is not navigable")
    return NavGrid(spec, floor, nav, component_of(nav, start), room_mask(spec, house), start)
