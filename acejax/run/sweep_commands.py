"""Sweep hyperparameters in one batched run: ``acejax sweep --suite NAME --grid alpha=1.0,1.6``.

Writes to OUT: episodes.jsonl (resumable), run.json (what was swept), sweep.json / sweep.md /
sweep.csv (one row per configuration and task: every metric with its 95% bootstrap CI, steps,
VLM requests made, paid and saved), summary.json/.md (as ``acejax run``), vlm_counters.json,
plots/sweep_<task>.png (each metric against each swept parameter) and, with --isolated, the
requests paid per configuration against a single configuration run alone (cost.json).

With ``--ray ADDRESS`` the sweep's jobs run as shards on a Ray cluster
(``acejax.run.distributed``; OUT/shards/<k>/), merged into OUT/episodes.jsonl and
OUT/vlm_counters.json before the tables are made; --isolated still runs here.
"""

from __future__ import annotations

import csv
import io
import os
import sys
import time
from pathlib import Path

from acejax.run.distributed import RAY_DEFAULTS, add_ray_arguments
from acejax.run.experiment import (RUN_DEFAULTS, ExperimentError, add_run_arguments,
                                   manifest_of, resolve, run_settings, sim_config)
from acejax.run.manifest import open_run_folder

SWEEP_DEFAULTS = {**RUN_DEFAULTS, "grid": None, "random": None, "seed": 0, "method": "ace",
                  "isolated": None, **RAY_DEFAULTS}


def add_arguments(p) -> None:
    add_run_arguments(p)
    p.add_argument("--grid", action="append", default=None, metavar="NAME=V1,V2|LO:HI[:log]",
                   help="an ACEConfig field and its values (repeat for more fields)")
    p.add_argument("--random", type=int, default=None, metavar="N",
                   help="random search: N configurations drawn from the --grid axes")
    p.add_argument("--seed", type=int, default=None, help="random-search seed (default 0)")
    p.add_argument("--methods", "--method", dest="method", default=None, metavar="METHOD",
                   help="the one base configuration the grid modifies (`acejax list methods`; "
                        "default ace)")
    p.add_argument("--isolated", nargs="?", const="", default=None, metavar="CONFIG",
                   help="also run one configuration alone (fresh cache, OUT/isolated) and "
                        "compare the VLM requests paid; default: the one equal to --method's "
                        "defaults, else the first")
    add_ray_arguments(p)


def _grid_specs(grid) -> list[str]:
    """--grid strings, or an experiment file's [grid] table (lists or 'lo:hi' strings)."""
    if grid is None:
        return []
    if isinstance(grid, dict):
        out = []
        for k, v in grid.items():
            vals = ",".join(str(x).lower() if isinstance(x, bool) else str(x)
                            for x in v) if isinstance(v, list) else str(v)
            out.append(f"{k}={vals}")
        return out
    return list(grid)


def _csv(rows: list[dict], axes: list[str]) -> str:
    from acejax.eval.summary import TASK_METRICS
    buf = io.StringIO()
    metrics = sorted({m for r in rows for m in TASK_METRICS[r["task"]]})
    cols = (["config", "task", "episodes"] + axes
            + [c for m in metrics for c in (m, m + "_lo", m + "_hi")]
            + ["mean_steps", "mean_steps_lo", "mean_steps_hi", "vlm_requests", "vlm_sent",
               "vlm_cache_hits", "vlm_deduped", "vlm_saved", "tokens_in", "tokens_out"])
    w = csv.writer(buf)
    w.writerow(cols)
    for r in rows:
        line = [r["config"], r["task"], r["episodes"]] + [r["params"].get(a, "") for a in axes]
        for m in metrics:
            line += [r.get(m, ""), *(r.get(m + "_ci") or ["", ""])]
        line += [r["mean_steps"], *r["mean_steps_ci"]]
        line += [r.get(k, "") for k in ("vlm_requests", "vlm_sent", "vlm_cache_hits",
                                         "vlm_deduped", "vlm_saved", "tokens_in", "tokens_out")]
        w.writerow(line)
    return buf.getvalue()


def write_text(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def main(args) -> int:
    from acejax.run import sweep as sw
    from acejax.run.commands import preflight
    from acejax.run.distributed import PROCESSES, ray_options, require_ray
    from acejax.run.methods import method as named_method
    from acejax.tasks.suites import SUITES, is_suite_name
    try:
        s = resolve(args, "sweep", SWEEP_DEFAULTS)
        if not is_suite_name(s["suite"]):
            raise ExperimentError(f"unknown suite {s['suite']!r}; known: {', '.join(SUITES)}")
        base = named_method(s["method"])
        axes = [sw.parse_axis(g) for g in _grid_specs(s["grid"])]
        if s["random"] is not None:
            configs = sw.random_configs(base, axes, int(s["random"]), int(s["seed"]), s["method"])
        else:
            configs = sw.grid_configs(base, axes, s["method"])
        ray_opts = ray_options(s)
        if ray_opts is not None and ray_opts.address != PROCESSES:
            require_ray()
        preflight(s)
    except ValueError as e:
        raise SystemExit(f"acejax sweep: {e}")
    names = [a.name for a in axes]
    out = Path(s["out"] or f"runs/sweep-{s['suite']}")
    lock = open_run_folder(out, s["resume"], "acejax sweep")
    try:
        return _sweep(s, configs, axes, base, names, out, ray_opts)
    finally:
        lock.release()


def _sweep(s, configs, axes, base, names, out: Path, ray_opts) -> int:
    from acejax.eval.plots import sweep_plot
    from acejax.eval.summary import LABELS, TASK_METRICS
    from acejax.run import sweep as sw
    from acejax.run.commands import (build_queue, check_not_sharded, queue_policy,
                                     report_validity, run_provenance, write_summary)
    from acejax.run.manifest import check_settings, write_run_json
    from acejax.tasks.suite_cache import load_suite
    check_not_sharded(out, s["resume"], ray_opts, "acejax sweep")
    early = manifest_of(s, command="sweep", method=s["method"], axes=names, random=s["random"],
                        seed=s["seed"], configs=sw.config_table(configs))
    check_settings(out, early, s["resume"])
    t0 = time.time()
    sim = sim_config(s)
    suite = load_suite(s["suite"], sim)
    settings = run_settings(s, suite)
    manifest = {**early, "budget_eqa": settings.budget_eqa, "budget_goal": settings.budget_goal}
    _, jobs = sw.sweep_jobs(suite, configs, s["episodes"], s["method"])
    sys.stderr.write(f"acejax sweep: {len(configs)} configurations x {len(jobs) // len(configs)} "
                     f"episodes = {len(jobs)} jobs in {settings.batch} slots\n")
    if ray_opts is not None:
        from acejax.run.distributed import VLMSpec, run_sharded
        write_run_json(out, manifest, s["resume"], run_provenance("sweep", s))
        records = run_sharded(jobs, [c.config for c in configs], suite.bank, sim, settings,
                              out, VLMSpec(s["vlm"], s["model"], s["base_url"],
                                           s["vlm_seed"], s["judge_model"],
                                           s["judge_base_url"]), ray_opts,
                              resume=s["resume"], cache_path=s["cache"],
                              plan_settings=manifest).records
    else:
        queue = build_queue(s["vlm"], suite.bank, s["model"], s["base_url"], s["vlm_seed"],
                            s["cache"] or out / "vlm-cache.sqlite", queue_policy(s),
                            s["judge_model"], s["judge_base_url"])
        try:
            write_run_json(out, manifest, s["resume"], run_provenance("sweep", s, queue))
            records = sw.evaluate(suite, [c.config for c in configs], jobs, queue, sim, out,
                                  settings, s["resume"])
        finally:
            queue.close()
    rate = float(s["vlm_max_fallback_rate"])
    summary_rows = write_summary(out, records, rate)
    rows = sw.sweep_rows(records, configs)
    totals = sw.totals_of(records)
    iso_totals, iso_name = None, None
    if s["isolated"] is not None:
        iso_totals = _isolated(s, configs, base, suite, sim, settings, out)
        iso_name = iso_totals.pop("config")
    cost = sw.cost_comparison(totals, len(configs), iso_totals)
    if iso_name is not None:
        cost["isolated_config"] = iso_name
    sw.write_json(out / "sweep.json", {"axes": names, "rows": rows, "cost": cost})
    sw.write_json(out / "cost.json", cost)
    write_text(out / "sweep.md", sw.sweep_markdown(rows, names) + "\n" + _cost_md(cost))
    write_text(out / "sweep.csv", _csv(rows, names))
    swept = [a.name for a in axes if a.is_range or len(a.values) > 1] or names
    for task in sorted({r["task"] for r in rows}):
        trows = [r for r in rows if r["task"] == task]
        metrics = [(m, LABELS[m] + " (%)") for m in TASK_METRICS[task]] + [("mean_steps", "steps")]
        sweep_plot(trows, swept, metrics, out / "plots" / f"sweep_{task}.png",
                   title=f"{s['suite']} {task}: {len(trows)} configurations")
    sys.stdout.write(sw.sweep_markdown(rows, names) + "\n" + _cost_md(cost))
    sys.stdout.write(f"\n{len(records)} episodes in {time.time() - t0:.0f} s; results in {out}\n")
    return report_validity("acejax sweep", out, summary_rows, rate)


def _isolated(s, configs, base, suite, sim, settings, out: Path) -> dict:
    """Run one configuration of the sweep alone with its own fresh cache; its request totals."""
    from acejax.run import sweep as sw
    from acejax.run.commands import build_queue, queue_policy, run_provenance
    from acejax.run.manifest import write_run_json
    want = s["isolated"]
    if want:
        pick = [c for c in configs if c.name == want]
        if not pick:
            raise SystemExit(f"acejax sweep: --isolated {want!r} is not a configuration of the "
                             f"sweep; known: {', '.join(c.name for c in configs)}")
        cfg = pick[0]
    else:
        cfg = next((c for c in configs if c.config == base), configs[0])
    iso = out / "isolated"
    # The isolated run starts after the sweep's: a resumed sweep may not have reached it yet.
    resume = s["resume"] and (iso / "run.json").exists()
    lock = open_run_folder(iso, resume, "acejax sweep --isolated")
    try:
        _, jobs = sw.sweep_jobs(suite, [cfg], s["episodes"], s["method"])
        queue = build_queue(s["vlm"], suite.bank, s["model"], s["base_url"], s["vlm_seed"],
                            iso / "vlm-cache.sqlite", queue_policy(s), s["judge_model"],
                            s["judge_base_url"])
        try:
            write_run_json(iso, manifest_of(s, command="sweep-isolated", config=cfg.name,
                                            budget_eqa=settings.budget_eqa,
                                            budget_goal=settings.budget_goal), resume,
                           run_provenance("sweep", s, queue))
            records = sw.evaluate(suite, [cfg.config], jobs, queue, sim, iso, settings, resume)
        finally:
            queue.close()
    finally:
        lock.release()
    return {**sw.totals_of(records), "config": cfg.name}


def _cost_md(cost: dict) -> str:
    t = cost["sweep"]
    lines = [f"VLM requests of the sweep ({cost['configurations']} configurations): "
             f"{t['requests']} made, {t['sent']} paid, {t['cache_hits']} cache hits, "
             f"{t['deduped']} deduplicated; paid per configuration "
             f"{cost['sweep_sent_per_config']:.1f}."]
    if "isolated" in cost:
        i = cost["isolated"]
        ratio = cost.get("paid_ratio_vs_isolated")
        lines.append(f"Isolated run of {cost.get('isolated_config')}: {i['requests']} made, "
                     f"{i['sent']} paid" + (f"; sweep pays {ratio:.2f}x of it per configuration."
                                            if ratio is not None else "."))
    return "\n".join(lines) + "\n"
