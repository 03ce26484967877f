"""The paper's tables (main results 1-3, ablations 4-7) from hand-made records."""

import csv
import io

import pytest

from acejax.eval import ablation as ab
from acejax.perception.pricing import PriceTable


def eqa(config, eid, score, spl_factor=1.0):
    m = (score - 1) / 4
    return {"config": config, "task": "eqa", "episode_id": eid, "llm_match": m,
            "llm_match_spl": m * spl_factor}


def goat(config, eid, successes):
    return {"config": config, "task": "goat", "episode_id": eid,
            "subtasks": [{"success": s, "spl": 0.5 * s} for s in successes]}


SCORES = {"blind": (1, 1), "baseline-1": (1, 3), "baseline-2": (3, 3), "dp-no-verify": (3, 5), "dp": (5, 5),
          "dp+ahs": (5, 5), "dp+ahs+vfr": (5, 5), "ace": (5, 5), "no-dp": (1, 5),
          "no-ahs": (3, 5), "no-vfr": (5, 5), "no-hlp": (5, 3), "oracle": (5, 5)}


def _records(only=None):
    return [eqa(m, f"q{i}", s) for m, ss in SCORES.items() if only is None or m in only
            for i, s in enumerate(ss)]


def test_table4_deltas_follow_the_papers_references():
    t = ab.build_table(_records(), 4, "eqa")
    rows = {r["method"]: r for r in t["rows"]}
    assert [r["method"] for r in t["rows"]] == list(SCORES)
    assert rows["baseline-1"]["llm_match"] == 25.0 and "llm_match_delta" not in rows["baseline-1"]
    # progressive: against the previous row
    assert rows["baseline-2"]["llm_match_delta"] == 25.0  # 50 - 25
    assert rows["dp-no-verify"]["ref"] == "baseline-2"
    assert rows["dp-no-verify"]["llm_match_delta"] == 25.0  # 75 - 50
    assert rows["dp"]["llm_match_delta"] == 25.0 and rows["dp+ahs"]["llm_match_delta"] == 0.0
    # leave-one-out: against full ACE
    assert rows["no-dp"]["ref"] == "ace" and rows["no-dp"]["llm_match_delta"] == -50.0
    assert rows["no-hlp"]["llm_match_delta"] == -25.0
    # paired CI over the two shared questions: differences (-100, 0) -> mean -50
    lo, hi = rows["no-dp"]["llm_match_delta_ci"]
    assert lo == -100.0 and hi == 0.0 and rows["no-dp"]["matched"] == 2
    assert rows["dp"]["marks"] == {"DP": "✓", "AHS": "×", "VFR": "×", "HLP": "×"}
    assert rows["baseline-1"]["marks"]["DP"] == "--"
    # the controls bound the table and are compared with nothing
    assert rows["blind"]["llm_match"] == 0.0 and rows["oracle"]["llm_match"] == 100.0
    assert rows["blind"]["ref"] is None and "llm_match_delta" not in rows["oracle"]


def test_subset_walks_the_reference_chain_back():
    t = ab.build_table(_records({"baseline-2", "dp", "ace", "no-hlp"}), 4, "eqa")
    rows = {r["method"]: r for r in t["rows"]}
    assert rows["dp"]["ref"] == "baseline-2"  # dp-no-verify absent: the nearest earlier row
    assert rows["ace"]["ref"] == "dp" and rows["baseline-2"]["ref"] is None
    assert rows["no-hlp"]["ref"] == "ace"


def test_table5_scores_goat_subtasks_and_table6_compares_with_ace():
    recs = [goat("ace", "e", [1, 1, 1, 0]), goat("ace-bbox", "e", [1, 0, 0, 0]),
            goat("no-ahs", "e", [1, 1, 0, 0])]
    t5 = ab.build_table(recs, 5, "goat")
    assert [r["method"] for r in t5["rows"]] == ["ace", "no-ahs"]
    assert t5["rows"][0]["sr"] == 75.0 and t5["rows"][0]["spl"] == 37.5
    assert t5["rows"][1]["sr_delta"] == -25.0 and t5["rows"][0]["label"].startswith("EVPLV+AHS")
    t6 = ab.build_table(recs, 6, "goat")  # no control ran: their rows are left out
    assert [r["method"] for r in t6["rows"]] == ["ace-bbox", "ace"]
    assert t6["rows"][0]["sr_delta"] == -50.0 and t6["rows"][0]["units"] == 4
    with pytest.raises(ab.AblationError, match="built for ovon, goat, not 'eqa'"):
        ab.build_table(recs, 5, "eqa")
    with pytest.raises(ab.AblationError, match="no records"):
        ab.build_table(recs, 4, "eqa")


def test_markdown_and_csv():
    recs = _records()
    recs[0]["vlm"] = {"task_cue": 8, "final_answer": 1, "fallbacks": 2}  # blind's first question
    t = ab.build_table(recs, 4, "eqa")
    md = ab.table_markdown(t)
    blind = t["rows"][0]
    assert blind["vlm_requests"] == 9 and blind["vlm_fallbacks"] == 2
    assert md.splitlines()[4].endswith("| 2 of 9 |")  # the blind row's fallbacks column
    assert "Fewer than 10 units in Blind (task text only), " in md  # two questions a row
    assert "| Baseline-2 (separated) | × | × | × | × | 2 | 50.0 [50.0, 50.0] | +25.0" in md
    assert "DP+AHS+VFR+HLP (full ACE)" in md and "w/o DP" in md
    rows = list(csv.DictReader(io.StringIO(ab.table_csv(t))))
    assert len(rows) == 13 and rows[8]["method"] == "no-dp" and float(rows[8]["llm_match_delta"]) == -50


def test_marks_keep_their_columns_in_a_table_read_back_from_json():
    """tables.json is written with sorted keys; the README re-renders tables from it, so the
    marks must land under DP, AHS, VFR, HLP whatever their order in the dict."""
    import json
    t = ab.build_table(_records(), 4, "eqa")
    back = json.loads(json.dumps(t, sort_keys=True))
    for table in (t, back):
        md = ab.table_markdown(table)
        assert "| DP w/o verify | loc. only | × | × | × |" in md
        assert "| w/o DP | × | ✓ | ✓ | ✓ |" in md and "| w/o HLP | ✓ | ✓ | ✓ | × |" in md
        rows = {r["method"]: r for r in csv.DictReader(io.StringIO(ab.table_csv(table)))}
        assert [rows["no-vfr"][c] for c in ("DP", "AHS", "VFR", "HLP")] == ["✓", "✓", "×", "✓"]


def test_delta_p_is_scipys_wilcoxon_over_the_shared_units():
    from scipy import stats
    a = [eqa("ace", f"q{i}", s) for i, s in enumerate([5, 5, 4, 5, 3, 5, 4, 5])]
    b = [eqa("no-hlp", f"q{i}", s) for i, s in enumerate([3, 5, 2, 4, 3, 1, 4, 2])]
    row = {r["method"]: r for r in ab.build_table(a + b, 4, "eqa")["rows"]}["no-hlp"]
    ma = [(x["llm_match"]) for x in b]
    mb = [(x["llm_match"]) for x in a]
    want = stats.wilcoxon(ma, mb, zero_method="wilcox").pvalue
    assert row["llm_match_delta_p"] == pytest.approx(want, rel=1e-3)
    assert row["llm_match_delta"] == pytest.approx(100 * (sum(ma) - sum(mb)) / 8, abs=0.01)
    # every paired difference 0: no test
    same = ab.build_table(a + [dict(r, config="no-hlp") for r in a], 4, "eqa")["rows"]
    assert same[1]["llm_match_delta"] == 0.0 and same[1]["llm_match_delta_p"] is None


def test_seeds_pool_into_units_paired_within_each_seed():
    # seed 0: ace beats no-hlp on q0 only; seed 1: on both questions
    by_seed = {0: [eqa("ace", "q0", 5), eqa("ace", "q1", 1), eqa("no-hlp", "q0", 1),
                   eqa("no-hlp", "q1", 1)],
               1: [eqa("ace", "q0", 5), eqa("ace", "q1", 5), eqa("no-hlp", "q0", 1),
                   eqa("no-hlp", "q1", 1)]}
    pooled = ab.pool_seeds(by_seed)
    assert {r["episode_id"] for r in pooled} == {"s0/q0", "s0/q1", "s1/q0", "s1/q1"}
    t = ab.build_table(pooled, 4, "eqa")
    rows = {r["method"]: r for r in t["rows"]}
    assert rows["ace"]["units"] == 4 and rows["ace"]["llm_match"] == 75.0
    assert rows["ace"]["llm_match_by_seed"] == {"0": 50.0, "1": 100.0}
    assert rows["no-hlp"]["llm_match_delta"] == -75.0 and rows["no-hlp"]["matched"] == 4
    md = ab.table_markdown(t)
    assert "LLM-Match per seed (0, 1)" in md and "| 50.0 / 100.0 |" in md
    assert "2 simulator seeds pooled" in md
    row = next(r for r in csv.DictReader(io.StringIO(ab.table_csv(t))) if r["method"] == "ace")
    assert row["llm_match_seed0"] == "50.0" and row["llm_match_seed1"] == "100.0"


def test_paper_comparison_sets_our_deltas_beside_the_papers():
    t = ab.build_table(_records(), 4, "eqa")
    cmp = {(c["method"], c["metric"]): c for c in ab.paper_comparison(t)}
    # the paper's Table 4: w/o DP 55.2 (Δ -6.4), Baseline-2 51.4 (Δ +0.0), DP+AHS SPL Δ -0.7
    nodp = cmp[("no-dp", "llm_match")]
    assert nodp["paper"] == 55.2 and nodp["paper_delta"] == -6.4 and nodp["delta"] == -50.0
    assert nodp["signs_agree"] is True and nodp["ci_excludes_0"] is False  # CI [-100, 0]
    assert cmp[("baseline-2", "llm_match")]["signs_agree"] is None  # the paper's +0.0
    assert cmp[("dp", "llm_match")]["signs_agree"] is True  # +25 here, +3.4 there
    assert cmp[("dp+ahs", "llm_match_spl")]["signs_agree"] is False  # 0.0 here, -0.7 there
    assert cmp[("dp+ahs", "llm_match_spl")]["no_effect_here"]
    assert not cmp[("dp", "llm_match")]["no_effect_here"]
    assert ("baseline-1", "llm_match") not in cmp and ("blind", "llm_match") not in cmp
    assert len(cmp) == 2 * 10  # every row with a Δ in both tables, both metrics
    md = ab.comparison_markdown(t, ab.paper_comparison(t))
    assert "tab:ablation_aeqa_components" in md
    assert "| w/o DP | LLM-Match | 55.2 | -6.4 | 50.0 | -50.0 [-100.0, +0.0] |" in md
    (line,) = [ln for ln in md.splitlines() if ln.startswith("| DP+AHS | LLM-Match SPL |")]
    assert line.endswith("| no (Δ 0 here) | no |")
    # a subset run compares ACE with Baseline-2 (its nearest earlier row): not the paper's Δ
    sub = ab.build_table(_records({"baseline-1", "baseline-2", "ace", "no-hlp"}), 4, "eqa")
    assert {c["method"] for c in ab.paper_comparison(sub)} == {"baseline-2", "no-hlp"}
    # the paper's goal-oriented ablations are GOAT-Bench's: none for OVON
    ovon = [{"config": m, "task": "ovon", "episode_id": "e0", "sr": 1.0, "spl": 0.5}
            for m in ("ace", "no-ahs")]
    assert ab.paper_comparison(ab.build_table(ovon, 5, "ovon")) == []
    goat_t = ab.build_table([goat("ace", "e", [1, 1]), goat("ace-bbox", "e", [1, 0])], 6, "goat")
    (sr, spl) = ab.paper_comparison(goat_t)
    assert sr["paper_delta"] == -2.1 and sr["delta"] == -50.0 and sr["signs_agree"]


def test_tables_for_and_methods_for():
    assert ab.tables_for("auto", {"eqa", "goat"}) == [4, 5]
    assert ab.tables_for("all", {"ovon"}) == [2, 5, 6]
    assert ab.tables_for("main", {"eqa", "goat"}) == [1, 3]
    assert ab.tables_for("all", {"eqa", "ovon", "goat"}) == [1, 2, 3, 4, 5, 6]
    assert ab.tables_for("3", {"goat"}) == [3]
    with pytest.raises(ab.AblationError, match="needs ovon or goat episodes"):
        ab.tables_for("6", {"eqa"})
    with pytest.raises(ab.AblationError, match="needs eqa episodes"):
        ab.tables_for("4", {"goat"})
    with pytest.raises(ab.AblationError, match="needs goat episodes"):
        ab.tables_for("3", {"eqa", "ovon"})
    with pytest.raises(ab.AblationError, match="one of auto, main, all"):
        ab.tables_for("7", {"eqa"})
    assert ab.methods_for([1]) == ["blind", "baseline-1", "baseline-2", "ace", "oracle"]
    # the main tables' configurations are a subset of Table 4's, in the same order, so a run
    # of Table 4 restricted to them (--rows) holds Table 1 (same configuration indices)
    assert ab.methods_for([4], ab.methods_for([1])) == ab.methods_for([1])
    assert ab.methods_for([5, 6])[-1] == "ace-bbox" and len(ab.methods_for([5, 6])) == 14
    assert ab.methods_for([4])[0] == "blind" and ab.methods_for([6]) == ["blind", "ace-bbox",
                                                                         "ace", "oracle"]
    assert ab.methods_for([4], ["no-dp", "ace"]) == ["ace", "no-dp"]
    with pytest.raises(ab.AblationError, match="not a row"):
        ab.methods_for([4], ["ace-bbox"])


def test_vlm_set_parsing_and_table7_row_cost():
    bs = ab.parse_vlm_set("sim:strong@gpt-4o, sim:weak, openai:Qwen/Qwen3.5-397B@qwen3.5-397b")
    assert [b.label for b in bs] == ["sim:strong", "sim:weak", "openai:Qwen/Qwen3.5-397B"]
    assert bs[0].vlm == "sim:strong" and bs[0].price_model == "gpt-4o" and bs[1].price_model is None
    assert bs[2].vlm == "openai" and bs[2].model == "Qwen/Qwen3.5-397B" and "/" not in bs[2].slug
    for bad in ("sim:huge", "openai", "claude:x", "sim,sim"):
        with pytest.raises(ab.AblationError):
            ab.parse_vlm_set(bad)
    recs = [dict(eqa("ace", "q1", 5), vlm_tokens=[600_000, 20_000],
                 vlm_sources={"k": {"sent": 3, "cache_hits": 1, "deduped": 0}}),
            dict(eqa("ace", "q2", 3), vlm_tokens=[400_000, 30_000],
                 vlm_sources={"k": {"sent": 2, "cache_hits": 0, "deduped": 2}})]
    row = ab.vlm_row(bs[0], "simulated-strong", recs, "eqa", PriceTable(), config="ace")
    assert row["metric"] == 75.0 and row["metric_name"] == "LLM-Match"
    assert (row["tokens_in"], row["tokens_out"], row["requests"], row["sent"]) == (1_000_000, 50_000, 8, 5)
    assert row["price_in_per_m"] == 5.0 and row["cost_usd"] == pytest.approx(5.0 + 0.75)
    unpriced = ab.vlm_row(bs[1], "simulated-weak", recs, "eqa", PriceTable())
    assert unpriced["cost_usd"] is None
    md = ab.vlm_markdown([row, unpriced])
    assert "$5.00 / $15.00" in md and "unpriced" in md and "5.7500" in md
    assert "| eqa | sim:strong | ace | gpt-4o |" in md  # the method of each row is named
    assert "| eqa | sim:weak | -- |" in md
    table = list(csv.DictReader(io.StringIO(ab.vlm_csv([row, unpriced]))))
    assert len(table) == 2 and table[0]["config"] == "ace"
    # beside the paper's tab:vlm_replacement: only ACE rows priced as a model it reports
    versus = ab.vlm_paper_markdown([row, unpriced, dict(row, config="blind")])
    assert versus.count("| eqa |") == 1
    assert "| eqa | sim:strong | gpt-4o | 60.4 | 75.0 [" in versus and "| 50.2 |" in versus
    assert ab.vlm_paper_markdown([unpriced]) == ""


def test_vlm_set_tables_from_experiment_files():
    bs = ab.parse_vlm_set([{"vlm": "openai", "model": "Qwen/Qwen3-VL-32B-Instruct",
                            "base_url": "http://localhost:8000/v1", "price_model": "qwen3-vl-32b"},
                           {"vlm": "sim:medium", "price_model": "qwen3.5-397b"}, "sim:weak"])
    assert bs[0].label == "openai:Qwen/Qwen3-VL-32B-Instruct"
    assert bs[0].base_url == "http://localhost:8000/v1" and bs[0].price_model == "qwen3-vl-32b"
    assert (bs[1].vlm, bs[1].price_model, bs[2].label) == ("sim:medium", "qwen3.5-397b", "sim:weak")
    with pytest.raises(ab.AblationError, match="unknown key 'url'"):
        ab.parse_vlm_set([{"vlm": "openai", "model": "m", "url": "x"}])
    with pytest.raises(ab.AblationError, match="needs a model"):
        ab.parse_vlm_set([{"vlm": "openai"}])


def goat_typed(config, eid, subtasks):
    """A GOAT record from (goal type, success, spl) per subtask."""
    return {"config": config, "task": "goat", "episode_id": eid,
            "subtasks": [{"goal_type": g, "success": s, "spl": p} for g, s, p in subtasks]}


def test_main_tables_compare_ace_with_baseline2_and_goat_by_goal_type():
    t1 = ab.build_table(_records(), 1, "eqa")
    rows = {r["method"]: r for r in t1["rows"]}
    assert list(rows) == ["blind", "baseline-1", "baseline-2", "ace", "oracle"]
    assert rows["ace"]["ref"] == "baseline-2" and rows["ace"]["llm_match_delta"] == 50.0
    assert rows["baseline-2"]["llm_match_delta"] == 25.0 and rows["blind"]["ref"] is None
    assert "Baseline-2 against Baseline-1, ACE against Baseline-2" in ab.table_markdown(t1)
    with pytest.raises(ab.AblationError, match="built for goat"):
        ab.build_table(_records(), 3, "eqa")
    recs = [goat_typed("ace", "e0", [("object", 1, 0.5), ("image", 0, 0.0),
                                     ("description", 1, 1.0)]),
            goat_typed("ace", "e1", [("object", 0, 0.0), ("object", 1, 0.25)]),
            goat_typed("baseline-2", "e0", [("object", 0, 0.0), ("image", 0, 0.0),
                                            ("description", 1, 0.5)]),
            goat_typed("baseline-2", "e1", [("object", 0, 0.0), ("object", 1, 0.25)])]
    t3 = ab.build_table(recs, 3, "goat")
    ace, b2 = t3["rows"][1], t3["rows"][0]
    assert (ace["method"], b2["method"]) == ("ace", "baseline-2")
    assert ace["sr"] == 60.0 and ace["sr_delta"] == 20.0 and ace["units"] == 5
    # by goal type: object subtasks (1, 0, 1) -> SR 66.67, SPL (0.5 + 0 + 0.25) / 3 = 25
    assert ace["sr_by_type"]["object"][0] == pytest.approx(66.67)
    assert ace["spl_by_type"]["object"][0] == 25.0
    assert ace["sr_by_type"]["image"][0] == 0.0 and ace["spl_by_type"]["description"][0] == 100.0
    assert ace["units_by_type"] == {"object": 3, "description": 1, "image": 1}
    md = ab.table_markdown(t3)
    assert "By goal type (object, description, image)" in md
    assert "| ACE | 66.7 [" in md and md.rstrip().endswith("| 3 / 1 / 1 |")
    rows = list(csv.DictReader(io.StringIO(ab.table_csv(t3))))
    assert rows[1]["method"] == "ace" and float(rows[1]["spl_description"]) == 100.0
    assert rows[1]["units_image"] == "1"


def test_main_tables_beside_the_papers_values_and_deltas():
    t1 = ab.build_table(_records(), 1, "eqa")
    levels = {(c["method"], c["metric"]): c for c in ab.paper_levels(t1)}
    # the paper's Table 1: blind GPT-4o 35.9 (no SPL), ACE 60.4 / 50.2
    assert set(levels) == {("blind", "llm_match"), ("ace", "llm_match"), ("ace", "llm_match_spl")}
    ace = levels[("ace", "llm_match")]
    assert ace["paper"] == 60.4 and ace["ours"] == 100.0
    assert ab.paper_comparison(t1) == []  # no Baseline row on the 184-subset
    assert "| Blind (task text only) | LLM-Match | 35.9 | 0.0 [0.0, 0.0] | 2 |" in \
        ab.levels_markdown(t1, ab.paper_levels(t1))
    recs = [goat("baseline-1", "e", [1, 0]), goat("baseline-2", "e", [1, 1]),
            goat("ace", "e", [1, 1])]
    t3 = ab.build_table([dict(r, subtasks=[dict(s, goal_type="object") for s in r["subtasks"]])
                         for r in recs], 3, "goat")
    cmp = {(c["method"], c["metric"]): c for c in ab.paper_comparison(t3)}
    # Baseline-1 and -2 from the paper's Table 5 (same subset); ACE's Δ 76.3 - 69.3
    b2 = cmp[("baseline-2", "sr")]
    assert b2["paper_delta"] == 0.5 and b2["delta"] == 50.0
    assert cmp[("ace", "sr")]["paper_delta"] == 7.0 and cmp[("ace", "sr")]["delta"] == 0.0
    assert cmp[("ace", "spl")]["paper_delta"] == 7.3
    assert len(ab.paper_levels(t3)) == 6
    # the ablation tables print no level comparison
    assert ab.paper_levels(ab.build_table(_records(), 4, "eqa")) == []
