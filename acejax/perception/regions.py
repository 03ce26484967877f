"""The 3x3 grid over an image that the VLM localises evidence in (Eq. 7, 8, 11).

Cells are numbered 0-8 row-major from the top left::

    0 1 2
    3 4 5
    6 7 8

Pixel bounds are half-open [x0, x1) x [y0, y1). Visual points are predicted *inside* a cell as
cell-normalised (x, y) in [0, 1]^2 and converted here to image-normalised (u, v), which Eq. 12
(``acejax.render.camera.normalized_to_pixel``) then maps to pixels. All functions are plain
NumPy and broadcast over arrays of cells / points.
"""

from __future__ import annotations

import numpy as np

GRID = 3
N_CELLS = GRID * GRID
# Crop+ (Eq. 8) side as a multiple of the cell side: the cell plus half a cell of context on
# every side, so an object cut by a cell border is seen whole.
CROP_PLUS_SCALE = 2.0


def _check_cell(cell) -> np.ndarray:
    c = np.asarray(cell)
    if not np.issubdtype(c.dtype, np.integer) or np.any((c < 0) | (c >= N_CELLS)):
        raise ValueError(f"grid cell {cell!r}: need integers in 0..{N_CELLS - 1}")
    return c


def cell_bounds(cell: int, width: int, height: int) -> tuple[int, int, int, int]:
    """Pixel bounds (x0, y0, x1, y1) of ``cell`` in a ``width`` x ``height`` image."""
    c = int(_check_cell(cell))
    row, col = divmod(c, GRID)
    return (col * width // GRID, row * height // GRID,
            (col + 1) * width // GRID, (row + 1) * height // GRID)


def crop_plus_bounds(cell: int, width: int, height: int,
                     scale: float = CROP_PLUS_SCALE) -> tuple[int, int, int, int]:
    """Bounds of Crop+ (Eq. 8): a window ``scale`` cells wide centred on ``cell``, shifted
    inward at the image border so its size stays the same (clipped only if larger than the
    image)."""
    if scale < 1.0:
        raise ValueError(f"crop_plus scale={scale}: must be >= 1")
    x0, y0, x1, y1 = cell_bounds(cell, width, height)
    cw = min(width, int(round(scale * width / GRID)))
    ch = min(height, int(round(scale * height / GRID)))
    cx, cy = (x0 + x1) / 2.0, (y0 + y1) / 2.0
    nx0 = int(round(cx - cw / 2.0))
    ny0 = int(round(cy - ch / 2.0))
    nx0 = min(max(nx0, 0), width - cw)
    ny0 = min(max(ny0, 0), height - ch)
    return nx0, ny0, nx0 + cw, ny0 + ch


def crop(pixels: np.ndarray, bounds: tuple[int, int, int, int]) -> np.ndarray:
    """The sub-image [y0:y1, x0:x1] of ``pixels`` [H, W, ...] (a copy)."""
    x0, y0, x1, y1 = bounds
    return np.array(pixels[y0:y1, x0:x1], copy=True)


def crop_plus(pixels: np.ndarray, cell: int, scale: float = CROP_PLUS_SCALE) -> np.ndarray:
    """Crop+ (Eq. 8) of ``pixels`` [H, W, 3] around ``cell``."""
    h, w = pixels.shape[:2]
    return crop(pixels, crop_plus_bounds(cell, w, h, scale))


def cell_point_to_image(cell, x, y) -> tuple[np.ndarray, np.ndarray]:
    """Cell-normalised point (x, y) in [0, 1]^2 inside ``cell`` -> image-normalised (u, v)
    (Eq. 11: the point is constrained to its cell by construction)."""
    c = _check_cell(cell)
    x = np.clip(np.asarray(x, np.float64), 0.0, 1.0)
    y = np.clip(np.asarray(y, np.float64), 0.0, 1.0)
    row, col = np.divmod(c, GRID)
    return (col + x) / GRID, (row + y) / GRID


def image_point_cell(u, v) -> np.ndarray:
    """Cell containing image-normalised (u, v) in [0, 1]^2 (points on the far edge go to the
    last row / column)."""
    u = np.clip(np.asarray(u, np.float64), 0.0, 1.0)
    v = np.clip(np.asarray(v, np.float64), 0.0, 1.0)
    col = np.minimum((u * GRID).astype(np.int64), GRID - 1)
    row = np.minimum((v * GRID).astype(np.int64), GRID - 1)
    return row * GRID + col


def box_center(box) -> tuple[float, float]:
    """Centre (u, v) of a normalised box (x0, y0, x1, y1): the "ACE w. bbox" target point."""
    x0, y0, x1, y1 = (float(b) for b in box)
    return (x0 + x1) / 2.0, (y0 + y1) / 2.0
