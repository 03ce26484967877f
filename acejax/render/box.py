"""Analytic ray–box renderer in pure JAX (jit + vmap, CPU and GPU).

Every pixel casts one ray per view; the answer is the nearest box along it (slab test), with
ties broken by the lower box index, so the result is exactly that of testing every box.

Acceleration: screen-space tiles. Per view, every box gets a lower bound on the z-depth of its
points (``zlb``, from the support function of the box along the optical axis) and the boxes
are sorted by it. The image is cut into ``tile``×``tile`` pixel tiles; each tile's pyramid is
bounded by four planes through the camera centre (through its extreme pixel-centre rays), and
a box is kept for the tile unless it lies wholly outside one of those planes. Each tile keeps
its first ``capacity`` surviving boxes in ``zlb`` order; its pixels test only those, in one
fused unrolled loop. A pixel whose nearest hit lies beyond the ``zlb`` of the first box that
did not fit could be wrong, so its tile is re-rendered by testing every box of the scene
(``_resolve_overflow``, a loop over compacted batches of such tiles). The result is therefore
exact whatever ``capacity`` is; ``capacity`` and ``tile`` only trade speed.

A 2-D grid of box lists walked with a DDA was the other candidate: under ``vmap`` a per-ray
loop runs as long as the slowest ray of the batch with every ray paying for every step, so it
tests more boxes per ray than the tiles do (see ``acejax.render.bench`` for the numbers).
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp

from acejax.render.camera import pixel_rays
from acejax.render.shading import shade
from acejax.render.types import BoxScene, Obs

_BIG = 3.0e38  # "no hit yet": finite, so an infinite t never ties with it
_T_MIN = 1e-4  # metres of z-depth; hits closer than this are ignored
_PLANE_MARGIN = 1e-3  # widen tile pyramids by this much (tangent units) against rounding
_CHUNK = 16  # boxes per unrolled step when a tile tests every box


def _inverse(d: jnp.ndarray) -> jnp.ndarray:
    """1/d with zero components nudged to ±1e-12 so the slab test stays NaN-free."""
    return 1.0 / jnp.where(jnp.abs(d) < 1e-12, jnp.where(d < 0, -1e-12, 1e-12), d)


def _slab_hit(rl, rh, inv):
    """Ray parameter of the first surface crossing of each box, and whether there is one.

    rl, rh: box lo/hi minus the ray origin, tuples of 3 arrays (x, y, z); inv: tuple of the 3
    inverse direction components; all broadcast together. Rays leaving a box they start in hit
    its far side (as a mesh ray cast does).
    """
    tn, tf = None, None
    for a in range(3):
        t1, t2 = rl[a] * inv[a], rh[a] * inv[a]
        lo_t, hi_t = jnp.minimum(t1, t2), jnp.maximum(t1, t2)
        tn = lo_t if tn is None else jnp.maximum(tn, lo_t)
        tf = hi_t if tf is None else jnp.minimum(tf, hi_t)
    t = jnp.where(tn > _T_MIN, tn, tf)
    return t, (tf >= tn) & (tf > _T_MIN)


def _nearest(inv, rl, rh, ids, best, best_id):
    """Fold candidates l = 0..L-1 into the running nearest hit (best, best_id).

    inv: 3 arrays of pixel shape; rl, rh: [L, 3, ...] and ids: [L, ...] where ``...``
    broadcasts with the pixel shape (slot axes lead so each slot is a contiguous slice).
    Empty slots hold the degenerate box rl = rh = 0 (a point at the ray origin), which no ray
    hits. A strictly nearer hit replaces the current one, so among exactly equal depths the
    earlier candidate wins. Unrolled so that XLA fuses the whole loop into one pass.
    """
    for l in range(ids.shape[0]):
        t, hit = _slab_hit(tuple(rl[l, a] for a in range(3)), tuple(rh[l, a] for a in range(3)),
                           inv)
        ok = hit & (t < best)
        best = jnp.where(ok, t, best)
        best_id = jnp.where(ok, ids[l], best_id)
    return best, best_id


def _nearest_all(inv, rl, rh, best, best_id):
    """As :func:`_nearest` over every box in index order: rl, rh [K, 3] (K a multiple of
    _CHUNK, padding rows zero), scanned in chunks of ``_CHUNK`` unrolled boxes."""
    k = rl.shape[0]
    ids = jnp.arange(k, dtype=jnp.int32).reshape(-1, _CHUNK)
    expand = (Ellipsis,) + (None,) * inv[0].ndim  # broadcast a chunk over the pixel axes

    def body(carry, chunk):
        crl, crh, cid = chunk
        return _nearest(inv, crl[expand], crh[expand], cid[expand], *carry), None

    chunks = (rl.reshape(-1, _CHUNK, 3), rh.reshape(-1, _CHUNK, 3), ids)
    (best, best_id), _ = jax.lax.scan(body, (best, best_id), chunks)
    return best, best_id


def _pad_boxes(lo, hi, valid):
    """Pad the box axis (second to last of lo/hi, last of valid) to a multiple of _CHUNK."""
    k = lo.shape[-2]
    pad = (-k) % _CHUNK
    if pad == 0:
        return lo, hi, valid
    widths = [(0, 0)] * (lo.ndim - 2) + [(0, pad), (0, 0)]
    return (jnp.pad(lo, widths), jnp.pad(hi, widths),
            jnp.pad(valid, [(0, 0)] * (valid.ndim - 1) + [(0, pad)]))


def _world_rays(K, T_c2w, width, height):
    """World ray directions [H, W, 3] with unit camera-frame z, so t is z-depth."""
    return pixel_rays(K, width, height) @ T_c2w[:3, :3].T


def _tile_planes(K, T_c2w, n_tiles, tile, axis):
    """Inward normals (world frame) of the two planes bounding each column (axis 0, u) or row
    (axis 1, v) of tiles: [n_tiles, 2, 3]."""
    f, c = K[axis, axis], K[axis, 2]
    first = jnp.arange(n_tiles, dtype=jnp.float32) * tile
    a0 = (first - c) / f - _PLANE_MARGIN
    a1 = (first + tile - 1 - c) / f + _PLANE_MARGIN
    one, zero = jnp.ones_like(a0), jnp.zeros_like(a0)
    if axis == 0:  # x/z >= a0 and x/z <= a1
        n = jnp.stack([jnp.stack([one, zero, -a0], -1), jnp.stack([-one, zero, a1], -1)], 1)
    else:
        n = jnp.stack([jnp.stack([zero, one, -a0], -1), jnp.stack([zero, -one, a1], -1)], 1)
    return n @ T_c2w[:3, :3].T


def _view_tiled(lo, hi, valid, T_c2w, K, width_p, height_p, tile, capacity):
    """Nearest hits of one view through its tile lists.

    lo, hi [K_max, 3], valid [K_max] (the view's scene); returns best t [Hp, Wp] (``_BIG``
    where no hit), best box index [Hp, Wp] int32, and [Tv, Tu] bool: tiles to redo exactly.
    """
    k_max = lo.shape[0]
    tu, tv = width_p // tile, height_p // tile
    o = T_c2w[:3, 3]
    rl_all, rh_all = lo - o, hi - o
    centre, half = 0.5 * (rl_all + rh_all), 0.5 * (hi - lo)

    # Sort boxes by a lower bound of the z-depth of their points (support function along z).
    fwd = T_c2w[:3, 2]
    zlb = jnp.where(valid, centre @ fwd - half @ jnp.abs(fwd), _BIG)
    order = jnp.argsort(zlb).astype(jnp.int32)
    c_s, h_s, v_s, zlb_s = centre[order], half[order], valid[order], zlb[order]

    def inside(normals):  # [n, 2, 3] -> [n, K]: box not wholly outside either plane
        reach = jnp.einsum("npi,ki->npk", normals, c_s) + jnp.einsum(
            "npi,ki->npk", jnp.abs(normals), h_s)
        return jnp.all(reach >= 0.0, axis=1)

    cols = inside(_tile_planes(K, T_c2w, tu, tile, 0))  # [Tu, K]
    rows = inside(_tile_planes(K, T_c2w, tv, tile, 1))  # [Tv, K]
    mask = rows[:, None, :] & cols[None, :, :] & v_s  # [Tv, Tu, K] in zlb order

    # Compact each tile's surviving boxes, in zlb order, into `capacity` slots; slot
    # `capacity` receives the first box that did not fit (its zlb bounds what was skipped).
    rank = jnp.cumsum(mask, axis=-1, dtype=jnp.int32)
    count = rank[..., -1]
    slot = jnp.where(mask & (rank <= capacity + 1), rank - 1, capacity + 1)
    iv, iu = jnp.meshgrid(jnp.arange(tv), jnp.arange(tu), indexing="ij")
    sel = jnp.zeros((tv, tu, capacity + 2), jnp.int32).at[
        iv[..., None], iu[..., None], slot].set(jnp.arange(k_max, dtype=jnp.int32))
    kept = sel[..., :capacity]
    kept_valid = jnp.arange(capacity) < count[..., None]
    cand = order[kept]  # [Tv, Tu, L] original box indices
    zlb_next = jnp.where(count > capacity, zlb_s[sel[..., capacity]], jnp.inf)

    # Pixels grouped per tile, [Tv, Tu, tile²], so a tile's candidates broadcast over them.
    d = _world_rays(K, T_c2w, width_p, height_p).reshape(tv, tile, tu, tile, 3)
    d = d.transpose(0, 2, 1, 3, 4).reshape(tv, tu, tile * tile, 3)
    inv = tuple(_inverse(d[..., a]) for a in range(3))
    # Slot axes first: [L, (3,) Tv, Tu, 1] broadcast over each tile's pixels.
    empty = ~kept_valid[..., None]
    rl_c = jnp.where(empty, 0.0, rl_all[cand])
    rh_c = jnp.where(empty, 0.0, rh_all[cand])
    slots_first = lambda x: jnp.moveaxis(x, (2, 3), (0, 1))[..., None]
    best = jnp.full((tv, tu, tile * tile), _BIG, jnp.float32)
    best_id = jnp.full((tv, tu, tile * tile), k_max, jnp.int32)
    best, best_id = _nearest(inv, slots_first(rl_c), slots_first(rh_c),
                             jnp.moveaxis(cand, 2, 0)[..., None], best, best_id)
    unsure = jnp.any(best >= zlb_next[..., None], axis=-1)
    untile = lambda x: x.reshape(tv, tu, tile, tile).transpose(0, 2, 1, 3).reshape(
        height_p, width_p)
    return untile(best), untile(best_id), unsure


def _resolve_overflow(lo, hi, valid, T_c2w, K, best, best_id, unsure, tile, batch_tiles):
    """Redo the ``unsure`` tiles by testing every box, ``batch_tiles`` tiles per iteration.

    lo, hi [N, K, 3], valid [N, K] per view; best, best_id [N, Hp, Wp]; unsure [N, Tv, Tu].
    """
    n, tv, tu = unsure.shape
    lo, hi, valid = _pad_boxes(lo, hi, valid)
    k_max = lo.shape[1]
    j = jnp.arange(tile)

    def redo(view, row, col):
        o, R = T_c2w[view, :3, 3], T_c2w[view, :3, :3]
        Kv = K[view]
        u = (col * tile + j).astype(jnp.float32)
        v = (row * tile + j).astype(jnp.float32)
        x = jnp.broadcast_to(((u - Kv[0, 2]) / Kv[0, 0])[None, :], (tile, tile))
        y = jnp.broadcast_to(((v - Kv[1, 2]) / Kv[1, 1])[:, None], (tile, tile))
        d = jnp.stack([x, y, jnp.ones_like(x)], -1) @ R.T
        inv = tuple(_inverse(d[..., a]) for a in range(3))
        b = jnp.full((tile, tile), _BIG, jnp.float32)
        bi = jnp.full((tile, tile), k_max, jnp.int32)
        keep = valid[view][:, None]
        return _nearest_all(inv, jnp.where(keep, lo[view] - o, 0.0),
                            jnp.where(keep, hi[view] - o, 0.0), b, bi)

    def cond(state):
        return jnp.any(state[2])

    def body(state):
        best, best_id, todo = state
        (flat,) = jnp.nonzero(todo.reshape(-1), size=batch_tiles, fill_value=n * tv * tu)
        real = flat < n * tv * tu
        flat = jnp.where(real, flat, 0)
        view, rest = flat // (tv * tu), flat % (tv * tu)
        row, col = rest // tu, rest % tu
        b, bi = jax.vmap(redo)(view, row, col)  # [C, tile, tile]
        rows = row[:, None, None] * tile + j[None, :, None]
        cols = col[:, None, None] * tile + j[None, None, :]
        views = jnp.where(real, view, n)[:, None, None]  # out of range -> dropped
        best = best.at[views, rows, cols].set(b, mode="drop")
        best_id = best_id.at[views, rows, cols].set(bi, mode="drop")
        todo = todo.at[jnp.where(real, view, n), row, col].set(False, mode="drop")
        return best, best_id, todo

    best, best_id, _ = jax.lax.while_loop(cond, body, (best, best_id, unsure))
    return best, best_id


def _surface(lo, hi, rgb, instance, T_c2w, K, best, best_id, width, height):
    """Obs fields of one view from its nearest hits (best [H, W], best_id [H, W])."""
    hit = best < _BIG
    box = jnp.where(hit, best_id, 0)
    o = T_c2w[:3, 3]
    d = _world_rays(K, T_c2w, width, height)
    inv = _inverse(d)
    t1, t2 = (lo[box] - o) * inv, (hi[box] - o) * inv  # [H, W, 3]
    t_in, t_out = jnp.minimum(t1, t2), jnp.maximum(t1, t2)
    entered = jnp.max(t_in, -1) > _T_MIN
    axis = jnp.where(entered, jnp.argmax(t_in, -1), jnp.argmin(t_out, -1))
    onehot = jax.nn.one_hot(axis, 3, dtype=jnp.float32)
    normal = -jnp.sign(jnp.sum(d * onehot, -1, keepdims=True)) * onehot  # faces the camera
    depth = jnp.where(hit, best, 0.0)
    return (shade(rgb[box], normal, depth, hit), depth,
            jnp.where(hit, instance[box], -1).astype(jnp.int32))


def _flatten_views(scene: BoxScene, scene_idx, T_c2w, K):
    """Per-view scene rows and cameras, flattened to N = B·V views."""
    B, V = T_c2w.shape[:2]
    K = jnp.broadcast_to(jnp.asarray(K, jnp.float32), (B, V, 3, 3))
    per_view = lambda a: jnp.repeat(a[scene_idx], V, axis=0)
    rows = tuple(per_view(a) for a in (scene.lo, scene.hi, scene.valid, scene.rgb, scene.instance))
    return rows, T_c2w.reshape(B * V, 4, 4).astype(jnp.float32), K.reshape(B * V, 3, 3)


def _finish(rows, T, K, best, best_id, B, V, width, height):
    lo, hi, _, rgb, inst = rows
    crop = lambda a: a[:, :height, :width]
    rgb_o, depth, instance = jax.vmap(partial(_surface, width=width, height=height))(
        lo, hi, rgb, inst, T, K, crop(best), crop(best_id))
    unflat = lambda a: a.reshape((B, V) + a.shape[1:])
    return Obs(rgb=unflat(rgb_o), depth=unflat(depth), instance=unflat(instance), K=unflat(K),
               T_c2w=unflat(T))


def default_tile(width: int, height: int) -> int:
    """Tile side in pixels: about 15° of a 120° view at 128² and 360²."""
    return 16 if max(width, height) <= 192 else 32


@partial(jax.jit, static_argnames=("width", "height", "tile", "capacity", "overflow_batch"))
def render_boxes(scene: BoxScene, scene_idx: jax.Array, T_c2w: jax.Array, K: jax.Array,
                 width: int, height: int, tile: int | None = None, capacity: int = 32,
                 overflow_batch: int | None = None) -> Obs:
    """Render B×V views of box scenes.

    scene:     S packed scenes; scene_idx [B] int32, the scene of each slot.
    T_c2w:     [B, V, 4, 4] camera-to-world poses; K [3, 3] or [B, V, 3, 3] intrinsics.
    width, height: image size in pixels (static).
    tile, capacity: tile side in pixels and boxes listed per tile (speed only, see module doc).
    overflow_batch: tiles re-rendered exactly per step of the overflow loop (static).
    Returns Obs with rgb [B, V, H, W, 3], depth/instance [B, V, H, W], K, T_c2w.
    """
    B, V = T_c2w.shape[:2]
    tile = default_tile(width, height) if tile is None else tile
    width_p, height_p = -(-width // tile) * tile, -(-height // tile) * tile
    rows, T, Kf = _flatten_views(scene, scene_idx, T_c2w, K)
    lo, hi, valid = rows[:3]
    best, best_id, unsure = jax.vmap(partial(
        _view_tiled, width_p=width_p, height_p=height_p, tile=tile, capacity=capacity))(
        lo, hi, valid, T, Kf)
    n_tiles = unsure.size
    if overflow_batch is None:
        overflow_batch = max(4, n_tiles // 256)
    best, best_id = _resolve_overflow(lo, hi, valid, T, Kf, best, best_id, unsure, tile,
                                      min(overflow_batch, n_tiles))
    return _finish(rows, T, Kf, best, best_id, B, V, width, height)


@partial(jax.jit, static_argnames=("width", "height"))
def render_boxes_reference(scene: BoxScene, scene_idx: jax.Array, T_c2w: jax.Array,
                           K: jax.Array, width: int, height: int) -> Obs:
    """Brute-force reference of :func:`render_boxes`: every pixel tests every box (plain
    vectorised slab test and argmin). Same signature and output; for tests and benchmarks."""
    B, V = T_c2w.shape[:2]
    rows, T, Kf = _flatten_views(scene, scene_idx, T_c2w, K)

    def view(lo, hi, valid, T, K):
        o = T[:3, 3]
        inv = _inverse(_world_rays(K, T, width, height))[..., None, :]  # [H, W, 1, 3]
        t1, t2 = (lo - o) * inv, (hi - o) * inv  # [H, W, K, 3]
        tn = jnp.max(jnp.minimum(t1, t2), -1)
        tf = jnp.min(jnp.maximum(t1, t2), -1)
        t = jnp.where(tn > _T_MIN, tn, tf)
        t = jnp.where((tf >= tn) & (tf > _T_MIN) & valid, t, jnp.inf)
        best_id = jnp.argmin(t, -1).astype(jnp.int32)  # first minimum: the lower index
        best = jnp.min(t, -1)
        return jnp.where(jnp.isfinite(best), best, _BIG), best_id

    best, best_id = jax.vmap(view)(rows[0], rows[1], rows[2], T, Kf)
    return _finish(rows, T, Kf, best, best_id, B, V, width, height)
