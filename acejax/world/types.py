"""Host-side scene types: a House is plain numpy + Python records, built once per scene.

Device code never sees a House; renderers take the packed arrays of :class:`BoxSet` (or a mesh),
and only the simulator, the simulated perception and the metrics read ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from acejax.world.grid import GridSpec

# Instance categories of the structure (not objects): present in every house.
STRUCTURE_CATEGORIES = ("floor", "wall", "ceiling", "door")


@dataclass(frozen=True)
class BoxSet:
    """Axis-aligned boxes composing a scene, K of them.

    lo, hi:   [K, 3] float32, world metres, lo < hi on every axis.
    instance: [K] int32, the instance id each box belongs to (index into House.instances).
    rgb:      [K, 3] uint8, base colour of the box (the renderer shades it).
    """

    lo: np.ndarray
    hi: np.ndarray
    instance: np.ndarray
    rgb: np.ndarray

    def __len__(self) -> int:
        return int(self.lo.shape[0])


@dataclass(frozen=True)
class Room:
    id: int
    type: str  # one of acejax.world.vocab.ROOM_TYPES
    lo: tuple[float, float]  # interior floor rectangle, world xy metres
    hi: tuple[float, float]

    @property
    def area_m2(self) -> float:
        return (self.hi[0] - self.lo[0]) * (self.hi[1] - self.lo[1])


@dataclass(frozen=True)
class Instance:
    """One instance: an object or a structural element (floor of a room, wall, door...)."""

    id: int
    category: str
    room_id: int  # -1 when it belongs to no single room (outer wall)
    color_name: str = ""
    rgb: tuple[int, int, int] = (128, 128, 128)
    state: str = ""  # "open"/"closed", "on"/"off", "up"/"down" where it applies, else ""
    support_id: int = -1  # instance it stands on (-1: the floor)
    box_ids: tuple[int, ...] = ()  # rows of House.boxes composing it

    @property
    def is_object(self) -> bool:
        """Neither structure nor a placeholder: a mesh scene's record is indexed by instance
        id, so ids its scan skips (HM3D numbers instances from 1) hold an entry with no name
        and no geometry, which is no object."""
        if not self.category and not self.box_ids:
            return False
        return self.category not in STRUCTURE_CATEGORIES


@dataclass
class House:
    """A single-floor scene with its ground truth."""

    seed: int
    rooms: list[Room]
    instances: list[Instance]
    boxes: BoxSet
    bounds: tuple[np.ndarray, np.ndarray]  # world (lo [3], hi [3]) of the whole house
    start_xy: np.ndarray  # [2] navigable start position
    start_yaw: float
    extras: dict = field(default_factory=dict)

    @property
    def objects(self) -> list[Instance]:
        return [o for o in self.instances if o.is_object]

    def nav_grid_spec(self, cell_m: float = 0.1, margin_m: float = 0.5) -> GridSpec:
        lo, hi = self.bounds
        x0, y0 = float(lo[0]) - margin_m, float(lo[1]) - margin_m
        nx = int(np.ceil((float(hi[0]) - x0 + margin_m) / cell_m))
        ny = int(np.ceil((float(hi[1]) - y0 + margin_m) / cell_m))
        return GridSpec((x0, y0), cell_m, (nx, ny))
