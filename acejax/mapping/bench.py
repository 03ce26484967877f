"""Mapping benchmark: the whole per-step mapping update (integrate + coverage + frontiers),
batched JAX against the NumPy reference, on panoramas rendered along walks through houses.

A frame is one slot's mapping step: fusing its panorama of V views (4 by default) into the
TSDF, re-deriving the 2-D maps and the island, accumulating coverage, extracting frontiers with
κ. Each slot walks its own house (``--houses`` distinct houses, cycled over the slots): the
first ``--warmup-steps`` steps (and the compilation) are not timed, so the timed steps run on
maps of a started episode; frames/s = slots × timed steps / seconds, the fastest of
``--repeats`` replays of the timed steps from the same map (the reference: of each step). The
reference runs on ``min(B, --ref-slots)`` slots, one at a time (its per-frame cost does not
depend on B).

Prints a table and writes ``results/bench_mapping.json`` as ``{"rows": [{"impl", "device",
"batch", "resolution", "frames_per_s", "bytes_per_slot", ...}, ...]}``; rows already in the
file for another (impl, device, batch, resolution) are kept, so CPU and GPU runs accumulate
(``--fresh`` starts over). Extra fields: views per frame, voxels and bytes the TSDF windows touch
per frame, voxels actually updated per frame, coverage samples per frame, frontier output bytes.
"""

from __future__ import annotations

import argparse
import time

import jax
import jax.numpy as jnp
import numpy as np

from acejax.config import CameraConfig, MapConfig
from acejax.mapping.state import MapSpec
from acejax.bench_paths import add_output_arguments, bench_path
from acejax.results import merge_rows, write_json

IMPLS = ("jax", "numpy-reference")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--impl", nargs="+", choices=IMPLS, default=list(IMPLS))
    parser.add_argument("--batch", nargs="+", type=int, default=[1, 8, 64], help="slots B")
    parser.add_argument("--resolution", nargs="+", type=int, default=[128, 360],
                        help="square image side in pixels, for every --batch")
    parser.add_argument("--extra", nargs="*", default=["1x1280"],
                        help="more BxRES rows (default: the paper's 1280² at B=1)")
    parser.add_argument("--views", type=int, default=4, help="views V per frame (panorama)")
    parser.add_argument("--steps", type=int, default=4, help="timed steps per slot")
    parser.add_argument("--warmup-steps", type=int, default=4,
                        help="untimed steps first (the compile, then a started map)")
    parser.add_argument("--repeats", type=int, default=3,
                        help="timings per measurement; the fastest counts (shared machines)")
    parser.add_argument("--houses", type=int, default=4, help="distinct houses over the slots")
    parser.add_argument("--ref-slots", type=int, default=2,
                        help="slots the NumPy reference runs per row")
    add_output_arguments(parser, "mapping")


def _device_label() -> str:
    from acejax.render.bench import device_label

    return device_label()


def _workload(n_houses: int, steps: int, cam: CameraConfig):
    """(houses [D], poses [D, T, 3], Obs with leaves [T, D, V, ...]) for D houses."""
    from acejax.mapping.workload import house_walk, render_walks
    from acejax.world.house import generate_house

    houses = [generate_house(s) for s in range(n_houses)]
    poses = np.stack([house_walk(h, steps, seed=s) for s, h in enumerate(houses)])
    return houses, poses, render_walks(houses, poses, cam)


def _slots(a: np.ndarray, B: int, D: int) -> np.ndarray:
    """Leaves [D, ...] → [B, ...], slot b taking house b % D."""
    return a[np.arange(B) % D]


def _run_jax(B, houses, poses, obs, config, warmup, repeats):
    from acejax.mapping.state import DepthViews, init_map
    from acejax.mapping.step import map_step_batch

    D = len(houses)
    T = poses.shape[1]
    lo = _slots(np.stack([h.bounds[0] for h in houses]), B, D)
    hi = _slots(np.stack([h.bounds[1] for h in houses]), B, D)
    m = init_map((lo, hi), config)
    ranges = jnp.full((B,), m.spec.coverage_range_m, jnp.float32)

    def inputs(t):
        o = DepthViews(*(jnp.asarray(_slots(a[t], B, D)) for a in (obs.depth, obs.K, obs.T_c2w)))
        return o, jnp.asarray(_slots(poses[:, t], B, D))

    updated = []
    for t in range(warmup):
        before = np.asarray(m.weight)
        o, p = inputs(t)
        m, fr = map_step_batch(m, o, p, ranges)
        updated.append(np.sum(np.asarray(m.weight) != before) / B)
    timed = [inputs(t) for t in range(warmup, T)]
    jax.block_until_ready(timed)
    seconds = []
    for _ in range(repeats):  # each repeat replays the timed steps from the same map
        run = jax.tree.map(jnp.copy, m)
        jax.block_until_ready(run)
        start = time.perf_counter()
        for o, p in timed:
            run, fr = map_step_batch(run, o, p, ranges)
        jax.block_until_ready((run, fr))
        seconds.append(time.perf_counter() - start)
    fr_bytes = sum(int(np.asarray(a).nbytes) for a in jax.tree.leaves(fr)) // B
    return B * len(timed) / min(seconds), m.spec, float(np.mean(updated)), fr_bytes


def _run_reference(n_slots, houses, poses, obs, config, warmup, repeats):
    from acejax.mapping import reference as ref
    from acejax.mapping.state import init_map

    T = poses.shape[1]
    seconds = 0.0
    for b in range(n_slots):
        h = b % len(houses)
        m0 = init_map(houses[h].bounds, config)
        r = ref.RefMap.empty(m0.spec, np.asarray(m0.origin))
        for t in range(T):
            views = (obs.depth[t, h], obs.K[t, h], obs.T_c2w[t, h])
            best = float("inf")
            for _ in range(repeats if t >= warmup else 1):  # the functions are pure
                start = time.perf_counter()
                out = ref.coverage(ref.integrate(r, *views), *views)
                ref.frontiers(out, poses[h, t])
                best = min(best, time.perf_counter() - start)
            r = out
            if t >= warmup:
                seconds += best
    return n_slots * (T - warmup) / seconds


def _plan(args) -> list[tuple[int, int]]:
    """(batch, resolution) pairs, grid first, then the extra rows."""
    pairs = [(B, res) for res in args.resolution for B in args.batch]
    for item in args.extra or []:
        try:
            B, res = (int(v) for v in item.lower().split("x"))
        except ValueError:
            raise ValueError(f"--extra {item!r}: expected BxRES, e.g. 1x1280") from None
        pairs.append((B, res))
    if any(B < 1 or res < 8 for B, res in pairs):
        raise ValueError("--batch >= 1 and --resolution >= 8 are required")
    return pairs


def main(args: argparse.Namespace) -> int:
    args.out = bench_path(args.out, "mapping")
    if min(args.steps, args.warmup_steps, args.houses, args.views, args.repeats) < 1:
        raise ValueError("--steps, --warmup-steps, --houses, --views and --repeats must be >= 1")
    pairs = _plan(args)
    config = MapConfig()
    device = args.device_name or _device_label()
    T = args.warmup_steps + args.steps
    header = (f"{'impl':<16} {'batch':>6} {'res':>5} {'frames/s':>10} {'views/s':>10} "
              f"{'MB/slot':>8} {'vox upd/frame':>13}")
    print(f"mapping step (integrate + coverage + frontiers), {args.views} views per frame; "
          f"{device}")
    print(header)
    print("-" * len(header))
    rows = []
    workload = (None, None)
    for B, res in pairs:
        if workload[0] != res:  # one resolution's images at a time, enough houses for its rows
            most = max(b for b, r in pairs if r == res)
            D = min(args.houses, max(most, args.ref_slots if "numpy-reference" in args.impl else 1))
            cam = CameraConfig(width=res, height=res, views=args.views)
            workload = (None, None)
            workload = (res, _workload(D, T, cam))
        houses, poses, obs = workload[1]
        for impl in args.impl:
            if impl == "jax":
                fps, spec, upd, fr_bytes = _run_jax(B, houses, poses, obs, config,
                                                    args.warmup_steps, args.repeats)
            else:
                fps = _run_reference(min(B, args.ref_slots), houses, poses, obs, config,
                                     args.warmup_steps, args.repeats)
                spec, upd, fr_bytes = MapSpec.from_config(config), None, None
            wx, wy = spec.window(spec.tsdf_half)
            cx, cy = spec.window(spec.coverage_half)
            touched = args.views * wx * wy * spec.shape[2]
            row = {"impl": impl, "device": device, "batch": B, "resolution": res,
                   "frames_per_s": round(fps, 2), "bytes_per_slot": spec.bytes_per_slot(),
                   "views": args.views, "views_per_s": round(fps * args.views, 1),
                   "voxels_touched_per_frame": touched,
                   "tsdf_bytes_touched_per_frame": touched * 2 * 2,  # i8 + u8, read + written
                   "coverage_samples_per_frame": args.views * cx * cy * (
                       spec.coverage_band[1] - spec.coverage_band[0]),
                   "timed_steps": args.steps, "warmup_steps": args.warmup_steps}
            if upd is not None:
                row["voxels_updated_per_frame"] = round(upd, 1)
                row["frontiers_bytes_per_slot"] = fr_bytes
            if impl == "numpy-reference":
                row["slots_run"] = min(B, args.ref_slots)
            rows.append(row)
            upd_s = f"{upd:>13.0f}" if upd is not None else f"{'':>13}"
            print(f"{impl:<16} {B:>6} {res:>5} {fps:>10.1f} {fps * args.views:>10.1f} "
                  f"{spec.bytes_per_slot() / 1e6:>8.2f} {upd_s}", flush=True)
    write_json(args.out, {"rows": merge_rows(args.out, rows, ("impl", "device", "batch", "resolution"), args.fresh)})
    print(f"wrote {args.out}")
    return 0
