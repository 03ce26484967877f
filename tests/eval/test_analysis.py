"""Behaviour analyses (paper §VI) on hand-made records with hand-computed answers."""

import math

import numpy as np
import pytest
from scipy import stats

from acejax.eval import analysis as an


def dec(step, pos, r, end=None, evidence=None, subtask=0):
    """A decision record choosing frontier 3 (of 2, 3) with task cue ``r``."""
    d = {"step": step, "subtask": subtask, "pos": list(pos), "chosen": 3, "frontiers": [2, 3],
         "r": [0.9, r]}
    if end is not None:
        d["end_pos"] = list(end)
    if evidence is not None:
        d["evidence"] = evidence
    return d


def eqa(eid, decisions, steps, stop=None, score=3, config="ace", **kw):
    r = {"episode_id": eid, "config": config, "task": "eqa", "steps": steps, "llm_score": score,
         "decisions": decisions, "vlm": {}}
    if stop is not None:
        r["stop"] = stop
    r.update(kw)
    return r


# ---------------------------------------------------------------------------- units


def test_chosen_r_reads_the_chosen_frontier():
    assert an.chosen_r(dec(0, (0, 0), 0.25)) == 0.25
    bad = dec(0, (0, 0), 0.25)
    bad["chosen"] = 7
    with pytest.raises(an.AnalysisError, match="chosen frontier 7"):
        an.chosen_r(bad)


def test_navigation_units_split_decisions_by_subtask():
    rec = {"episode_id": "g", "config": "ace", "task": "goat", "vlm": {},
           "decisions": [dec(0, (0, 0), 0.1), dec(0, (5, 5), 0.2, subtask=1),
                         dec(1, (6, 5), 0.3, subtask=1)],
           "subtasks": [{"steps": 2, "success": True, "stop": "commit"},
                        {"steps": 4, "success": False, "stop": "budget"}]}
    u0, u1 = an.units_of(rec)
    assert [len(u0.moves), len(u1.moves)] == [1, 2]
    assert u0.success and not u1.success and u1.stop == "budget"
    # plain record: the end of a move is the next decision's position when it follows at once
    assert np.allclose(u1.moves[0].end, (6, 5)) and u1.moves[1].end is None
    assert u1.moves[0].evidence is False and u1.moves[1].evidence is None  # proxy


def test_stop_inference_without_recorded_stops():
    committed = an.units_of(eqa("a", [dec(0, (0, 0), 0.1)], steps=5))[0]
    at_budget = an.units_of(eqa("b", [dec(0, (0, 0), 0.1)], steps=10))[0]
    moved_last = an.units_of(eqa("c", [dec(3, (0, 0), 0.1)], steps=4))[0]
    assert an.stop_reason(committed, 10) == "commit" and an.commit_step(committed, 10) == 4
    assert an.stop_reason(at_budget, {"eqa": 10}) == "budget"
    assert an.stop_reason(moved_last, 10) == "budget"  # a move at the last step: budget ended it
    recorded = an.units_of(eqa("d", [], steps=10, stop="commit"))[0]
    assert an.commit_step(recorded, 10) == 9


# ---------------------------------------------------------------------------- weak RTC


def test_weak_rtc_commitment_rate_against_hand_count():
    # episode a commits at step 6; weak decisions (r < 0.5) at steps 0, 2, 3 -> gaps 6, 4, 3
    a = eqa("a", [dec(0, (0, 0), 0.2), dec(1, (1, 0), 0.6), dec(2, (2, 0), 0.4),
                  dec(3, (3, 0), 0.1)], steps=7, stop="commit")
    # episode b never commits: two weak decisions that never succeed
    b = eqa("b", [dec(0, (0, 0), 0.3), dec(1, (0, 1), 0.3)], steps=10, stop="budget")
    eps = an.episodes([a, b])
    num, den = an.weak_rtc_counts(eps, ks=range(1, 11))
    assert den[:, 0].tolist() == [3, 2]
    rate = num.sum(0) / den.sum(0)
    expect = [0, 0, 1, 2, 2, 3, 3, 3, 3, 3]
    assert rate.tolist() == pytest.approx([e / 5 for e in expect])
    curve = an.rate_curve(num, den, list(range(1, 11)))
    assert curve["rate"][4] == pytest.approx(2 / 5) and curve["events"] == 5
    assert curve["lo"][4] <= 2 / 5 <= curve["hi"][4]
    # r exactly 0.5 is not weak
    c = eqa("c", [dec(0, (0, 0), 0.5)], steps=3, stop="commit")
    assert an.weak_rtc_counts(an.episodes([c]), ks=[5])[1].sum() == 0


# ---------------------------------------------------------------------------- reselection


def _reselect_unit():
    moves = [((0, 0), (1, 0), False),  # m0: low-yield visit ending at (1, 0)
             ((1, 0), (2, 0), True),
             ((2, 0), (3, 0), False),  # m2: low-yield at (3, 0)
             ((3, 0), (2, 0), True),
             ((2, 0), (1.05, 0), True),  # m4: back within 0.8 m of m0's end, 4 decisions later
             ((1.05, 0), (1.0, 0.5), True)]  # m5: again, 5 decisions later
    ds = [dec(i, s, 0.9, end=e, evidence=ev) for i, (s, e, ev) in enumerate(moves)]
    return eqa("r", ds, steps=6, stop="budget")


def test_reselection_counts_against_hand_count():
    eps = an.episodes([_reselect_unit()])
    num, den = an.reselection_counts(eps, ks=range(1, 8), radius_m=0.8, travel_m=0.8)
    assert den[0].tolist() == [6] * 7
    assert num[0].tolist() == [2, 2, 2, 2, 1, 0, 0]
    # a 1.0 m radius also catches m1 (ends 1.0 m from m0's end, 1.0 m travelled) and m3
    # (ends 1.0 m from m2's end)
    num, _ = an.reselection_counts(eps, ks=[1, 2], radius_m=1.0, travel_m=0.8)
    assert num[0].tolist() == [4, 3]  # at K = 2 m1 is too soon after m0; m3 still counts (m0)
    # a long travel requirement excludes every return (at most 4.45 m between)
    num, _ = an.reselection_counts(eps, ks=[1], radius_m=0.8, travel_m=5.0)
    assert num[0, 0] == 0


def test_reselection_needs_intervening_travel():
    ds = [dec(0, (0, 0), 0.9, end=(1, 0), evidence=False),
          dec(1, (1, 0), 0.9, end=(1.3, 0), evidence=True)]
    eps = an.episodes([eqa("t", ds, steps=2, stop="budget")])
    num, _ = an.reselection_counts(eps, ks=[1], radius_m=0.8, travel_m=0.8)
    assert num[0, 0] == 0  # 0.3 m after the visit: a local adjustment, not a return
    num, _ = an.reselection_counts(eps, ks=[1], radius_m=0.8, travel_m=0.2)
    assert num[0, 0] == 1


# ---------------------------------------------------------------------------- PR(K), Eq. 32


def _square_walk(eid, config="ace"):
    path = [(0, 0), (1, 0), (2, 0), (2, 1), (1, 1)]
    ds = [dec(i, path[i], 0.9, end=path[i + 1], evidence=True) for i in range(4)]
    return eqa(eid, ds, steps=4, stop="budget", config=config)


def test_window_ratios_and_episode_pr_by_hand():
    u = an.units_of(_square_walk("s"))[0]
    r2 = an.window_ratios(u.moves, 2)
    assert r2 == pytest.approx([1.0, math.sqrt(2) / 2, math.sqrt(2) / 2], rel=1e-5)
    assert an.episode_pr([u], 2) == pytest.approx((1 + math.sqrt(2)) / 3, rel=1e-5)
    assert an.episode_pr([u], 4) == pytest.approx(math.sqrt(2) / 4, rel=1e-5)
    assert an.episode_pr([u], 5) is None  # no window of 5 moves


def test_windows_skip_moves_with_unknown_ends():
    ds = [dec(0, (0, 0), 0.9), dec(1, (1, 0), 0.9), dec(5, (4, 0), 0.9), dec(6, (5, 0), 0.9)]
    u = an.units_of(eqa("p", ds, steps=7))[0]
    # ends known for steps 0 (-> 1) and 5 (-> 6); 1 and 6 have none (not followed at once)
    assert an.window_ratios(u.moves, 1) == pytest.approx([1.0, 1.0], rel=1e-5)
    assert an.window_ratios(u.moves, 2) == []


def test_progress_ratio_matches_episodes_across_runs():
    a = an.episodes([_square_walk("e1"), _square_walk("e2"), _square_walk("only-a")])
    straight = [dec(i, (i, 0), 0.9, end=(i + 1, 0), evidence=True) for i in range(4)]
    b = an.episodes([eqa("e1", straight, 4, "budget"), _square_walk("e2")])
    res = an.progress_ratio(a, b, ks=[2, 4], k_test=2)
    k2 = res["per_k"][0]
    assert k2["episodes"] == ["e1", "e2"]  # only episodes both runs have
    assert k2["a_mean"] == pytest.approx((1 + math.sqrt(2)) / 3, rel=1e-5)
    assert k2["b_mean"] == pytest.approx((1 + (1 + math.sqrt(2)) / 3) / 2, rel=1e-5)
    t = res["test"]
    assert (t["higher"], t["lower"], t["same"]) == (0, 1, 1)


def test_paired_test_matches_scipy_and_the_papers_statistics():
    # nine higher, two lower, five equal; the lower ones rank 6th and 7th by |difference|:
    # W = min(W+, W-) = 13, r_rb = (53 - 13) / 66 = 0.606, as reported in §VI-B.
    d = np.array([1, 2, 3, 4, 5, 8, 9, 10, 11, -6, -7, 0, 0, 0, 0, 0], float) / 100
    b = np.full(d.size, 0.7)
    t = an.paired_test(b + d, b)
    ref = stats.wilcoxon(b + d, b, zero_method="wilcox")
    assert t["W"] == pytest.approx(13.0) and t["W"] == pytest.approx(float(ref.statistic))
    assert t["p"] == pytest.approx(float(ref.pvalue)) and t["p"] == pytest.approx(0.075, abs=5e-4)
    assert t["r_rb"] == pytest.approx(40 / 66)
    assert (t["higher"], t["lower"], t["same"]) == (9, 2, 5)
    assert t["mean_diff"] == pytest.approx(d.mean())
    rng = np.random.default_rng(3)
    x, y = rng.normal(size=20), rng.normal(size=20)
    t = an.paired_test(x, y)
    assert t["p"] == pytest.approx(float(stats.wilcoxon(x, y).pvalue))
    ranks = stats.rankdata(np.abs(x - y))
    wp, wm = ranks[x > y].sum(), ranks[x < y].sum()
    assert t["r_rb"] == pytest.approx((wp - wm) / (wp + wm))
    assert an.paired_test([1, 2], [1, 2])["W"] is None  # all zero differences: no test


# ---------------------------------------------------------------------------- bootstrap


def test_ratio_ci_is_the_pooled_ratio_with_an_enclosing_interval():
    num, den = np.array([1, 0, 3, 2]), np.array([2, 1, 4, 2])
    rate, lo, hi = an.ratio_ci(num, den)
    assert rate == pytest.approx(6 / 9) and lo <= rate <= hi
    rate, lo, hi = an.ratio_ci(np.array([1, 1]), np.array([2, 2]))
    assert (rate, lo, hi) == (0.5, 0.5, 0.5)
    assert math.isnan(an.ratio_ci(np.zeros(0), np.zeros(0))[0])
    m, lo2, hi2 = an.mean_ci(np.array([[1.0, 2.0], [3.0, 4.0]]))
    assert m.tolist() == [2.0, 3.0] and (lo2 <= m).all() and (m <= hi2).all()


# ---------------------------------------------------------------------------- Fig. 4, funnels


def test_steps_scores_groups_by_answer_score():
    recs = [eqa("a", [], 4, score=5), eqa("b", [], 8, score=5), eqa("c", [], 10, score=1)]
    s = an.steps_scores(recs)
    assert s["mean_steps"] == pytest.approx(22 / 3) and s["mean_score"] == pytest.approx(11 / 3)
    assert s["by_score"][5] == {"n": 2, "mean": 6.0, "median": 6.0, "q1": 5.0, "q3": 7.0}
    assert s["by_score"][3] == {"n": 0}


def test_evp_funnel_counts_terminal_successes():
    def sub(success, **f):
        base = {k: 0 for k in ("recall", "positive", "cues", "verify", "verified", "terminal")}
        return {"steps": 3, "success": success, "stop": "commit", "funnel": {**base, **f}}
    rec = {"episode_id": "g", "config": "ace", "task": "goat", "decisions": [], "vlm": {},
           "subtasks": [sub(True, recall=8, positive=2, cues=2, verify=2, verified=1, terminal=1),
                        sub(False, recall=4, positive=1, cues=1, verify=1, verified=1, terminal=1),
                        sub(True, recall=4)]}
    f = an.evp_funnel([rec])["goal"]
    assert f["source"] == "recorded"
    assert f["stages"] == {"recall attempts": 16, "positive proposals": 3, "navigation cues": 3,
                           "close-range verified": 2, "terminal": 2, "successful": 1}
    plain = dict(rec, subtasks=[{"steps": 3, "success": True}],
                 vlm={"visual_point": 12, "point_verify": 2})
    f = an.evp_funnel([plain])["goal"]
    assert f["source"] == "request counts" and f["stages"]["recall attempts"] == 12
    assert f["stages"]["positive proposals"] is None


def test_evp_recovery_selects_near_passes_without_object_evidence():
    def sub(closest, success, spl=0.0, confirmed=0, terminal=0):
        return {"closest_m": closest, "success": success, "spl": spl,
                "funnel": {"object_confirmed": confirmed, "terminal": terminal}}

    def goat(config, subs):
        return {"episode_id": "g", "config": config, "task": "goat", "subtasks": subs}
    without = goat("no-dp", [sub(0.4, True, 0.5), sub(0.9, False), sub(1.6, False),
                             sub(0.2, True, 1.0, confirmed=1), sub(1.0, False)])
    ace = goat("ace", [sub(0.3, True, 0.8, terminal=1), sub(0.5, True, 0.4, terminal=1),
                       sub(2.0, False, terminal=1), sub(0.2, True, 1.0), sub(1.1, False)])
    r = an.evp_recovery([without], [ace])
    # near (≤ 1.0 m) without a confirmed object: subtasks 0, 1 and 4 (3 is confirmed, 2 far)
    assert r["recorded"] and r["subtasks"] == 3 and r["compared"] == 5
    assert r["without"] == {"successes": 1, "sr": 33.3, "spl": 16.7}
    assert r["ace"] == {"successes": 2, "sr": 66.7, "spl": 40.0, "terminal_evp": 2,
                        "terminal_evp_successes": 2}
    old = goat("no-dp", [{"success": True, "spl": 1.0, "funnel": {}}])  # before closest_m
    assert an.evp_recovery([old], [ace]) == {"recorded": False}


def test_evp_recovery_report_names_both_configurations():
    from acejax.eval.analysis_commands import report_markdown
    rec = {"recorded": True, "near_m": 1.0, "subtasks": 3, "compared": 5,
           "without": {"successes": 1, "sr": 33.3, "spl": 16.7},
           "ace": {"successes": 2, "sr": 66.7, "spl": 40.0, "terminal_evp": 2,
                   "terminal_evp_successes": 2}}
    g = an.analyze_group([_square_walk("s")], an.AnalysisParams(), {"eqa": 6})
    comps = {"evp_recovery": {"ace_config": "run:ace", "without_config": "other:no-dp", **rec}}
    md = report_markdown({"run:ace": g, "other:no-dp": g}, {}, comps, an.AnalysisParams(), {})
    assert "subtasks where other:no-dp came within 1 m" in md
    assert "| other:no-dp | 3 | 1 | 33.3 | 16.7 | -- |" in md
    assert "| run:ace | 3 | 2 | 66.7 | 40.0 | 2 (2) |" in md
    assert "| run:ace | 1 | 4.00 | 3.00 |" in md  # the answered question's steps and score
    # a goal-task run has no answers: no empty Fig. 4 table
    nav = {**g, "steps_scores": {**g["steps_scores"], "n": 0}}
    md = report_markdown({"run:ace": nav}, {}, {}, an.AnalysisParams(), {})
    assert "Steps to answer" not in md


def test_analyze_group_summarises_every_analysis():
    g = an.analyze_group([_reselect_unit(), _square_walk("s")], an.AnalysisParams(),
                         {"eqa": 6})
    assert g["episodes"] == 2 and g["frontier_decisions"] == 10
    assert g["stops"] == {"budget": 2} and g["sources"]["stop"] == "recorded"
    assert g["reselection"]["hits"][0] == 2 and g["reselection"]["events"] == 10
    assert g["pr"][4]["n"] == 2
    with pytest.raises(an.AnalysisError, match="twice"):
        an.episodes([_square_walk("s"), _square_walk("s")])


def test_mechanism_counts_by_hand():
    """VFR moved the argmax of U_base - P_hist; HLP moved the choice away from argmax U_base."""
    from acejax.eval.analysis import mechanism_counts
    d_vfr = {"frontiers": [0, 1], "chosen": 1, "u_base": [0.9, 0.5], "rejected": [True, False],
             "p_prog": [0.0, 0.0], "prog_active": False, "u": [None, 0.5]}
    d_hlp = {"frontiers": [0, 2], "chosen": 2, "u_base": [0.9, 0.8], "rejected": [False, False],
             "p_prog": [1.0, 0.0], "prog_active": True, "u": [0.6, 0.8]}
    d_none = {"frontiers": [3], "chosen": 3, "u_base": [0.4], "rejected": [False],
              "p_prog": [0.0], "prog_active": True, "u": [0.4]}
    # Baseline-1: the VLM's pick, off the argmax of U_base, with no penalty in force
    d_pick = {"frontiers": [0, 1], "chosen": 1, "u_base": [0.9, 0.5], "rejected": [False, False],
              "p_prog": [0.0, 0.0], "prog_active": False, "u": [0.0, 1.0]}
    m = mechanism_counts([{"decisions": [d_vfr, d_hlp]}, {"decisions": [d_none, d_pick]}])
    assert m == {"decisions": 4, "vfr_rejected_argmax": 1, "hlp_changed": 1, "hlp_active": 2}
