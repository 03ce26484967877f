"""Analytic ray–box renderer in pure JAX (jit + vmap, CPU and GPU).

Every pixel casts one ray per view and reports the nearest box surface along it (slab test):
the same depth as testing every box. Only where two boxes have a surface at exactly the same
depth (coplanar overlapping faces) may the instance differ from the brute-force reference
:func:`render_boxes_reference`, which keeps the lower box index.

Acceleration: screen-space tiles, built per view on the device. Every box gets a lower bound
on the z-depth of its points (``zlb``, the support function of the box along the optical axis)
and the boxes are sorted by it. The image is cut into ``tile``×``tile`` pixel tiles; each
tile's pyramid is bounded by four planes through the camera centre (through its extreme
pixel-centre rays), and a box is kept for the tile unless it lies wholly outside one of them.
Each tile lists its first ``capacity`` surviving boxes in ``zlb`` order and its pixels test
only those, in unrolled chains that XLA fuses into one pass. A pixel whose nearest hit lies
beyond the ``zlb`` of the first box that did not fit could be wrong, so its tile is redone by
testing every box inside the tile's pyramid (``_resolve_overflow``, a loop over compacted
batches of such tiles). The result is exact whatever ``capacity`` is; ``tile``, ``capacity``
and ``view_chunk`` only trade speed.

Why not a 2-D grid of box lists walked by a DDA: under ``vmap`` a per-ray loop runs as many
steps as the longest ray of the batch and every ray pays for every step, while a tile's list
is shared by all of its pixels and sorted once per view.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp

from acejax.programs import program
from acejax.render.renderer import check_render_args
from acejax.render.shading import shade
from acejax.render.types import BoxScene, Obs

_BIG = 3.0e38  # "no hit yet": finite, so an infinite t never ties with it
_T_MIN = 1e-4  # metres of z-depth; hits closer than this are ignored
_PLANE_MARGIN = 1e-3  # widen tile pyramids by this much (tangent units) against rounding
_CHUNK = 8  # boxes per unrolled step when an overflowing tile tests all of its boxes
_UNROLL = 8  # tile-list slots per unrolled step (measured fastest on XLA:CPU; compiles fast)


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


def _nearest_scan(inv, rl, rh, ids, best, best_id, unroll):
    """:func:`_nearest` over L candidates as a scan over chunks of ``unroll`` (XLA stops fusing
    much longer unrolled chains); rl, rh [L, 3, ...], ids [L, ...]. Pads with empty slots."""
    n = ids.shape[0]
    if n <= unroll:
        return _nearest(inv, rl, rh, ids, best, best_id)
    pad = (-n) % unroll
    if pad:
        rl, rh = (jnp.concatenate([a, jnp.zeros((pad,) + a.shape[1:], a.dtype)]) for a in (rl, rh))
        ids = jnp.concatenate([ids, jnp.zeros((pad,) + ids.shape[1:], ids.dtype)])
    chunks = tuple(a.reshape((-1, unroll) + a.shape[1:]) for a in (rl, rh, ids))

    def body(carry, chunk):
        return _nearest(inv, *chunk, *carry), None

    (best, best_id), _ = jax.lax.scan(body, (best, best_id), chunks)
    return best, best_id


def _ray_dirs(K, T_c2w, u, v):
    """World ray directions (x, y, z components, each of the broadcast shape of pixel
    coordinates ``u``, ``v``) with unit camera-frame z, so the ray parameter t is z-depth.
    Every code path builds its rays here, so they agree to the last bit."""
    x = (u - K[0, 2]) / K[0, 0]
    y = (v - K[1, 2]) / K[1, 1]
    R = T_c2w[:3, :3]
    return tuple(x * R[a, 0] + y * R[a, 1] + R[a, 2] for a in range(3))


def _image_dirs(K, T_c2w, width, height):
    """World ray directions of a whole image: 3 arrays [H, W]."""
    u = jnp.arange(width, dtype=jnp.float32)[None, :]
    v = jnp.arange(height, dtype=jnp.float32)[:, None]
    return _ray_dirs(K, T_c2w, u, v)


def _prefix_count(mask):
    """Inclusive running count of True along the last axis, as int32 (a blocked cumsum by
    exact small-integer matmuls; XLA's CPU cumsum is several times slower)."""
    k = mask.shape[-1]
    block = 32
    kp = -(-k // block) * block
    m = jnp.pad(mask, [(0, 0)] * (mask.ndim - 1) + [(0, kp - k)]).astype(jnp.float32)
    m = m.reshape(mask.shape[:-1] + (kp // block, block))
    hi = jax.lax.Precision.HIGHEST
    within = jnp.matmul(m, jnp.triu(jnp.ones((block, block), jnp.float32)), precision=hi)
    before = jnp.matmul(within[..., -1], jnp.triu(jnp.ones((kp // block,) * 2, jnp.float32), 1),
                        precision=hi)
    total = within + before[..., None]
    return total.reshape(mask.shape[:-1] + (kp,))[..., :k].astype(jnp.int32)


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


def _inside(normals, centre, half):
    """[n, K] bool: box (centre, half extents [K, 3], relative to the camera) not wholly on the
    outer side of either plane of a tile row or column (inward normals [n, 2, 3])."""
    reach = jnp.einsum("npi,ki->npk", normals, centre) + jnp.einsum(
        "npi,ki->npk", jnp.abs(normals), half)
    return jnp.all(reach >= 0.0, axis=1)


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

    cols = _inside(_tile_planes(K, T_c2w, tu, tile, 0), c_s, h_s)  # [Tu, K]
    rows = _inside(_tile_planes(K, T_c2w, tv, tile, 1), c_s, h_s)  # [Tv, K]
    mask = rows[:, None, :] & cols[None, :, :] & v_s  # [Tv, Tu, K] in zlb order

    # Compact each tile's surviving boxes, in zlb order, into `capacity` slots, and find the
    # first box that did not fit (its zlb bounds the depth of everything skipped).
    rank = _prefix_count(mask)  # [Tv, Tu, K]
    count = rank[..., -1]
    nth = jnp.arange(1, capacity + 2, dtype=jnp.int32)
    find = lambda r: jnp.searchsorted(r, nth, side="left", method="scan_unrolled")
    sel = jnp.minimum(jax.vmap(jax.vmap(find))(rank), k_max - 1).astype(jnp.int32)
    kept_valid = jnp.arange(capacity) < count[..., None]
    cand = order[sel[..., :capacity]]  # [Tv, Tu, L] original box indices
    zlb_next = jnp.where(count > capacity, zlb_s[sel[..., capacity]], jnp.inf)

    # Pixels grouped per tile, [Tv, Tu, tile²], so a tile's candidates broadcast over them.
    p = jnp.arange(tile * tile)
    u = (jnp.arange(tu)[:, None] * tile + p % tile).astype(jnp.float32)[None]  # [1, Tu, P]
    v = (jnp.arange(tv)[:, None] * tile + p // tile).astype(jnp.float32)[:, None]  # [Tv, 1, P]
    inv = tuple(_inverse(d) for d in _ray_dirs(K, T_c2w, u, v))
    # Slot axes first: [L, (3,) Tv, Tu, 1] broadcast over each tile's pixels.
    empty = ~kept_valid[..., None]
    rl_c = jnp.where(empty, 0.0, rl_all[cand])
    rh_c = jnp.where(empty, 0.0, rh_all[cand])
    slots_first = lambda x: jnp.moveaxis(x, (2, 3), (0, 1))[..., None]
    best = jnp.full((tv, tu, tile * tile), _BIG, jnp.float32)
    best_id = jnp.full((tv, tu, tile * tile), k_max, jnp.int32)
    best, best_id = _nearest_scan(inv, slots_first(rl_c), slots_first(rh_c),
                                  jnp.moveaxis(cand, 2, 0)[..., None], best, best_id, _UNROLL)
    unsure = jnp.any(best >= zlb_next[..., None], axis=-1)
    untile = lambda x: x.reshape(tv, tu, tile, tile).transpose(0, 2, 1, 3).reshape(
        height_p, width_p)
    return untile(best), untile(best_id), unsure


def _resolve_overflow(scene, view_scene, T_c2w, K, best, best_id, unsure, tile, batch_tiles):
    """Redo the ``unsure`` tiles exactly, ``batch_tiles`` tiles per iteration: each tests every
    box inside its pyramid (in index order, so ties go to the lower index).

    view_scene [N] scene of each view; best, best_id [N, Hp, Wp]; unsure [N, Tv, Tu].
    """
    n, tv, tu = unsure.shape
    k_max = scene.capacity
    k_pad = -(-k_max // _CHUNK) * _CHUNK
    j = jnp.arange(tile)

    def redo(view, row, col):
        Kv, pose, s = K[view], T_c2w[view], view_scene[view]
        o = pose[:3, 3]
        rl, rh = scene.lo[s] - o, scene.hi[s] - o
        centre, half = 0.5 * (rl + rh), 0.5 * (scene.hi[s] - scene.lo[s])
        keep = (_inside(_tile_planes(Kv, pose, tu, tile, 0)[col][None], centre, half)[0]
                & _inside(_tile_planes(Kv, pose, tv, tile, 1)[row][None], centre, half)[0]
                & scene.valid[s])
        order = jnp.argsort(~keep, stable=True).astype(jnp.int32)  # kept boxes first
        count = jnp.sum(keep)
        listed = (jnp.arange(k_max) < count)[:, None]
        pad = lambda a: jnp.pad(a, [(0, k_pad - k_max)] + [(0, 0)] * (a.ndim - 1))
        rl_s, rh_s = pad(jnp.where(listed, rl[order], 0.0)), pad(jnp.where(listed, rh[order], 0.0))
        ids = pad(order)
        u = (col * tile + j).astype(jnp.float32)[None, :]
        v = (row * tile + j).astype(jnp.float32)[:, None]
        inv = tuple(_inverse(d) for d in _ray_dirs(Kv, pose, u, v))

        def step(state):
            c, b, bi = state
            take = lambda a: jax.lax.dynamic_slice_in_dim(a, c * _CHUNK, _CHUNK)[
                (Ellipsis, None, None)]
            return (c + 1,) + _nearest(inv, take(rl_s), take(rh_s), take(ids), b, bi)

        state = (jnp.int32(0), jnp.full((tile, tile), _BIG, jnp.float32),
                 jnp.full((tile, tile), k_max, jnp.int32))
        _, b, bi = jax.lax.while_loop(lambda st: st[0] * _CHUNK < count, step, state)
        return b, bi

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
    d = _image_dirs(K, T_c2w, width, height)
    # One gather per pixel of a packed per-box row: lo, hi, rgb, instance (exact in float32).
    table = jnp.concatenate([lo - o, hi - o, rgb.astype(jnp.float32),
                             instance[:, None].astype(jnp.float32)], 1)
    row = table[box]  # [H, W, 10]
    t_in, t_out = [], []
    for a in range(3):
        inv = _inverse(d[a])
        t1, t2 = row[..., a] * inv, row[..., 3 + a] * inv
        t_in.append(jnp.minimum(t1, t2))
        t_out.append(jnp.maximum(t1, t2))
    # The face crossed: the entry face (largest entry t), or for a ray starting inside the box
    # the exit face (smallest exit t); its normal points against the ray.
    entered = jnp.maximum(jnp.maximum(t_in[0], t_in[1]), t_in[2]) > _T_MIN
    in0 = (t_in[0] >= t_in[1]) & (t_in[0] >= t_in[2])
    in1 = ~in0 & (t_in[1] >= t_in[2])
    out0 = (t_out[0] <= t_out[1]) & (t_out[0] <= t_out[2])
    out1 = ~out0 & (t_out[1] <= t_out[2])
    on0 = jnp.where(entered, in0, out0)
    on1 = jnp.where(entered, in1, out1)
    on = (on0, on1, ~on0 & ~on1)
    normal = jnp.stack([jnp.where(on[a], -jnp.sign(d[a]), 0.0) for a in range(3)], -1)
    depth = jnp.where(hit, best, 0.0)
    base = row[..., 6:9].astype(jnp.uint8)
    return (shade(base, normal, depth, hit), depth,
            jnp.where(hit, row[..., 9].astype(jnp.int32), -1))


def _flatten_views(scene_idx, T_c2w, K):
    """Scene index [N], pose [N, 4, 4] and intrinsics [N, 3, 3] of the N = B·V views."""
    B, V = T_c2w.shape[:2]
    K = jnp.broadcast_to(jnp.asarray(K, jnp.float32), (B, V, 3, 3))
    view_scene = jnp.repeat(jnp.asarray(scene_idx, jnp.int32), V)
    return view_scene, T_c2w.reshape(B * V, 4, 4).astype(jnp.float32), K.reshape(B * V, 3, 3)


def _map_views(fn, chunk, *args):
    """``jax.vmap(fn)`` over the leading (view) axis of ``args``, ``chunk`` views at a time
    (a sequential ``lax.map`` over chunks keeps a CPU's working set in cache); None: all."""
    n = jax.tree.leaves(args)[0].shape[0]
    if chunk is None or chunk >= n:
        return jax.vmap(fn)(*args)
    pad = (-n) % chunk
    split = lambda a: jnp.concatenate([a, jnp.repeat(a[-1:], pad, 0)]).reshape(
        (-1, chunk) + a.shape[1:])
    out = jax.lax.map(lambda xs: jax.vmap(fn)(*xs), jax.tree.map(split, args))
    return jax.tree.map(lambda a: a.reshape((-1,) + a.shape[2:])[:n], out)


def _finish(scene, view_scene, T, K, best, best_id, B, V, width, height, chunk, rgb=True):
    crop = lambda a: a[:, :height, :width]
    unflat = lambda a: a.reshape((B, V) + a.shape[1:])
    if not rgb:  # depth and instance only: no face normals, no shading
        best, best_id = crop(best), crop(best_id)
        hit = best < _BIG
        inst = jax.vmap(lambda s, bi: scene.instance[s][bi])(view_scene, jnp.where(hit, best_id, 0))
        return Obs(rgb=jnp.zeros((B, V, 0, 0, 3), jnp.uint8),
                   depth=unflat(jnp.where(hit, best, 0.0)),
                   instance=unflat(jnp.where(hit, inst, -1).astype(jnp.int32)), K=unflat(K),
                   T_c2w=unflat(T))

    def surface(s, pose, k, b, bi):
        return _surface(scene.lo[s], scene.hi[s], scene.rgb[s], scene.instance[s], pose, k, b,
                        bi, width, height)

    rgb_o, depth, instance = _map_views(surface, chunk, view_scene, T, K, crop(best),
                                        crop(best_id))
    return Obs(rgb=unflat(rgb_o), depth=unflat(depth), instance=unflat(instance), K=unflat(K),
               T_c2w=unflat(T))


def default_tile(width: int, height: int) -> int:
    """Tile side in pixels: about 15° of a 120° view at 128² and 360²."""
    return 16 if max(width, height) <= 192 else 32


def default_view_chunk() -> int | None:
    """Views rendered together: 8 on a CPU (cache-sized), all of them on an accelerator."""
    return 8 if jax.default_backend() == "cpu" else None


@program(static_argnames=("width", "height", "tile", "capacity", "overflow_batch",
                          "view_chunk", "rgb"))
def render_boxes(scene: BoxScene, scene_idx: jax.Array, T_c2w: jax.Array, K: jax.Array,
                 width: int, height: int, tile: int | None = None, capacity: int = 32,
                 overflow_batch: int | None = None, view_chunk: int | None = 0,
                 rgb: bool = True) -> Obs:
    """Render B×V views of box scenes.

    scene:     S packed scenes; scene_idx [B] int32, the scene of each slot.
    T_c2w:     [B, V, 4, 4] camera-to-world poses; K [3, 3] or [B, V, 3, 3] intrinsics.
    width, height: image size in pixels (static).
    Speed only (static; see the module doc): ``tile`` side in pixels (default
    :func:`default_tile`), ``capacity`` boxes listed per tile, ``overflow_batch`` tiles redone
    per step of the exact overflow loop, ``view_chunk`` views processed together (0: the
    backend's default, :func:`default_view_chunk`; None: all).
    rgb: False skips shading (static): ``rgb`` is then empty [B, V, 0, 0, 3], for consumers of
    depth and instance only (the agent's maps and detector, the simulated VLM); depth and
    instance are the same either way.
    Returns Obs with rgb [B, V, H, W, 3], depth/instance [B, V, H, W], K, T_c2w.
    """
    check_render_args(scene_idx, T_c2w, K, width, height)
    B, V = T_c2w.shape[:2]
    tile = default_tile(width, height) if tile is None else tile
    chunk = default_view_chunk() if view_chunk == 0 else view_chunk
    width_p, height_p = -(-width // tile) * tile, -(-height // tile) * tile
    view_scene, T, Kf = _flatten_views(scene_idx, T_c2w, K)

    def tiled(s, pose, k):
        return _view_tiled(scene.lo[s], scene.hi[s], scene.valid[s], pose, k, width_p, height_p,
                           tile, capacity)

    best, best_id, unsure = _map_views(tiled, chunk, view_scene, T, Kf)
    n_tiles = unsure.size
    if overflow_batch is None:
        overflow_batch = max(4, n_tiles // 256)
    best, best_id = _resolve_overflow(scene, view_scene, T, Kf, best, best_id, unsure, tile,
                                      min(overflow_batch, n_tiles))
    return _finish(scene, view_scene, T, Kf, best, best_id, B, V, width, height, chunk, rgb)


@partial(jax.jit, static_argnames=("width", "height"))
def render_boxes_reference(scene: BoxScene, scene_idx: jax.Array, T_c2w: jax.Array,
                           K: jax.Array, width: int, height: int) -> Obs:
    """Brute-force reference of :func:`render_boxes`: every pixel tests every box (plain
    vectorised slab test and argmin). Same signature and output; for tests and benchmarks."""
    check_render_args(scene_idx, T_c2w, K, width, height)
    B, V = T_c2w.shape[:2]
    view_scene, T, Kf = _flatten_views(scene_idx, T_c2w, K)

    def view(s, T, K):
        lo, hi, valid = scene.lo[s], scene.hi[s], scene.valid[s]
        o = T[:3, 3]
        inv = jnp.stack([_inverse(d) for d in _image_dirs(K, T, width, height)], -1)
        t1, t2 = (lo - o) * inv[..., None, :], (hi - o) * inv[..., None, :]  # [H, W, K, 3]
        tn = jnp.max(jnp.minimum(t1, t2), -1)
        tf = jnp.min(jnp.maximum(t1, t2), -1)
        t = jnp.where(tn > _T_MIN, tn, tf)
        t = jnp.where((tf >= tn) & (tf > _T_MIN) & valid, t, jnp.inf)
        best_id = jnp.argmin(t, -1).astype(jnp.int32)  # first minimum: the lower index
        best = jnp.min(t, -1)
        return jnp.where(jnp.isfinite(best), best, _BIG), best_id

    best, best_id = jax.vmap(view)(view_scene, T, Kf)
    return _finish(scene, view_scene, T, Kf, best, best_id, B, V, width, height, None)
