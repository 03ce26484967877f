"""What images show, counted on the device: per-instance pixel statistics of a batch of images.

The simulated VLM reads an image through these statistics alone
(:class:`~acejax.perception.simulated.seeing.VisibleInstances`). They are computed where the
image was rendered, for every image of a round in one call per image shape, and only the
per-instance tables cross to the host (about 80 kB an image instead of its 1 MB of buffers).

Every statistic is an integer, so summation order does not matter: sums of rounded values
(depth in centimetres, facing in 1/1024) are exact, and the comparisons of floats (a depth
step, open space) are single IEEE operations. One term is not bit-stable across programs:
the facing |cos| is a chain of products and sums that XLA may contract into fused
multiply-adds differently in another program or on another device, which moves
round(1024 |cos|) by one unit in a few pixels in 10,000 (measured on the CPU: the
component-wise form here against the [H, W, 3]-vector form it replaced, 0.03 %);
``facing_q`` may differ by that much between a CPU and a GPU run (not measured on a GPU).
A unit of one pixel moves an instance's mean facing by under 1/1024 and the recognition
odds it scales by less still. Per
image, with ``n_ids`` id slots (every instance id of the scenes is below it):

==============  ==========================================================================
count [I]       pixels of the instance
bbox [I, 4]     x0, y0, x1, y1 of its pixels (inclusive)
cells [I, 9]    its pixels per cell of the 3×3 grid of image-normalised coordinates
anchor [I, 2]   its pixel nearest to its centroid rounded to a pixel (ties: raster order)
depth_cm [I]    sum of its pixels' z-depths, each rounded to centimetres
facing_q [I]    sum of round(1024 |cos|) between viewing ray and surface normal, over its
                pixels whose right and lower neighbours belong to it (``facing_n`` [I])
rests_on [I]    the instance it visibly rests on (id, -1 none): along its lower outline
                (pixels whose lower neighbour is another), the instance met just below, no
                more than ``SUPPORT_DEPTH_STEP_M`` farther, on at least half the outline
no_hit          pixels with no surface; far: pixels with no surface or one beyond the
                image's ``far_depth``
==============  ==========================================================================

The support relation counts (instance, instance below) pairs among the image's visible
instances; an image showing more than ``max_visible`` instances is flagged in ``overflow``
and its support relations are left out (``rests_on`` -1), never wrong.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax import ops

from acejax.perception.regions import GRID
from acejax.programs import program

SUPPORT_DEPTH_STEP_M = 0.25
DEPTH_UNITS_PER_M = 100  # depths summed in centimetres
FACING_UNITS = 1024  # |cos| summed in 1/1024
MAX_VISIBLE = 256
_BIG = 2 ** 30


def _one(instance, depth, K, far_depth, n_ids: int, max_visible: int):
    """Statistics of one image: instance i32 [H, W], depth f32 [H, W], K f32 [3, 3],
    far_depth f32 []. Returns a dict of int32 arrays (see the module doc)."""
    H, W = instance.shape
    P = H * W
    I = n_ids
    f = instance.reshape(-1)
    d = depth.reshape(-1)
    pix = jnp.arange(P, dtype=jnp.int32)
    xs, ys = pix % W, pix // W
    valid = f >= 0
    seg = jnp.where(valid, f, I)  # slot I collects the pixels of no instance
    n = I + 1
    one = valid.astype(jnp.int32)
    # Integer sums over one segmentation share a scatter (on a CPU four stacked columns cost
    # ~1.5x one column, four separate ones ~2.5x).
    d_cm = jnp.where(valid, jnp.round(d * DEPTH_UNITS_PER_M), 0.0).astype(jnp.int32)
    sums = ops.segment_sum(jnp.stack([one, jnp.where(valid, xs, 0), jnp.where(valid, ys, 0),
                                      d_cm], -1), seg, n)
    count, sx, sy, depth_cm = sums[:, 0], sums[:, 1], sums[:, 2], sums[:, 3]
    x0 = ops.segment_min(jnp.where(valid, xs, _BIG), seg, n)
    y0 = ops.segment_min(jnp.where(valid, ys, _BIG), seg, n)
    x1 = ops.segment_max(jnp.where(valid, xs, -1), seg, n)
    y1 = ops.segment_max(jnp.where(valid, ys, -1), seg, n)
    col = jnp.minimum(xs * GRID // max(W - 1, 1), GRID - 1)
    row = jnp.minimum(ys * GRID // max(H - 1, 1), GRID - 1)
    cells = ops.segment_sum(one, seg * (GRID * GRID) + row * GRID + col, n * GRID * GRID)
    cells = cells.reshape(n, GRID * GRID)
    # Anchor: nearest pixel to the centroid rounded to a pixel (integer arithmetic).
    c = jnp.maximum(count, 1)
    rx, ry = (2 * sx + c) // (2 * c), (2 * sy + c) // (2 * c)
    dist = jnp.where(valid, (xs - rx[seg]) ** 2 + (ys - ry[seg]) ** 2, _BIG)
    dmin = ops.segment_min(dist, seg, n)
    first = ops.segment_min(jnp.where(valid & (dist == dmin[seg]), pix, _BIG), seg, n)
    first = jnp.where(count > 0, first, 0)
    anchor = jnp.stack([first % W, first // W], -1)
    # Facing: |cos| of the back-projected neighbours' normal and the viewing ray, component by
    # component (x, y, z planes of [H, W]: ~17x faster on a CPU than [H, W, 3] vectors).
    jj = jnp.arange(W, dtype=jnp.float32)[None, :]
    ii = jnp.arange(H, dtype=jnp.float32)[:, None]
    zz = depth
    X, Y = (jj - K[0, 2]) * zz / K[0, 0], (ii - K[1, 2]) * zz / K[1, 1]
    right = lambda A: A[:-1, 1:] - A[:-1, :-1]
    down = lambda A: A[1:, :-1] - A[:-1, :-1]
    u0, u1, u2 = right(X), right(Y), right(zz)
    v0, v1, v2 = down(X), down(Y), down(zz)
    n0, n1, n2 = u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0  # u × v
    r0, r1, r2 = X[:-1, :-1], Y[:-1, :-1], zz[:-1, :-1]
    cos = jnp.abs(n0 * r0 + n1 * r1 + n2 * r2) / jnp.maximum(
        jnp.sqrt(n0 * n0 + n1 * n1 + n2 * n2) * jnp.sqrt(r0 * r0 + r1 * r1 + r2 * r2), 1e-12)
    cur = instance[:-1, :-1]
    same = (cur >= 0) & (instance[:-1, 1:] == cur) & (instance[1:, :-1] == cur) & (
        zz[:-1, :-1] > 0)
    seg_f = jnp.where(same, cur, I).reshape(-1)
    q = jnp.where(same, jnp.round(cos * FACING_UNITS), 0.0).astype(jnp.int32).reshape(-1)
    facing = ops.segment_sum(jnp.stack([q, same.astype(jnp.int32).reshape(-1)], -1), seg_f, n)
    facing_q, facing_n = facing[:, 0], facing[:, 1]
    # Support: (instance, instance just below) pairs along lower outlines, among the visible.
    a, b = instance[:-1, :], instance[1:, :]
    edge = (a >= 0) & (b != a)
    seg_a = jnp.where(edge, a, I).reshape(-1)
    outline = ops.segment_sum(edge.astype(jnp.int32).reshape(-1), seg_a, n)
    step = depth[1:, :] - depth[:-1, :]
    ok = (edge & (b >= 0) & (jnp.abs(step) <= SUPPORT_DEPTH_STEP_M)).reshape(-1)
    present = count[:I] > 0
    rank = jnp.cumsum(present.astype(jnp.int32)) - 1  # [I] rank among the visible ids
    visible = jnp.sum(present.astype(jnp.int32))
    L = max_visible
    ra = jnp.clip(rank[jnp.clip(a.reshape(-1), 0, I - 1)], 0, L - 1)
    rb = jnp.clip(rank[jnp.clip(b.reshape(-1), 0, I - 1)], 0, L - 1)
    pair = ops.segment_sum(ok.astype(jnp.int32), jnp.where(ok, ra * L + rb, L * L), L * L + 1)
    pair = pair[:L * L].reshape(L, L)
    best = jnp.argmax(pair, axis=1)  # first maximum: the lowest id
    best_n = jnp.take_along_axis(pair, best[:, None], 1)[:, 0]
    id_of_rank = jnp.nonzero(present, size=L, fill_value=I)[0].astype(jnp.int32)
    outline_r = outline[id_of_rank]
    keep = (best_n > 0) & (2 * best_n >= outline_r) & (visible <= L)
    support_r = jnp.where(keep, id_of_rank[best], -1)
    rests_on = jnp.full((n,), -1, jnp.int32).at[id_of_rank].set(support_r)
    hit = d > 0.0
    no_hit = jnp.sum((~hit).astype(jnp.int32))
    far = no_hit + jnp.sum((hit & (d > far_depth)).astype(jnp.int32))
    bbox = jnp.stack([x0, y0, x1, y1], -1)
    cut = lambda v: v[:I]
    return {"count": cut(count), "bbox": cut(bbox), "cells": cut(cells),
            "anchor": cut(anchor), "depth_cm": cut(depth_cm), "facing_q": cut(facing_q),
            "facing_n": cut(facing_n), "rests_on": cut(rests_on), "no_hit": no_hit,
            "far": far, "overflow": visible > L}


@program(static_argnames=("n_ids", "max_visible"))
def image_statistics(instance: jax.Array, depth: jax.Array, K: jax.Array, far_depth: jax.Array,
                     n_ids: int, max_visible: int = MAX_VISIBLE) -> dict:
    """Statistics of N images of one shape: instance i32 [N, H, W] (-1 none, ids < n_ids),
    depth f32 [N, H, W] (0 no hit), K f32 [N, 3, 3], far_depth f32 [N]. Returns a dict of
    int32 arrays with a leading N (bool ``overflow``); see the module doc."""
    return jax.vmap(lambda i, d, k, f: _one(i, d, k, f, n_ids, max_visible))(
        instance, depth, K, far_depth)
