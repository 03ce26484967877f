"""Spatial-direction keys of frontiers (paper Eq. 15): c = (Quant_p(f), Quant_d(d)).

Quant_p bins the centroid's world x and y into squares of side ``pos_bin_m`` (5 voxels of 0.1 m =
0.5 m by default) aligned to the world origin; Quant_d bins the heading of the outward direction,
atan2(d_y, d_x) taken in [0°, 360°), into ``dir_bins`` bins of ``dir_bin_deg`` starting at 0°
(bin k covers [k·w, (k+1)·w); 360° wraps to bin 0; when w does not divide 360 the last bin is
narrower). A zero direction has heading 0°.

The key is one non-negative int32 code:

    code = (ix + 2048) << 19 | (iy + 2048) << 7 | k

with ix, iy clipped to [-2048, 2047] (±1024 m at 0.5 m bins, far beyond any house) and k < 128.
-1 marks "no key" (an invalid frontier). All functions are pure jnp; shapes in docstrings are
for one slot and broadcast over leading axes.
"""

from __future__ import annotations

import jax.numpy as jnp

POS_BITS = 12
DIR_BITS = 7
MAX_DIR_BINS = 1 << DIR_BITS  # 128
_POS_OFFSET = 1 << (POS_BITS - 1)  # 2048
NO_KEY = -1


def quantize_position(xy: jnp.ndarray, pos_bin_m: jnp.ndarray) -> jnp.ndarray:
    """Quant_p: world xy [..., 2] (m; a trailing z, if any, is ignored) → bins [..., 2] int32."""
    xy = jnp.asarray(xy, jnp.float32)[..., :2]
    b = jnp.floor(xy / jnp.asarray(pos_bin_m, jnp.float32))  # pos_bin_m: per-slot scalar
    return jnp.clip(b, -_POS_OFFSET, _POS_OFFSET - 1).astype(jnp.int32)


def quantize_direction(d: jnp.ndarray, dir_bin_deg: jnp.ndarray,
                       dir_bins: jnp.ndarray) -> jnp.ndarray:
    """Quant_d: direction vectors [..., 2] (any length; z ignored) → bin [...] int32 in
    [0, dir_bins)."""
    d = jnp.asarray(d, jnp.float32)
    heading = jnp.mod(jnp.degrees(jnp.arctan2(d[..., 1], d[..., 0])), 360.0)
    k = jnp.floor(heading / jnp.asarray(dir_bin_deg, jnp.float32)).astype(jnp.int32)
    # mod: a heading that rounds to 360.0 belongs to bin 0 (the wrap).
    return jnp.mod(k, jnp.asarray(dir_bins, jnp.int32))


def encode_key(pos_bins: jnp.ndarray, dir_bin: jnp.ndarray) -> jnp.ndarray:
    """(bins [..., 2], direction bin [...]) → int32 code [...]."""
    ix = pos_bins[..., 0] + _POS_OFFSET
    iy = pos_bins[..., 1] + _POS_OFFSET
    return (ix << (POS_BITS + DIR_BITS)) | (iy << DIR_BITS) | dir_bin


def decode_key(key: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray, jnp.ndarray]:
    """int32 code [...] → (ix, iy, direction bin), each [...] int32."""
    key = jnp.asarray(key, jnp.int32)
    mask = (1 << POS_BITS) - 1
    ix = ((key >> (POS_BITS + DIR_BITS)) & mask) - _POS_OFFSET
    iy = ((key >> DIR_BITS) & mask) - _POS_OFFSET
    return ix, iy, key & (MAX_DIR_BINS - 1)


def frontier_keys(centroid: jnp.ndarray, direction: jnp.ndarray, valid: jnp.ndarray,
                  pos_bin_m: jnp.ndarray, dir_bin_deg: jnp.ndarray,
                  dir_bins: jnp.ndarray) -> jnp.ndarray:
    """Eq. 15 keys of one slot's frontiers.

    centroid [M, 2] world m, direction [M, 2] outward direction, valid [M] bool; bin settings
    are per-slot scalars (``ACEParams.pos_bin_m``, ``dir_bin_deg``, ``dir_bins``).
    Returns int32 [M]; NO_KEY (-1) where not valid.
    """
    code = encode_key(quantize_position(centroid, pos_bin_m),
                      quantize_direction(direction, dir_bin_deg, dir_bins))
    return jnp.where(valid, code, NO_KEY)
