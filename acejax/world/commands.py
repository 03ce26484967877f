"""Houses and scans: describe one as JSON, or render its top-down map and start views.

``acejax world describe --seed S`` prints one JSON object (rooms, object counts per category,
navigable area, bounds). ``acejax world render --seed S --out DIR`` writes the top-down map and a
strip of egocentric RGB / depth / instance views of the panoramic capture at the start pose.
With ``--scene FILE`` instead of ``--seed``, both inspect a scan
(:mod:`acejax.world.scan_commands`).
``acejax world stats --suite NAME [--out FILE]`` prints the suite's scene and episode
distributions beside the benchmarks' published figures (:mod:`acejax.world.stats`) and writes
them as JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections import Counter

import numpy as np

from acejax.world.house import HouseParams, generate_house
from acejax.world.navgrid import navgrid
from acejax.world.types import House


def _scene_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--seed", type=int, help="procedural house seed (non-negative integer)")
    g.add_argument("--scene", help="a scan: mesh file (GLB/PLY/OBJ, a .semantic.glb with its "
                   ".semantic.txt), an HM3D scene folder, or a folder/stem of one")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="world_command", required=True)
    d = sub.add_parser("describe", help="print one JSON object describing a house or a scan")
    _scene_arguments(d)
    r = sub.add_parser("render", help="write the top-down map and start-pose views of a house "
                       "or a scan's level")
    _scene_arguments(r)
    r.add_argument("--out", required=True, help="output folder (created if missing)")
    r.add_argument("--level", type=int, default=0,
                   help="--scene: the floor level to render, 0 the lowest (default 0)")
    r.add_argument("--at", type=float, nargs=2, metavar=("X", "Y"), default=None,
                   help="--scene: view from this xy, in the loaded z-up frame of describe's "
                   "bounds (a GLB's x and -z); default the reachable cell farthest from obstacles")
    r.add_argument("--resolution", type=int, default=256, help="egocentric view size in pixels (default 256)")
    r.add_argument("--views", type=int, default=4, help="views of the panoramic capture (default 4)")
    r.add_argument("--px-per-m", type=float, default=40.0, help="top-down map scale (default 40 px/m)")
    r.add_argument("--renderer", choices=("box", "mesh"), default="box",
                   help="analytic box renderer (JAX) or Warp mesh renderer of the exported mesh "
                   "(a --scene scan always renders through the mesh renderer)")
    st = sub.add_parser("stats", help="scene and episode distributions of a suite beside the "
                        "published HM3D / HM3DSem / A-EQA / HM3D-OVON / GOAT-Bench figures")
    st.add_argument("--suite", required=True,
                    help="suite name, or procedural:eqa=N,ovon=N,goat=N,houses=H,seed=S")
    st.add_argument("--out", default=None, help="write the JSON here too")


def describe(house: House) -> dict:
    """JSON-ready summary of a house."""
    nav = navgrid(house)
    lo, hi = house.bounds
    counts = Counter(o.category for o in house.objects)
    return {
        "seed": house.seed,
        "rooms": [{"id": r.id, "type": r.type, "area_m2": round(r.area_m2, 3),
                   "lo": [round(v, 3) for v in r.lo], "hi": [round(v, 3) for v in r.hi]} for r in house.rooms],
        "floor_area_m2": round(sum(r.area_m2 for r in house.rooms), 3),
        "objects": dict(sorted(counts.items())),
        "num_objects": int(sum(counts.values())),
        "num_instances": len(house.instances),
        "num_boxes": len(house.boxes),
        "doors": [{k: d[k] for k in ("rooms", "kind", "state", "xy")} for d in house.extras.get("doors", [])],
        "navigable_area_m2": round(nav.reachable_area_m2, 3),
        "bounds": {"lo": [round(float(v), 3) for v in lo], "hi": [round(float(v), 3) for v in hi]},
        "start": {"xy": [round(float(v), 3) for v in house.start_xy], "yaw": round(float(house.start_yaw), 4)},
    }


def _instance_colors(ids: np.ndarray) -> np.ndarray:
    """Distinct colours per instance id (a fixed integer hash); black for -1. [..., 3] uint8."""
    h = (ids.astype(np.int64) * 2654435761) & 0xFFFFFF
    rgb = np.stack([(h >> 16) & 255, (h >> 8) & 255, h & 255], -1).astype(np.uint8)
    rgb = np.maximum(rgb, 40)
    return np.where((ids < 0)[..., None], 0, rgb).astype(np.uint8)


def _depth_colors(depth: np.ndarray, max_m: float) -> np.ndarray:
    import cv2

    d = np.clip(depth / max_m, 0, 1)
    flat = (255 * (1 - d)).astype(np.uint8).reshape(-1, depth.shape[-1])  # near = warm
    img = cv2.applyColorMap(flat, cv2.COLORMAP_TURBO)[..., ::-1].reshape(depth.shape + (3,))
    return np.where((depth <= 0)[..., None], 0, img).astype(np.uint8)


def view_strip(rgb: np.ndarray, depth: np.ndarray, instance: np.ndarray, gap: int = 4) -> np.ndarray:
    """Rows RGB / depth / instance of V views ([V, H, W, ...]) as one image."""
    V, H, W = depth.shape
    max_m = float(depth.max()) if np.any(depth > 0) else 1.0
    rows = [np.asarray(rgb, np.uint8), _depth_colors(np.asarray(depth), max_m), _instance_colors(np.asarray(instance))]
    out = np.full((3 * H + 2 * gap, V * W + (V - 1) * gap, 3), 255, np.uint8)
    for r, imgs in enumerate(rows):
        for v in range(V):
            out[r * (H + gap):r * (H + gap) + H, v * (W + gap):v * (W + gap) + W] = imgs[v]
    return out


def render_views(house: House, resolution: int, views: int, renderer: str = "box",
                 mesh=None, xy=None):
    """(rgb [V, H, W, 3], depth [V, H, W], instance [V, H, W]) of the panoramic capture at
    ``xy`` (default the start pose), from the renderer of ``acejax.render`` (imported here: it
    is the heavy part). renderer "mesh" renders ``mesh`` (a SceneMesh in the house's frame;
    default the house's boxes as a mesh)."""
    from acejax.config import CameraConfig
    from acejax.render.renderer import render_panorama

    cam = CameraConfig(width=resolution, height=resolution, views=views)
    x, y = house.start_xy if xy is None else xy
    pose = np.array([[x, y, house.start_yaw]], np.float32)
    if renderer == "box":
        from acejax.render.box import render_boxes
        from acejax.render.types import pack_scenes

        obs = render_panorama(render_boxes, pack_scenes([house.boxes]), pose, cam)
    else:
        from acejax.render.mesh import pack_meshes, release_meshes, render_mesh
        from acejax.world.mesh import house_mesh

        m = house_mesh(house) if mesh is None else mesh
        scene = pack_meshes([m])  # a SceneMesh, with its textures
        try:
            obs = render_panorama(render_mesh, scene, pose, cam)
            obs = type(obs)(*(np.asarray(x) for x in (obs.rgb, obs.depth, obs.instance, obs.K, obs.T_c2w)))
        finally:
            release_meshes(scene)
    return np.asarray(obs.rgb[0]), np.asarray(obs.depth[0]), np.asarray(obs.instance[0])


def _check(args) -> None:
    if args.seed is not None and args.seed < 0:
        raise SystemExit(f"acejax world: --seed={args.seed}: must be a non-negative integer")
    if getattr(args, "resolution", 8) < 8:
        raise SystemExit(f"acejax world render: --resolution={args.resolution}: must be >= 8")
    if getattr(args, "views", 1) < 1:
        raise SystemExit(f"acejax world render: --views={args.views}: must be >= 1")
    if getattr(args, "px_per_m", 1.0) <= 0:
        raise SystemExit(f"acejax world render: --px-per-m={args.px_per_m}: must be > 0")


def stats_main(args: argparse.Namespace) -> int:
    import time

    from acejax.tasks.suites import SuiteError, build_suite
    from acejax.world.stats import format_table, suite_stats

    t0 = time.perf_counter()
    try:
        suite = build_suite(args.suite)
    except SuiteError as e:
        raise SystemExit(f"acejax world stats: {e}") from None
    t1 = time.perf_counter()
    out = suite_stats(suite)
    out["seconds"] = {"build_suite": round(t1 - t0, 2), "stats": round(time.perf_counter() - t1, 2)}
    print(format_table(out))
    if args.out:
        os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
        with open(args.out, "w") as fh:
            json.dump(out, fh, indent=1)
            fh.write("\n")
    return 0


def main(args: argparse.Namespace) -> int:
    if args.world_command == "stats":
        return stats_main(args)
    _check(args)
    if args.scene is not None:
        from acejax.world import scan_commands
        return (scan_commands.describe_main(args) if args.world_command == "describe"
                else scan_commands.render_main(args))
    house = generate_house(args.seed, HouseParams())
    if args.world_command == "describe":
        json.dump(describe(house), sys.stdout)
        sys.stdout.write("\n")
        return 0
    from acejax.world.topdown import write_png, write_topdown

    os.makedirs(args.out, exist_ok=True)
    top = os.path.join(args.out, f"house_{args.seed}_topdown.png")
    write_topdown(house, top, px_per_m=args.px_per_m)
    rgb, depth, inst = render_views(house, args.resolution, args.views, args.renderer)
    strip = os.path.join(args.out, f"house_{args.seed}_views.png")
    write_png(strip, view_strip(rgb, depth, inst))
    print(json.dumps({"topdown": top, "views": strip, "resolution": args.resolution, "views_n": args.views,
                      "renderer": args.renderer}))
    return 0
