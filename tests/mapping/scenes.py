"""Synthetic scenes for the mapping tests: axis-aligned boxes and exact ray-cast z-depth.

A tiny NumPy slab caster, independent of the package's renderer, so that the mapping kernels are
tested against geometry known in closed form.
"""

from __future__ import annotations

import math

import numpy as np

from acejax.config import CameraConfig


def room_boxes(size=(6.0, 5.0), height=2.6, wall=0.1, door=None, extra=()):
    """Boxes (lo [K, 3], hi [K, 3]) of a closed rectangular room [0, sx] × [0, sy] (interior),
    floor slab under z = 0 and a ceiling at ``height``. ``door``: (x0, x1) of an opening in the
    wall y = sy. ``extra``: more (lo, hi) boxes (furniture)."""
    sx, sy = size
    lo, hi = [], []

    def box(a, b):
        lo.append(a)
        hi.append(b)

    box((-1, -1, -0.2), (sx + 1, sy + 1, 0.0))  # floor
    box((-1, -1, height), (sx + 1, sy + 1, height + 0.2))  # ceiling
    box((-wall, -wall, 0), (0, sy + wall, height))  # x = 0
    box((sx, -wall, 0), (sx + wall, sy + wall, height))  # x = sx
    box((-wall, -wall, 0), (sx + wall, 0, height))  # y = 0
    if door is None:
        box((-wall, sy, 0), (sx + wall, sy + wall, height))
    else:
        box((-wall, sy, 0), (door[0], sy + wall, height))
        box((door[1], sy, 0), (sx + wall, sy + wall, height))
    for a, b in extra:
        box(a, b)
    return np.array(lo, np.float64), np.array(hi, np.float64)


def intrinsics(width, height, hfov_deg):
    f = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
    return np.array([[f, 0, (width - 1) / 2.0], [0, f, (height - 1) / 2.0], [0, 0, 1]])


def camera_pose(xy, yaw, height_m, tilt_deg):
    """OpenCV camera-to-world 4x4 (x right, y down, z forward), as acejax.render.camera."""
    t = math.radians(tilt_deg)
    fwd = np.array([math.cos(t) * math.cos(yaw), math.cos(t) * math.sin(yaw), math.sin(t)])
    right = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    down = np.cross(fwd, right)
    T = np.eye(4)
    T[:3, :3] = np.stack([right, down, fwd], -1)
    T[:3, 3] = [xy[0], xy[1], height_m]
    return T


def cast_depth(boxes, K, T, width, height, max_depth=10.0):
    """z-depth [H, W] (0 = no hit within max_depth) of the boxes seen by camera (K, T)."""
    lo, hi = boxes
    v, u = np.meshgrid(np.arange(height), np.arange(width), indexing="ij")
    rays = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u, float)],
                    -1).reshape(-1, 3)
    d = rays @ T[:3, :3].T  # world directions with camera z = 1, so t is z-depth
    o = T[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t1 = (lo[None] - o) * inv[:, None]
        t2 = (hi[None] - o) * inv[:, None]
    tmin = np.nanmax(np.minimum(t1, t2), axis=-1)
    tmax = np.nanmin(np.maximum(t1, t2), axis=-1)
    hit = (tmax >= tmin) & (tmax > 0) & (tmin > 0)
    t = np.where(hit, tmin, np.inf).min(axis=1)
    t = np.where(np.isfinite(t) & (t <= max_depth), t, 0.0)
    return t.reshape(height, width).astype(np.float32)


def panorama(boxes, xy, yaw=0.0, cam: CameraConfig = CameraConfig(), width=None, views=None):
    """(depth [V, H, W], K [V, 3, 3], T_c2w [V, 4, 4]) float32 of a panoramic capture at xy."""
    W = width or cam.width
    V = views or cam.views
    K = intrinsics(W, W, cam.hfov_deg)
    Ts = [camera_pose(xy, yaw + 2 * math.pi * k / V, cam.height_m, cam.tilt_deg)
          for k in range(V)]
    depth = np.stack([cast_depth(boxes, K, T, W, W, cam.max_depth_m) for T in Ts])
    return (depth, np.repeat(K[None], V, 0).astype(np.float32),
            np.stack(Ts).astype(np.float32))
