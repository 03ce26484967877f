"""Sharded-slots benchmark: one device against all local devices, in the same process.

Two measurements for each B per device (``--batch-per-device``, default 256 and 1024), each
once with the slots on one device (today's default, ``devices=None``) and once sharded over
the first ``--devices`` local devices (default: all) with B per device on each, so the sharded
run has devices × B slots:

observe    the device step that renders each slot's panorama and updates its maps and
           frontiers (``acejax.run.device.observe``). Slots walk fixed walks through
           ``--houses`` procedural houses; the first ``--warmup-steps`` steps (and the
           compile) are untimed. frames/s = slots × timed steps / seconds.
evaluator  a short :class:`acejax.run.driver.Evaluator` run with the simulated VLM: one wave of
           exactly B jobs (the demo suite's EQA and OVON episodes under copies of the ace
           configuration; GOAT is left out so that no long episode runs on alone), each
           ``--eval-budget`` decision steps. The same run goes first untimed (it compiles
           everything); the timed run starts fresh (no VLM cache). episodes/s = jobs /
           seconds, frames/s = slot steps / seconds. The host side (VLM simulation, per-slot
           Python) is part of it and does not shrink with more devices.

Prints a table and writes ``results/bench_sharded.json`` as ``{"rows": [{"bench", "device",
"devices", "batch_per_device", "batch", "frames_per_s", "episodes_per_s", "speedup", ...}]}``;
rows of another (bench, device, devices, batch_per_device, resolution) already in the file are
kept (``--fresh`` starts over). ``speedup`` is the row's frames/s over the 1-device row of the
same B per device.

On a CPU, ``--cpu-devices N`` splits the host into N XLA devices (set before jax is imported);
they share the host's cores, so such rows check that the code runs, not that it scales.

    python experiments/bench_sharded.py                        # GPUs: 256 and 1024 per device
    python experiments/bench_sharded.py --cpu-devices 2 --batch-per-device 2 --resolution 64 \\
        --steps 2 --warmup-steps 1 --eval-budget 2             # the CPU check
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # this checkout's acejax, whatever is installed
KEY = ("bench", "device", "devices", "batch_per_device", "resolution")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--batch-per-device", nargs="+", type=int, default=[256, 1024],
                   help="slots per device B")
    p.add_argument("--devices", type=int, default=None,
                   help="local devices of the sharded runs (default: all)")
    p.add_argument("--resolution", type=int, default=128, help="mapping render size (px)")
    p.add_argument("--steps", type=int, default=4, help="timed observe steps")
    p.add_argument("--warmup-steps", type=int, default=2, help="untimed observe steps first")
    p.add_argument("--houses", type=int, default=4, help="distinct houses over the slots")
    p.add_argument("--walks", type=int, default=4, help="distinct walks per house")
    p.add_argument("--eval-batch-per-device", nargs="*", type=int, default=None,
                   help="B per device of the evaluator runs (default: --batch-per-device; "
                        "none: skip them)")
    p.add_argument("--eval-budget", type=int, default=2, help="decision steps per evaluator job")
    p.add_argument("--cpu-devices", type=int, default=None,
                   help="split the CPU into N XLA devices (sets XLA_FLAGS before jax loads)")
    p.add_argument("--device-name", default=None, help="device label (default: detected)")
    p.add_argument("--out", default=str(ROOT / "results/bench_sharded.json"),
                   help="JSON output path")
    p.add_argument("--fresh", action="store_true", help="discard rows already in --out")


# ------------------------------------------------------------------------------- observe


def _walks(n_houses: int, n_walks: int, steps: int, sim):
    """(SceneBank of n_houses houses, poses f32 [n_houses * n_walks, steps, 3], scene of
    each walk i32 [n_houses * n_walks])."""
    import numpy as np

    from acejax.mapping.workload import house_walk
    from acejax.run.bank import SceneBank

    bank = SceneBank([f"house-{s}" for s in range(n_houses)], sim)
    poses, scene = [], []
    for s, key in enumerate(bank.keys):
        for w in range(n_walks):
            poses.append(house_walk(bank[key].house, steps, seed=w))
            scene.append(s)
    return bank, np.stack(poses), np.asarray(scene, np.int32)


def bench_observe(B: int, shard, bank, walks, walk_scene, sim, warmup: int) -> float:
    """frames/s of ``observe`` on B slots placed by ``shard`` (slot b follows walk b % W)."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    from acejax.mapping.state import init_map
    from acejax.run import device

    pick = np.arange(B) % len(walks)
    scene = walk_scene[pick]
    maps = init_map((bank.bounds_lo[scene], bank.bounds_hi[scene]), sim.map)
    cov = jnp.full((B,), maps.spec.coverage_range_m, jnp.float32)
    maps, scene_d, cov = shard.place((maps, jnp.asarray(scene), cov))
    boxes = shard.replicate(bank.geometry)
    poses = [shard.place(jnp.asarray(walks[pick, t])) for t in range(walks.shape[1])]
    for t in range(warmup):
        _, maps, _ = device.observe(boxes, maps, scene_d, poses[t], cov, sim.camera)
    jax.block_until_ready((maps, poses))
    start = time.perf_counter()
    for t in range(warmup, len(poses)):
        obs, maps, fr = device.observe(boxes, maps, scene_d, poses[t], cov, sim.camera)
    jax.block_until_ready((obs, maps, fr))
    seconds = time.perf_counter() - start
    if shard.active and shard.unsharded(maps):
        raise RuntimeError(f"observe gathered {shard.unsharded(maps)[:3]} off the slot axis")
    return B * (len(poses) - warmup) / seconds


# ------------------------------------------------------------------------------- evaluator


def _eval_jobs(suite, B: int):
    """Exactly B jobs: the suite's EQA and OVON episodes under copies ace-0, ace-1, ... of the
    ace configuration (job ids stay unique)."""
    from acejax.run.jobs import eqa_job, nav_job
    from acejax.run.methods import method

    eps = [("eqa", q) for q in suite.questions] + [("ovon", e) for e in suite.ovon]
    jobs, configs = [], []
    while len(jobs) < B:
        c = len(configs)
        configs.append(method("ace"))
        for task, e in eps[:B - len(jobs)]:
            name = f"ace-{c}"
            jobs.append(eqa_job(e, c, name) if task == "eqa" else nav_job(e, task, c, name))
    return configs, jobs


def bench_evaluator(B: int, devices, suite, sim, budget: int, work: Path) -> tuple[float, float]:
    """(frames/s, episodes/s) of a timed Evaluator run of B jobs in B slots."""
    from acejax.run.commands import build_queue
    from acejax.run.driver import Evaluator, RunSettings

    configs, jobs = _eval_jobs(suite, B)

    def run(name: str, steps: int) -> tuple[list[dict], float]:
        out = work / name
        shutil.rmtree(out, ignore_errors=True)
        queue = build_queue("sim", suite.bank, None, None, 0, None)
        settings = RunSettings(batch=B, budget_eqa=steps, budget_goal=steps, checkpoint_every=0,
                               progress=False, devices=devices)
        try:
            start = time.perf_counter()
            records = Evaluator(jobs, configs, queue, suite.bank, sim, out, settings).run()
            return records, time.perf_counter() - start
        finally:
            queue.close()

    # The same run untimed first: it compiles every program at this B and placement, the
    # prompt renderer's batch shapes included (they follow the requests of each VLM round).
    run("warmup", budget)
    records, seconds = run("timed", budget)
    if len(records) != B:
        raise RuntimeError(f"evaluator: {len(records)} records for {B} jobs")
    slot_steps = sum(int(r["steps"]) for r in records)
    return slot_steps / seconds, B / seconds


# ------------------------------------------------------------------------------- main


def main(args: argparse.Namespace) -> int:
    if args.cpu_devices is not None:
        if "jax" in sys.modules:
            raise SystemExit("--cpu-devices: jax is already imported; run this as a script")
        os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_force_host_"
                                   f"platform_device_count={args.cpu_devices}").strip()
        os.environ["JAX_PLATFORMS"] = "cpu"
    import jax

    from acejax.config import CameraConfig, SimConfig
    from acejax.render.bench import device_label
    from acejax.results import merge_rows, write_json
    from acejax.run.sharding import SlotSharding
    from acejax.tasks.suites import build_suite

    if min(args.batch_per_device + [args.steps, args.warmup_steps + 1, args.houses, args.walks,
                                    args.eval_budget]) < 1:
        raise SystemExit("--batch-per-device, --steps, --houses, --walks and --eval-budget "
                         "must be >= 1, --warmup-steps >= 0")
    local = jax.local_devices()
    n = args.devices or len(local)
    if not 1 <= n <= len(local):
        raise SystemExit(f"--devices {n}: this host has {len(local)} local devices")
    label = args.device_name or device_label()
    virtual = local[0].platform == "cpu" and len(local) > 1
    eval_bpd = (args.batch_per_device if args.eval_batch_per_device is None
                else args.eval_batch_per_device)
    sim = SimConfig(camera=CameraConfig(width=args.resolution, height=args.resolution))
    counts = [1] if n == 1 else [1, n]
    print(f"sharded slots, {label}; {n} of {len(local)} local {local[0].platform} devices"
          + (" (virtual XLA host devices sharing the CPU's cores)" if virtual else ""))
    header = (f"{'bench':<10} {'devices':>7} {'B/dev':>6} {'B':>6} {'frames/s':>10} "
              f"{'episodes/s':>10} {'speedup':>7}")
    print(header)
    print("-" * len(header))
    rows = []

    def emit(bench, count, bpd, fps, eps, extra):
        base = next((r["frames_per_s"] for r in rows if r["bench"] == bench
                     and r["batch_per_device"] == bpd and r["devices"] == 1), None)
        row = {"bench": bench, "device": label, "devices": count, "batch_per_device": bpd,
               "batch": bpd * count, "resolution": args.resolution,
               "frames_per_s": round(fps, 2),
               "episodes_per_s": None if eps is None else round(eps, 3),
               "speedup": round(fps / base, 3) if base else None,
               "platform": local[0].platform, "virtual_devices": virtual, **extra}
        rows.append(row)
        eps_s = f"{eps:>10.3f}" if eps is not None else f"{'':>10}"
        sp = f"{row['speedup']:>7.2f}" if row["speedup"] else f"{'':>7}"
        print(f"{bench:<10} {count:>7} {bpd:>6} {bpd * count:>6} {fps:>10.2f} {eps_s} {sp}",
              flush=True)

    steps = args.warmup_steps + args.steps
    bank, walks, walk_scene = _walks(args.houses, args.walks, steps, sim)
    for bpd in args.batch_per_device:
        for count in counts:
            shard = SlotSharding.none() if count == 1 else SlotSharding.over(count)
            fps = bench_observe(bpd * count, shard, bank, walks, walk_scene, sim,
                                args.warmup_steps)
            emit("observe", count, bpd, fps, None,
                 {"timed_steps": args.steps, "warmup_steps": args.warmup_steps,
                  "views": sim.camera.views})
    if eval_bpd:
        suite = build_suite("demo", sim)
        with tempfile.TemporaryDirectory(prefix="bench_sharded_") as tmp:
            for bpd in eval_bpd:
                for count in counts:
                    fps, eps = bench_evaluator(bpd * count, None if count == 1 else count,
                                               suite, sim, args.eval_budget, Path(tmp))
                    emit("evaluator", count, bpd, fps, eps,
                         {"budget": args.eval_budget, "vlm": "sim:strong", "suite": "demo"})
    write_json(args.out, {"rows": merge_rows(args.out, rows, KEY, fresh=args.fresh)})
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(parser)
    sys.exit(main(parser.parse_args()))
