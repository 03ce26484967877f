"""Inspecting a scan: ``acejax world describe --scene FILE`` and ``acejax world render --scene
FILE --out DIR``.

FILE is a mesh file (GLB/PLY/OBJ; a ``.semantic.glb`` picks up its ``.semantic.txt``), an HM3D
scene folder (``00002-S2ab``, its mesh found as :mod:`acejax.world.scene_files` finds one), or
a folder and stem (``scans/val/S2ab``). Positions are in the loaded, z-up frame: a y-up
GLB's (x, y, z) is (x, -z, y) there, so a level's floor z is the file's y.

describe prints one JSON object: the floor levels (:mod:`acejax.world.mesh_levels`; floor z,
slab area, navigable area of the largest reachable component; none where the scan has no
floor level, e.g. a z-up file read as y-up: see its bounds), the instances per category
(names through :func:`~acejax.world.category_names.canonical_category`), the names the
vocabulary does not know with their counts, and the support relations the geometry gives
(:mod:`acejax.world.mesh_support`). render writes, for one level, the top-down navigable grid
with every object's view points (blue dots) and the viewing point (red), and the RGB / depth /
instance strip of the panoramic capture there: ``--at X Y``'s cell, else the reachable cell
farthest from the level's obstacles and edges.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
from collections import Counter
from pathlib import Path

import numpy as np
from scipy import ndimage

from acejax.world.category_names import canonical_category, unknown_names
from acejax.world.mesh import SceneFileError, SceneMesh
from acejax.world.mesh_levels import MIN_LEVEL_AREA_M2, FloorLevel, floor_levels
from acejax.world.mesh_scene import MeshLevel, MeshSceneSource
from acejax.world.mesh_support import support_ids
from acejax.world.scene_files import SceneFiles, find_scene_files, scene_files, scene_stems


def resolve_scene(value: str) -> SceneFiles:
    """The files of ``--scene`` (see the module docstring); SceneFileError when none."""
    p = Path(value)
    if p.is_file():
        return scene_files(p).check()
    if p.is_dir():
        return find_scene_files(p.name, p).check()
    if p.parent.is_dir():
        return find_scene_files(p.name, p.parent).check()
    raise SceneFileError(f"{value}: no such mesh file or scene folder")


def _extent_m(mesh: SceneMesh, cell_m: float = 0.1) -> float:
    """A map side that holds the whole scan (a multiple of the cell)."""
    span = float((mesh.vertices[:, :2].max(0) - mesh.vertices[:, :2].min(0)).max())
    return math.ceil((span + 2.0) / cell_m) * cell_m


def _level(mesh: SceneMesh, lv: FloorLevel, k: int, starts=None) -> MeshLevel:
    src = MeshSceneSource(mesh, np.zeros((0, 3)) if starts is None else starts, level_z=lv.z)
    return MeshLevel(src, extent_m=_extent_m(mesh), name=f"{mesh.source}:L{k}")


def _levels(mesh: SceneMesh) -> list[FloorLevel]:
    levels = floor_levels(mesh.vertices, mesh.faces)
    if not levels:
        raise SceneFileError(f"{mesh.source}: no floor level (no enclosed horizontal region of at "
                             f"least {MIN_LEVEL_AREA_M2:g} m²)")
    return levels


def describe_scan(mesh: SceneMesh) -> dict:
    """JSON-ready summary of a scan (see the module docstring)."""
    fi = mesh.face_instance
    ids = sorted({int(i) for i in np.unique(fi) if i >= 0} | {int(i) for i in mesh.instances})
    raw = {i: str((mesh.instances.get(i) or {}).get("category", "") or "") for i in ids}
    named = {i: c for i, c in ((i, canonical_category(r) if r else "") for i, r in raw.items())
             if c}  # HM3D's "unknown" names nothing
    cats = Counter(named.values())
    unknown = dict(sorted(unknown_names(named.values()).items()))
    levels = []
    for k, lv in enumerate(floor_levels(mesh.vertices, mesh.faces)):
        nav = _level(mesh, lv, k).nav
        levels.append({"level": k, "floor_z": round(lv.z, 3), "slab_area_m2": round(lv.area_m2, 2),
                       "navigable_area_m2": round(nav.reachable_area_m2, 2),
                       "enclosed": round(lv.enclosed, 3)})
    on = Counter(f"{named[a]} on {named[b]}"
                 for a, b in support_ids(mesh.vertices, mesh.faces, fi, named).items())
    lo, hi = mesh.vertices.min(0), mesh.vertices.max(0)
    return {
        "scene": mesh.source,
        "faces": mesh.num_faces,
        "unlabelled_faces": int((fi < 0).sum()),
        "bounds": {"lo": [round(float(v), 3) for v in lo], "hi": [round(float(v), 3) for v in hi]},
        "levels": levels,
        "num_instances": len(ids),
        "instances_without_category": len(ids) - len(named),
        "categories": dict(sorted(cats.items())),
        "unknown_categories": unknown,
        "supports": dict(sorted(on.items())),
    }


def describe_main(args: argparse.Namespace) -> int:
    mesh = resolve_scene(args.scene).load()
    json.dump(describe_scan(mesh), sys.stdout)
    sys.stdout.write("\n")
    return 0


def render_main(args: argparse.Namespace) -> int:
    from acejax.world.commands import render_views, view_strip
    from acejax.world.topdown import draw_points, render_grid_topdown, write_png

    files = resolve_scene(args.scene)
    mesh = files.load()
    levels = _levels(mesh)
    k = args.level
    if not 0 <= k < len(levels):
        raise SystemExit(f"acejax world: render --level={k}: {files.mesh} has {len(levels)} "
                         f"floor level(s), 0..{len(levels) - 1}")
    starts = None if args.at is None else np.array([[args.at[0], args.at[1], levels[k].z]])
    lvl = _level(mesh, levels[k], k, starts)
    if args.at is None:  # the most open reachable cell: its views show the most of the level
        clear = ndimage.distance_transform_edt(lvl.nav.reachable)
        at = lvl.nav.spec.to_world(np.array(np.unravel_index(np.argmax(clear), clear.shape)))
    else:  # MeshLevel refused an --at with no navigable cell near it
        at = lvl.nav.spec.to_world(np.array(lvl.start_cells[0]))
    stem = f"{scene_stems(str(files.mesh))[0]}_L{k}"
    os.makedirs(args.out, exist_ok=True)
    # the viewing point is the map's start marker
    img = render_grid_topdown(dataclasses.replace(lvl.house, start_xy=at), lvl.nav,
                              px_per_m=args.px_per_m)
    vps = lvl.view_points()
    draw_points(img, lvl.house, vps.xy, px_per_m=args.px_per_m, radius_px=1)
    top = os.path.join(args.out, f"{stem}_topdown.png")
    write_png(top, img)
    rgb, depth, inst = render_views(lvl.house, args.resolution, args.views, "mesh", mesh=lvl.mesh,
                                    xy=at)
    strip = os.path.join(args.out, f"{stem}_views.png")
    write_png(strip, view_strip(rgb, depth, inst))
    print(json.dumps({"topdown": top, "views": strip, "level": k,
                      "floor_z": round(levels[k].z, 3), "at": [round(float(v), 3) for v in at],
                      "view_points": int(len(vps.xy)),
                      "objects_seen_from": int((vps.count() > 0).sum()),
                      "resolution": args.resolution, "views_n": args.views}))
    return 0
