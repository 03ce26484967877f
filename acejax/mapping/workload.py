"""Mapping workloads for tests and benchmarks (host side): walks through procedural houses and
the panoramas rendered along them.

A walk starts at the house's start pose and follows shortest 8-connected paths over the
navigable grid (ground truth; only the workload generator reads it) to random reachable goals,
one pose every ``step_m`` metres, facing the direction of travel. Deterministic in ``seed``.
"""

from __future__ import annotations

import math
from collections import deque

import jax.numpy as jnp
import numpy as np

from acejax.config import CameraConfig
from acejax.render.types import Obs

_NEIGHBOURS = [(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1) if (di, dj) != (0, 0)]


def _path(reachable: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> list:
    """Cells of a shortest 8-connected path a → b over ``reachable`` (breadth-first)."""
    prev = {a: None}
    queue = deque([a])
    nx, ny = reachable.shape
    while queue:
        c = queue.popleft()
        if c == b:
            break
        for di, dj in _NEIGHBOURS:
            n = (c[0] + di, c[1] + dj)
            if 0 <= n[0] < nx and 0 <= n[1] < ny and reachable[n] and n not in prev:
                prev[n] = c
                queue.append(n)
    out, c = [], b
    while c is not None:
        out.append(c)
        c = prev.get(c)
    return out[::-1]


def house_walk(house, steps: int, step_m: float = 1.0, seed: int = 0) -> np.ndarray:
    """Agent poses f32 [steps, 3] (x, y, yaw) of a walk through ``house``."""
    from acejax.world.navgrid import navgrid

    grid = navgrid(house)
    rng = np.random.default_rng(seed)
    cells = np.argwhere(grid.reachable)
    here = tuple(int(v) for v in grid.start_cell)
    poses = [(float(house.start_xy[0]), float(house.start_xy[1]), float(house.start_yaw))]
    stride = max(1, int(round(step_m / grid.spec.cell_m)))
    while len(poses) < steps:
        goal = tuple(int(v) for v in cells[rng.integers(len(cells))])
        path = _path(grid.reachable, here, goal)
        if len(path) <= stride:
            continue
        xy = grid.spec.to_world(np.array(path))
        for k in range(stride, len(path), stride):
            d = xy[k] - xy[k - stride]
            poses.append((float(xy[k, 0]), float(xy[k, 1]), math.atan2(d[1], d[0])))
            if len(poses) == steps:
                break
        here = path[-1] if len(poses) < steps else here
    return np.array(poses[:steps], np.float32)


def render_walks(houses, poses: np.ndarray, cam: CameraConfig, chunk: int = 16) -> Obs:
    """Panoramas along walks: houses [D], poses [D, T, 3] → Obs with leaves [T, D, V, ...]
    (depth, K, T_c2w as numpy; rgb and instance dropped to save memory)."""
    from acejax.render.box import render_boxes
    from acejax.render.renderer import render_panorama
    from acejax.render.types import pack_scenes

    scene = pack_scenes([h.boxes for h in houses])
    D, T = poses.shape[:2]
    flat = poses.transpose(1, 0, 2).reshape(T * D, 3)
    idx = np.tile(np.arange(D, dtype=np.int32), T)
    depth, K, Tc = [], [], []
    for s in range(0, T * D, chunk):
        o = render_panorama(render_boxes, scene, jnp.asarray(flat[s:s + chunk]), cam,
                            jnp.asarray(idx[s:s + chunk]))
        depth.append(np.asarray(o.depth))
        K.append(np.broadcast_to(np.asarray(o.K), o.depth.shape[:2] + (3, 3)))
        Tc.append(np.asarray(o.T_c2w))
    V, H, W = depth[0].shape[1:]
    shape = (T, D, V)
    return Obs(rgb=None, depth=np.concatenate(depth).reshape(shape + (H, W)),
               instance=None, K=np.concatenate(K).reshape(shape + (3, 3)).astype(np.float32),
               T_c2w=np.concatenate(Tc).reshape(shape + (4, 4)))
