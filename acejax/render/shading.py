"""Shading shared by every renderer, so that the same surface gets the same colour whichever
renderer drew it.

Wrapped Lambert ("half-Lambert") on the camera-facing face normal under one fixed directional
light, plus ambient, times a gentle distance falloff. The light direction has three distinct
non-zero components, so all six faces of an axis-aligned box get different brightness and
corners, tabletops and the floor read apart even for boxes of one base colour.
"""

from __future__ import annotations

import numpy as np
import jax.numpy as jnp

# World-frame direction towards the light (z up), unit length.
LIGHT_DIR = tuple((np.array([0.45, 0.25, 0.86]) / np.linalg.norm([0.45, 0.25, 0.86])).tolist())
AMBIENT = 0.30
FALLOFF_PER_M = 0.04  # brightness ∝ 1 / (1 + FALLOFF_PER_M · depth)


def shade(base_rgb: jnp.ndarray, normal: jnp.ndarray, depth: jnp.ndarray,
          hit: jnp.ndarray) -> jnp.ndarray:
    """Shaded colour [..., 3] uint8 of surfaces with base colour ``base_rgb`` [..., 3] uint8,
    unit world normals ``normal`` [..., 3] facing the camera, z-depth ``depth`` [...] metres;
    black where ``hit`` [...] is False."""
    cos = jnp.einsum("...i,i->...", normal, jnp.asarray(LIGHT_DIR, jnp.float32))
    wrapped = 0.5 + 0.5 * cos  # in [0, 1]; never a flat black face
    light = (AMBIENT + (1.0 - AMBIENT) * wrapped) / (1.0 + FALLOFF_PER_M * depth)
    rgb = base_rgb.astype(jnp.float32) * light[..., None]
    rgb = jnp.where(hit[..., None], rgb, 0.0)
    return jnp.clip(jnp.round(rgb), 0.0, 255.0).astype(jnp.uint8)
