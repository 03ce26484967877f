"""GridSpec: the 2-D cell grid shared by the navigable grid (ground truth) and the agent's maps.

Cells are indexed [i, j] with i along world x and j along world y; cell (i, j) covers
[x0 + i·s, x0 + (i+1)·s) × [y0 + j·s, y0 + (j+1)·s) and its centre is x0 + (i + 0.5)·s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GridSpec:
    origin: tuple[float, float]  # world (x0, y0) of the grid's lower corner, metres
    cell_m: float
    shape: tuple[int, int]  # (nx, ny)

    def to_cell(self, xy):
        """World xy [..., 2] → integer cells [..., 2] (floor; may fall outside the grid)."""
        xy = np.asarray(xy, dtype=np.float64)
        return np.floor((xy - np.asarray(self.origin)) / self.cell_m).astype(np.int32)

    def to_world(self, ij):
        """Cells [..., 2] → world xy [..., 2] of the cell centres."""
        ij = np.asarray(ij, dtype=np.float64)
        return (np.asarray(self.origin) + (ij + 0.5) * self.cell_m).astype(np.float32)

    def contains(self, ij) -> np.ndarray:
        ij = np.asarray(ij)
        return (ij[..., 0] >= 0) & (ij[..., 0] < self.shape[0]) & (ij[..., 1] >= 0) & (
            ij[..., 1] < self.shape[1])

    @staticmethod
    def centered(center_xy, extent_m: float, cell_m: float) -> "GridSpec":
        """A square grid of side ``extent_m`` centred on ``center_xy``."""
        n = int(round(extent_m / cell_m))
        half = n * cell_m / 2.0
        return GridSpec((float(center_xy[0]) - half, float(center_xy[1]) - half), cell_m, (n, n))
