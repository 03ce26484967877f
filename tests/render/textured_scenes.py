"""Tiny textured and semantic GLB scans for the texture tests, built with trimesh (y-up on disk,
as glTF and HM3D store them; acejax loads them z-up).

UVs passed to these builders are trimesh's (v up: v = 1 is the image's top row), which
trimesh writes to glTF flipped; ``expected_texel`` states that convention independently of
acejax's sampler."""

from __future__ import annotations

import numpy as np
import trimesh
from PIL import Image

from acejax.world.mesh import Z_TO_Y


def quad(p0, du, dv):
    """Vertices [4, 3] p0, p0+du, p0+du+dv, p0+dv and faces [2, 3] (normal along du × dv)."""
    p0, du, dv = (np.asarray(a, np.float64) for a in (p0, du, dv))
    v = np.stack([p0, p0 + du, p0 + du + dv, p0 + dv])
    return v, np.array([[0, 1, 2], [0, 2, 3]])


def quad_fan(p0, du, dv):
    """The same quad as :func:`quad` triangulated as a fan of 4 triangles around its centre."""
    v, _ = quad(p0, du, dv)
    v = np.concatenate([v, v.mean(0, keepdims=True)])
    return v, np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])


def checkerboard(h: int, w: int) -> np.ndarray:
    """[h, w, 3] uint8: red channel a checkerboard (255 / 40), green = 20·row + 10,
    blue = 20·col + 10, so every texel has its own colour."""
    r, c = np.mgrid[0:h, 0:w]
    img = np.stack([np.where((r + c) % 2 == 0, 255, 40), 20 * r + 10, 20 * c + 10], -1)
    return img.astype(np.uint8)


def textured(vertices, faces, uv, image) -> trimesh.Trimesh:
    """A trimesh (world z-up vertices, stored y-up) with per-vertex trimesh UVs and a PNG
    base-colour texture."""
    m = trimesh.Trimesh(np.asarray(vertices, np.float64) @ Z_TO_Y.T, faces, process=False)
    mat = trimesh.visual.material.PBRMaterial(baseColorTexture=Image.fromarray(image))
    m.visual = trimesh.visual.TextureVisuals(uv=np.asarray(uv, np.float64), material=mat)
    return m


def vertex_coloured(vertices, faces, rgb) -> trimesh.Trimesh:
    m = trimesh.Trimesh(np.asarray(vertices, np.float64) @ Z_TO_Y.T, faces, process=False)
    rgba = np.concatenate([np.broadcast_to(np.asarray(rgb, np.uint8), (len(vertices), 3)),
                           np.full((len(vertices), 1), 255, np.uint8)], 1)
    m.visual = trimesh.visual.ColorVisuals(m, vertex_colors=rgba)
    return m


def write_glb(path, parts: dict) -> None:
    """Write trimesh parts {node name: Trimesh} as one GLB."""
    scene = trimesh.Scene()
    for name, m in parts.items():
        scene.add_geometry(m, node_name=name, geom_name=name)
    with open(path, "wb") as fh:
        fh.write(scene.export(file_type="glb"))


def expected_texel(image: np.ndarray, uv_trimesh) -> np.ndarray:
    """The texel nearest sampling must read at trimesh UVs [..., 2] (REPEAT wrapping): the
    image's top row is v = 1, so row = floor((1 - v) · h), col = floor(u · w), each mod size."""
    h, w = image.shape[:2]
    uv = np.asarray(uv_trimesh, np.float64)
    col = np.floor(uv[..., 0] * w).astype(np.int64) % w
    row = np.floor((1.0 - uv[..., 1]) * h).astype(np.int64) % h
    return image[row, col]


def texel_margin(image: np.ndarray, uv_trimesh) -> np.ndarray:
    """Distance, in texels, of trimesh UVs [..., 2] from the nearest texel border."""
    h, w = image.shape[:2]
    uv = np.asarray(uv_trimesh, np.float64)
    x, y = uv[..., 0] * w, (1.0 - uv[..., 1]) * h
    fx, fy = x - np.floor(x), y - np.floor(y)
    return np.minimum.reduce([fx, 1 - fx, fy, 1 - fy])


def camera_rays(K: np.ndarray, T: np.ndarray, width: int, height: int):
    """(origin [3], directions [H, W, 3]) of pixel-centre rays with unit camera z (OpenCV frame,
    pixel centres at integer coordinates), in the world."""
    u, v = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    cam = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1)
    return T[:3, 3].astype(np.float64), cam @ T[:3, :3].T.astype(np.float64)


def hex_rgb(h: str) -> tuple[int, int, int]:
    return tuple(int(h[k:k + 2], 16) for k in (0, 2, 4))
