"""Summaries of a run: one row per (configuration, task) with every metric and its 95%
confidence interval (``acejax.eval.intervals``: Wilson for SR, BCa bootstrap for the others),
the share of VLM answers that were fallbacks, as JSON and a markdown table (percentages, as
the paper). A configuration whose fallback share passed the threshold is marked invalid."""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from acejax.eval.intervals import MIN_N, mean_ci, proportion_ci

TASK_METRICS = {"eqa": ("llm_match", "llm_match_spl"), "ovon": ("sr", "spl"),
                "goat": ("sr", "spl")}
LABELS = {"llm_match": "LLM-Match", "llm_match_spl": "LLM-Match SPL", "sr": "SR", "spl": "SPL",
          "sr_official": "SR (official)", "spl_official": "SPL (official)"}
# Navigation by the benchmark's own success rule (acejax.eval.metrics.OFFICIAL_RULES), beside
# the paper's; left out for records written before it existed.
OFFICIAL_METRICS = {"ovon": ("sr_official", "spl_official"),
                    "goat": ("sr_official", "spl_official")}
_SUBTASK_KEY = {"sr": "success", "spl": "spl", "sr_official": "success_official",
                "spl_official": "spl_official"}
# Entries of a record's "vlm" counts that are not requests answered.
_NOT_REQUESTS = ("fallbacks", "request_errors")


def _values(records: list[dict], task: str, metric: str) -> np.ndarray:
    if task == "goat":  # GOAT scores subtasks (each starts where the last stopped)
        key = _SUBTASK_KEY[metric]
        return np.array([float(s[key]) for r in records for s in r["subtasks"]])
    return np.array([float(r[metric]) for r in records])


def in_episode_order(records: list[dict]) -> list[dict]:
    """``records`` sorted by episode id (stable): the bootstrap resamples by position, so a
    fixed order makes a summary independent of the order episodes finished in (batch size,
    shards of a distributed run)."""
    return sorted(records, key=lambda r: str(r.get("episode_id", "")))


def interval(values: np.ndarray, metric: str, seed: int = 0):
    """(mean, lo, hi) of one metric's per-unit values: SR is a proportion (Wilson), the rest
    means of continuous values (BCa)."""
    if metric in ("sr", "sr_official"):
        v = np.asarray(values, np.float64)
        return proportion_ci(int(np.sum(v > 0.5)), len(v))
    return mean_ci(values, seed=seed)


def summarize(records: list[dict], seed: int = 0) -> list[dict]:
    """Rows {config, task, episodes, units, <metric>: mean %, <metric>_ci: [lo %, hi %],
    mean_steps, vlm_requests, vlm_fallbacks, fallback_rate (share of answers)}."""
    groups = defaultdict(list)
    for r in records:
        groups[(r["config_index"], r["config"], r["task"])].append(r)
    rows = []
    for (ci, name, task), recs in sorted(groups.items()):
        recs = in_episode_order(recs)
        row = {"config": name, "config_index": ci, "task": task, "episodes": len(recs)}
        official = tuple(m for m in OFFICIAL_METRICS.get(task, ()) if all(
            all(_SUBTASK_KEY[m] in s for s in r["subtasks"]) if task == "goat" else m in r
            for r in recs))
        for m in TASK_METRICS[task] + official:
            vals = _values(recs, task, m)
            mean, lo, hi = interval(vals, m, seed=seed)
            row[m] = round(100 * mean, 2)
            row[m + "_ci"] = [round(100 * lo, 2), round(100 * hi, 2)]
            row["units"] = int(len(vals))
        row["ci"] = "wilson (SR), BCa bootstrap (others)" if row["units"] >= MIN_N else \
            f"fewer than {MIN_N} units: intervals not meaningful"
        if task == "goat":
            row["subtasks"] = sum(len(r["subtasks"]) for r in recs)
        row["mean_steps"] = round(float(np.mean([r["steps"] for r in recs])), 2)
        # (Sub)tasks ended by the step budget, not by the agent: never a success.
        stops = [s.get("stop") for r in recs for s in (r["subtasks"] if "subtasks" in r else [r])]
        row["budget_stops"] = sum(st == "budget" for st in stops)
        row.update(fallback_counts(recs))
        rows.append(row)
    return rows


def fallback_counts(records: list[dict]) -> dict:
    """{vlm_requests, vlm_fallbacks, fallback_rate (share of answers)} over ``records``."""
    vlm = defaultdict(int)
    for r in records:
        for k, v in r.get("vlm", {}).items():
            vlm[k] += v
    n = int(sum(v for k, v in vlm.items() if k not in _NOT_REQUESTS))
    fb = int(vlm.get("fallbacks", 0))
    return {"vlm_requests": n, "vlm_fallbacks": fb,
            "fallback_rate": round(fb / n, 4) if n else 0.0}


def invalid_rows(rows: list[dict], max_fallback_rate: float) -> list[str]:
    """Why rows are invalid: their share of fallback answers passed ``max_fallback_rate``."""
    return [f"{r['config']}/{r['task']}: {r['vlm_fallbacks']} of {r['vlm_requests']} VLM answers "
            f"were fallbacks ({100 * r['fallback_rate']:.1f}%)"
            for r in rows if r.get("fallback_rate", 0.0) > max_fallback_rate]


def markdown(rows: list[dict], max_fallback_rate: float | None = None) -> str:
    """A markdown table: metrics as mean [95% CI] in percent (no interval below MIN_N units),
    VLM requests and fallbacks (count and share); rows past ``max_fallback_rate`` are marked."""
    head = ("| config | task | n | metric 1 | metric 2 | official rule | budget stops | steps "
            "| VLM requests | fallbacks |")
    lines = [head, "|" + " --- |" * 10]
    few = bad = False
    for r in rows:
        small = r.get("units", MIN_N) < MIN_N
        few |= small

        def cell(m):
            lo, hi = r[m + "_ci"]
            return f"{LABELS[m]} {r[m]:.1f}" + (" [n<10]" if small else f" [{lo:.1f}, {hi:.1f}]")

        cells = [cell(m) for m in TASK_METRICS[r["task"]]]
        official = "; ".join(cell(m) for m in OFFICIAL_METRICS.get(r["task"], ()) if m in r)
        n = f"{r['episodes']}" + (f" ({r['subtasks']} subtasks)" if "subtasks" in r else "")
        rate = r.get("fallback_rate", 0.0)
        invalid = max_fallback_rate is not None and rate > max_fallback_rate
        bad |= invalid
        fb = f"{r['vlm_fallbacks']} ({100 * rate:.1f}%)" + (" INVALID" if invalid else "")
        lines.append(f"| {r['config']} | {r['task']} | {n} | {cells[0]} | {cells[1]} | "
                     f"{official or '—'} | {r.get('budget_stops', 0)} | "
                     f"{r['mean_steps']:.1f} | {r['vlm_requests']} | {fb} |")
    if few:
        lines.append(f"\n[n<10]: fewer than {MIN_N} episodes (subtasks for GOAT); no 95% "
                     "interval is shown.")
    if bad:
        lines.append(f"\nINVALID: more than {100 * max_fallback_rate:g}% of the VLM answers were "
                     "fallbacks; these numbers do not measure the method.")
    return "\n".join(lines) + "\n"
