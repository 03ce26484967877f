"""One level of a mesh scene, built for simulation: the level's frame, navigable grid, goal
view points and a :class:`~acejax.world.types.House`-compatible ground-truth record.

The level's frame
    A scan is simulated one floor (level) at a time. Floor levels come from the mesh
    (:mod:`acejax.world.mesh_levels`: large enclosed horizontal slabs, never a bed or a
    table top); a level is the one given, else the one most of its starts stand on, else
    the lowest. The mesh is shifted so that this floor lies at z = 0 — the height every part
    of the agent (camera at 1.5 m, body band, TSDF) is measured from — and x, y stay as they
    are, so episode positions keep their xy. Positions read from episode files are moved
    into the frame with :func:`to_level_frame`.

Ground truth record (``MeshLevel.house``)
    ``instances[i]`` is instance id i (ids as the mesh labels faces, so goal names such as
    "chair_42" keep pointing at their instance); its category is the mesh's annotation mapped
    onto the vocabulary (:mod:`acejax.world.category_names`), else the name the episode files
    give an instance the mesh leaves unnamed, else "" (ids with no annotation; file suites
    leave out an episode whose goal names an annotated instance otherwise). Colour and
    state are kept where the file carries them; so is support (acejax's own exports), else
    it comes from the geometry (:mod:`acejax.world.mesh_support`: the object an instance's
    bottom rests on). Rooms are unknown (``rooms == []``, ``room_id == -1``). ``boxes``
    holds one box per instance, the bounds of its faces: an instance's extent for the
    simulated VLM's tables and the metrics, not geometry to render (meshes render through
    :mod:`acejax.render.mesh`).
    ``extras["geometry_digest"]`` fingerprints the mesh for caches; ``extras["floor_z"]`` is
    the shift applied.

The navigable grid lies on the agent's map grid (``GridSpec.centered`` on ``house.bounds``,
side ``extent_m``): it is computed once on a grid covering the mesh, and the map grid is
placed on that grid's lattice around the reachable area, so it is a crop of it.
Host-side (numpy, and a Warp BVH on the CPU for view points).
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from acejax.world.category_names import canonical_category, is_walkable
from acejax.world.grid import GridSpec
from acejax.world.mesh import SceneFileError, SceneMesh
from acejax.world.mesh_levels import MIN_LEVEL_AREA_M2, floor_levels, start_levels
from acejax.world.mesh_navgrid import FLOOR_TOL_M, NavGridError, mesh_navgrid
from acejax.world.mesh_raster import triangles
from acejax.world.mesh_support import support_ids
from acejax.world.navgrid import NavGrid
from acejax.world.types import BoxSet, House, Instance
from acejax.world.viewpoints import ViewPoints

BOUNDS_MARGIN_M = 1.0  # the level's xy bounds: the reachable area plus this


class MeshSceneError(SceneFileError):
    """A mesh scene cannot be simulated (no floor under the starts, too large for the map)."""


@dataclass(frozen=True)
class MeshSceneSource:
    """What one level of a mesh scene is built from.

    mesh:       the scan as loaded (z-up, the file's frame).
    starts_xyz: [N, 3] episode start positions on this level (file frame); may be empty.
    level_z:    the level's floor height (file frame); None: the floor level
                (:func:`~acejax.world.mesh_levels.floor_levels`) most starts are on, else
                the lowest.
    categories: instance id -> category the episode files give instances the mesh leaves
        unnamed (the mesh's own names win).
    """

    mesh: SceneMesh
    starts_xyz: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    level_z: float | None = None
    categories: Mapping[int, str] = field(default_factory=dict)


def to_level_frame(xyz, floor_z: float) -> np.ndarray:
    """Positions [..., 3] of the file's frame in the level's frame (z - floor_z)."""
    p = np.array(xyz, np.float32, copy=True)
    p[..., 2] -= np.float32(floor_z)
    return p


def geometry_digest(mesh: SceneMesh) -> str:
    d = hashlib.sha256()
    for a in (mesh.vertices, mesh.faces, mesh.face_instance):
        d.update(np.ascontiguousarray(a).tobytes())
    return d.hexdigest()[:16]


def _category(iid: int, attrs: Mapping[int, dict], unnamed: Mapping[int, str]) -> str:
    raw = (attrs.get(iid) or {}).get("category")
    return (canonical_category(raw) if raw else "") or str(unnamed.get(iid, ""))


def ground_truth_house(mesh: SceneMesh, categories: Mapping[int, str], bounds, start_xy,
                       floor_z: float, digest: str) -> House:
    """The House-compatible record of a level-frame mesh (see the module docstring)."""
    fi = mesh.face_instance
    labelled = np.flatnonzero(fi >= 0)
    ids = set(np.unique(fi[labelled]).tolist()) | set(mesh.instances) | set(categories)
    ids = {int(i) for i in ids if int(i) >= 0}
    n = max(ids) + 1 if ids else 0
    order = labelled[np.argsort(fi[labelled], kind="stable")]
    uid, first = np.unique(fi[order], return_index=True)
    rows = dict(zip(uid.tolist(), np.split(order, first[1:])))
    tri = triangles(mesh.vertices, mesh.faces)
    cats = {i: _category(i, mesh.instances, categories) for i in range(n)}
    # acejax's own exports carry support_id; a scan's comes from its geometry
    derived = ({} if all("support_id" in (mesh.instances.get(i) or {}) for i in rows)
               else support_ids(mesh.vertices, mesh.faces, fi, cats))
    lo, hi, rgb, inst_of_box = [], [], [], []
    instances = []
    for i in range(n):
        attrs = mesh.instances.get(i) or {}
        faces = rows.get(i)
        box_ids: tuple[int, ...] = ()
        colour = tuple(int(c) for c in attrs.get("rgb", (128, 128, 128)))[:3]
        if faces is not None and len(faces):
            pts = tri[faces].reshape(-1, 3)
            a, b = pts.min(0), pts.max(0)
            b = np.maximum(b, a + 1e-3)  # a flat instance still gets a box of some thickness
            if "rgb" not in attrs and mesh.face_rgb is not None:
                mean = np.asarray(mesh.face_rgb[faces], np.float64).mean(0).round()
                colour = tuple(int(c) for c in mean)
            box_ids = (len(lo),)
            lo.append(a)
            hi.append(b)
            rgb.append(colour)
            inst_of_box.append(i)
        instances.append(Instance(
            id=i, category=cats[i], room_id=-1,
            color_name=str(attrs.get("color_name", "")), rgb=colour,
            state=str(attrs.get("state", "")),
            support_id=int(attrs.get("support_id", derived.get(i, -1))),
            box_ids=box_ids))
    boxes = BoxSet(np.asarray(lo, np.float32).reshape(-1, 3),
                   np.asarray(hi, np.float32).reshape(-1, 3),
                   np.asarray(inst_of_box, np.int32), np.asarray(rgb, np.uint8).reshape(-1, 3))
    return House(seed=-1, rooms=[], instances=instances, boxes=boxes,
                 bounds=(np.asarray(bounds[0], np.float64), np.asarray(bounds[1], np.float64)),
                 start_xy=np.asarray(start_xy, np.float32), start_yaw=0.0,
                 extras={"source": mesh.source, "floor_z": float(floor_z),
                         "geometry_digest": digest})


def _crop(a: np.ndarray, i0: int, j0: int, n: int, fill) -> np.ndarray:
    out = np.full((n, n), fill, a.dtype)
    si0, sj0 = max(i0, 0), max(j0, 0)
    si1, sj1 = min(i0 + n, a.shape[0]), min(j0 + n, a.shape[1])
    if si1 > si0 and sj1 > sj0:
        out[si0 - i0:si1 - i0, sj0 - j0:sj1 - j0] = a[si0:si1, sj0:sj1]
    return out


class MeshLevel:
    """One simulated level of a mesh scene (see the module docstring).

    name: the scene key; mesh: the level-frame SceneMesh; floor_z: its shift (file frame);
    house: the ground-truth record; nav: NavGrid on the map grid; start_cells: per source
    start, its reachable cell (i, j) or None where the start is unusable (no floor or no
    navigable cell within 0.5 m, or on another component).
    """

    def __init__(self, source: MeshSceneSource, *, extent_m: float, cell_m: float = 0.1,
                 radius_m: float = 0.18, height_m: float = 1.5, camera_height_m: float = 1.5,
                 name: str = ""):
        mesh = source.mesh
        self.name = name or mesh.source or "<mesh>"
        starts = np.asarray(source.starts_xyz, np.float64).reshape(-1, 3)
        self.floor_z = floor_z = (float(source.level_z) if source.level_z is not None
                                  else self._level_z(mesh, starts))
        v = mesh.vertices.astype(np.float32, copy=True)
        v[:, 2] -= np.float32(floor_z)
        self.mesh = SceneMesh(v, mesh.faces, mesh.face_instance, mesh.face_rgb,
                              dict(mesh.instances), mesh.source, mesh.texture)
        cats = {i: _category(i, mesh.instances, source.categories)
                for i in set(np.unique(mesh.face_instance).tolist()) if i >= 0}
        fi = mesh.face_instance
        walk_ids = np.array([i for i, c in cats.items() if is_walkable(c)], np.int64)
        floor_ids = np.array([i for i, c in cats.items() if canonical_category(c) == "floor"],
                             np.int64)
        walkable = np.isin(fi, walk_ids)
        # Sight lines pass through this level's own floor (targets resting on it touch it, as
        # for boxes) but not through other levels' floors or any ceiling: an object on another
        # storey is out of sight.
        near_floor = np.abs(v[mesh.faces][..., 2]).max(1) <= FLOOR_TOL_M
        self._see_through = np.isin(fi, floor_ids) & near_floor
        nav, cells = self._navgrid(v, mesh.faces, starts, walkable, extent_m, cell_m, radius_m,
                                   height_m)
        self.nav, self.start_cells = nav, cells
        reach = np.argwhere(nav.reachable)
        lo_xy = nav.spec.to_world(reach.min(0)) - cell_m / 2 - BOUNDS_MARGIN_M
        hi_xy = nav.spec.to_world(reach.max(0)) + cell_m / 2 + BOUNDS_MARGIN_M
        centre = np.asarray(nav.spec.origin, np.float64) + np.array(nav.spec.shape) * cell_m / 2
        half = np.minimum(np.maximum(centre - lo_xy, hi_xy - centre),
                          nav.spec.shape[0] * cell_m / 2)
        zlo = max(float(v[:, 2].min()), -0.5)
        zhi = max(min(float(v[:, 2].max()), 3.0), zlo + 0.1)
        bounds = (np.r_[centre - half, zlo], np.r_[centre + half, zhi])
        self.house = ground_truth_house(self.mesh, source.categories, bounds,
                                        nav.spec.to_world(np.array(nav.start_cell)), floor_z,
                                        geometry_digest(self.mesh))
        self._sight = None  # SightMesh, built on first use (Warp is imported then)
        self._view_points: dict[int, np.ndarray] = {}
        self.camera_height_m = camera_height_m

    def _level_z(self, mesh: SceneMesh, starts: np.ndarray) -> float:
        """The floor level most starts are on (the lowest on ties), or without starts the
        lowest level (file frame)."""
        levels = floor_levels(mesh.vertices, mesh.faces)
        if not levels:
            raise MeshSceneError(f"{self.name}: no floor level (no enclosed horizontal region of "
                                 f"at least {MIN_LEVEL_AREA_M2:g} m²)")
        if not len(starts):
            return levels[0].z
        on, why = start_levels(mesh.vertices, mesh.faces, levels, starts)
        if not (on >= 0).any():
            raise MeshSceneError(f"{self.name}: no episode start is on a floor level (first "
                                 f"start {starts[0].tolist()}: {why[0]})")
        return levels[int(np.argmax(np.bincount(on[on >= 0])))].z

    def _navgrid(self, v, faces, starts, walkable, extent_m, cell_m, radius_m, height_m):
        """Navigable grid on a grid over the mesh, then cropped to the map grid centred on the
        reachable area (the map grid's origin lies on the first grid's lattice)."""
        lo, hi = v[:, :2].min(0).astype(np.float64) - 0.5, v[:, :2].max(0).astype(np.float64) + 0.5
        shape = tuple(int(math.ceil((b - a) / cell_m)) for a, b in zip(lo, hi))
        full_spec = GridSpec((float(lo[0]), float(lo[1])), cell_m, shape)
        try:
            full, cells = mesh_navgrid(v, faces, full_spec, starts[:, :2], walkable, radius_m,
                                       height_m, name=self.name)
        except NavGridError as e:
            raise MeshSceneError(str(e)) from None
        reach = np.argwhere(full.reachable)
        span = (reach.max(0) - reach.min(0) + 1) * cell_m
        n = int(round(extent_m / cell_m))
        if np.any(span > n * cell_m + 1e-6):
            raise MeshSceneError(f"{self.name}: the reachable area spans {span.max():.1f} m, more "
                                 f"than the map's side MapConfig.extent_xy_m={extent_m} m")
        mid = (reach.min(0) + reach.max(0) + 1) / 2.0
        i0, j0 = (int(math.floor(c - n / 2)) for c in mid)
        origin = (full_spec.origin[0] + i0 * cell_m, full_spec.origin[1] + j0 * cell_m)
        spec = GridSpec(origin, cell_m, (n, n))
        start = (full.start_cell[0] - i0, full.start_cell[1] - j0)
        cells = [None if c is None or not full.reachable[c] else (c[0] - i0, c[1] - j0)
                 for c in cells]
        nav = NavGrid(spec, _crop(full.floor, i0, j0, n, False),
                      _crop(full.navigable, i0, j0, n, False),
                      _crop(full.reachable, i0, j0, n, False), _crop(full.room, i0, j0, n, -1),
                      start)
        return nav, cells

    @property
    def sight(self):
        from acejax.world.mesh_viewpoints import SightMesh
        if self._sight is None:
            self._sight = SightMesh(self.mesh.vertices, self.mesh.faces, self.mesh.face_instance,
                                    self._see_through)
        return self._sight

    def view_point_cells(self, instance_id: int) -> np.ndarray:
        """Cells [P, 2] (reachable, within 1 m, in sight) of ``instance_id`` (cached)."""
        i = int(instance_id)
        if i not in self._view_points:
            from acejax.world.mesh_viewpoints import mesh_object_view_points
            self._view_points[i] = mesh_object_view_points(self.sight, i, self.nav,
                                                           camera_height_m=self.camera_height_m)
        return self._view_points[i]

    def view_points(self, instance_ids=None) -> ViewPoints:
        """View points of ``instance_ids`` (default: every object of the record)."""
        ids = ([o.id for o in self.house.objects if o.box_ids] if instance_ids is None
               else [int(i) for i in instance_ids])
        cells = [self.view_point_cells(i) for i in ids]
        offsets = np.concatenate([[0], np.cumsum([len(c) for c in cells])]).astype(np.int64)
        flat = np.concatenate(cells, 0) if cells else np.zeros((0, 2), np.int32)
        return ViewPoints(np.asarray(ids, np.int32), offsets, flat.astype(np.int32),
                          self.nav.spec.to_world(flat))
