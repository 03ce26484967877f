"""Geodesic target fields: Jacobi sweeps against line passes (``acejax.world.geodesic``).

Times the fields of the navigation phase's program (``acejax.run.device.target_fields``: one
field per row to a target disc on that row's house, exact where a walk from the row's agent
cell reads it; the discs are computed once, outside the timing) with each relaxation order, on the houses of a procedural suite, and the fully
converged fields of the metrics (``distance_fields``). Agent and target cells are drawn at
random among each house's reachable cells. Checks that the orders agree: the converged fields
bit for bit, and the early-stopped Jacobi field at every agent cell.

Prints a table and writes ``results/bench_fields.json``; rows for other (device, batch, grid,
program, method) are kept. On an accelerator it says whether ``default_method`` picks the
faster order there.

    PYTHONPATH=. python experiments/bench_fields.py --batch 16 64 256
"""

from __future__ import annotations

import argparse
import sys
import time

from acejax.bench_paths import bench_path
from acejax.results import merge_rows, write_json


def _inputs(reachable, batch: int, seed: int, cell_m: float):
    """Scene index [B], agent and target cells [B, 2] drawn on each house's reachable cells."""
    import numpy as np
    rng = np.random.default_rng(seed)
    scene = rng.integers(reachable.shape[0], size=batch)
    cells = [np.argwhere(reachable[s]) for s in range(reachable.shape[0])]
    pick = lambda s: cells[s][rng.integers(len(cells[s]))]
    agent = np.stack([pick(s) for s in scene])
    target = np.stack([pick(s) for s in scene])
    return scene.astype(np.int32), agent, ((target + 0.5) * cell_m).astype(np.float32)


def _time(fn, repeats: int) -> float:
    import jax
    jax.block_until_ready(fn())  # compile
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        best = min(best, time.perf_counter() - t0)
    return best


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--batch", nargs="+", type=int, default=[16, 64])
    p.add_argument("--houses", type=int, default=16)
    p.add_argument("--seed", type=int, default=7, help="procedural suite seed")
    p.add_argument("--repeats", type=int, default=3, help="timed calls (fastest kept)")
    p.add_argument("--out", default=None)
    args = p.parse_args(argv)

    import jax
    import jax.numpy as jnp
    import numpy as np

    from acejax.config import SimConfig
    from acejax.render.bench import device_label
    from acejax.run.device import _target_sources
    from acejax.tasks.suite_cache import load_suite
    from acejax.world import geodesic

    out = bench_path(args.out, "fields")
    sim = SimConfig()
    cell_m = sim.map.voxel_m
    suite = load_suite(f"procedural:eqa={4 * args.houses},houses={args.houses},seed={args.seed}",
                       sim)
    host = np.asarray(suite.bank.reachable)
    grid = "x".join(map(str, host.shape[1:]))

    def target_fields(method):  # device.target_fields' fields with the order forced
        return jax.jit(jax.vmap(lambda f, src, cell: geodesic.distance_field(
            f, src, cell_m, exact_at=cell, method=method)))

    rows = []
    for batch in args.batch:
        scene, agent, target = _inputs(host, batch, args.seed + batch, cell_m)
        free = host[scene]
        src = np.asarray(jax.vmap(lambda f, tg: _target_sources(  # map origins at 0
            f, jnp.zeros(2), cell_m, tg, jnp.float32(0.3)))(free, target))
        f_d, s_d, a_d = (jnp.asarray(x) for x in (free, src, agent.astype(np.int32)))
        fields = {}
        for method in ("jacobi", "lines"):
            fn = target_fields(method)
            fields[method] = np.asarray(fn(f_d, s_d, a_d))
            rows.append({"device": device_label(), "batch": batch, "grid": grid,
                         "program": "target_fields", "method": method,
                         "s_per_call": round(_time(lambda: fn(f_d, s_d, a_d), args.repeats), 4)})
        at = (np.arange(batch), agent[:, 0], agent[:, 1])
        if not np.array_equal(fields["jacobi"][at], fields["lines"][at]):
            raise SystemExit("bench_fields: the orders disagree at an agent cell")
        full = {}
        for method in ("jacobi", "lines"):
            full[method] = np.asarray(geodesic.distance_fields(free, src, cell_m=cell_m,
                                                               method=method))
            rows.append({"device": device_label(), "batch": batch, "grid": grid,
                         "program": "distance_fields", "method": method,
                         "s_per_call": round(_time(lambda: geodesic.distance_fields(
                             free, src, cell_m=cell_m, method=method), args.repeats), 4)})
        if not np.array_equal(full["jacobi"], full["lines"]):
            raise SystemExit("bench_fields: the converged fields differ")

    print("| device | B | grid | program | method | s per call | fields/s |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        r["fields_per_s"] = round(r["batch"] / r["s_per_call"], 1)
        print(f"| {r['device']} | {r['batch']} | {r['grid']} | {r['program']} | {r['method']} "
              f"| {r['s_per_call']:.3f} | {r['fields_per_s']:.1f} |")
    by = {(r["batch"], r["program"], r["method"]): r["s_per_call"] for r in rows}
    default = geodesic.default_method()
    for batch in args.batch:
        faster = min(("jacobi", "lines"), key=lambda m: by[(batch, "target_fields", m)])
        print(f"B={batch}: {faster} is faster for target_fields; the default here is {default}")
    merged = merge_rows(out, rows, ("device", "batch", "grid", "program", "method"), False)
    write_json(out, {"benchmark": "fields", "unit": "seconds per batched call (fastest)",
                     "rows": merged})
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
