"""The paper's tables in one batched run: ``acejax ablate --suite NAME [--table 1-6|main|all]``.

Every row's configuration runs as slots of one run (OUT/episodes.jsonl, resumable); tables go to
OUT as table<N>_<task>.md / .csv / .png and tables.json. With ``--vlm-set`` the suite runs once
per backend instead (OUT/vlm/<backend>/, each with its own fresh cache) and Table 7 is written
(table7.md / .csv / .json).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from acejax.run.distributed import RAY_DEFAULTS, add_ray_arguments
from acejax.run.experiment import (RUN_DEFAULTS, ExperimentError, add_run_arguments,
                                   manifest_of, resolve, run_settings, sim_config)

ABLATE_DEFAULTS = {**RUN_DEFAULTS, **RAY_DEFAULTS, "table": "auto", "rows": None,
                   "vlm_set": None, "methods": "ace", "vlm_seeds": None}


def add_arguments(p) -> None:
    add_run_arguments(p)
    add_ray_arguments(p)  # each configuration table's run (and each seed's) sharded
    p.add_argument("--table", default=None,
                   help="auto (ablations: 4 for EQA, 5 for goal tasks), main (1 A-EQA, 2 OVON, "
                        "3 GOAT by goal type: blind, Baseline-1, Baseline-2, ACE, oracle), all, "
                        "or one of 1-6 (6: ACE w. bbox)")
    p.add_argument("--rows", default=None,
                   help="comma-separated subset of the table's configurations")
    p.add_argument("--vlm-set", default=None,
                   help="Table 7: comma-separated backends, sim[:strength][@price-model] or "
                        "openai:MODEL[@price-model], one run each")
    p.add_argument("--methods", default=None,
                   help="configurations of each --vlm-set run (default ace)")
    p.add_argument("--vlm-seeds", default=None,
                   help="comma-separated simulator seeds: one run per seed (OUT/seed-<s>/), "
                        "tables pooled over them with each seed's figure beside (replaces "
                        "--vlm-seed)")


def _split(v) -> list[str] | None:
    if v is None:
        return None
    items = v if isinstance(v, list) else str(v).split(",")
    return [s.strip() for s in items if str(s).strip()]


def _seed_list(v) -> list[int] | None:
    """--vlm-seeds as distinct integers (None when not given)."""
    items = _split(v)
    if items is None:
        return None
    try:
        seeds = [int(x) for x in items]
    except ValueError:
        raise ExperimentError(f"--vlm-seeds {v!r}: comma-separated integers") from None
    if not seeds or len(set(seeds)) != len(seeds):
        raise ExperimentError(f"--vlm-seeds {v!r}: give distinct seeds")
    return seeds


def _write(path: Path, text: str) -> None:
    from acejax.run.sweep_commands import write_text
    write_text(path, text)


def _run(s, suite, methods, out: Path, vlm: str, model, price_model=None,
         base_url=None, resume: bool | None = None) -> list[dict]:
    from acejax.run import sweep as sw
    from acejax.run.commands import (build_queue, check_not_sharded, jobs_for, queue_policy,
                                     run_provenance)
    from acejax.run.distributed import VLMSpec, ray_options, run_sharded
    from acejax.run.manifest import open_run_folder, write_run_json
    resume = s["resume"] if resume is None else resume
    ray_opts = ray_options(s)
    lock = open_run_folder(out, resume, "acejax ablate")
    try:
        check_not_sharded(out, resume, ray_opts, "acejax ablate")
        sim, settings = sim_config(s), run_settings(s, suite)
        base_url = base_url or s["base_url"]
        here = {**s, "vlm": vlm, "model": model, "base_url": base_url}
        manifest = manifest_of(here, command="ablate", methods=methods, price_model=price_model,
                               budget_eqa=settings.budget_eqa, budget_goal=settings.budget_goal)
        configs, jobs = jobs_for(suite, methods, s["episodes"])
        cache = s["cache"] if s["cache"] and not s["vlm_set"] else out / "vlm-cache.sqlite"
        # sharded: the shards' backend, built here only to be described (no cache, no request)
        queue = build_queue(vlm, suite.bank, model, base_url, s["vlm_seed"],
                            None if ray_opts else cache, queue_policy(s),
                            s["judge_model"], s["judge_base_url"])
        if price_model:
            queue.price_model = price_model
        try:
            write_run_json(out, manifest, resume, run_provenance("ablate", here, queue))
            if ray_opts is None:
                return sw.evaluate(suite, configs, jobs, queue, sim, out, settings, resume)
        finally:
            queue.close()
        return run_sharded(jobs, configs, suite.bank, sim, settings, out,
                           VLMSpec(vlm, model, base_url, s["vlm_seed"], s["judge_model"],
                                   s["judge_base_url"]),
                           ray_opts, resume=resume, cache_path=cache,
                           plan_settings=manifest).records
    finally:
        lock.release()


def main(args) -> int:
    from acejax.eval import ablation as ab
    from acejax.run.commands import preflight, report_validity, write_summary
    from acejax.run.methods import method
    from acejax.run.sweep import write_json
    from acejax.tasks.suite_cache import load_suite
    from acejax.tasks.suites import SUITES, is_suite_name
    try:
        s = resolve(args, "ablate", ABLATE_DEFAULTS)
        if not is_suite_name(s["suite"]):
            raise ExperimentError(f"unknown suite {s['suite']!r}; known: {', '.join(SUITES)}")
        backends = ab.parse_vlm_set(s["vlm_set"]) if s["vlm_set"] else None
        seeds = _seed_list(s["vlm_seeds"])
        if seeds is not None and backends is not None:
            raise ExperimentError("--vlm-seeds goes with the ablation tables, not --vlm-set")
        if seeds is not None and not str(s["vlm"]).startswith("sim"):
            raise ExperimentError("--vlm-seeds: seeds are the simulated VLM's (--vlm sim)")
        vlm_methods = _split(s["methods"]) or ["ace"]
        for m in vlm_methods:
            method(m)
        if backends is None:
            preflight(s)
        from acejax.run.distributed import PROCESSES, ray_options, require_ray
        ray_opts = ray_options(s)
        if ray_opts is not None and backends is not None:
            raise ExperimentError("--vlm-set (Table 7) runs without --ray")
        if ray_opts is not None and ray_opts.address != PROCESSES:
            require_ray()
    except ValueError as e:
        raise SystemExit(f"acejax ablate: {e}")
    out = Path(s["out"] or f"runs/ablate-{s['suite']}")
    t0 = time.time()
    suite = load_suite(s["suite"], sim_config(s))
    tasks = ({"eqa"} if suite.questions else set()) | ({"ovon"} if suite.ovon else set()) | \
        ({"goat"} if suite.goat else set())
    if s["episodes"] is not None:  # jobs_for takes the first N episodes in this task order
        order = ["eqa"] * len(suite.questions) + ["ovon"] * len(suite.ovon) + ["goat"] * len(suite.goat)
        tasks = set(order[:s["episodes"]])
    if backends is not None:
        from acejax.run.lock import RunLock
        try:
            out.mkdir(parents=True, exist_ok=True)
            lock = RunLock(out, "acejax ablate --vlm-set").acquire()
        except OSError as e:
            raise SystemExit(f"acejax ablate: --out cannot be written: {e.strerror or e} "
                             f"({out})") from None
        try:
            return _vlm_table(s, suite, backends, vlm_methods, tasks, out, t0)
        finally:
            lock.release()
    try:
        numbers = ab.tables_for(str(s["table"]), tasks)
        methods = ab.methods_for(numbers, _split(s["rows"]))
    except ValueError as e:
        raise SystemExit(f"acejax ablate: {e}")
    sys.stderr.write(f"acejax ablate: Table(s) {', '.join(map(str, numbers))}: "
                     f"{len(methods)} configurations in one run\n")
    if seeds is None:
        records = _run(s, suite, methods, out, s["vlm"], s["model"])
    else:
        by_seed = {}
        for sd in seeds:
            sys.stderr.write(f"acejax ablate: simulator seed {sd} ({out / f'seed-{sd}'})\n")
            sub = out / f"seed-{sd}"
            # A resumed run may have stopped before it reached this seed: the seed starts fresh.
            by_seed[sd] = _run({**s, "vlm_seed": sd}, suite, methods, sub, s["vlm"], s["model"],
                               resume=s["resume"] and (sub / "run.json").exists())
        records = ab.pool_seeds(by_seed)
    rate = float(s["vlm_max_fallback_rate"])
    summary_rows = write_summary(out, records, rate)
    built = []
    for n in numbers:
        for task in sorted(tasks):
            if task not in ab.TABLES[n].tasks:
                continue
            t = ab.build_table(records, n, task)
            built.append(t)
            stem = out / f"table{n}_{task}"
            _write(stem.with_suffix(".md"), ab.table_markdown(t))
            _write(stem.with_suffix(".csv"), ab.table_csv(t))
            _plot_table(t, stem.with_suffix(".png"))
            sys.stdout.write(ab.table_markdown(t) + "\n")
            versus, levels = ab.paper_comparison(t), ab.paper_levels(t)
            text = ""
            if levels:
                t["paper_levels"] = levels
                text += ab.levels_markdown(t, levels) + "\n"
            if versus:
                t["paper_comparison"] = versus
                text += ab.comparison_markdown(t, versus)
            if text:
                _write(out / f"table{n}_{task}_paper.md", text)
                sys.stdout.write(text + "\n")
    write_json(out / "tables.json", {"tables": built, "seeds": seeds or [s["vlm_seed"]],
                                     "suite": s["suite"],
                                     **_provenance(out / "tables.json", s["resume"], t0)})
    sys.stdout.write(f"{len(records)} episodes in {time.time() - t0:.0f} s; results in {out}\n")
    return report_validity("acejax ablate", out, summary_rows, rate)


def _provenance(doc: Path, resume: bool, t0: float) -> dict:
    """Wall time (a resumed table adds the earlier invocations' time from ``doc``), device
    and the invocation that remakes the table (its arguments without ``--resume``)."""
    import json
    from acejax.render.bench import device_label
    wall = time.time() - t0
    if resume and doc.is_file():
        try:
            wall += float(json.loads(doc.read_text()).get("wall_s", 0.0))
        except (ValueError, OSError):
            pass
    return {"wall_s": round(wall, 1), "device": device_label(),
            "argv": [a for a in sys.argv[1:] if a != "--resume"]}


def _plot_table(t: dict, path: Path) -> None:
    from acejax.eval.plots import metric_bars
    from acejax.eval.summary import LABELS
    metric_bars(t["rows"], [(m, LABELS[m]) for m in t["metrics"]], "label", path,
                title=f"Table {t['table']} ({t['task']})")


def _vlm_table(s, suite, backends, methods, tasks, out: Path, t0: float) -> int:
    from acejax.eval import ablation as ab
    from acejax.perception.pricing import PriceTable
    from acejax.run.sweep import write_json
    prices = PriceTable()
    rows = []
    for b in backends:
        sys.stderr.write(f"acejax ablate: VLM {b.label} ({', '.join(methods)})\n")
        sub = out / "vlm" / b.slug
        # A resumed Table 7 may not have reached this backend yet: it starts fresh.
        records = _run(s, suite, methods, sub, b.vlm, b.model, b.price_model, b.base_url,
                       resume=s["resume"] and (sub / "run.json").exists())
        model = b.model or f"simulated-{b.vlm.partition(':')[2] or 'strong'}"
        for task in sorted(tasks):
            for m in methods:
                recs = [r for r in records if r["config"] == m]
                rows.append(ab.vlm_row(b, model, recs, task, prices, config=m))
    write_json(out / "table7.json", {"rows": rows, "suite": s["suite"],
                                     **_provenance(out / "table7.json", s["resume"], t0)})
    from acejax.run.sweep_commands import write_text
    write_text(out / "table7.md", ab.vlm_markdown(rows))
    write_text(out / "table7.csv", ab.vlm_csv(rows))
    versus = ab.vlm_paper_markdown(rows)
    if versus:
        write_text(out / "table7_paper.md", versus)
    from acejax.eval.plots import metric_bars
    for task in sorted(tasks):
        trows = [dict(r, label=f"{r['vlm']} ({r['config']})") for r in rows if r["task"] == task]
        metric_bars(trows, [("metric", trows[0]["metric_name"]), ("spl", "SPL")], "label",
                    out / f"table7_{task}.png", title=f"Table 7 ({task})")
    sys.stdout.write(ab.vlm_markdown(rows) + (f"\n{versus}" if versus else ""))
    sys.stdout.write(f"\nresults in {out} ({time.time() - t0:.0f} s)\n")
    return 0
