"""Behaviour analyses of a run (paper §VI): ``acejax analyze RUN_DIR [--against OTHER_RUN]``.

Without --against, each configuration of RUN_DIR is analysed and full ACE is compared with the
ablation each analysis of the paper uses, where the run has it: w/o DP (steps and scores),
w/o AHS (weak-RTC commitment), w/o VFR (exhausted-region reselection), w/o HLP (PR(K) with the
paired Wilcoxon test). With --against, one configuration of each run (--config,
--against-config; default: the run's only configuration, else ``ace``) is compared in every
analysis. Writes report.md, analysis.json and PNG plots to --out (default RUN_DIR/analysis).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def add_arguments(p) -> None:
    p.add_argument("run_dir", help="folder of a run (episodes.jsonl)")
    p.add_argument("--against", default=None, help="second run to compare with (matched episodes)")
    p.add_argument("--config", default=None, help="configuration of RUN_DIR to compare")
    p.add_argument("--against-config", default=None, help="configuration of --against")
    p.add_argument("--out", default=None, help="output folder (default RUN_DIR/analysis)")
    p.add_argument("--budget", type=int, default=None,
                   help="decision steps per (sub)task, where run.json does not say")
    p.add_argument("--k-max", type=int, default=10, help="largest K of the K curves (10)")
    p.add_argument("--k-weak", type=int, default=5, help="K of the weak-RTC summary (5)")
    p.add_argument("--k-reselect", type=int, default=2, help="K of the reselection summary (2)")
    p.add_argument("--k-pr", type=int, default=4, help="K of the paired PR test (4)")
    p.add_argument("--r-max", type=float, default=0.5, help="weak reactive task cue: r below (0.5)")
    p.add_argument("--unit-m", type=float, default=0.1,
                   help="metres per map unit of the reselection radius/travel (0.1: one voxel)")
    p.add_argument("--radius-units", type=float, default=8.0, help="reselection radius (8 units)")
    p.add_argument("--travel-units", type=float, default=8.0,
                   help="minimum intervening travel (8 units)")
    p.add_argument("--seed", type=int, default=0, help="bootstrap seed")


def load_run(run_dir) -> tuple[list[dict], dict]:
    """(records, manifest) of a run folder; the manifest is {} without run.json."""
    from acejax.eval.analysis import AnalysisError
    from acejax.run.records import read_run_records
    d = Path(run_dir)
    path = d / "episodes.jsonl"
    if not path.exists():
        raise AnalysisError(f"{path}: no such file (not a run folder)")
    records = read_run_records(path)
    if not records:
        raise AnalysisError(f"{path}: no finished episodes")
    man = {}
    if (d / "run.json").exists():
        try:
            man = json.loads((d / "run.json").read_text())
        except json.JSONDecodeError as e:
            raise AnalysisError(f"{d / 'run.json'}: not valid JSON ({e})") from None
    return records, man


def budgets(manifest: dict, cli: int | None) -> dict:
    eqa = manifest.get("budget_eqa", cli)
    goal = manifest.get("budget_goal", cli)
    return {"eqa": eqa, "ovon": goal, "goat": goal}


def _pick(groups: dict, want: str | None, where: str) -> str:
    from acejax.eval.analysis import AnalysisError
    if want is not None:
        if want not in groups:
            raise AnalysisError(f"{where}: no configuration {want!r}; has {', '.join(groups)}")
        return want
    if len(groups) == 1:
        return next(iter(groups))
    if "ace" in groups:
        return "ace"
    raise AnalysisError(f"{where}: several configurations ({', '.join(groups)}); name one")


def main(args) -> int:
    from acejax.eval import analysis as an
    try:
        result = run_analysis(args)
    except (an.AnalysisError, ValueError) as e:
        raise SystemExit(f"acejax analyze: {e}")
    sys.stdout.write(result["report"])
    sys.stdout.write(f"\nwritten to {result['out']}\n")
    return 0


def run_analysis(args) -> dict:
    """The whole command (for tests too): returns {"out", "report", "json"}."""
    from acejax.eval import analysis as an
    from acejax.eval import plots
    from acejax.run.sweep import write_json
    from acejax.run.lock import RunLock
    from acejax.run.sweep_commands import write_text
    recs_a, man_a = load_run(args.run_dir)
    params = an.AnalysisParams(ks=tuple(range(1, args.k_max + 1)), r_max=args.r_max,
                               unit_m=args.unit_m, radius_units=args.radius_units,
                               travel_units=args.travel_units, k_weak=args.k_weak,
                               k_reselect=args.k_reselect, k_pr=args.k_pr, seed=args.seed)
    ga = an.group_by_config(recs_a)
    if args.against is None:
        groups = ga
        bud = {k: budgets(man_a, args.budget) for k in groups}
        pairs = {name: [a, b] for name, (a, b) in an.PAPER_PAIRS.items()
                 if a in groups and b in groups}
    else:
        recs_b, man_b = load_run(args.against)
        gb = an.group_by_config(recs_b)
        ca = _pick(ga, args.config, str(args.run_dir))
        cb = _pick(gb, args.against_config, str(args.against))
        la, lb = f"{Path(args.run_dir).name}:{ca}", f"{Path(args.against).name}:{cb}"
        if la == lb:
            la, lb = f"A:{ca}", f"B:{cb}"
        groups = {la: ga[ca], lb: gb[cb]}
        bud = {la: budgets(man_a, args.budget), lb: budgets(man_b, args.budget)}
        pairs = {name: [la, lb] for name in an.PAPER_PAIRS}
    per = {g: an.analyze_group(r, params, bud[g]) for g, r in groups.items()}
    comps = {}
    if "hlp" in pairs:
        a, b = pairs["hlp"]
        comps["pr"] = {"a": a, "b": b, **an.compare(groups[a], groups[b], params)}
    if "dp" in pairs:  # ACE against w/o EVPLV: did EVP recover what object memory missed?
        a, b = pairs["dp"]
        rec = an.evp_recovery(groups[b], groups[a])
        if rec.get("recorded") and rec["compared"]:
            comps["evp_recovery"] = {"ace_config": a, "without_config": b, **rec}
    out = Path(args.out) if args.out else Path(args.run_dir) / "analysis"
    if out.exists() and not out.is_dir():
        raise an.AnalysisError(f"--out is a file, not a folder ({out})")
    try:
        out.mkdir(parents=True, exist_ok=True)
        lock = RunLock(out, "acejax analyze").acquire()
    except OSError as e:
        raise an.AnalysisError(f"--out cannot be written: {e.strerror or e} ({out})") from None
    try:
        figs = _plots(per, pairs, comps, params, out, plots)
        doc = {"params": vars(params), "groups": per, "pairs": pairs, "comparisons": comps,
               "plots": figs}
        report = report_markdown(per, pairs, comps, params, figs)
        write_json(out / "analysis.json", doc)
        write_text(out / "report.md", report)
    finally:
        lock.release()
    return {"out": out, "report": report, "json": doc}


def _labels(pairs: dict, key: str, per: dict, need) -> list[str]:
    if key in pairs:
        return list(pairs[key])
    return [g for g in per if need(per[g])]


def _plots(per, pairs, comps, p, out: Path, plots) -> dict:
    figs = {}
    eqa = _labels(pairs, "dp", per, lambda r: r["steps_scores"]["n"] > 0)
    if eqa:
        figs["steps_scores"] = str(plots.steps_and_scores(
            {g: {"steps": per[g]["steps_scores"]["steps"], "scores": per[g]["steps_scores"]["scores"]}
             for g in eqa}, out / "steps_scores.png", title="Steps to answer and answer scores"))
    for kind in ("goal", "answer"):
        have = {g: r["funnel"][kind]["stages"] for g, r in per.items() if kind in r["funnel"]}
        if have:
            order = list(dict.fromkeys(k for st in have.values() for k in st))
            figs[f"funnel_{kind}"] = str(plots.funnel(
                have, out / f"funnel_{kind}.png", order=order,
                title="EVP funnel" if kind == "goal" else "Region-evidence funnel"))
    for key, field, ylabel, name in (("ahs", "weak_rtc", "weak-RTC commitment rate", "weak_rtc"),
                                     ("vfr", "reselection", "exhausted-region reselection rate",
                                      "reselection")):
        labels = _labels(pairs, key, per, lambda r: r[field]["events"] > 0)
        curves = {g: per[g][field] for g in labels if per[g][field]["events"] > 0}
        if curves:
            figs[name] = str(plots.rate_curves(_nan(curves), out / f"{name}.png", ylabel,
                                               xlabel="K (decisions)" if key == "ahs"
                                               else "K (minimum revisit gap, decisions)"))
    if "pr" in comps and comps["pr"]["per_k"]:
        c = comps["pr"]
        per_k = {lab: {"k": [r["k"] for r in c["per_k"]],
                       "rate": [r[s + "_mean"] for r in c["per_k"]],
                       "lo": [r[s + "_ci"][0] for r in c["per_k"]],
                       "hi": [r[s + "_ci"][1] for r in c["per_k"]]}
                 for lab, s in ((c["a"], "a"), (c["b"], "b"))}
        at = next((r for r in c["per_k"] if r["k"] == c["k_test"]), None)
        if at is not None:
            figs["progress_ratio"] = str(plots.paired_progress(
                per_k, (at["a"], at["b"]), (c["a"], c["b"]), c["k_test"],
                out / "progress_ratio.png", title="Rolling progress ratio PR(K), Eq. 32"))
    return figs


def _nan(curves: dict) -> dict:
    f = lambda xs: [float("nan") if x is None else x for x in xs]
    return {g: {"k": c["k"], "rate": f(c["rate"]), "lo": f(c["lo"]), "hi": f(c["hi"])}
            for g, c in curves.items()}


def _pct(x, nd: int = 1) -> str:
    return "--" if x is None else f"{100 * x:.{nd}f}%"


def _at(curve: dict, k: int):
    return curve["rate"][curve["k"].index(k)] if k in curve["k"] else None


def _ci_at(curve: dict, k: int) -> str:
    if k not in curve["k"]:
        return ""
    i = curve["k"].index(k)
    lo, hi = curve["lo"][i], curve["hi"][i]
    return "" if lo is None else f" [{100 * lo:.1f}, {100 * hi:.1f}]"


def report_markdown(per: dict, pairs: dict, comps: dict, p, figs: dict) -> str:
    L = ["# Behaviour analyses (paper §VI)", ""]
    L.append("| configuration | episodes | units | frontier decisions | stops (commit / budget / "
             "no frontier) | stop source | move source |")
    L.append("|" + " --- |" * 7)
    for g, r in per.items():
        s = r["stops"]
        L.append(f"| {g} | {r['episodes']} | {r['units']} | {r['frontier_decisions']} | "
                 f"{s.get('commit', 0)} / {s.get('budget', 0)} / {s.get('no_frontier', 0)} | "
                 f"{r['sources']['stop']} | {r['sources']['moves']} |")
    L += ["", "## Decisions VFR and HLP changed", ""]
    L.append("| configuration | decisions | argmax rejected by VFR (Eq. 24) | choice moved by "
             "HLP (Eq. 31) | HLP active |")
    L.append("|" + " --- |" * 5)
    for g, r in per.items():
        m = r["mechanisms"]
        L.append(f"| {g} | {m['decisions']} | {m['vfr_rejected_argmax']} | {m['hlp_changed']} | "
                 f"{m['hlp_active']} |")
    answered = {g: r["steps_scores"] for g, r in per.items() if r["steps_scores"]["n"]}
    if answered:  # questions only: a goal-task run has no answers to score
        L += ["", "## Steps to answer and answer score (Fig. 4)", ""]
        L.append("| configuration | questions | mean steps | mean score | steps by score "
                 "1/2/3/4/5 (mean, n) |")
        L.append("|" + " --- |" * 5)
        for g, ss in answered.items():
            by = " / ".join(f"{v['mean']:.1f} ({v['n']})" if v["n"] else "-- (0)"
                            for v in ss["by_score"].values())
            L.append(f"| {g} | {ss['n']} | {ss['mean_steps']:.2f} | {ss['mean_score']:.2f} | "
                     f"{by} |")
    if "dp" in pairs:
        L.append(f"\nCompared: {pairs['dp'][0]} vs {pairs['dp'][1]} (with/without DP).")
    L += ["", "## Evidence funnels (§VI-A.2)", ""]
    for kind, title in (("goal", "EVP funnel (goal tasks)"), ("answer", "Region funnel (EQA)")):
        rows = {g: r["funnel"][kind] for g, r in per.items() if kind in r["funnel"]}
        if not rows:
            continue
        names = list(dict.fromkeys(k for f in rows.values() for k in f["stages"]))
        L.append(f"**{title}**\n")
        L.append("| configuration | source | " + " | ".join(names) + " |")
        L.append("|" + " --- |" * (len(names) + 2))
        for g, f in rows.items():
            L.append(f"| {g} | {f['source']} | " + " | ".join(
                "--" if f["stages"].get(n) is None else str(f["stages"][n]) for n in names) + " |")
        L.append("")
    if "evp_recovery" in comps:
        c = comps["evp_recovery"]
        w, a = c["without"], c["ace"]
        fmt = lambda v: "--" if v is None else f"{v:.1f}"
        L += ["**EVP recovery** (subtasks where "
              f"{c['without_config']} came within {c['near_m']:g} m of a goal view point and "
              f"confirmed no object: {c['subtasks']} of {c['compared']} subtasks both ran)", "",
              "| configuration | subtasks | successes | SR | SPL | terminal EVPs (successful) |",
              "| --- | --- | --- | --- | --- | --- |",
              f"| {c['without_config']} | {c['subtasks']} | {w['successes']} | {fmt(w['sr'])} | "
              f"{fmt(w['spl'])} | -- |",
              f"| {c['ace_config']} | {c['subtasks']} | {a['successes']} | {fmt(a['sr'])} | "
              f"{fmt(a['spl'])} | {a['terminal_evp']} ({a['terminal_evp_successes']}) |", ""]
    L += [f"## Weak-RTC commitment (r < {p.r_max}, commitment within K decisions)", ""]
    L += _curve_table(per, "weak_rtc", p.k_weak, "weak-RTC decisions")
    if "ahs" in pairs:
        L.append(f"\nCompared: {pairs['ahs'][0]} vs {pairs['ahs'][1]} (with/without AHS).")
    L += ["", f"## Exhausted-region reselection (within {p.radius_units:g} map units = "
          f"{p.radius_units * p.unit_m:g} m of a low-yield visit, ≥ K decisions later, ≥ "
          f"{p.travel_units * p.unit_m:g} m of travel between)", ""]
    L += _curve_table(per, "reselection", p.k_reselect, "frontier selections")
    if "vfr" in pairs:
        L.append(f"\nCompared: {pairs['vfr'][0]} vs {pairs['vfr'][1]} (with/without VFR).")
    L += ["", "## Rolling progress ratio PR(K), Eq. 32", ""]
    L.append("| configuration | " + " | ".join(f"K={k}" for k in p.ks) + " |")
    L.append("|" + " --- |" * (len(p.ks) + 1))
    for g, r in per.items():
        L.append(f"| {g} | " + " | ".join(
            "--" if r["pr"][k]["mean"] is None else f"{100 * r['pr'][k]['mean']:.1f} "
            f"(n={r['pr'][k]['n']})" for k in p.ks) + " |")
    if "pr" in comps:
        c = comps["pr"]
        L += ["", f"Matched episodes, {c['a']} (A) vs {c['b']} (B):", "",
              "| K | matched | PR A [95% CI] | PR B [95% CI] | A − B [95% CI] |",
              "|" + " --- |" * 5]
        for r in c["per_k"]:
            if not r["n"]:
                L.append(f"| {r['k']} | 0 | -- | -- | -- |")
                continue
            cell = lambda s: (f"{100 * r[s + '_mean']:.1f} [{100 * r[s + '_ci'][0]:.1f}, "
                              f"{100 * r[s + '_ci'][1]:.1f}]")
            L.append(f"| {r['k']} | {r['n']} | {cell('a')} | {cell('b')} | {cell('diff')} |")
        t = c["test"]
        if t:
            if t["W"] is None:
                L.append(f"\nK={c['k_test']}: {t['n']} matched episodes, all differences zero "
                         "(no test).")
            else:
                L.append(f"\nK={c['k_test']}: {t['n']} matched episodes; A higher in "
                         f"{t['higher']}, lower in {t['lower']}, same in {t['same']}; paired mean "
                         f"difference {100 * t['mean_diff']:+.2f} pp; two-sided Wilcoxon "
                         f"signed-rank W={t['W']:.1f}, p={t['p']:.3f}; rank-biserial "
                         f"r={t['r_rb']:.3f}.")
    if figs:
        L += ["", "## Plots", ""] + [f"- {k}: {Path(v).name}" for k, v in figs.items()]
    return "\n".join(L) + "\n"


def _curve_table(per: dict, field: str, k0: int, events: str) -> list[str]:
    ks = next(iter(per.values()))[field]["k"]
    L = [f"| configuration | {events} | at K={k0} [95% CI] | " + " | ".join(f"K={k}" for k in ks)
         + " |", "|" + " --- |" * (len(ks) + 3)]
    for g, r in per.items():
        c = r[field]
        L.append(f"| {g} | {c['events']} | {_pct(_at(c, k0))}{_ci_at(c, k0)} | "
                 + " | ".join(_pct(x) for x in c["rate"]) + " |")
    return L
