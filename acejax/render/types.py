"""Device-side rendering types: the observation ``Obs`` and the packed box scenes ``BoxScene``.

Both are pytrees (``jax.tree_util.register_dataclass``) so they pass through ``jit``/``vmap``.
``pack_scenes`` is the host-side builder of a ``BoxScene`` from one or several ``BoxSet``.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from acejax.world.types import BoxSet


class SceneError(ValueError):
    """A scene handed to a renderer is malformed; the message names the scene and field."""


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class Obs:
    """Rendered views; leading axes ``...`` are the batch (usually [B, V]).

    rgb:      [..., H, W, 3] uint8, shaded colour (see ``acejax.render.shading``).
    depth:    [..., H, W] float32, z-depth in metres along the optical axis, 0 where no hit.
    instance: [..., H, W] int32, instance id of the surface hit, -1 where no hit.
    K:        [..., 3, 3] float32 intrinsics.
    T_c2w:    [..., 4, 4] float32 camera-to-world pose (OpenCV camera frame, world z up).
    """

    rgb: jax.Array
    depth: jax.Array
    instance: jax.Array
    K: jax.Array
    T_c2w: jax.Array


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class BoxScene:
    """S scenes of axis-aligned boxes, each padded to K_max boxes.

    lo, hi:   [S, K_max, 3] float32 world metres (padding rows are zero).
    instance: [S, K_max] int32 instance id per box (-1 on padding).
    rgb:      [S, K_max, 3] uint8 base colour per box.
    valid:    [S, K_max] bool, False on padding rows.

    The renderer's acceleration structure is built per view on the device (screen-space tiles
    of box lists, see ``acejax.render.box``), so nothing beyond the boxes is stored here.
    """

    lo: jax.Array
    hi: jax.Array
    instance: jax.Array
    rgb: jax.Array
    valid: jax.Array

    @property
    def num_scenes(self) -> int:
        return int(self.lo.shape[0])

    @property
    def capacity(self) -> int:
        return int(self.lo.shape[1])


def _round_up(n: int, multiple: int) -> int:
    return max(multiple, -(-n // multiple) * multiple)


def pack_scenes(box_sets: list[BoxSet], k_max: int | None = None, multiple: int = 64) -> BoxScene:
    """Pack host ``BoxSet``s into one device ``BoxScene`` (scene s = ``box_sets[s]``).

    ``k_max`` is the padded box capacity; by default the largest scene's box count rounded up
    to ``multiple`` so that houses of similar size share one compiled renderer.
    Raises ``SceneError`` naming the scene and field when a box set is malformed or too large.
    """
    if len(box_sets) == 0:
        raise SceneError("pack_scenes: box_sets is empty")
    sizes = []
    for s, bs in enumerate(box_sets):
        _check_box_set(bs, f"box_sets[{s}]")
        sizes.append(len(bs))
    if k_max is None:
        k_max = _round_up(max(sizes), multiple)
    if max(sizes) > k_max:
        s = int(np.argmax(sizes))
        raise SceneError(f"box_sets[{s}]: {sizes[s]} boxes exceed k_max={k_max}")
    S = len(box_sets)
    lo = np.zeros((S, k_max, 3), np.float32)
    hi = np.zeros((S, k_max, 3), np.float32)
    inst = np.full((S, k_max), -1, np.int32)
    rgb = np.zeros((S, k_max, 3), np.uint8)
    valid = np.zeros((S, k_max), bool)
    for s, bs in enumerate(box_sets):
        n = len(bs)
        lo[s, :n] = bs.lo
        hi[s, :n] = bs.hi
        inst[s, :n] = bs.instance
        rgb[s, :n] = bs.rgb
        valid[s, :n] = True
    return BoxScene(lo=jnp.asarray(lo), hi=jnp.asarray(hi), instance=jnp.asarray(inst),
                    rgb=jnp.asarray(rgb), valid=jnp.asarray(valid))


def _check_box_set(bs: BoxSet, name: str) -> None:
    lo, hi = np.asarray(bs.lo), np.asarray(bs.hi)
    n = lo.shape[0] if lo.ndim == 2 else -1
    if lo.ndim != 2 or lo.shape[1] != 3:
        raise SceneError(f"{name}.lo: expected shape [K, 3], got {lo.shape}")
    if hi.shape != lo.shape:
        raise SceneError(f"{name}.hi: expected shape {lo.shape}, got {hi.shape}")
    if np.asarray(bs.instance).shape != (n,):
        raise SceneError(f"{name}.instance: expected shape ({n},), got {np.asarray(bs.instance).shape}")
    if np.asarray(bs.rgb).shape != (n, 3):
        raise SceneError(f"{name}.rgb: expected shape ({n}, 3), got {np.asarray(bs.rgb).shape}")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise SceneError(f"{name}.lo/hi: non-finite coordinates")
    bad = np.nonzero(np.any(hi <= lo, axis=1))[0]
    if bad.size:
        raise SceneError(f"{name}.hi: must exceed lo on every axis; box {int(bad[0])} has "
                         f"lo={lo[bad[0]].tolist()} hi={hi[bad[0]].tolist()}")
