"""Evaluate a suite: ``acejax run --suite NAME`` (or ``--experiment FILE``); results in DIR:
episodes.jsonl, summary.json/.md, run.json (settings and provenance, ``acejax.run.manifest``),
vlm_counters.json, paid.jsonl. The folder is locked while the run writes it; ``--resume``
continues it only under the settings it was started with.

With ``--ray ADDRESS`` the jobs run as shards on a Ray cluster (``acejax.run.distributed``),
each in DIR/shards/<k>/, merged into DIR/episodes.jsonl; the summary is the same.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from acejax.config import ConfigError
from acejax.run.distributed import RAY_DEFAULTS, add_ray_arguments
from acejax.run.experiment import RUN_DEFAULTS, add_run_arguments


RUN_COMMAND_DEFAULTS = {**RUN_DEFAULTS, "out": "runs/latest", "methods": "ace,baseline-2",
                        "episodes_file": None, "scene_dir": None, **RAY_DEFAULTS}


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_run_arguments(p, RUN_COMMAND_DEFAULTS)
    p.add_argument("--seed", dest="vlm_seed", type=int, default=None,
                   help="old name of --vlm-seed")
    p.add_argument("--episodes-file", action="append", default=None, metavar="PATH",
                   help="--suite files: an A-EQA / GOAT-Bench / HM3D-OVON episode file or a "
                        "folder of them (repeatable)")
    p.add_argument("--scene-dir", default=None, metavar="DIR",
                   help="--suite files: folder of the scans (HM3D layout: <id>.basis.glb, "
                        "<id>.semantic.glb + <id>.semantic.txt, in subfolders too)")
    p.add_argument("--methods", default=None,
                   help="comma-separated configurations (`acejax list methods`; default "
                        f"{RUN_COMMAND_DEFAULTS['methods']})")
    p.add_argument("--plots", action="store_true", help="top-down trajectory plot per episode")
    add_ray_arguments(p)


def split_names(v) -> list[str]:
    """A comma-separated string (or a list from an experiment file) as names."""
    if v is None:
        return []
    items = v if isinstance(v, list) else str(v).split(",")
    return [str(x).strip() for x in items if str(x).strip()]


def check_vlm(vlm: str) -> None:
    """Refuse a ``--vlm`` value before any work: sim[:strength] or openai."""
    kind, colon, strength = str(vlm).partition(":")
    if kind == "sim":
        from acejax.perception.simulated.noise import PRESETS
        if colon and strength not in PRESETS:
            raise ConfigError(f"--vlm: unknown simulated VLM strength {strength!r}; known: "
                              f"{', '.join(PRESETS)} ({vlm})")
    elif kind != "openai" or colon:
        raise ConfigError(f"--vlm: sim[:{'|'.join(('strong', 'medium', 'weak'))}] or openai "
                          f"(the model goes in --model) ({vlm})")
    else:
        from acejax.perception.openai_backend import require_api_key
        require_api_key()


def preflight(s: dict) -> None:
    """What can be refused before any work: the VLM (and its key) and an existing ``--cache``
    that is not a readable reply cache."""
    check_vlm(s["vlm"])
    if s.get("cache") and Path(s["cache"]).exists():
        from acejax.perception.cache import ResponseCache
        ResponseCache(s["cache"]).close()


def queue_policy(s: dict) -> dict:
    """VLMQueue arguments of the failure policy settings (acejax.run.experiment)."""
    return {"timeout_s": float(s["vlm_timeout"]), "max_retries": int(s["vlm_retries"]),
            "concurrency": int(s["vlm_concurrency"]), "max_failures": int(s["vlm_max_failures"]),
            "max_fallback_rate": float(s["vlm_max_fallback_rate"]),
            "breaker_after": int(s["vlm_breaker_after"])}


def add_judge_arguments(p: argparse.ArgumentParser) -> None:
    """--judge-model / --judge-base-url (acejax.perception.judging)."""
    p.add_argument("--judge-model", default=None,
                   help="LLM-Match judge: a model on an OpenAI-compatible server, or 'rubric' "
                        "for the deterministic rubric (default: the agent's backend; a real "
                        "agent then grades itself, with a warning)")
    p.add_argument("--judge-base-url", default=None,
                   help="base URL of the --judge-model server (default: the OpenAI API)")


def build_queue(vlm: str, bank, model, base_url, seed: int, cache, policy: dict | None = None,
                judge_model=None, judge_base_url=None):
    """The VLM queue for ``--vlm``: the simulated VLM over the bank's houses, or an
    OpenAI-compatible server (key from $OPENAI_API_KEY; checked before any work). ``policy``:
    :func:`queue_policy` (default: the queue's). LLM-Match requests go to ``judge_model`` when
    given (acejax.perception.judging), with a warning on stderr where a real agent grades
    itself."""
    from acejax.perception.queue import VLMQueue
    from acejax.perception.render_keys import SceneRenderer
    check_vlm(vlm)
    renderer = SceneRenderer(bank.houses(), geometry=bank.geometry)
    kind, _, strength = vlm.partition(":")
    if kind == "sim":
        from acejax.perception.simulated import SimulatedVLM
        backend = SimulatedVLM(renderer, strength or "strong", seed=seed)
    else:
        from acejax.perception.openai_backend import OpenAIBackend, OpenAISettings
        settings = OpenAISettings(model=model or "gpt-4o", base_url=base_url)
        backend = OpenAIBackend(settings, render=renderer.rgb, appearance=renderer.appearance)
    from acejax.perception.judging import with_judge
    backend, warning = with_judge(backend, kind, judge_model, judge_base_url)
    if warning:
        sys.stderr.write(f"acejax: warning: {warning}\n")
    return VLMQueue(backend, cache=cache, **(policy or {}))


def run_provenance(command: str, s: dict, queue=None) -> dict:
    """run.json's provenance of this invocation (the backend identity names the simulator's
    version or the model; never a key)."""
    from acejax.run.experiment import policy_of
    from acejax.run.manifest import provenance
    ident = queue.backend.identity() if queue is not None else {}
    info = provenance(command, ident, policy_of(s))
    if queue is not None:
        info["vlm_endpoint"] = queue.backend.endpoint()
    if queue is not None:
        from acejax.perception.judging import describe_judge
        info["judge"] = describe_judge(queue.backend)
    else:
        info["judge"] = {"model": s.get("judge_model") or "agent",
                         "base_url": s.get("judge_base_url")}
    return info


def jobs_for(suite, methods, episodes=None):
    from acejax.run.jobs import eqa_job, nav_job
    from acejax.run.methods import method
    configs = [method(m) for m in methods]
    eps = ([("eqa", q) for q in suite.questions] + [("ovon", e) for e in suite.ovon]
           + [("goat", e) for e in suite.goat])
    if episodes is not None:
        eps = eps[:episodes]
    # Longest first (GOAT chains several subtasks), so continuous batching ends with short jobs
    # instead of one long episode running alone.
    eps.sort(key=lambda te: {"goat": 0, "ovon": 1, "eqa": 2}[te[0]])
    jobs = []
    for task, e in eps:
        for ci, name in enumerate(methods):
            jobs.append(eqa_job(e, ci, name) if task == "eqa" else nav_job(e, task, ci, name))
    return configs, jobs


def write_summary(out: Path, records: list[dict], max_fallback_rate: float = 0.05,
                  judge: dict | None = None) -> list[dict]:
    """summary.json / summary.md of ``records`` (and the LLM-Match judge where known); a
    configuration whose share of fallback answers passed ``max_fallback_rate`` makes the
    summary ``"valid": false``."""
    from acejax.eval.summary import invalid_rows, markdown, summarize
    rows = summarize(records)
    bad = invalid_rows(rows, max_fallback_rate)
    doc = {"valid": not bad, "max_fallback_rate": max_fallback_rate, "rows": rows,
           **({"judge": judge} if judge else {})}
    if bad:
        doc["invalid"] = bad
    tmp = out / "summary.json.tmp"
    tmp.write_text(json.dumps(doc, indent=1))
    os.replace(tmp, out / "summary.json")
    text = markdown(rows, max_fallback_rate)
    tmp = out / "summary.md.tmp"
    tmp.write_text(text)
    os.replace(tmp, out / "summary.md")
    return rows


def report_validity(command: str, out: Path, rows: list[dict], max_fallback_rate: float) -> int:
    """0, or 1 with a line on stderr when some configuration's results are invalid."""
    from acejax.eval.summary import invalid_rows
    bad = invalid_rows(rows, max_fallback_rate)
    if not bad:
        return 0
    sys.stderr.write(f"{command}: results INVALID, VLM fallbacks above "
                     f"{100 * max_fallback_rate:g}% ({'; '.join(bad)}; {out / 'summary.json'})\n")
    return 1


def _outcome(r: dict) -> str:
    if r["task"] == "eqa":
        return f"LLM-Match {100 * r['llm_match']:.0f}, stop {r['stop']}, {r['steps']} steps"
    subs = r["subtasks"]
    ok = sum(bool(t["success"]) for t in subs)
    return f"SR {ok}/{len(subs)}, SPL {100 * r['spl']:.0f}, {r['steps']} steps"


def write_plots(out: Path, bank, records: list[dict], jobs) -> None:
    """OUT/plots/<job>.png per record: the episode's start, its goals' view points, the path
    coloured by time and the outcome (``acejax.eval.plots.trajectory_plot``)."""
    from acejax.eval.plots import trajectory_plot
    from acejax.tasks.navigation import instance_id_of
    by_id = {j.job_id: j for j in jobs}
    for r in records:
        job, scene = by_id[r["job_id"]], bank[r["scene"]]
        if job.answer_oriented:
            goals = [scene.view_point_cells([int(i) for i in job.question.evidence_ids])]
        else:
            goals = [scene.view_point_cells([instance_id_of(n) for n in g.instance_ids])
                     for g in job.goals]
        spec = scene.nav.spec
        title = f"{r['episode_id']} ({r['config']}, {r['task']}): {_outcome(r)}"
        trajectory_plot(scene.nav.reachable, spec.origin, spec.cell_m, r["trajectory"],
                        r["trajectory"][0], goals, title,
                        out / "plots" / (r["job_id"].replace("/", "__") + ".png"))


def main(args) -> int:
    from acejax.run.distributed import PROCESSES, ray_options, require_ray
    from acejax.run.experiment import manifest_of, resolve, run_settings, sim_config
    from acejax.run.manifest import check_settings, open_run_folder, write_run_json
    from acejax.run.methods import method
    from acejax.tasks.suite_cache import load_suite
    from acejax.tasks.suites import (FILES_SUITE, SUITES, NoEpisodeError, is_suite_name,
                                      suite_from_files)
    s = resolve(args, "run", RUN_COMMAND_DEFAULTS)
    methods = split_names(s["methods"])
    if not methods:
        raise ConfigError(f"--methods: no configuration named ({s['methods']!r})")
    for m in methods:
        method(m)  # unknown names fail here, before any work
    preflight(s)
    if s["suite"] == FILES_SUITE:
        if not s["episodes_file"]:
            raise SystemExit("acejax run: --suite files needs --episodes-file PATH")
    elif not is_suite_name(s["suite"]):
        raise SystemExit(f"acejax run: unknown suite {s['suite']!r}; known: "
                         f"{', '.join(SUITES)}, {FILES_SUITE}")
    elif s["episodes_file"] or s["scene_dir"]:
        raise SystemExit("acejax run: --episodes-file / --scene-dir go with --suite files")
    ray_opts = ray_options(s)
    if ray_opts is not None and ray_opts.address != PROCESSES:
        require_ray()
    if s["devices"] is not None:  # before any work; with --ray each worker has its own devices
        from acejax.run.sharding import check_split, slot_sharding
        if ray_opts is None:
            slot_sharding(s["devices"], s["batch"])
        else:
            check_split(s["devices"], s["batch"])
        if s["suite"] == FILES_SUITE and s["devices"] > 1:
            raise SystemExit("acejax run: --devices: mesh scenes (--suite files) render with "
                             "Warp meshes held by one device; run them without --devices")
    out = Path(s["out"])
    files = [str(f) for f in s["episodes_file"] or []]
    early = manifest_of(s, command="run", methods=methods, episodes_file=files,
                        scene_dir=s["scene_dir"])
    lock = open_run_folder(out, s["resume"], "acejax run")
    try:
        check_not_sharded(out, s["resume"], ray_opts, "acejax run")
        check_settings(out, early, s["resume"])
        t0 = time.time()
        if s["progress"]:
            sys.stderr.write(f"acejax run: building suite {s['suite']} ({', '.join(methods)}; "
                             f"results in {out})\n")
        sim = sim_config(s)
        if s["suite"] == FILES_SUITE:
            try:
                suite = suite_from_files(s["episodes_file"], scene_dir=s["scene_dir"], sim=sim)
            except NoEpisodeError as e:  # every reason, then the one-line refusal
                print_file_diagnostics(e.notes, e.dropped)
                raise
            print_file_diagnostics(suite.notes, suite.dropped, len(suite))
        else:
            suite = load_suite(s["suite"], sim)
        configs, jobs = jobs_for(suite, methods, s["episodes"])
        settings = run_settings(s, suite)
        manifest = {**early, "budget_eqa": settings.budget_eqa,
                    "budget_goal": settings.budget_goal}
        if ray_opts is not None:
            from acejax.perception.judging import describe_judge
            from acejax.run.distributed import VLMSpec, run_sharded
            # the shards' backend, built here only to be described (no cache, no request)
            probe = build_queue(s["vlm"], suite.bank, s["model"], s["base_url"], s["vlm_seed"],
                                None, queue_policy(s), s["judge_model"], s["judge_base_url"])
            try:
                judge = describe_judge(probe.backend)
                write_run_json(out, manifest, s["resume"], run_provenance("run", s, probe))
            finally:
                probe.close()
            run = run_sharded(jobs, configs, suite.bank, sim, settings, out,
                              VLMSpec(s["vlm"], s["model"], s["base_url"], s["vlm_seed"],
                                      s["judge_model"], s["judge_base_url"]),
                              ray_opts, resume=s["resume"], cache_path=s["cache"],
                              plan_settings=manifest)
            records = run.records
            tot = run.totals()
            counts = [tot.get(k, 0) for k in ("requests", "sent", "cache_hits", "deduped",
                                              "fallbacks")]
        else:
            from acejax.run.sweep import evaluate
            queue = build_queue(s["vlm"], suite.bank, s["model"], s["base_url"], s["vlm_seed"],
                                s["cache"] or out / "vlm-cache.sqlite", queue_policy(s),
                                s["judge_model"], s["judge_base_url"])
            from acejax.perception.judging import describe_judge
            judge = describe_judge(queue.backend)
            try:
                write_run_json(out, manifest, s["resume"], run_provenance("run", s, queue))
                records = evaluate(suite, configs, jobs, queue, sim, out, settings, s["resume"])
            finally:
                queue.close()
            t = queue.totals()
            counts = [t.requests, t.sent, t.cache_hits, t.deduped, t.fallbacks]
        rate = float(s["vlm_max_fallback_rate"])
        rows = write_summary(out, records, rate, judge)
        if args.plots:
            write_plots(out, suite.bank, records, jobs)
    finally:
        lock.release()
    from acejax.eval.summary import markdown
    sys.stdout.write(markdown(rows, rate))
    sys.stdout.write(f"\n{len(records)} episodes in {time.time() - t0:.0f} s; VLM: "
                     "{} requests, {} sent, {} cache hits, {} deduped, {} fallbacks; "
                     "results in {}\n".format(*counts, out))
    return report_validity("acejax run", out, rows, rate)


def print_file_diagnostics(notes, dropped, kept: int | None = None, file=None) -> None:
    """A file suite's diagnostics on stderr: one line per file with names outside the
    vocabulary, one per episode left out, and how many were left out of how many."""
    file = file or sys.stderr
    for line in notes:
        file.write(f"acejax run: {line}\n")
    for why in dropped:
        file.write(f"acejax run: left out {why}\n")
    if dropped and kept is not None:
        file.write(f"acejax run: {len(dropped)} of {len(dropped) + kept} episodes left out, "
                   "reasons above\n")


def check_not_sharded(out: Path, resume: bool, ray_opts, command: str) -> None:
    """A sharded run's OUT resumes only as a sharded run (its progress is in OUT/shards/)."""
    from acejax.run.shards import plan_path
    if resume and ray_opts is None and plan_path(out).exists():
        raise SystemExit(f"{command}: {out} holds a sharded run ({plan_path(out)}); resume it "
                         "with --ray ADDRESS")
