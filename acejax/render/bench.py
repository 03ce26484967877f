"""Render benchmark: frames/s of the JAX box renderer and the Warp mesh renderer on one house.

Prints a table and writes ``results/bench_render.json`` as ``{"rows": [{"impl", "device",
"batch", "resolution", "frames_per_s", "rays_per_s", "boxes", "views"}, ...]}``. Rows of an
existing file for other (impl, device, batch, resolution, views) are kept, so CPU and GPU runs
accumulate in one file (``--fresh`` starts over). A frame is one H×W view; a batch of B slots
renders B·V frames per call. Timings are wall-clock medians after a compiling warm-up call.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

from acejax.render import camera
from acejax.bench_paths import add_output_arguments, bench_path
from acejax.results import merge_rows, write_json

IMPLS = ("jax-box", "jax-box-brute", "warp-mesh")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--impl", nargs="+", choices=IMPLS, default=["jax-box", "warp-mesh"],
                        help="renderers to time (jax-box-brute: the all-boxes reference)")
    parser.add_argument("--batch", nargs="+", type=int, default=[1, 8, 64], help="slots B")
    parser.add_argument("--resolution", nargs="+", type=int, default=[128, 360],
                        help="square image side in pixels")
    parser.add_argument("--views", type=int, default=1, help="views V per slot")
    parser.add_argument("--seed", type=int, default=0, help="house seed (generate_house)")
    parser.add_argument("--repeats", type=int, default=5, help="timed calls, at least")
    parser.add_argument("--min-seconds", type=float, default=1.0,
                        help="keep timing calls until this much time has passed")
    add_output_arguments(parser, "render")


def device_label() -> str:
    """The JAX device's name; on the CPU, the processor model and core count."""
    dev = jax.devices()[0]
    if dev.platform != "cpu":
        return dev.device_kind
    model = platform.processor() or "cpu"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"cpu: {model} ({os.cpu_count()} cores)"


def sample_poses(house, n: int, seed: int) -> np.ndarray:
    """n agent poses (x, y, yaw) on reachable cells of the house, deterministic in seed."""
    from acejax.world.navgrid import navgrid

    grid = navgrid(house)
    cells = np.argwhere(grid.reachable)
    rng = np.random.default_rng(seed)
    pick = cells[rng.integers(len(cells), size=n)]
    xy = grid.spec.to_world(pick)
    return np.concatenate([xy, rng.uniform(-np.pi, np.pi, (n, 1))], 1).astype(np.float32)


def _time(fn, repeats: int, min_seconds: float) -> float:
    """Median wall seconds of ``fn()`` (a jitted call), after one compiling call."""
    jax.block_until_ready(fn())
    times, start = [], time.perf_counter()
    while len(times) < repeats or time.perf_counter() - start < min_seconds:
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _renderers(impls, house):
    """impl -> (render function, its scene); warp-mesh is left out when warp is missing."""
    from acejax.render.box import render_boxes, render_boxes_reference
    from acejax.render.types import pack_scenes

    boxes = pack_scenes([house.boxes])
    out = {}
    for impl in impls:
        if impl == "jax-box":
            out[impl] = (render_boxes, boxes)
        elif impl == "jax-box-brute":
            out[impl] = (render_boxes_reference, boxes)
        elif impl == "warp-mesh":
            try:
                from acejax.render import mesh
            except ImportError as e:  # e.g. a GPU machine without warp-lang
                print(f"warp-mesh: skipped ({e})", file=sys.stderr)
                continue
            out[impl] = (mesh.render_mesh, mesh.pack_meshes([mesh.boxes_to_mesh(house.boxes)]))
    return out


def main(args: argparse.Namespace) -> int:
    from acejax.world.house import generate_house

    args.out = bench_path(args.out, "render")
    if min(args.batch) < 1 or min(args.resolution) < 8 or args.views < 1:
        raise ValueError("--batch >= 1, --resolution >= 8 and --views >= 1 are required")
    house = generate_house(args.seed)
    n_boxes = len(house.boxes)
    device = args.device_name or device_label()
    renderers = _renderers(args.impl, house)
    print(f"house seed {args.seed}: {n_boxes} boxes; {args.views} view(s) per slot; {device}")
    header = f"{'impl':<14} {'batch':>6} {'res':>5} {'frames/s':>11} {'Mrays/s':>9}"
    print(header)
    print("-" * len(header))
    rows = []
    for impl, (render, scene) in renderers.items():
        for res in args.resolution:
            K = camera.intrinsics(res, res, 120.0)
            for B in args.batch:
                poses = jnp.asarray(sample_poses(house, B, args.seed))
                yaws = camera.panorama_yaws(poses[:, 2], args.views)
                xy = jnp.broadcast_to(poses[:, None, :2], yaws.shape + (2,))
                T = camera.camera_pose(xy, yaws, 1.5, -30.0)
                idx = jnp.zeros((B,), jnp.int32)
                seconds = _time(lambda: render(scene, idx, T, K, res, res), args.repeats,
                                args.min_seconds)
                frames = B * args.views / seconds
                row = {"impl": impl, "device": device, "batch": B, "resolution": res,
                       "frames_per_s": round(frames, 2),
                       "rays_per_s": round(frames * res * res, 1), "boxes": n_boxes,
                       "views": args.views}
                rows.append(row)
                print(f"{impl:<14} {B:>6} {res:>5} {frames:>11.1f} {frames * res * res / 1e6:>9.2f}",
                      flush=True)
    write_json(args.out, {"rows": merge_rows(args.out, rows, ("impl", "device", "batch", "resolution", "views"), args.fresh)})
    print(f"wrote {args.out}")
    return 0
