"""Geodesic distance fields to (sub)task goals, for the metrics (L*, success, closest approach).

A field depends only on its scene and its goal's view-point cells, and every method of a run
walks the same episodes one after another (``jobs_for`` puts an episode's jobs side by side),
so the methods of an episode share its fields: :class:`GoalFields` computes the fields it has
not seen in one device call (``device.geodesic_to``, rows padded to a power of two so that few
programs are compiled) and keeps the latest ones up to a byte budget. A field is exact and the
same whichever batch computed it (the relaxation runs to convergence on integer move counts),
so sharing one changes no result.
"""

from __future__ import annotations

import math
from collections import OrderedDict

import jax.numpy as jnp
import numpy as np

from acejax.run import device
from acejax.world.geodesic import grid_sources

DEFAULT_BUDGET_BYTES = 256 << 20


class GoalFields:
    """Distance fields f32 [nx, ny] (m) to sets of goal cells on the bank's scenes.

    reachable: bool [S, nx, ny], the scenes' navigable grids (device array).
    """

    def __init__(self, reachable, cell_m: float, budget_bytes: int = DEFAULT_BUDGET_BYTES):
        self.reachable, self.cell_m = reachable, cell_m
        self.shape = tuple(int(n) for n in reachable.shape[1:])
        self.capacity = max(1, budget_bytes // (4 * self.shape[0] * self.shape[1]))
        self._fields: OrderedDict[tuple, np.ndarray] = OrderedDict()
        self.computed = 0  # fields computed (the rest came from the store)

    @staticmethod
    def key(scene: int, cells: np.ndarray) -> tuple:
        """cells: i32 [K, 2], the goal's view-point cells (their order does not matter)."""
        c = np.unique(np.asarray(cells, np.int64).reshape(-1, 2), axis=0)
        return (int(scene), c.tobytes())

    def get(self, requests: list[tuple[int, np.ndarray]]) -> list[np.ndarray]:
        """Fields for ``requests`` [(scene index, cells i32 [K, 2])], read-only, in order."""
        keys = [self.key(s, c) for s, c in requests]
        missing = list(dict.fromkeys(k for k in keys if k not in self._fields))
        if missing:
            n = 1 << int(math.ceil(math.log2(len(missing))))
            src = np.zeros((n,) + self.shape, bool)
            scenes = np.full(n, missing[0][0], np.int32)  # padding rows: no sources, all inf
            for j, (scene, cells) in enumerate(missing):
                src[j] = grid_sources(self.shape, np.frombuffer(cells, np.int64))
                scenes[j] = scene
            fields = np.asarray(device.geodesic_to(self.reachable, jnp.asarray(scenes),
                                                   jnp.asarray(src), cell_m=self.cell_m))
            for j, k in enumerate(missing):
                f = fields[j].copy()
                f.setflags(write=False)
                self._fields[k] = f
            self.computed += len(missing)
        out = []
        for k in keys:
            self._fields.move_to_end(k)
            out.append(self._fields[k])
        while len(self._fields) > self.capacity:
            self._fields.popitem(last=False)
        return out
