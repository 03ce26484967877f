"""Whole-run benchmark: slot-steps/s, jobs/hour and seconds per phase of ``acejax run``.

For each scene kind and batch size B, runs ``--jobs`` jobs of one method (default ACE) on a
procedural suite (or the ``--suite`` named) with the simulated VLM and a cold reply cache, and
times every phase of the decision step (:mod:`acejax.run.phases`: compile, observe, remember,
think, decide, navigate, host). ``--scene procedural`` renders the houses with the JAX box
renderer; ``--scene mesh`` exports the same houses to GLB and runs them through the Warp mesh
renderer, as a real scan runs. Slot-steps count occupied slots only (the idle slots of a run's
tail compute but are not counted).

Prints a table and writes ``results/bench_run.json`` as ``{"rows": [{"impl", "device",
"batch", "scene", "slot_steps_per_s", "jobs_per_hour", "phase_s": {...}, ...}]}``; rows for
other (impl, device, batch, scene, method, task, budget, resolution, suite) are kept, so CPU and
GPU rows accumulate.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

from acejax.bench_paths import add_output_arguments, bench_path
from acejax.config import ConfigError, SimConfig
from acejax.results import merge_rows, write_json

SCENES = ("procedural", "mesh")
DEFAULT_RESOLUTION = SimConfig().camera.width


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--batch", nargs="+", type=int, default=[1, 8, 64], help="slots B")
    parser.add_argument("--scene", nargs="+", choices=SCENES, default=["procedural"],
                        help="procedural houses (box renderer) or their GLB export (Warp)")
    parser.add_argument("--method", default="ace", help="configuration (`acejax list methods`)")
    parser.add_argument("--task", choices=("eqa", "ovon", "goat"), default="eqa",
                        help="episodes of this task")
    parser.add_argument("--jobs", type=int, default=None,
                        help="jobs per row (default: B, at least 4)")
    parser.add_argument("--houses", type=int, default=None,
                        help="procedural houses of the suite (default: one per 4 jobs, at "
                             "least 4: a house holds a few questions of each category)")
    parser.add_argument("--budget", type=int, default=50, help="decision steps per (sub)task")
    parser.add_argument("--seed", type=int, default=7, help="procedural suite seed")
    parser.add_argument("--suite", default=None,
                        help="run the first --jobs jobs of --task of this suite (`acejax list "
                             "suites`) instead of a procedural suite of --houses and --seed")
    parser.add_argument("--resolution", type=int, default=None,
                        help="mapping render size in pixels (default: the run's, "
                             f"{DEFAULT_RESOLUTION})")
    add_output_arguments(parser, "run")


def _suite_name(args, n_jobs: int) -> str:
    if args.suite:
        return args.suite
    houses = args.houses or max(4, -(-n_jobs // 4))
    return f"procedural:{args.task}={n_jobs},houses={houses},seed={args.seed}"


def _suite(name: str, sim):
    from acejax.tasks.suite_cache import load_suite  # the build is not what a row times
    return load_suite(name, sim)


def _mesh_bank(suite, sim, folder: Path):
    """The suite's houses exported to GLB and loaded back as mesh scenes (Warp renderer)."""
    import numpy as np

    from acejax.run.bank import SceneBank
    from acejax.world.mesh import export_glb, load_scene_mesh
    from acejax.world.mesh_scene import MeshSceneSource
    meshes = {}
    for key in suite.bank.keys:
        house = suite.bank[key].house
        path = folder / f"{key}.glb"
        export_glb(house, path)
        starts = np.array([[*house.start_xy, 0.0]], np.float32)
        meshes[key] = MeshSceneSource(load_scene_mesh(path), starts)
    return SceneBank(suite.bank.keys, sim, meshes=meshes)


def bench_row(scene: str, batch: int, args, sim) -> dict:
    """Run one (scene, B) configuration; the row of bench_run.json."""
    from dataclasses import replace

    from acejax.perception.queue import VLMQueue
    from acejax.perception.render_keys import SceneRenderer
    from acejax.perception.simulated import SimulatedVLM
    from acejax.run.commands import jobs_for
    from acejax.run.driver import Evaluator, RunSettings
    from acejax.run.phases import PhaseClock

    n_jobs = args.jobs or max(batch, 4)
    name = _suite_name(args, n_jobs)
    t_build = time.perf_counter()
    suite = _suite(name, sim)
    with tempfile.TemporaryDirectory(prefix="acejax-bench-run-") as tmp:
        tmp = Path(tmp)
        bank = suite.bank if scene == "procedural" else _mesh_bank(suite, sim, tmp)
        suite = replace(suite, bank=bank)
        configs, jobs = jobs_for(suite, [args.method])
        jobs = [j for j in jobs if j.task == args.task][:n_jobs]
        if not jobs:
            raise ConfigError(f"bench run: suite {name!r} has no {args.task} episodes")
        build_s = time.perf_counter() - t_build
        renderer = SceneRenderer(bank.houses(), geometry=bank.geometry)
        queue = VLMQueue(SimulatedVLM(renderer, "strong", seed=0), cache=tmp / "cache.sqlite")
        settings = RunSettings(batch=batch, budget_eqa=args.budget, budget_goal=args.budget,
                               checkpoint_every=0, progress=False)
        clock = PhaseClock(sync=True)
        ev = Evaluator(jobs, configs, queue, bank, sim, tmp / "run", settings, clock=clock)
        t0 = time.perf_counter()
        try:
            records = ev.run()
        finally:
            queue.close()
            if scene == "mesh":
                bank.close()
        wall = time.perf_counter() - t0
    steady = wall - clock.seconds["compile"]
    totals = queue.totals()
    return {"scene": scene, "batch": batch, "method": args.method, "task": args.task,
            "budget": args.budget, "resolution": sim.camera.width, "jobs": len(records),
            "slot_steps": ev.slot_steps,
            "steps": ev.global_step, "wall_s": round(wall, 3),
            "slot_steps_per_s": round(ev.slot_steps / wall, 3),
            "slot_steps_per_s_steady": round(ev.slot_steps / max(steady, 1e-9), 3),
            "jobs_per_hour": round(3600.0 * len(records) / wall, 1),
            "phase_s": {k: round(v, 3) for k, v in clock.seconds.items()},
            "vlm_requests": totals.requests, "vlm_sent": totals.sent,
            "suite_build_s": round(build_s, 3),
            "houses": name}


def _table(rows: list[dict]) -> str:
    phases = ("compile", "observe", "remember", "think", "decide", "navigate", "host")
    head = ("| scene | B | jobs | slot-steps | slot-steps/s | steady | jobs/h | "
            + " | ".join(phases) + " |")
    lines = [head, "|" + "---|" * (7 + len(phases))]
    for r in rows:
        ph = " | ".join(f"{r['phase_s'].get(p, 0.0):.1f}" for p in phases)
        lines.append(f"| {r['scene']} | {r['batch']} | {r['jobs']} | {r['slot_steps']} | "
                     f"{r['slot_steps_per_s']:.2f} | {r['slot_steps_per_s_steady']:.2f} | "
                     f"{r['jobs_per_hour']:.0f} | {ph} |")
    return "\n".join(lines)


def main(args: argparse.Namespace) -> int:
    from acejax.render.bench import device_label
    from acejax.run.methods import method

    args.out = bench_path(args.out, "run")
    if min(args.batch) < 1 or args.budget < 1 or (args.houses is not None and args.houses < 1) \
            or (args.jobs is not None and args.jobs < 1) \
            or (args.resolution is not None and args.resolution < 8):
        raise ConfigError("--batch, --budget, --houses and --jobs must be >= 1, "
                          "--resolution >= 8")
    if args.suite and args.houses is not None:
        raise ConfigError("--houses makes a procedural suite: not with --suite")
    method(args.method)  # an unknown name fails before any work
    if "mesh" in args.scene:
        try:
            import warp  # noqa: F401
        except ImportError as e:
            raise ConfigError(f"--scene mesh needs warp-lang ({e})") from None
    import jax

    from acejax.config import CameraConfig
    sim = SimConfig()
    if args.resolution is not None:
        sim = SimConfig(camera=CameraConfig(width=args.resolution, height=args.resolution))
    device = args.device_name or device_label()
    rows = []
    fresh = args.fresh
    for scene in args.scene:
        for b in args.batch:
            row = {"impl": f"acejax-{jax.default_backend()}", "device": device,
                   **bench_row(scene, b, args, sim)}
            rows.append(row)
            print(_table([row]).splitlines()[-1], file=sys.stderr, flush=True)
            # written after every row: a long benchmark cut short keeps what it measured
            merged = merge_rows(args.out, [row], ("impl", "device", "batch", "scene", "method",
                                                  "task", "budget", "resolution", "houses"),
                                fresh)
            fresh = False
            write_json(args.out, {"benchmark": "run", "unit": "slot-steps/s (occupied slots)",
                                  "phases": "seconds; compile counted apart (acejax.run.phases)",
                                  "rows": merged})
    print(_table(rows))
    print(f"wrote {os.path.relpath(args.out)}")
    return 0
