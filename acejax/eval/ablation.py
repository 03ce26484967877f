"""The paper's result tables from one run's records: Tables 1-3 (main results, §V-B to §V-D),
the ablation tables 4-6 (§V-E, §V-F) and the replacement table 7 (§VI-A).

- Tables 1-3 (A-EQA, HM3D-OVON, GOAT-Bench): the two controls, Baseline-1, Baseline-2 and ACE,
  with Δ of Baseline-2 against Baseline-1 and of ACE against Baseline-2 (the paper's Tables 1-3
  compare ACE with other published methods, which have no offline analogue; Baseline-1 and -2
  are the paper's own weaker decision strategies, §V-E). Table 3 breaks SR and SPL down by
  goal type (object, description, image).
- Table 4 (answer-oriented, LLM-Match and LLM-Match SPL) and Table 5 (goal-oriented, SR and
  SPL, DP = EVPLV): Baseline-1, Baseline-2, the progressive rows (DP w/o verify, DP, +AHS,
  +VFR, +HLP = full ACE) with Δ to the adjacent previous row, and the leave-one-out rows with Δ
  to full ACE.
- Table 6: ACE w. bbox against ACE (Δ to ACE).
- Every one of Tables 4-6 is bounded by the two controls (issue 12), without Δ: ``blind`` (the
  same VLM from the task text alone) first and ``oracle`` (ground-truth path and evidence
  views) last.
- Table 7: one run per VLM backend: metric, SPL, price per million input/output tokens, tokens
  and cost actually spent.

Metrics are percentages with 95% bootstrap CIs over units (EQA questions and OVON episodes; GOAT
subtasks, as ``acejax.eval.summary``); Δ is the difference of the two rows' means, with a
paired bootstrap CI and a two-sided Wilcoxon signed-rank p (scipy, zero differences dropped)
over the units both rows evaluated.

Runs with several simulator seeds are pooled (:func:`pool_seeds`): a unit is (seed, episode),
so Δ pairs the two rows within each seed, and every row also carries each seed's own mean.
:func:`paper_comparison` sets our Δs beside the paper's (:mod:`acejax.eval.paper_values`).
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass

import numpy as np

from acejax.eval.analysis import paired_test
from acejax.eval.intervals import MIN_N
from acejax.eval.metrics import bootstrap_ci
from acejax.eval.paper_values import paper_table
from acejax.eval.summary import LABELS, TASK_METRICS, fallback_counts


class AblationError(ValueError):
    """A table that cannot be built from the given records or settings."""


COMPONENTS = ("DP", "AHS", "VFR", "HLP")  # the mark columns, in the paper's order


@dataclass(frozen=True)
class Row:
    """One table row: the configuration (``acejax.run.methods`` name), its label, the component
    marks (DP, AHS, VFR, HLP), the row Δ is computed against and its section."""

    method: str
    label: str
    marks: tuple[str, str, str, str]
    ref: str | None
    section: str


Y, N, NA = "✓", "×", "--"

BLIND = Row("blind", "Blind (task text only)", (NA, NA, NA, NA), None, "lower bound")
ORACLE = Row("oracle", "Oracle (ground-truth path and views)", (NA, NA, NA, NA), None,
             "upper bound")


def _component_rows(dp: str) -> tuple[Row, ...]:
    return (
        BLIND,
        Row("baseline-1", "Baseline-1 (holistic)", (NA, NA, N, N), None, "baselines"),
        Row("baseline-2", "Baseline-2 (separated)", (N, N, N, N), "baseline-1", "baselines"),
        Row("dp-no-verify", f"{dp} w/o verify", ("loc. only", N, N, N), "baseline-2",
            "progressive"),
        Row("dp", dp, (Y, N, N, N), "dp-no-verify", "progressive"),
        Row("dp+ahs", f"{dp}+AHS", (Y, Y, N, N), "dp", "progressive"),
        Row("dp+ahs+vfr", f"{dp}+AHS+VFR", (Y, Y, Y, N), "dp+ahs", "progressive"),
        Row("ace", f"{dp}+AHS+VFR+HLP (full ACE)", (Y, Y, Y, Y), "dp+ahs+vfr", "progressive"),
        Row("no-dp", f"w/o {dp}", (N, Y, Y, Y), "ace", "leave-one-out"),
        Row("no-ahs", "w/o AHS", (Y, N, Y, Y), "ace", "leave-one-out"),
        Row("no-vfr", "w/o VFR", (Y, Y, N, Y), "ace", "leave-one-out"),
        Row("no-hlp", "w/o HLP", (Y, Y, Y, N), "ace", "leave-one-out"),
        ORACLE,
    )


@dataclass(frozen=True)
class Table:
    number: int
    title: str
    tasks: tuple[str, ...]  # the tasks it is built for
    rows: tuple[Row, ...]
    by_goal_type: bool = False  # GOAT: metrics per goal type beside the overall ones
    delta_rule: str = ("progressive rows against the previous row, leave-one-out rows against "
                       "full ACE")


_MAIN_ROWS = (
    BLIND,
    Row("baseline-1", "Baseline-1 (holistic)", (NA, NA, N, N), None, "baselines"),
    Row("baseline-2", "Baseline-2 (separated)", (N, N, N, N), "baseline-1", "baselines"),
    Row("ace", "ACE", (Y, Y, Y, Y), "baseline-2", "ours"),
    ORACLE,
)
_MAIN_RULE = "Baseline-2 against Baseline-1, ACE against Baseline-2"
GOAL_TYPES = ("object", "description", "image")

TABLES: dict[int, Table] = {
    1: Table(1, "Main results on A-EQA (paper Table 1)", ("eqa",), _MAIN_ROWS,
             delta_rule=_MAIN_RULE),
    2: Table(2, "Main results on HM3D-OVON (paper Table 2)", ("ovon",), _MAIN_ROWS,
             delta_rule=_MAIN_RULE),
    3: Table(3, "Main results on GOAT-Bench, by goal type (paper Table 3)", ("goat",),
             _MAIN_ROWS, by_goal_type=True, delta_rule=_MAIN_RULE),
    4: Table(4, "Ablation of ACE components, answer-oriented (paper Table 4)", ("eqa",),
             _component_rows("DP")),
    5: Table(5, "Ablation of ACE components, goal-oriented (paper Table 5; DP = EVPLV)",
             ("ovon", "goat"), _component_rows("EVPLV")),
    6: Table(6, "Bbox-based localization against evidential visual points (paper Table 6)",
             ("ovon", "goat"), (BLIND, Row("ace-bbox", "ACE w. bbox", (Y, Y, Y, Y), "ace", "bbox"),
                                Row("ace", "ACE", (Y, Y, Y, Y), None, "bbox"), ORACLE),
             delta_rule="ACE w. bbox against ACE"),
}
MAIN_TABLES = (1, 2, 3)
TABLE_CHOICES = "auto, main, all, 1, 2, 3, 4, 5, 6"


def tables_for(spec: str, tasks: set[str]) -> list[int]:
    """Table numbers for ``--table`` given the suite's tasks: auto (the ablations, 4 for EQA and
    5 for goal tasks), main (those of Tables 1-3 the tasks have), all (main and 4-6), or one
    number."""
    applies = lambda t: bool(set(TABLES[t].tasks) & tasks)
    if spec == "auto":
        out = [t for t in (4, 5) if applies(t)]
    elif spec == "main":
        out = [t for t in MAIN_TABLES if applies(t)]
    elif spec == "all":
        out = [t for t in sorted(TABLES) if applies(t)]
    elif spec in tuple(map(str, TABLES)):
        out = [int(spec)]
        if not applies(out[0]):
            raise AblationError(f"Table {spec} needs {' or '.join(TABLES[out[0]].tasks)} "
                                f"episodes; the suite has {sorted(tasks)}")
    else:
        raise AblationError(f"--table {spec!r}: one of {TABLE_CHOICES}")
    if not out:
        raise AblationError(f"no table applies to tasks {sorted(tasks)}")
    return out


def methods_for(tables: list[int], only: list[str] | None = None) -> list[str]:
    """The configurations a set of tables needs (in table order), optionally restricted."""
    names = list(dict.fromkeys(r.method for t in tables for r in TABLES[t].rows))
    if only is None:
        return names
    unknown = [m for m in only if m not in names]
    if unknown:
        raise AblationError(f"--rows {unknown[0]!r} is not a row of Table(s) "
                            f"{', '.join(map(str, tables))}; rows: {', '.join(names)}")
    return [m for m in names if m in only]


# ---------------------------------------------------------------------------- values


def unit_values(records: list[dict], task: str, metric: str) -> dict:
    """{unit key: value in [0, 1]}; units are episodes, GOAT subtasks ((episode, k) keys)."""
    out = {}
    for r in records:
        if r["task"] != task:
            continue
        if task == "goat":
            key = "success" if metric == "sr" else "spl"
            for k, s in enumerate(r["subtasks"]):
                out[(r["episode_id"], k)] = float(s[key])
        else:
            out[r["episode_id"]] = float(r[metric])
    return out


def goal_types(records: list[dict]) -> dict:
    """{(episode, k): goal type} of the GOAT subtasks of ``records`` (unit keys as
    :func:`unit_values`)."""
    return {(r["episode_id"], k): s["goal_type"] for r in records if r["task"] == "goat"
            for k, s in enumerate(r["subtasks"])}


def paired_delta(a: dict, b: dict, n_boot: int = 2000, seed: int = 0):
    """Mean(a) − mean(b) over all units of each; over their common units a bootstrap CI of the
    mean paired difference and the Wilcoxon signed-rank p (None where they share no unit, or
    where every paired difference is 0). Returns (Δ, CI, p, common units)."""
    if not a or not b:
        return None, None, None, 0
    delta = float(np.mean(list(a.values())) - np.mean(list(b.values())))
    common = [k for k in a if k in b]
    if not common:
        return delta, None, None, 0
    d = np.array([a[k] - b[k] for k in common])
    _, lo, hi = bootstrap_ci(d, n_boot=n_boot, seed=seed)
    p = paired_test([a[k] for k in common], [b[k] for k in common])["p"]
    return delta, [lo, hi], p, len(common)


def pool_seeds(records_by_seed: dict[int, list[dict]]) -> list[dict]:
    """The records of runs that differ only in the simulator seed, as one run whose units are
    (seed, episode): episode ids become ``s<seed>/<id>`` and each record keeps ``sim_seed``."""
    return [{**r, "episode_id": f"s{seed}/{r['episode_id']}", "sim_seed": seed}
            for seed, recs in records_by_seed.items() for r in recs]


def _resolve_ref(row: Row, rows: dict[str, Row], present: set[str]) -> str | None:
    """The row's reference, walking back the chain past configurations not in the run."""
    ref = row.ref
    while ref is not None and ref not in present:
        ref = rows[ref].ref if ref in rows else None
    return ref


def build_table(records: list[dict], number: int, task: str, seed: int = 0) -> dict:
    """Table ``number`` for ``task`` from one run's records: rows with marks, metrics, CIs and
    Δ to their reference rows (percent)."""
    table = TABLES[number]
    if task not in table.tasks:
        raise AblationError(f"Table {number} is built for {', '.join(table.tasks)}, not {task!r}")
    metrics = TASK_METRICS[task]
    by = {}
    for r in records:
        if r["task"] == task:
            by.setdefault(r["config"], []).append(r)
    rows_by = {r.method: r for r in table.rows}
    present = {m for m in rows_by if m in by}
    if not present:
        raise AblationError(f"Table {number}: no records of its configurations for task {task}")
    out = []
    for row in table.rows:
        if row.method not in present:
            continue
        ref = _resolve_ref(row, rows_by, present)
        entry = {"method": row.method, "label": row.label, "section": row.section,
                 "marks": dict(zip(COMPONENTS, row.marks)), "ref": ref,
                 "units": 0, **fallback_counts(by[row.method])}
        for m in metrics:
            vals = unit_values(by[row.method], task, m)
            mean, lo, hi = bootstrap_ci(list(vals.values()), seed=seed)
            entry["units"] = len(vals)
            entry[m] = round(100 * mean, 2)
            entry[m + "_ci"] = [round(100 * lo, 2), round(100 * hi, 2)]
            seeds = sorted({r["sim_seed"] for r in by[row.method] if "sim_seed" in r})
            if seeds:
                entry[m + "_by_seed"] = {
                    str(sd): round(100 * float(np.mean(list(unit_values(
                        [r for r in by[row.method] if r.get("sim_seed") == sd], task,
                        m).values()))), 2) for sd in seeds}
            if ref is not None:
                d, ci, p, n = paired_delta(vals, unit_values(by[ref], task, m), seed=seed)
                entry[m + "_delta"] = None if d is None else round(100 * d, 2)
                entry[m + "_delta_ci"] = None if ci is None else [round(100 * c, 2) for c in ci]
                entry[m + "_delta_p"] = None if p is None else float(f"{p:.4g}")
                entry["matched"] = n
            if table.by_goal_type:
                types = goal_types(by[row.method])
                entry[m + "_by_type"] = {}
                for g in GOAL_TYPES:
                    part = [v for k, v in vals.items() if types[k] == g]
                    if part:
                        mean, lo, hi = bootstrap_ci(part, seed=seed)
                        entry[m + "_by_type"][g] = [round(100 * v, 2) for v in (mean, lo, hi)]
                        entry.setdefault("units_by_type", {})[g] = len(part)
        out.append(entry)
    return {"table": number, "title": table.title, "task": task, "metrics": list(metrics),
            "rows": out, "delta_rule": table.delta_rule,
            **({"goal_types": list(GOAL_TYPES)} if table.by_goal_type else {})}


def paper_comparison(t: dict) -> list[dict]:
    """Our Δ beside the paper's for every row of table ``t`` (from :func:`build_table`) that
    both report against the same reference row, per metric: whether the signs agree and
    whether our CI excludes 0. Empty where the paper has no such table (e.g. Table 5 on
    OVON)."""
    paper = paper_table(t["table"], t["task"])
    if paper is None:
        return []
    declared = {row.method: row.ref for row in TABLES[t["table"]].rows}
    out = []
    for r in t["rows"]:
        theirs = paper.rows.get(r["method"])
        # a row whose reference is missing from the run was compared with an earlier row,
        # not with the one the paper's Δ is against
        if theirs is None or r["ref"] != declared.get(r["method"]):
            continue
        for m in t["metrics"]:
            value, pd = theirs.get(m, (None, None))
            ours = r.get(m + "_delta")
            if pd is None or ours is None:
                continue
            ci = r.get(m + "_delta_ci")
            out.append({"method": r["method"], "label": r["label"], "metric": m,
                        "ref": r["ref"], "paper": value, "paper_delta": pd, "ours": r[m],
                        "delta": ours, "delta_ci": ci, "p": r.get(m + "_delta_p"),
                        "units": r.get("matched", 0),
                        # a Δ of 0 has no sign: the paper's +0.0 agrees with nothing
                        "signs_agree": None if pd == 0 else bool(np.sign(ours) == np.sign(pd)),
                        "no_effect_here": ours == 0,  # the two rows gave the same results
                        "ci_excludes_0": bool(ci) and (ci[0] > 0 or ci[1] < 0)})
    return out


def paper_levels(t: dict) -> list[dict]:
    """For the main tables (1-3): our value beside the paper's for every row and metric the
    paper prints (blind and ACE; Baseline-1 and -2 on GOAT), with our 95% CI. The levels are
    not expected to match (a simulated VLM in procedural houses against GPT-4o on HM3D); what
    carries over is the ordering, which the Δs test."""
    paper = paper_table(t["table"], t["task"])
    if paper is None or t["table"] not in MAIN_TABLES:
        return []
    out = []
    for r in t["rows"]:
        for m in t["metrics"]:
            value = paper.rows.get(r["method"], {}).get(m, (None, None))[0]
            if value is not None:
                out.append({"method": r["method"], "label": r["label"], "metric": m,
                            "paper": value, "ours": r[m], "ci": r[m + "_ci"],
                            "units": r["units"]})
    return out


def levels_markdown(t: dict, rows: list[dict]) -> str:
    """:func:`paper_levels` as a Markdown table."""
    paper = paper_table(t["table"], t["task"])
    lines = [f"**Table {t['table']} ({t['task']}): our values beside the paper's `{paper.label}` "
             f"({paper.benchmark}, GPT-4o on HM3D).** Percent; ours with its 95% bootstrap CI.",
             "", "| Row | Metric | Paper | Ours [95% CI] | n |", "| --- | --- | --- | --- | --- |"]
    for c in rows:
        lo, hi = c["ci"]
        lines.append(f"| {c['label']} | {LABELS[c['metric']]} | {c['paper']:.1f} | "
                     f"{c['ours']:.1f} [{lo:.1f}, {hi:.1f}] | {c['units']} |")
    return "\n".join(lines) + "\n"


def _agree(c: dict) -> str:
    if c["signs_agree"] is None:
        return "-- (paper Δ 0)"
    if c["signs_agree"]:
        return "yes"
    return "no (Δ 0 here)" if c.get("no_effect_here") else "no"


def comparison_markdown(t: dict, rows: list[dict]) -> str:
    """The comparison of :func:`paper_comparison` as a Markdown table."""
    paper = paper_table(t["table"], t["task"])
    lines = [f"**Table {t['table']} ({t['task']}) against the paper's "
             f"`{paper.label}` ({paper.benchmark}).** Δ in percentage points; ours with its "
             "95% paired bootstrap CI and Wilcoxon signed-rank p over the matched units.", "",
             "| Row | Metric | Paper | Paper Δ | Ours | Our Δ [95% CI] | p | n | Signs agree "
             "| Our CI excludes 0 |", "|" + " --- |" * 10]
    for c in rows:
        p = "--" if c["p"] is None else f"{c['p']:.3g}"
        lines.append(f"| {c['label']} | {LABELS[c['metric']]} | {c['paper']:.1f} | "
                     f"{c['paper_delta']:+.1f} | {c['ours']:.1f} | "
                     f"{_fmt_delta(c['delta'], c['delta_ci'])} | {p} | {c['units']} | "
                     f"{_agree(c)} | "
                     f"{'yes' if c['ci_excludes_0'] else 'no'} |")
    return "\n".join(lines) + "\n"


def _fmt_delta(d, ci) -> str:
    if d is None:
        return "--"
    s = f"{d:+.1f}"
    return s + (f" [{ci[0]:+.1f}, {ci[1]:+.1f}]" if ci else "")


def _seeds(t: dict) -> list[str]:
    """The simulator seeds pooled in table ``t`` (empty for a one-seed run)."""
    return sorted({sd for r in t["rows"] for m in t["metrics"]
                   for sd in r.get(m + "_by_seed", {})}, key=int)


def _marks(row: dict) -> list[str]:
    """A row's marks in the columns' order (a table read back from tables.json, which is
    written with sorted keys, holds them in alphabetical order)."""
    return [row["marks"][c] for c in COMPONENTS]


def table_markdown(t: dict) -> str:
    ms = t["metrics"]
    seeds = _seeds(t)
    head = ["Method", *COMPONENTS, "n"]
    for m in ms:
        head += [f"{LABELS[m]} ↑ [95% CI]", "Δ [95% CI], p"]
        if seeds:
            head.append(f"{LABELS[m]} per seed ({', '.join(seeds)})")
    head.append("fallbacks")
    how = t.get("delta_rule", TABLES[t["table"]].delta_rule)
    pooled = (f" Units of {len(seeds)} simulator seeds pooled (a unit is a seed's episode; Δ "
              "pairs rows within a seed)." if len(seeds) > 1 else
              f" Simulator seed {seeds[0]}." if seeds else "")
    lines = [f"**Table {t['table']}** ({t['task']}): {t['title']}. Δ: {how}, percentage points; "
             "CIs: 95% bootstrap over units (Δ: paired over shared units); p: two-sided "
             f"Wilcoxon signed-rank over the shared units.{pooled}", "",
             "| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    section = None
    for r in t["rows"]:
        if section is not None and r["section"] != section:
            lines.append("| " + " | ".join([""] * len(head)) + " |")
        section = r["section"]
        cells = [r["label"], *_marks(r), str(r["units"])]
        for m in ms:
            lo, hi = r[m + "_ci"]
            cells.append(f"{r[m]:.1f} [{lo:.1f}, {hi:.1f}]")
            delta = _fmt_delta(r.get(m + "_delta"), r.get(m + "_delta_ci"))
            p = r.get(m + "_delta_p")
            cells.append(delta if p is None else f"{delta}, p={p:.2g}")
            if seeds:
                by = r.get(m + "_by_seed", {})
                cells.append(" / ".join(f"{by[sd]:.1f}" if sd in by else "--" for sd in seeds))
        cells.append(f"{r.get('vlm_fallbacks', 0)} of {r.get('vlm_requests', 0)}")
        lines.append("| " + " | ".join(cells) + " |")
    few = [r["label"] for r in t["rows"] if r["units"] < MIN_N]
    if few:
        lines += ["", f"Fewer than {MIN_N} units in {', '.join(few)}: intervals not meaningful."]
    if t.get("goal_types"):
        lines += ["", *_by_type_markdown(t)]
    return "\n".join(lines) + "\n"


def _by_type_markdown(t: dict) -> list[str]:
    """Table 3's breakdown: each row's metrics per goal type (subtasks of that type as units)."""
    types = t["goal_types"]
    head = ["Method"] + [f"{g}: {LABELS[m]} [95% CI]" for g in types for m in t["metrics"]] + \
        [f"n ({', '.join(types)})"]
    lines = [f"By goal type ({', '.join(types)}), each over the subtasks of that type:", "",
             "| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for r in t["rows"]:
        cells = [r["label"]]
        for g in types:
            for m in t["metrics"]:
                v = r.get(m + "_by_type", {}).get(g)
                cells.append("--" if v is None else f"{v[0]:.1f} [{v[1]:.1f}, {v[2]:.1f}]")
        n = r.get("units_by_type", {})
        cells.append(" / ".join(str(n.get(g, 0)) for g in types))
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def table_csv(t: dict) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    ms = t["metrics"]
    seeds = _seeds(t)
    types = t.get("goal_types", [])
    w.writerow(["table", "task", "method", "label", "section", *COMPONENTS, "units",
                "ref", "vlm_requests", "vlm_fallbacks"]
               + [c for m in ms for c in (m, m + "_lo", m + "_hi", m + "_delta", m + "_delta_lo",
                                          m + "_delta_hi", m + "_delta_p",
                                          *(f"{m}_seed{sd}" for sd in seeds))]
               + [c for g in types for c in (*(f"{m}_{g}{x}" for m in ms
                                               for x in ("", "_lo", "_hi")), f"units_{g}")])
    blank = lambda v: "" if v is None else v
    for r in t["rows"]:
        line = [t["table"], t["task"], r["method"], r["label"], r["section"],
                *_marks(r), r["units"], r["ref"] or "", r.get("vlm_requests", ""),
                r.get("vlm_fallbacks", "")]
        for m in ms:
            dci = r.get(m + "_delta_ci") or ["", ""]
            by = r.get(m + "_by_seed", {})
            line += [r[m], *r[m + "_ci"], blank(r.get(m + "_delta")), *dci,
                     blank(r.get(m + "_delta_p")), *(blank(by.get(sd)) for sd in seeds)]
        for g in types:
            for m in ms:
                line += r.get(m + "_by_type", {}).get(g) or ["", "", ""]
            line.append(r.get("units_by_type", {}).get(g, 0))
        w.writerow(line)
    return buf.getvalue()


# ---------------------------------------------------------------------------- Table 7


@dataclass(frozen=True)
class Backend:
    """One ``--vlm-set`` entry: ``sim[:strength][@price-model]`` or
    ``openai:MODEL[@price-model]`` (price-model: price the tokens as this model)."""

    label: str
    vlm: str  # as ``acejax run --vlm``: "sim:weak", "openai"
    model: str | None
    price_model: str | None
    base_url: str | None = None  # OpenAI-compatible server of this backend (default: --base-url)

    @property
    def slug(self) -> str:
        return "".join(c if c.isalnum() or c in "-." else "-" for c in self.label).strip("-")


def parse_vlm_set(spec) -> list[Backend]:
    """Backends from a comma-separated string, a list of entry strings, or (experiment files)
    a list of tables {vlm = "sim:weak" | "openai", model, price_model, base_url, label}."""
    if isinstance(spec, str):
        spec = spec.split(",")
    out = []
    for entry in spec:
        if isinstance(entry, dict):
            out.append(_backend_table(entry))
            continue
        entry = str(entry).strip()
        if not entry:
            continue
        label, _, price = entry.partition("@")
        kind, _, rest = label.partition(":")
        if kind == "sim":
            if rest not in ("", "strong", "medium", "weak"):
                raise AblationError(f"--vlm-set {entry!r}: simulated strengths are strong, "
                                    "medium, weak")
            out.append(Backend(label, label, None, price or None))
        elif kind == "openai":
            if not rest:
                raise AblationError(f"--vlm-set {entry!r}: openai needs a model (openai:gpt-4o)")
            out.append(Backend(label, "openai", rest, price or None))
        else:
            raise AblationError(f"--vlm-set {entry!r}: entries are sim[:strength][@model] or "
                                "openai:MODEL[@model]")
    labels = [b.label for b in out]
    if not out or len(set(labels)) != len(labels):
        raise AblationError(f"--vlm-set {spec!r}: needs distinct entries")
    return out


def _backend_table(t: dict) -> Backend:
    unknown = sorted(set(t) - {"vlm", "model", "price_model", "base_url", "label"})
    if unknown:
        raise AblationError(f"vlm_set entry {t!r}: unknown key {unknown[0]!r}")
    vlm = str(t.get("vlm", ""))
    model = t.get("model")
    if vlm == "openai":
        if not model:
            raise AblationError(f"vlm_set entry {t!r}: openai needs a model")
        label = t.get("label") or f"openai:{model}"
    else:
        (b,) = parse_vlm_set(vlm)
        if model:
            raise AblationError(f"vlm_set entry {t!r}: a simulated VLM takes no model")
        label = t.get("label") or b.label
    return Backend(str(label), vlm, model, t.get("price_model"), t.get("base_url"))


def vlm_row(backend: Backend, model_name: str, records: list[dict], task: str, prices,
            seed: int = 0, config: str | None = None) -> dict:
    """One Table 7 row: metric and SPL with CIs, price, tokens and cost of paid requests, of
    ``records`` (one configuration's, named ``config``: ACE or a control) on ``task``."""
    from acejax.run.accounting import record_sources, record_tokens
    m1, m2 = TASK_METRICS[task]
    recs = [r for r in records if r["task"] == task]
    row = {"vlm": backend.label, "config": config, "model": model_name,
           "priced_as": backend.price_model or model_name, "task": task, "units": 0}
    for key, m in (("metric", m1), ("spl", m2)):
        vals = list(unit_values(recs, task, m).values())
        mean, lo, hi = bootstrap_ci(vals, seed=seed)
        row["units"] = len(vals)
        row[key], row[key + "_ci"] = round(100 * mean, 2), [round(100 * lo, 2), round(100 * hi, 2)]
    row["metric_name"] = LABELS[m1]
    tin = sum(record_tokens(r)[0] for r in recs)
    tout = sum(record_tokens(r)[1] for r in recs)
    src = [record_sources(r) for r in recs]
    row["requests"] = int(sum(s["requests"] for s in src if s))
    row["sent"] = int(sum(s["sent"] for s in src if s))
    row["tokens_in"], row["tokens_out"] = int(tin), int(tout)
    price = prices.get(row["priced_as"])
    row["price_in_per_m"] = None if price is None else price.input_per_m
    row["price_out_per_m"] = None if price is None else price.output_per_m
    row["cost_usd"] = None if price is None else round(price.cost(tin, tout), 6)
    return row


def vlm_markdown(rows: list[dict]) -> str:
    head = ["Task", "VLM", "Method", "priced as", "Cost ($/M in / out)", "metric ↑ [95% CI]",
            "SPL ↑ [95% CI]", "n", "requests (paid)", "tokens in / out", "cost spent ($)"]
    lines = ["**Table 7**: replacement of VLMs (one run per backend, its own fresh cache).", "",
             "| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for r in rows:
        price = ("unpriced" if r["price_in_per_m"] is None
                 else f"${r['price_in_per_m']:.2f} / ${r['price_out_per_m']:.2f}")
        cost = "--" if r["cost_usd"] is None else f"{r['cost_usd']:.4f}"
        lines.append("| " + " | ".join([
            r["task"], r["vlm"], r.get("config") or "--", r["priced_as"], price,
            f"{r['metric_name']} {r['metric']:.1f} [{r['metric_ci'][0]:.1f}, {r['metric_ci'][1]:.1f}]",
            f"{r['spl']:.1f} [{r['spl_ci'][0]:.1f}, {r['spl_ci'][1]:.1f}]", str(r["units"]),
            f"{r['requests']} ({r['sent']})", f"{r['tokens_in']} / {r['tokens_out']}", cost]) + " |")
    return "\n".join(lines) + "\n"


def vlm_paper_markdown(rows: list[dict]) -> str:
    """ACE's Table 7 rows beside the paper's for the model each is priced as (empty when no
    row is priced as a model the paper reports on its task)."""
    from acejax.eval.paper_values import VLM_REPLACEMENT
    lines = []
    for r in rows:
        paper = VLM_REPLACEMENT.get((r["task"], r["priced_as"]))
        if r.get("config") not in (None, "ace") or paper is None:
            continue
        lines.append(f"| {r['task']} | {r['vlm']} | {r['priced_as']} | {paper[0]:.1f} | "
                     f"{r['metric']:.1f} [{r['metric_ci'][0]:.1f}, {r['metric_ci'][1]:.1f}] | "
                     f"{paper[1]:.1f} | {r['spl']:.1f} [{r['spl_ci'][0]:.1f}, "
                     f"{r['spl_ci'][1]:.1f}] | {r['units']} |")
    if not lines:
        return ""
    head = ("**Table 7: ACE's rows beside the paper's `tab:vlm_replacement`** (each simulated "
            "preset beside the model it is priced as; the paper's VLMs on HM3D). LLM-Match or "
            "SR, percent; ours with its 95% bootstrap CI.")
    return "\n".join([head, "", "| Task | VLM | paper's model | Paper | Ours [95% CI] | "
                       "Paper SPL | Our SPL [95% CI] | n |", "|" + " --- |" * 8] + lines) + "\n"


def vlm_csv(rows: list[dict]) -> str:
    buf = io.StringIO()
    cols = ["task", "vlm", "config", "model", "priced_as", "price_in_per_m", "price_out_per_m",
            "metric_name", "metric", "metric_lo", "metric_hi", "spl", "spl_lo", "spl_hi", "units",
            "requests", "sent", "tokens_in", "tokens_out", "cost_usd"]
    w = csv.writer(buf)
    w.writerow(cols)
    for r in rows:
        flat = {"config": None, **r, "metric_lo": r["metric_ci"][0], "metric_hi": r["metric_ci"][1],
                "spl_lo": r["spl_ci"][0], "spl_hi": r["spl_ci"][1]}
        w.writerow(["" if flat[c] is None else flat[c] for c in cols])
    return buf.getvalue()
