"""SceneBank: the scenes of a run, built once on the host and packed for the device.

Every scene gets a navigable grid on the *agent's map grid* (same origin, cell size and shape as
``acejax.mapping.init_map``), so a frontier's target cell is directly a navigation cell and one
compiled geodesic/navigation program serves every scene. View points are computed lazily per
object, since only goal and evidence objects need them.

Scene keys resolve, in this order, through ``meshes`` (key -> a
:class:`~acejax.world.mesh_scene.MeshSceneSource`, a mesh path or
:class:`~acejax.world.scene_files.SceneFiles`), through ``scene_dir`` (HM3D's layout,
:func:`~acejax.world.scene_files.find_scene_files`), and as procedural houses ``house-<seed>``
(acejax.tasks.navigation.scene_key). A mesh scene is one level of a scan in its level frame
(:mod:`acejax.world.mesh_scene`). Every file is found before any is loaded, so a missing file
fails at once, naming it.

Device geometry (``geometry``): a run of procedural houses only renders with the box renderer
(a ``BoxScene``); as soon as one scene is a mesh, every scene is packed into one Warp
``MeshScene`` (houses triangulated), so one renderer serves the run.
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass, field
from typing import Mapping

import jax
import jax.numpy as jnp
import numpy as np

from acejax.config import SimConfig
from acejax.render.types import BoxScene, pack_scenes
from acejax.world.grid import GridSpec
from acejax.world.house import generate_house
from acejax.world.mesh import house_mesh
from acejax.world.mesh_scene import MeshLevel, MeshSceneSource
from acejax.world.navgrid import NavGrid, navgrid
from acejax.world.scene_files import SceneFiles, find_scene_files, scene_files
from acejax.world.types import House
from acejax.world.viewpoints import object_view_points


class SceneKeyError(ValueError):
    """A scene key names no scene this run can build."""


def is_procedural(key: str) -> bool:
    prefix, _, seed = key.partition("-")
    return prefix == "house" and seed.isdigit()


def house_for_key(key: str) -> House:
    """The procedural house a scene key names (``house-<seed>``)."""
    if not is_procedural(key):
        raise SceneKeyError(f"scene {key!r}: not a procedural house ('house-<seed>'); a real "
                            "scene needs its mesh files (SceneBank meshes= or scene_dir=, "
                            "acejax run --scene-dir)")
    return generate_house(int(key.partition("-")[2]))


def map_grid_spec(house: House, sim: SimConfig) -> GridSpec:
    """The agent map's 2-D grid for ``house`` (centred on its xy bounds, as init_map does)."""
    lo, hi = house.bounds
    centre = (np.asarray(lo[:2], np.float64) + np.asarray(hi[:2], np.float64)) / 2.0
    return GridSpec.centered(centre, sim.map.grid_xy * sim.map.voxel_m, sim.map.voxel_m)


@dataclass
class Scene:
    """key; house: ground truth (a procedural house, or a mesh level's record); nav: NavGrid
    on the map grid; level: the MeshLevel of a mesh scene (None for procedural houses)."""

    key: str
    house: House
    nav: NavGrid
    level: MeshLevel | None = None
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
            if self.level is not None:
                out.append(self.level.view_point_cells(i))
                continue
            if i not in self._view_points:
                self._view_points[i] = object_view_points(self.house, i, self.nav)
            out.append(self._view_points[i])
        return np.concatenate(out, 0) if out else np.zeros((0, 2), np.int32)


def mesh_level(src: MeshSceneSource, sim: SimConfig, name: str) -> MeshLevel:
    """The level a bank builds from ``src`` under ``sim``'s map grid, agent and camera (raises
    MeshSceneError where it has no floor level or no navigable cell near its starts)."""
    return MeshLevel(src, extent_m=sim.map.grid_xy * sim.map.voxel_m, cell_m=sim.map.voxel_m,
                     radius_m=sim.agent_radius_m, camera_height_m=sim.camera.height_m, name=name)


class SceneBank:
    """Scenes by key, with their device arrays.

    geometry:  the run's scenes for the renderer: BoxScene [S, K_max] (procedural houses only)
               or MeshScene [S] (any mesh scene in the run; see the module docstring).
    boxes:     the BoxScene when ``geometry`` is one, else None.
    reachable: bool [S, nx, ny], each scene's start component on the map grid.
    bounds_lo, bounds_hi: f32 [S, 3] scene bounds (for init_map).

    meshes: key -> MeshSceneSource | MeshLevel (built by :func:`mesh_level`) | SceneFiles |
    mesh path, for keys that are mesh scenes;
    scene_dir: a folder of scans (HM3D layout) for keys neither in ``meshes`` nor procedural.
    """

    def __init__(self, keys, sim: SimConfig = SimConfig(), *,
                 meshes: Mapping[str, MeshSceneSource | SceneFiles | str | os.PathLike]
                 | None = None,
                 scene_dir: str | os.PathLike | None = None):
        self.sim = sim
        self.keys = list(dict.fromkeys(keys))
        if not self.keys:
            raise SceneKeyError("a run needs at least one scene")
        self.index = {k: s for s, k in enumerate(self.keys)}
        sources = self._resolve(dict(meshes or {}), scene_dir)
        self.scenes = []
        for k in self.keys:
            src = sources.get(k)
            if src is None:
                house = house_for_key(k)
                nav = navgrid(house, radius_m=sim.agent_radius_m, cell_m=sim.map.voxel_m,
                              spec=map_grid_spec(house, sim))
                self.scenes.append(Scene(k, house, nav))
                continue
            if isinstance(src, SceneFiles):
                src = MeshSceneSource(src.load())
            level = src if isinstance(src, MeshLevel) else mesh_level(src, sim, k)
            self.scenes.append(Scene(k, level.house, level.nav, level))
        if any(s.level is not None for s in self.scenes):
            from acejax.render.mesh import pack_meshes
            self.geometry = pack_meshes([s.level.mesh if s.level is not None
                                         else house_mesh(s.house) for s in self.scenes])
            self.boxes = None
        else:
            self.geometry = self.boxes = pack_scenes([s.house.boxes for s in self.scenes])
        self.reachable = jnp.asarray(np.stack([s.nav.reachable for s in self.scenes]))
        self.bounds_lo = np.stack([np.asarray(s.house.bounds[0], np.float32) for s in self.scenes])
        self.bounds_hi = np.stack([np.asarray(s.house.bounds[1], np.float32) for s in self.scenes])

    def _resolve(self, meshes: dict, scene_dir) -> dict:
        """key -> MeshSceneSource | SceneFiles (checked to exist) for every mesh key; raises
        before anything is loaded."""
        out = {}
        for k in self.keys:
            if k in meshes:
                v = meshes[k]
                out[k] = v if isinstance(v, (MeshSceneSource, MeshLevel)) else \
                    scene_files(v).check()
            elif scene_dir is not None and not is_procedural(k):
                out[k] = find_scene_files(k, scene_dir).check()
            elif not is_procedural(k):
                house_for_key(k)  # raises SceneKeyError naming the key
        return out

    @property
    def renderer(self) -> str:
        """"box" or "mesh": which renderer ``geometry`` is for."""
        return "box" if isinstance(self.geometry, BoxScene) else "mesh"

    def close(self) -> None:
        """Free the Warp meshes of a mesh ``geometry`` (no render may follow)."""
        if self.renderer == "mesh":
            from acejax.render.mesh import release_meshes
            release_meshes(self.geometry)

    def __getitem__(self, key: str) -> Scene:
        try:
            return self.scenes[self.index[key]]
        except KeyError:
            raise SceneKeyError(f"scene {key!r} is not in this run's bank") from None

    def placed(self, sharding) -> "SceneBank":
        """This bank with its device arrays (geometry, reachable) put with ``sharding`` (e.g.
        replicated over a mesh, acejax.run.sharding); the host-side scenes are shared, not
        copied. ``sharding`` None: this bank itself. A mesh geometry stays on one device: its
        Warp meshes live in one device's memory, so a sharding over several is refused."""
        if sharding is None:
            return self
        if self.renderer == "mesh" and len(sharding.device_set) > 1:
            from acejax.run.sharding import ShardingError
            mesh_keys = [s.key for s in self.scenes if s.level is not None]
            raise ShardingError(f"devices={len(sharding.device_set)}: mesh scenes ({mesh_keys[0]}"
                                f"{', ...' if len(mesh_keys) > 1 else ''}) render with Warp "
                                "meshes held by one device; run them without --devices")
        out = copy.copy(self)
        out.geometry, out.reachable = jax.device_put((self.geometry, self.reachable), sharding)
        out.boxes = out.geometry if self.boxes is not None else None
        return out

    def houses(self) -> dict[str, House]:
        return {s.key: s.house for s in self.scenes}
