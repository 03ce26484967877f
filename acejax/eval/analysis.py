"""Behaviour analyses of paper §VI from recorded decisions and episodes (host-side numpy/scipy).

Inputs are the records of ``episodes.jsonl``. A *unit* is what one decision sequence belongs
to: an EQA question, or one subtask of a navigation episode (R_t and H_t are reset between
subtasks). Statistics are episode-level: bootstrap intervals resample whole episodes.

- Steps to commit and answer scores (Fig. 4): per EQA episode its steps to the final answer and
  its judge score σ ∈ 1..5; means, and the step distribution per score group.
- Evidence funnels (§VI-A.2, Fig. 6b): EVP recall attempts → positive proposals → navigation
  cues → close-range verified → terminal → successful (goal tasks); screens → proposed regions
  → Crop⁺ checks → passed → commits (EQA).
- EVP recovery (§VI-A.2, Fig. 6a): the goal subtasks in which the configuration without
  EVPLV ("no-dp") came within ``near_m`` (1.0 m, the success distance) of a goal view point
  yet confirmed no object, i.e. passed near the target without object evidence; its SR and SPL
  there, and full ACE's on the same subtasks with how many of them ended on a terminal EVP
  (needs the per-subtask ``closest_m`` that records carry since it was added).
- Weak-RTC commitment rate (§VI-B, Fig. 8a-b): among frontier decisions whose chosen frontier
  has r < ``r_max`` (0.5), the share after which the (sub)task commits within K decision steps.
- Exhausted-region reselection rate (Fig. 8c-d): a frontier visit is low-yield when the
  observation right after it produced no candidate evidence; a later selection is a
  reselection when it ends within ``radius`` of a low-yield visit's end, comes ≥ K frontier
  decisions later and after ≥ ``travel`` of frontier moves in between. Rate = reselections /
  all frontier selections. Distances are in map units of ``unit_m`` metres (default one map
  voxel, 0.1 m: "8 map units" = 0.8 m).
- Rolling progress ratio PR(K), Eq. 32 (Fig. 8e-f): the mean over an episode's windows of K
  consecutive frontier moves of Δ(W) / (L(W) + ε) (Eq. 28), then over matched episodes; paired
  Wilcoxon signed-rank test (zero differences dropped) and matched-pairs rank-biserial
  correlation r = (W⁺ − W⁻) / (W⁺ + W⁻).

Recorded fields used: ``decisions[i]`` {step, subtask, pos, chosen, frontiers, r, end_pos,
evidence}; per unit ``steps``, ``stop`` and ``funnel`` (see acejax.run.driver). Records written
before the driver kept ``end_pos``/``evidence``/``stop`` lack them; then p_e is the next decision's
position when it follows at the next step (else the move is unknown), "low-yield" is the proxy
"the next step was another frontier decision", and a unit committed when it ended before the
budget without a frontier move at its last step. Results say which source they used.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from acejax.policy.progress import PROGRESS_EPS

K_RANGE = tuple(range(1, 11))
WEAK_R = 0.5
RESELECT_UNITS = 8.0  # "within 8 map units", "at least 8 map units of intervening travel"


class AnalysisError(ValueError):
    """Records that cannot be analysed (missing fields, nothing to compare)."""


# ---------------------------------------------------------------------------- units


@dataclass
class Move:
    """One frontier decision: start p_s, end p_e (None: unknown), Eq. 17 feedback."""

    index: int  # position among the unit's frontier decisions
    step: int
    start: np.ndarray
    end: np.ndarray | None
    evidence: bool | None
    r: float  # reactive task-cue score of the chosen frontier


@dataclass
class Unit:
    """A question or a navigation subtask and its frontier decisions."""

    episode: str
    subtask: int
    task: str
    steps: int
    stop: str | None  # "commit" | "budget" | "no_frontier" (None: not recorded)
    decisions: list
    score: int | None = None  # EQA judge score
    success: bool | None = None  # navigation success
    funnel: dict | None = None
    moves: list = field(default_factory=list)
    instrumented: bool = False


def chosen_r(d: dict) -> float:
    """r of the chosen frontier of decision record ``d``."""
    try:
        return float(d["r"][d["frontiers"].index(d["chosen"])])
    except (ValueError, KeyError, IndexError):
        raise AnalysisError(f"decision at step {d.get('step')}: chosen frontier {d.get('chosen')} "
                            "is not among its valid frontiers") from None


def _moves(decisions: list[dict]) -> tuple[list[Move], bool]:
    out, instrumented = [], all("end_pos" in d for d in decisions) and bool(decisions)
    for i, d in enumerate(decisions):
        nxt = decisions[i + 1] if i + 1 < len(decisions) else None
        follows = nxt is not None and nxt["step"] == d["step"] + 1
        if "end_pos" in d:
            end = np.asarray(d["end_pos"], float)
        elif follows:
            end = np.asarray(nxt["pos"], float)  # H_t closes the move at the next step's pose
        else:
            end = None
        if "evidence" in d:
            ev = d["evidence"]
        else:  # proxy: the agent kept exploring at the very next step
            ev = False if follows else None
        out.append(Move(i, int(d["step"]), np.asarray(d["pos"], float), end,
                        None if ev is None else bool(ev), chosen_r(d)))
    return out, instrumented


def units_of(record: dict) -> list[Unit]:
    """The units of one record (one for EQA, one per subtask for navigation)."""
    dec = record.get("decisions") or []
    if record["task"] == "eqa":
        u = Unit(record["episode_id"], 0, "eqa", int(record["steps"]), record.get("stop"), dec,
                 score=int(record["llm_score"]), funnel=record.get("funnel"))
        u.moves, u.instrumented = _moves(dec)
        return [u]
    out = []
    for k, s in enumerate(record.get("subtasks") or []):
        ds = [d for d in dec if d.get("subtask", 0) == k]
        u = Unit(record["episode_id"], k, record["task"], int(s["steps"]), s.get("stop"), ds,
                 success=bool(s["success"]), funnel=s.get("funnel"))
        u.moves, u.instrumented = _moves(ds)
        out.append(u)
    return out


def _budget(budget, task: str):
    return budget.get(task) if isinstance(budget, dict) else budget


def stop_reason(u: Unit, budget) -> str:
    """The recorded stop, else inferred: a frontier move at the last step means the budget
    ended the unit; otherwise it committed if it ended before ``budget`` (an ending at the
    budget without a move is counted as the budget, conservatively)."""
    if u.stop is not None:
        return u.stop
    if any(d["step"] == u.steps - 1 for d in u.decisions):
        return "budget"
    budget = _budget(budget, u.task)
    if budget is None or u.steps < budget:
        return "commit"
    return "budget"


def commit_step(u: Unit, budget) -> int | None:
    """Decision step t at which the unit committed (its stop step), None if it did not.
    budget: steps per unit, or {task: steps}, or None (unknown)."""
    return u.steps - 1 if stop_reason(u, budget) == "commit" else None


# ---------------------------------------------------------------------------- bootstrap


def ratio_ci(num: np.ndarray, den: np.ndarray, n_boot: int = 2000, level: float = 0.95,
             seed: int = 0) -> tuple[float, float, float]:
    """Σnum / Σden with a percentile bootstrap CI resampling rows (episodes).
    num, den [E] or [E, K] (then each column separately, returning arrays)."""
    num, den = np.asarray(num, float), np.asarray(den, float)
    if num.shape[0] == 0 or den.sum() == 0:
        nan = np.full(num.shape[1:], np.nan) if num.ndim > 1 else float("nan")
        return nan, nan, nan
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, num.shape[0], size=(n_boot, num.shape[0]))
    with np.errstate(invalid="ignore", divide="ignore"):
        boots = num[idx].sum(axis=1) / den[idx].sum(axis=1)
        point = num.sum(axis=0) / den.sum(axis=0)
    lo, hi = np.nanquantile(boots, [(1 - level) / 2, 1 - (1 - level) / 2], axis=0)
    if num.ndim == 1:
        return float(point), float(lo), float(hi)
    return point, lo, hi


def mean_ci(values, n_boot: int = 2000, level: float = 0.95, seed: int = 0):
    """Mean and percentile bootstrap CI (rows resampled); values [E] or [E, K]."""
    v = np.asarray(values, float)
    return ratio_ci(v, np.ones_like(v), n_boot, level, seed)


# ---------------------------------------------------------------------------- grouping


def episodes(records: list[dict]) -> dict[str, list[Unit]]:
    """episode id -> its units, for one configuration's records."""
    out = {}
    for r in records:
        if r["episode_id"] in out:
            raise AnalysisError(f"episode {r['episode_id']} appears twice in one configuration")
        out[r["episode_id"]] = units_of(r)
    return out


def group_by_config(records: list[dict], prefix: str = "") -> dict[str, list[dict]]:
    g = defaultdict(list)
    for r in records:
        g[prefix + r["config"]].append(r)
    return dict(g)


# ---------------------------------------------------------------------------- Fig. 4


def steps_scores(records: list[dict]) -> dict:
    """EQA steps to the final answer and judge scores: means and per-score-group statistics."""
    eqa = [r for r in records if r["task"] == "eqa"]
    steps = np.array([r["steps"] for r in eqa], float)
    scores = np.array([r["llm_score"] for r in eqa], int)
    groups = {}
    for s in range(1, 6):
        v = steps[scores == s]
        groups[s] = {"n": int(v.size)}
        if v.size:
            q1, med, q3 = np.percentile(v, [25, 50, 75])
            groups[s].update(mean=float(v.mean()), median=float(med), q1=float(q1), q3=float(q3))
    return {"n": int(len(eqa)), "mean_steps": float(steps.mean()) if eqa else None,
            "mean_score": float(scores.mean()) if eqa else None,
            "steps": steps.tolist(), "scores": scores.tolist(), "by_score": groups}


# ---------------------------------------------------------------------------- funnels


GOAL_STAGES = (("recall attempts", "recall"), ("positive proposals", "positive"),
               ("navigation cues", "cues"), ("close-range verified", "verified"),
               ("terminal", "terminal"))
ANSWER_STAGES = (("region screens", "screens"), ("proposed regions", "cells"),
                 ("Crop+ checks", "crop_checks"), ("passed", "crops_passed"))


def evp_funnel(records: list[dict]) -> dict:
    """The EVP funnel of goal tasks (counts summed over subtasks) and, for EQA, the region
    funnel. With plain records only what the per-episode request counts show is filled in."""
    goal = [r for r in records if r["task"] != "eqa"]
    eqa = [r for r in records if r["task"] == "eqa"]
    out = {}
    if goal:
        subs = [s for r in goal for s in r.get("subtasks") or []]
        if subs and all("funnel" in s for s in subs):
            st = {name: int(sum(s["funnel"].get(k, 0) for s in subs)) for name, k in GOAL_STAGES}
            st["successful"] = int(sum(bool(s["funnel"].get("terminal")) and bool(s["success"])
                                       for s in subs))
            obj = {k: int(sum(s["funnel"].get(k, 0) for s in subs))
                   for k in ("object_select", "object_chosen", "object_verify",
                             "object_confirmed", "object_terminal")}
            out["goal"] = {"source": "recorded", "stages": st, "object": obj,
                           "subtasks": len(subs)}
        else:
            vlm = lambda k: int(sum(r["vlm"].get(k, 0) for r in goal))
            st = {name: None for name, _ in GOAL_STAGES}
            st["recall attempts"] = vlm("visual_point") + vlm("bbox_localize")
            st["close-range checks"] = vlm("point_verify")
            st["successful"] = None
            out["goal"] = {"source": "request counts", "stages": st, "subtasks": len(subs)}
    if eqa:
        if all("funnel" in r for r in eqa):
            st = {name: int(sum(r["funnel"].get(k, 0) for r in eqa)) for name, k in ANSWER_STAGES}
            st["commits"] = int(sum(r.get("stop") == "commit" for r in eqa))
            out["answer"] = {"source": "recorded", "stages": st, "questions": len(eqa)}
        else:
            vlm = lambda k: int(sum(r["vlm"].get(k, 0) for r in eqa))
            st = {"region screens": vlm("region_screen"), "proposed regions": None,
                  "Crop+ checks": vlm("crop_verify"), "passed": None, "commits": None}
            out["answer"] = {"source": "request counts", "stages": st, "questions": len(eqa)}
    return out


# ---------------------------------------------------------------------------- EVP recovery

NEAR_M = 1.0  # "passes near the target": within the paper's success distance of a view point


def _goal_subtasks(records: list[dict]) -> dict:
    """{(episode, k): subtask record} of the goal tasks of ``records``."""
    return {(r["episode_id"], k): s for r in records if r["task"] != "eqa"
            for k, s in enumerate(r.get("subtasks") or [])}


def evp_recovery(without: list[dict], ace: list[dict], near_m: float = NEAR_M) -> dict:
    """§VI-A.2: subtasks where ``without`` (the w/o EVPLV records) came within ``near_m`` of a
    goal view point and confirmed no object; SR/SPL of both configurations on them (percent)
    and ACE's terminal EVPs there. ``{"recorded": False}`` for records without ``closest_m``."""
    a, b = _goal_subtasks(without), _goal_subtasks(ace)
    if not a or not all("closest_m" in s and "funnel" in s for s in list(a.values()) +
                        list(b.values())):
        return {"recorded": False}
    sel = [k for k, s in a.items() if k in b and s["closest_m"] <= near_m
           and not s["funnel"].get("object_confirmed", 0)]

    def rates(subs: list[dict]) -> dict:
        n = len(subs)
        return {"successes": int(sum(bool(s["success"]) for s in subs)),
                "sr": round(100 * float(np.mean([bool(s["success"]) for s in subs])), 1) if n
                else None,
                "spl": round(100 * float(np.mean([s["spl"] for s in subs])), 1) if n else None}

    terminal = [b[k] for k in sel if b[k]["funnel"].get("terminal", 0)]
    return {"recorded": True, "near_m": near_m, "subtasks": len(sel),
            "compared": len([k for k in a if k in b]),
            "without": rates([a[k] for k in sel]),
            "ace": {**rates([b[k] for k in sel]), "terminal_evp": len(terminal),
                    "terminal_evp_successes": int(sum(bool(s["success"]) for s in terminal))}}


# ---------------------------------------------------------------------------- weak RTC


def weak_rtc_counts(eps: dict[str, list[Unit]], ks=K_RANGE, r_max: float = WEAK_R,
                    budget=None) -> tuple[np.ndarray, np.ndarray]:
    """Per episode and K: (commitments within K of a weak-RTC decision, weak-RTC decisions).
    Returns two [E, len(ks)] arrays (rows in ``eps`` order)."""
    ks = np.asarray(ks)
    num = np.zeros((len(eps), len(ks)))
    den = np.zeros((len(eps), len(ks)))
    for e, units in enumerate(eps.values()):
        for u in units:
            tc = commit_step(u, budget)
            for m in u.moves:
                if not m.r < r_max:
                    continue
                den[e] += 1
                if tc is not None and tc > m.step:
                    num[e] += (tc - m.step) <= ks
    return num, den


# ---------------------------------------------------------------------------- reselection


def reselections(u: Unit, k: int, radius_m: float, travel_m: float) -> int:
    """Frontier selections of ``u`` that are exhausted-region reselections at gap ``k``."""
    moves = u.moves
    seg = np.array([np.linalg.norm(m.end - m.start) if m.end is not None else 0.0
                    for m in moves])
    cum = np.concatenate([[0.0], np.cumsum(seg)])  # cum[j+1] - cum[i+1]: moves i+1..j
    count = 0
    for j, mj in enumerate(moves):
        if mj.end is None:
            continue
        for i in range(0, j - k + 1):
            mi = moves[i]
            if mi.end is None or mi.evidence is not False:
                continue
            if (np.linalg.norm(mj.end - mi.end) <= radius_m
                    and cum[j + 1] - cum[i + 1] >= travel_m - 1e-9):
                count += 1
                break
    return count


def reselection_counts(eps: dict[str, list[Unit]], ks=K_RANGE,
                       radius_m: float = RESELECT_UNITS * 0.1,
                       travel_m: float = RESELECT_UNITS * 0.1) -> tuple[np.ndarray, np.ndarray]:
    """Per episode and K: (reselections, frontier selections); two [E, len(ks)] arrays."""
    num = np.zeros((len(eps), len(ks)))
    den = np.zeros((len(eps), len(ks)))
    for e, units in enumerate(eps.values()):
        for u in units:
            den[e] += len(u.moves)
            for c, k in enumerate(ks):
                num[e, c] += reselections(u, int(k), radius_m, travel_m)
    return num, den


# ---------------------------------------------------------------------------- PR(K), Eq. 32


def window_ratios(moves: list[Move], k: int) -> list[float]:
    """Δ(W) / (L(W) + ε) (Eq. 28) of every window of ``k`` consecutive frontier moves whose
    end points are all known."""
    out = []
    for a in range(0, len(moves) - k + 1):
        w = moves[a:a + k]
        if any(m.end is None for m in w):
            continue
        length = sum(float(np.linalg.norm(m.end - m.start)) for m in w)
        disp = float(np.linalg.norm(w[-1].end - w[0].start))
        out.append(disp / (length + PROGRESS_EPS))
    return out


def episode_pr(units: list[Unit], k: int) -> float | None:
    """An episode's PR: the mean of its window ratios (windows never span subtasks)."""
    ratios = [x for u in units for x in window_ratios(u.moves, k)]
    return float(np.mean(ratios)) if ratios else None


def paired_test(a, b) -> dict:
    """Two-sided paired Wilcoxon signed-rank test of a − b (zero differences dropped) and the
    matched-pairs rank-biserial correlation r = (W⁺ − W⁻) / (W⁺ + W⁻)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = a - b
    nz = d[d != 0]
    out = {"n": int(d.size), "higher": int((d > 0).sum()), "lower": int((d < 0).sum()),
           "same": int((d == 0).sum()), "mean_a": float(a.mean()) if d.size else None,
           "mean_b": float(b.mean()) if d.size else None,
           "mean_diff": float(d.mean()) if d.size else None}
    if nz.size == 0:
        out.update(W=None, p=None, r_rb=None, w_plus=0.0, w_minus=0.0)
        return out
    ranks = stats.rankdata(np.abs(nz))
    wp, wm = float(ranks[nz > 0].sum()), float(ranks[nz < 0].sum())
    res = stats.wilcoxon(a, b, zero_method="wilcox", alternative="two-sided")
    out.update(W=float(res.statistic), p=float(res.pvalue), w_plus=wp, w_minus=wm,
               r_rb=(wp - wm) / (wp + wm))
    return out


def progress_ratio(eps_a: dict[str, list[Unit]], eps_b: dict[str, list[Unit]], ks=K_RANGE,
                   k_test: int = 4, seed: int = 0) -> dict:
    """PR(K) of two runs over matched episodes (both have ≥ 1 valid K-move window), with
    episode-level bootstrap bands (the same resampled episodes for both) and the paired test at
    ``k_test``."""
    per_k = []
    for k in ks:
        common = [e for e in eps_a if e in eps_b]
        pa = {e: episode_pr(eps_a[e], k) for e in common}
        pb = {e: episode_pr(eps_b[e], k) for e in common}
        matched = [e for e in common if pa[e] is not None and pb[e] is not None]
        va = np.array([pa[e] for e in matched])
        vb = np.array([pb[e] for e in matched])
        row = {"k": int(k), "episodes": matched, "a": va.tolist(), "b": vb.tolist(),
               "n": len(matched)}
        for name, v in (("a", va), ("b", vb), ("diff", va - vb)):
            m, lo, hi = mean_ci(v, seed=seed) if v.size else (math.nan,) * 3
            row[name + "_mean"], row[name + "_ci"] = m, [lo, hi]
        per_k.append(row)
    at = next((r for r in per_k if r["k"] == k_test), None)
    test = paired_test(at["a"], at["b"]) if at and at["n"] else None
    return {"per_k": per_k, "k_test": k_test, "test": test}


# ---------------------------------------------------------------------------- one group


@dataclass
class AnalysisParams:
    ks: tuple = K_RANGE
    r_max: float = WEAK_R
    unit_m: float = 0.1  # metres per map unit (one voxel of the map)
    radius_units: float = RESELECT_UNITS
    travel_units: float = RESELECT_UNITS
    k_weak: int = 5  # the paper's defaults for single-number summaries
    k_reselect: int = 2
    k_pr: int = 4
    seed: int = 0


def _finite(v) -> float:
    return float(v) if v is not None and np.isfinite(float(v)) and float(v) > -1e30 else -np.inf


def mechanism_counts(records: list[dict], w_prog: float = 0.30) -> dict:
    """How often VFR and HLP changed a frontier decision, from the recorded decisions (issue
    13's counters): ``vfr_rejected_argmax``: decisions whose argmax of U_base - P_hist over
    the valid frontiers, rejection ignored, was rejected by Eq. 24 (VFR moved the choice);
    ``hlp_changed``: decisions whose argmax of U_base over the frontiers not rejected differs
    from the chosen one, argmax of U = U_base - P_hist (Eq. 31: the penalty moved it), counted
    only where the penalty was in force (``prog_active``): elsewhere a choice off that argmax is
    not HLP's (Baseline-1's VLM picks its frontier itself).
    ``w_prog``: the penalty weight (the paper's 0.30), which records do not carry."""
    n = vfr = hlp = active = 0
    for r in records:
        for d in r.get("decisions", []):
            if "u_base" not in d or not d.get("frontiers"):
                continue
            ub = np.array([_finite(x) for x in d["u_base"]])
            rej = np.asarray(d.get("rejected", [False] * len(ub)), bool)
            pen = w_prog * np.asarray(d.get("p_prog", [0.0] * len(ub)), np.float64) \
                if d.get("prog_active") else np.zeros(len(ub))
            pos = d["frontiers"].index(d["chosen"]) if d["chosen"] in d["frontiers"] else None
            if pos is None:
                continue
            n += 1
            active += bool(d.get("prog_active"))
            vfr += bool(rej[int(np.argmax(ub - pen))])
            if d.get("prog_active") and not rej.all():
                hlp += int(np.argmax(np.where(rej, -np.inf, ub))) != pos
    return {"decisions": n, "vfr_rejected_argmax": vfr, "hlp_changed": hlp,
            "hlp_active": active}


def rate_curve(num: np.ndarray, den: np.ndarray, ks, seed: int = 0) -> dict:
    rate, lo, hi = ratio_ci(num, den, seed=seed)
    f = lambda x: [None if not np.isfinite(v) else float(v) for v in np.atleast_1d(x)]
    return {"k": [int(k) for k in ks], "rate": f(rate), "lo": f(lo), "hi": f(hi),
            "events": int(den[:, 0].sum()) if den.size else 0,
            "hits": [int(x) for x in num.sum(axis=0)] if num.size else []}


def analyze_group(records: list[dict], p: AnalysisParams, budget: dict | None = None) -> dict:
    """Every single-run analysis of one configuration's records. budget: {task: decision steps
    per unit}; a task missing from it takes its longest unit as the budget."""
    eps = episodes(records)
    units = [u for us in eps.values() for u in us]
    budget = dict(budget or {})
    for u in units:
        if budget.get(u.task) is None:
            budget[u.task] = max(v.steps for v in units if v.task == u.task)
    stops = defaultdict(int)
    for u in units:
        stops[stop_reason(u, budget)] += 1
    wn, wd = weak_rtc_counts(eps, p.ks, p.r_max, budget)
    rn, rd = reselection_counts(eps, p.ks, p.radius_units * p.unit_m, p.travel_units * p.unit_m)
    instrumented = bool(units) and all(u.stop is not None for u in units)
    return {
        "episodes": len(eps), "units": len(units), "budget": budget,
        "sources": {"stop": "recorded" if instrumented else "inferred",
                    "moves": "recorded" if all(u.instrumented or not u.moves for u in units)
                    else "inferred (next decision / proxy evidence)"},
        "stops": dict(stops),
        "frontier_decisions": int(sum(len(u.moves) for u in units)),
        "mechanisms": mechanism_counts(records),
        "steps_scores": steps_scores(records),
        "funnel": evp_funnel(records),
        "weak_rtc": rate_curve(wn, wd, p.ks, p.seed),
        "reselection": rate_curve(rn, rd, p.ks, p.seed),
        "pr": {int(k): _mean_pr(eps, k, p.seed) for k in p.ks},
    }


def _mean_pr(eps, k, seed):
    v = [x for x in (episode_pr(us, k) for us in eps.values()) if x is not None]
    if not v:
        return {"n": 0, "mean": None, "ci": [None, None]}
    m, lo, hi = mean_ci(v, seed=seed)
    return {"n": len(v), "mean": m, "ci": [lo, hi]}


# paper §VI: which ablation each analysis compares full ACE with
PAPER_PAIRS = {"dp": ("ace", "no-dp"), "ahs": ("ace", "no-ahs"), "vfr": ("ace", "no-vfr"),
               "hlp": ("ace", "no-hlp")}


def compare(a: list[dict], b: list[dict], p: AnalysisParams) -> dict:
    """PR(K) over matched episodes of two configurations (Eq. 32 and the paired test)."""
    return progress_ratio(episodes(a), episodes(b), p.ks, p.k_pr, p.seed)
