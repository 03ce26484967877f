"""Textures of a triangle mesh, host side: per-face images and per-corner UVs, and the one
texel rule that every reader of a texture uses (the loader's per-face colours, HM3DSem's
texture-encoded instance colours, and the device renderer, :mod:`acejax.render.mesh`).

UVs follow glTF: ``(u, v)`` with the origin at the image's top-left texel corner, u along a
row, v down the rows, wrapping (glTF's default REPEAT) outside [0, 1).

Sampling is nearest-texel: texel (row, col) = (floor(v·h), floor(u·w)) of the wrapped uv. Why
nearest and not bilinear: the agent's views are small (a 90° camera with 512 px sees ~8 mm per
pixel on a wall 2 m away, ~4 cm at 10 m), so a detailed scan's texels are mostly smaller than a
pixel's footprint; there bilinear filtering changes little (minification aliasing would need
mip-maps, which neither rule has), while nearest reads one texel instead of four, returns
colours that exist in the texture (exact, testable), and is the only correct rule for
texture-encoded instance colours, which must never be blended.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MeshTexture:
    """Textures of a mesh of F faces.

    images:     tuple of [h, w, 3] uint8 RGB images.
    face_image: [F] int32 index into ``images`` per face; -1: the face has no texture (it keeps
                its ``face_rgb``).
    face_uv:    [F, 3, 2] float32 UV of each face corner (glTF convention, module docstring).
    """

    images: tuple
    face_image: np.ndarray
    face_uv: np.ndarray


def texel_rowcol(uv, width, height, xp=np):
    """(row, col) int32 of the texel that nearest sampling reads at ``uv`` [..., 2] in images of
    ``width`` × ``height`` texels (arrays broadcasting with uv[..., 0]); ``xp``: numpy or
    jax.numpy, so host and device read the same texel."""
    u, v = uv[..., 0], uv[..., 1]
    u = u - xp.floor(u)
    v = v - xp.floor(v)
    col = xp.clip(xp.floor(u * width), 0, width - 1).astype(xp.int32)
    row = xp.clip(xp.floor(v * height), 0, height - 1).astype(xp.int32)
    return row, col


def sample_faces(texture: MeshTexture, faces: np.ndarray, bary: np.ndarray) -> np.ndarray:
    """[n, 3] uint8 texel of face rows ``faces`` [n] (all textured) at barycentric weights
    ``bary`` [n, 3] (or [3], the same point of every face) of their corners."""
    faces = np.asarray(faces, np.int64)
    w = np.broadcast_to(np.asarray(bary, np.float32), (len(faces), 3))
    uv = np.einsum("nk,nkc->nc", w, texture.face_uv[faces])
    img = texture.face_image[faces]
    out = np.zeros((len(faces), 3), np.uint8)
    for i in np.unique(img):
        sel = np.flatnonzero(img == i)
        im = texture.images[int(i)]
        row, col = texel_rowcol(uv[sel], im.shape[1], im.shape[0])
        out[sel] = im[row, col]
    return out


CENTROID = np.full(3, 1.0 / 3.0, np.float32)
# Points 90 % of the way from the centroid to each corner: "the corners" for the check that a
# face's texels agree, pulled in so that a corner lying exactly on the border of its face's
# texel region does not read the neighbouring region.
NEAR_CORNERS = (0.9 * np.eye(3) + 0.1 * CENTROID).astype(np.float32)


def face_texels(texture: MeshTexture, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(colour [n, 3] uint8 at each face's UV centroid, agree [n] bool: the texels near its
    three corners all have that colour) for textured face rows ``faces`` [n]."""
    centre = sample_faces(texture, faces, CENTROID)
    agree = np.ones(len(centre), bool)
    for w in NEAR_CORNERS:
        agree &= np.all(sample_faces(texture, faces, w) == centre, -1)
    return centre, agree
