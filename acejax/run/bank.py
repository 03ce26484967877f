"""SceneBank: the scenes of a run, built once on the host and packed for the device.

Every scene gets a navigable grid on the *agent's map grid* (same origin, cell size and shape as
``acejax.mapping.init_map``), so a frontier's target cell is directly a navigation cell and one
compiled geodesic/navigation program serves every scene. Procedural houses are named
``house-<seed>`` (acejax.tasks.navigation.scene_key); view points are computed lazily per
object, since only goal and evidence objects need them.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np

from acejax.config import SimConfig
from acejax.render.types import BoxScene, pack_scenes
from acejax.world.grid import GridSpec
from acejax.world.house import generate_house
from acejax.world.navgrid import NavGrid, navgrid
from acejax.world.types import House
from acejax.world.viewpoints import object_view_points


class SceneKeyError(ValueError):
    """A scene key names no scene this run can build."""


def house_for_key(key: str) -> House:
    """The procedural house a scene key names (``house-<seed>``)."""
    prefix, _, seed = key.partition("-")
    if prefix != "house" or not seed.isdigit():
        raise SceneKeyError(f"scene {key!r}: only procedural houses ('house-<seed>') can be "
                            "simulated here; real HM3D scenes need their mesh files")
    return generate_house(int(seed))


def map_grid_spec(house: House, sim: SimConfig) -> GridSpec:
    """The agent map's 2-D grid for ``house`` (centred on its xy bounds, as init_map does)."""
    lo, hi = house.bounds
    centre = (np.asarray(lo[:2], np.float64) + np.asarray(hi[:2], np.float64)) / 2.0
    return GridSpec.centered(centre, sim.map.grid_xy * sim.map.voxel_m, sim.map.voxel_m)


@dataclass
class Scene:
    key: str
    house: House
    nav: NavGrid
    _view_points: dict = field(default_factory=dict)

    def snap(self, xy) -> np.ndarray:
        """World xy [2] of the reachable map cell nearest to ``xy``: agents stand on cell
        centres, so that cell arithmetic on the device never sits on a cell boundary."""
        cells = np.argwhere(self.nav.reachable)
        centres = self.nav.spec.to_world(cells)
        return centres[int(np.argmin(np.sum((centres - np.asarray(xy, np.float32)) ** 2, 1)))]

    def view_point_cells(self, instance_ids) -> np.ndarray:
        """Cells [P, 2] from which any of ``instance_ids`` is seen (reachable, ≤ 1 m away)."""
        out = []
        for i in instance_ids:
            i = int(i)
            if i not in self._view_points:
                self._view_points[i] = object_view_points(self.house, i, self.nav)
            out.append(self._view_points[i])
        return np.concatenate(out, 0) if out else np.zeros((0, 2), np.int32)


class SceneBank:
    """Scenes by key, with their device arrays.

    boxes:     BoxScene [S, K_max] for the box renderer.
    reachable: bool [S, nx, ny], each scene's start component on the map grid.
    bounds_lo, bounds_hi: f32 [S, 3] scene bounds (for init_map).
    """

    def __init__(self, keys, sim: SimConfig = SimConfig()):
        self.sim = sim
        self.keys = list(dict.fromkeys(keys))
        if not self.keys:
            raise SceneKeyError("a run needs at least one scene")
        self.index = {k: s for s, k in enumerate(self.keys)}
        self.scenes = []
        for k in self.keys:
            house = house_for_key(k)
            nav = navgrid(house, radius_m=sim.agent_radius_m, cell_m=sim.map.voxel_m,
                          spec=map_grid_spec(house, sim))
            self.scenes.append(Scene(k, house, nav))
        self.boxes: BoxScene = pack_scenes([s.house.boxes for s in self.scenes])
        self.reachable = jnp.asarray(np.stack([s.nav.reachable for s in self.scenes]))
        self.bounds_lo = np.stack([np.asarray(s.house.bounds[0], np.float32) for s in self.scenes])
        self.bounds_hi = np.stack([np.asarray(s.house.bounds[1], np.float32) for s in self.scenes])

    def __getitem__(self, key: str) -> Scene:
        try:
            return self.scenes[self.index[key]]
        except KeyError:
            raise SceneKeyError(f"scene {key!r} is not in this run's bank") from None

    def placed(self, sharding) -> "SceneBank":
        """This bank with its device arrays (boxes, reachable) put with ``sharding`` (e.g.
        replicated over a mesh, acejax.run.sharding); the host-side scenes are shared, not
        copied. ``sharding`` None: this bank itself."""
        if sharding is None:
            return self
        out = copy.copy(self)
        out.boxes, out.reachable = jax.device_put((self.boxes, self.reachable), sharding)
        return out

    def houses(self) -> dict[str, House]:
        return {s.key: s.house for s in self.scenes}
