"""Host cost of the VLM path: the queue and the simulated VLM with the device work taken out.

Records every round a real run sends to the queue (``acejax bench run``'s setting: a
procedural EQA suite, ACE, the simulated VLM), then answers the recorded rounds again:

- ``record``: the run itself (device renders and pixel statistics included);
- ``sent``: a fresh queue without a reply cache over the same simulated VLM, whose perceived
  images are all still in memory, so every distinct request is answered again but nothing is
  rendered: the host's cost of building, keying, answering and parsing a request;
- ``cached``: the rounds again through a queue whose reply cache holds every answer (the
  cost of a cache hit, the common case once a run repeats a request).

Each replay runs ``--repeat`` times and the fastest counts. To compare code versions, replay
one recording (``--recording``) with each version in turn, e.g. from a worktree of the
older commit with ``PYTHONPATH`` pointing at it.

Replies of the ``sent`` and ``cached`` passes must equal the recording's (checked). Prints a
table and writes ``results/bench_vlm_host.json``; rows for other (device, batch, budget,
label) are kept.

    PYTHONPATH=. python experiments/bench_vlm_host.py --batch 64 --budget 10 --label main
"""

from __future__ import annotations

import argparse
import pickle
import sys
import tempfile
import time
from pathlib import Path

from acejax.bench_paths import bench_path
from acejax.results import merge_rows, write_json


def _suite(args):
    from acejax.config import SimConfig
    from acejax.tasks.suites import build_suite
    return build_suite(f"procedural:eqa={args.batch},houses={max(4, args.batch // 4)},"
                       f"seed={args.seed}", SimConfig())


def _vlm(suite):
    from acejax.perception.render_keys import SceneRenderer
    from acejax.perception.simulated import SimulatedVLM
    renderer = SceneRenderer(suite.bank.houses(), geometry=suite.bank.geometry)
    return SimulatedVLM(renderer, "strong", seed=0, cache_size=10 ** 7)


def _record(args, tmp: Path):
    from acejax.config import SimConfig
    from acejax.perception.queue import VLMQueue
    from acejax.run.commands import jobs_for
    from acejax.run.driver import Evaluator, RunSettings

    sim = SimConfig()
    suite = _suite(args)
    configs, jobs = jobs_for(suite, [args.method])
    vlm = _vlm(suite)
    queue = VLMQueue(vlm, cache=None)
    rounds: list[tuple[list, list]] = []
    answer = queue.answer

    def recording(requests):
        out = answer(requests)
        rounds.append((list(requests), [r.value for r in out]))
        return out

    queue.answer = recording
    settings = RunSettings(batch=args.batch, budget_eqa=args.budget, budget_goal=args.budget,
                           checkpoint_every=0, progress=False)
    ev = Evaluator(jobs[:args.batch], configs, queue, suite.bank, sim, tmp / "run", settings)
    t0 = time.perf_counter()
    ev.run()
    wall = time.perf_counter() - t0
    queue.answer = answer
    queue.close()
    return vlm, rounds, wall, ev.slot_steps


def _replay(vlm, rounds, cache) -> tuple[float, int]:
    from acejax.perception.queue import VLMQueue
    queue = VLMQueue(vlm, cache=cache)
    mismatches = 0
    t0 = time.perf_counter()
    for requests, values in rounds:
        got = queue.answer(requests)
        mismatches += sum(g.value != v for g, v in zip(got, values))
    wall = time.perf_counter() - t0
    queue.close()
    return wall, mismatches


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--batch", type=int, default=64)
    p.add_argument("--budget", type=int, default=10)
    p.add_argument("--method", default="ace")
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--label", default="main", help="what code this row measured")
    p.add_argument("--repeat", type=int, default=3, help="replays of each kind (fastest kept)")
    p.add_argument("--out", default=None)
    p.add_argument("--recording", default=None,
                   help="pickle of the recorded rounds: written once, then replayed (code "
                        "changes to the agent or the run need a new one)")
    args = p.parse_args(argv)
    from acejax.render.bench import device_label
    out = bench_path(args.out, "vlm_host")
    with tempfile.TemporaryDirectory(prefix="acejax-vlm-host-") as tmp:
        tmp = Path(tmp)
        rec = Path(args.recording) if args.recording else None
        if rec is not None and rec.exists():  # the rounds and percepts of an earlier record
            with open(rec, "rb") as f:
                seen, rounds, rec_wall, slot_steps = pickle.load(f)
            vlm = _vlm(_suite(args))
            vlm._seen.update(seen)
        else:
            vlm, rounds, rec_wall, slot_steps = _record(args, tmp)
            if rec is not None:
                with open(rec, "wb") as f:
                    pickle.dump((vlm._seen, rounds, rec_wall, slot_steps), f)
        n_req = sum(len(r) for r, _ in rounds)
        # the fastest of --repeat passes: the machine's other load only ever adds time
        sent = [_replay(vlm, rounds, None) for _ in range(args.repeat)]
        cache = tmp / "cache.sqlite"
        _replay(vlm, rounds, cache)  # fill
        hits = [_replay(vlm, rounds, cache) for _ in range(args.repeat)]
        sent_wall, bad_sent = min(w for w, _ in sent), sum(b for _, b in sent)
        hit_wall, bad_hit = min(w for w, _ in hits), sum(b for _, b in hits)
    row = {"device": device_label(), "batch": args.batch, "budget": args.budget,
           "label": args.label, "slot_steps": slot_steps, "rounds": len(rounds),
           "requests": n_req, "record_s": round(rec_wall, 3), "sent_s": round(sent_wall, 3),
           "cached_s": round(hit_wall, 3),
           "sent_us_per_request": round(1e6 * sent_wall / n_req, 1),
           "cached_us_per_request": round(1e6 * hit_wall / n_req, 1),
           "host_ms_per_slot_step": round(1e3 * sent_wall / slot_steps, 3),
           "mismatches": bad_sent + bad_hit}
    merged = merge_rows(out, [row], ("device", "batch", "budget", "label"), False)
    write_json(out, {"benchmark": "vlm_host", "rows": merged})
    print("| label | B | slot-steps | requests | record s | sent s | cached s | "
          "µs/request sent | µs/request cached | host ms/slot-step | mismatches |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in merged:
        print(f"| {r['label']} | {r['batch']} | {r['slot_steps']} | {r['requests']} | "
              f"{r['record_s']} | {r['sent_s']} | {r['cached_s']} | {r['sent_us_per_request']} | "
              f"{r['cached_us_per_request']} | {r['host_ms_per_slot_step']} | "
              f"{r['mismatches']} |")
    return 1 if row["mismatches"] else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
