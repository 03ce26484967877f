"""Shared scenes for the simulated-perception tests: one house, one renderer (compiled once per
test session), and views looking at given objects."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from acejax.perception.render_keys import RenderKey, SceneRenderer
from acejax.world.house import generate_house
from acejax.world.navgrid import navgrid
from acejax.world.viewpoints import object_view_points

SCENE = "house-2"
SOURCE = 1280  # the paper's frame size: crops keep detail


@lru_cache(maxsize=None)
def house():
    return generate_house(2)


@lru_cache(maxsize=None)
def nav():
    return navgrid(house())


@lru_cache(maxsize=None)
def renderer() -> SceneRenderer:
    # batches of exactly 16: every call of the session reuses one program per image shape.
    return SceneRenderer({SCENE: house()}, cache_size=512, min_batch=16, max_batch=16)


def centre(iid: int) -> np.ndarray:
    b = house().boxes
    ids = list(house().instances[iid].box_ids)
    return (b.lo[ids].min(0) + b.hi[ids].max(0)) / 2.0


@lru_cache(maxsize=None)
def _view_cells(iid: int) -> np.ndarray:
    return object_view_points(house(), iid, nav())


def seeable(objs) -> list:
    """The objects among ``objs`` that have a view point."""
    return [o for o in objs if len(_view_cells(o.id))]


def look_at(iid: int, k: int = 0, size: int = SOURCE) -> RenderKey:
    """A view from the k-th view point of ``iid`` (spread over its list) facing it."""
    cells = _view_cells(iid)
    if len(cells) == 0:
        raise ValueError(f"instance {iid} has no view point")
    c = cells[(k * 7919) % len(cells)]
    xy = nav().spec.to_world(c)
    ctr = centre(iid)
    yaw = math.atan2(ctr[1] - xy[1], ctr[0] - xy[0])
    return RenderKey.from_pose(SCENE, xy, yaw, width=size, height=size)


def tour(n: int, size: int = SOURCE, seed: int = 0) -> list[RenderKey]:
    """n views from random reachable cells with random headings."""
    rng = np.random.default_rng(seed)
    cells = np.argwhere(nav().reachable)
    pick = cells[rng.choice(len(cells), n, replace=False)]
    xy = nav().spec.to_world(pick)
    yaw = rng.uniform(-math.pi, math.pi, n)
    return [RenderKey.from_pose(SCENE, p, y, width=size, height=size) for p, y in zip(xy, yaw)]


def objects_of(category: str):
    return [o for o in house().objects if o.category == category]
