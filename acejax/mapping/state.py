"""MapState: one slot's TSDF voxel volume and 2-D maps, and MapSpec, its static layout.

Grid layout (shared with :class:`acejax.world.grid.GridSpec`): voxel [i, j, k] with i along world
x, j along world y, k along z; voxel (i, j, k) covers ``origin + [i, i+1) × s`` etc. and its
centre is ``origin + (i + 0.5)·s``. The 2-D maps use the same [i, j] cells. ``origin`` is a per-
slot array (each slot may hold a different house); the shape and everything else that sizes an
array or a window is static (:class:`MapSpec`, a pytree meta field), so one compiled program
serves every slot.

Storage (per slot, default 256 × 256 × 32 grid): the TSDF value is int8 (value·127; the sign and
the 1/127-of-truncation step, 4 mm at 0.5 m truncation, are all Eq. 1 and the 2-D maps need) and
the weight uint8 (observations counted up to ``max_weight``): 2 bytes/voxel, 4.19 MB; the four
2-D maps are bool (1 byte/cell, 64 KiB each). Total ≈ 4.46 MB per slot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from acejax.config import ACEConfig, MapConfig
from acejax.world.grid import GridSpec

TSDF_SCALE = 127.0  # int8 TSDF code = round(value · 127), value ∈ [-1, 1]


class MapBoundsError(ValueError):
    """The scene does not fit the map grid; the message names the field."""


def window_half(range_m: float, cell_m: float) -> int:
    """Half-width h (cells) of a window of 2h+1 cells, centred on the cell holding a point p,
    that contains every cell whose centre lies within ``range_m`` of p along that axis."""
    return int(math.ceil(range_m / cell_m)) + 1


@dataclass(frozen=True)
class MapSpec:
    """Static layout and rules of the maps (hashable; a pytree meta field of MapState).

    Lengths in metres; ``shape`` = (nx, ny, nz) voxels. Built by :meth:`from_config`.
    """

    voxel_m: float
    shape: tuple[int, int, int]
    z_min_m: float  # grid bottom relative to the floor
    integration_range_m: float
    truncation_m: float
    max_weight: int
    body_band: tuple[int, int]  # voxel k range [k0, k1) of the obstacle band
    coverage_band: tuple[int, int]  # voxel k range [k0, k1) sampled by coverage rays
    coverage_range_m: float  # largest coverage range (sizes the window; Eq. 21)
    reveal_distance_m: float
    max_frontiers: int
    max_frontier_cells: int
    min_frontier_cells: int
    max_frontier_span_deg: float

    @staticmethod
    def from_config(config: MapConfig, coverage_range_m: float | None = None) -> "MapSpec":
        s = config.voxel_m
        nz = config.grid_z

        def band(lo_m: float, hi_m: float) -> tuple[int, int]:
            # voxels whose centre height above the floor lies in [lo, hi]
            k = np.arange(nz)
            h = config.z_min_m + (k + 0.5) * s
            sel = k[(h >= lo_m - 1e-6) & (h <= hi_m + 1e-6)]
            if sel.size == 0:
                raise MapBoundsError(f"MapConfig band ({lo_m}, {hi_m}) holds no voxel of the "
                                     f"z range [{config.z_min_m}, {config.z_max_m}]")
            return int(sel[0]), int(sel[-1]) + 1

        cov = ACEConfig().coverage_range_m if coverage_range_m is None else coverage_range_m
        if cov <= 0:
            raise MapBoundsError(f"coverage_range_m={cov!r}: must be > 0")
        return MapSpec(
            voxel_m=float(s),
            shape=(config.grid_xy, config.grid_xy, nz),
            z_min_m=float(config.z_min_m),
            integration_range_m=float(config.integration_range_m),
            truncation_m=float(config.truncation_voxels * s),
            max_weight=int(config.max_weight),
            body_band=band(*config.body_band_m),
            coverage_band=band(*config.coverage_band_m),
            coverage_range_m=float(cov),
            reveal_distance_m=float(config.reveal_distance_m),
            max_frontiers=int(config.max_frontiers),
            max_frontier_cells=int(config.max_frontier_cells),
            min_frontier_cells=int(config.min_frontier_cells),
            max_frontier_span_deg=float(config.max_frontier_span_deg),
        )

    @property
    def tsdf_half(self) -> int:
        return window_half(self.integration_range_m, self.voxel_m)

    @property
    def coverage_half(self) -> int:
        return window_half(self.coverage_range_m, self.voxel_m)

    @property
    def reveal_half(self) -> int:
        return window_half(self.reveal_distance_m, self.voxel_m)

    def window(self, half: int) -> tuple[int, int]:
        """xy size of a (2h+1)-cell window, clipped to the grid."""
        return min(2 * half + 1, self.shape[0]), min(2 * half + 1, self.shape[1])

    def bytes_per_slot(self) -> int:
        """Bytes of one slot's MapState: int8 + uint8 voxels, four bool maps, origin, cell."""
        nx, ny, nz = self.shape
        return nx * ny * nz * 2 + 4 * nx * ny + 3 * 4 + 2 * 4


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class MapState:
    """One slot's maps (add a leading axis B for a batch; ``spec`` is shared).

    origin:   f32 [3]   world xyz (m) of the grid's lower corner.
    tsdf:     i8  [nx, ny, nz]  TSDF value·127 (positive in front of surfaces).
    weight:   u8  [nx, ny, nz]  number of fused observations (0 = unknown), saturating.
    explored: bool [nx, ny]  a voxel of the column was observed within the integration range,
                             or the agent stood in the cell.
    obstacle: bool [nx, ny]  an occupied voxel in the body band.
    coverage: bool [nx, ny]  visual coverage C_t (Eq. 21).
    island:   bool [nx, ny]  the connected free component holding the agent.
    agent_cell: i32 [2]      the agent's cell at the last integration.
    """

    origin: jax.Array
    tsdf: jax.Array
    weight: jax.Array
    explored: jax.Array
    obstacle: jax.Array
    coverage: jax.Array
    island: jax.Array
    agent_cell: jax.Array
    spec: MapSpec = field(metadata=dict(static=True))

    @property
    def free(self) -> jax.Array:
        """bool [nx, ny]: explored ∧ ¬obstacle."""
        return self.explored & ~self.obstacle

    def grid_spec(self) -> GridSpec:
        """Host-side GridSpec of one slot's 2-D maps."""
        o = np.asarray(self.origin, np.float64)
        if o.shape != (3,):
            raise ValueError(f"MapState.origin has shape {o.shape}; grid_spec needs one slot")
        return GridSpec((float(o[0]), float(o[1])), self.spec.voxel_m, self.spec.shape[:2])


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class DepthViews:
    """V depth views of one slot (add a leading axis B for a batch).

    depth: f32 [V, H, W] z-depth (m), 0 = no hit.  K: f32 [V, 3, 3].  T_c2w: f32 [V, 4, 4].
    Any object with these three attributes (e.g. the renderer's Obs) is accepted by the mapping
    functions; this type is for callers that hold depth without a renderer.
    """

    depth: jax.Array
    K: jax.Array
    T_c2w: jax.Array


def init_map(bounds, config: MapConfig = MapConfig(), coverage_range_m: float | None = None,
             floor_z: float = 0.0) -> MapState:
    """An empty map whose grid is centred on the scene's xy bounds, bottom at floor + z_min.

    bounds: (lo, hi) world metres, each [..., 3] (a leading batch axis gives a batch of maps);
    only x and y are used. ``floor_z``: the floor height (the camera height and the body band
    are measured from it; 0 in the package's scenes). Raises MapBoundsError when the scene's
    footprint is larger than the grid. ``coverage_range_m`` defaults to
    ``ACEConfig.coverage_range_m`` (3.5 m). Host-side: ``bounds`` are numpy-convertible.
    """
    spec = MapSpec.from_config(config, coverage_range_m)
    lo = np.asarray(bounds[0], np.float64)
    hi = np.asarray(bounds[1], np.float64)
    if lo.shape != hi.shape or lo.shape[-1:] != (3,):
        raise MapBoundsError(f"bounds: expected (lo, hi) of shape [..., 3], got {lo.shape} and "
                             f"{hi.shape}")
    extent = (hi - lo)[..., :2]
    side = spec.shape[0] * spec.voxel_m
    if np.any(extent > side) or np.any(extent < 0):
        raise MapBoundsError(f"bounds: a scene footprint of {np.max(extent):.2f} m exceeds "
                             f"MapConfig.extent_xy_m={side} m (or lo > hi)")
    centre = (lo[..., :2] + hi[..., :2]) / 2.0
    origin = np.concatenate([centre - side / 2.0,
                             np.full(centre.shape[:-1] + (1,), floor_z + spec.z_min_m)], -1)
    return _empty_map(origin.astype(np.float32), spec)


@partial(jax.jit, static_argnames="spec")
def _empty_map(origin: jax.Array, spec: MapSpec) -> MapState:
    """Empty maps with grid origins ``origin`` f32 [..., 3]: one program, where the grids'
    zeros would compile one eager program each."""
    batch = origin.shape[:-1]
    nx, ny, nz = spec.shape
    return MapState(
        origin=origin,
        tsdf=jnp.zeros(batch + (nx, ny, nz), jnp.int8),
        weight=jnp.zeros(batch + (nx, ny, nz), jnp.uint8),
        explored=jnp.zeros(batch + (nx, ny), bool),
        obstacle=jnp.zeros(batch + (nx, ny), bool),
        coverage=jnp.zeros(batch + (nx, ny), bool),
        island=jnp.zeros(batch + (nx, ny), bool),
        agent_cell=jnp.zeros(batch + (2,), jnp.int32),
        spec=spec,
    )


def world_to_cell(map_: MapState, xy: jax.Array) -> jax.Array:
    """Cells i32 [..., 2] (floor; may fall outside the grid) of world points xy [..., 2]."""
    return jnp.floor((xy - map_.origin[:2]) / map_.spec.voxel_m).astype(jnp.int32)


def cell_to_world(map_: MapState, ij: jax.Array) -> jax.Array:
    """World xy f32 [..., 2] of the centres of cells ij [..., 2]."""
    return map_.origin[:2] + (ij.astype(jnp.float32) + 0.5) * map_.spec.voxel_m


def select_slots(mask: jax.Array, new: MapState, old: MapState) -> MapState:
    """Per slot, ``new`` where mask [B] else ``old`` (resets finished slots in a batch)."""
    def pick(a, b):
        m = mask.reshape(mask.shape + (1,) * (a.ndim - mask.ndim))
        return jnp.where(m, a, b)
    return jax.tree.map(pick, new, old)
