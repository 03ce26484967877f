"""`acejax sweep`, `acejax ablate` and `acejax analyze` end to end on the demo suite's first EQA
questions (tiny budgets, 64² renders, B = 3: the golden demo run's shapes, so these runs share
its compiled programs: test_driver, which starts first, has put them in the session's cache)."""

import argparse
import csv
import json

import pytest

from acejax.eval import ablation_commands, analysis_commands
from acejax.run import sweep_commands
from acejax.run.manifest import RunFolderError
from acejax.run.records import read_records

COMMON = ["--suite", "demo", "--batch", "3", "--resolution", "64", "--no-progress",
          "--checkpoint-every", "2"]


def _args(module, argv):
    p = argparse.ArgumentParser()
    module.add_arguments(p)
    return p.parse_args(argv)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("cmds")
    sweep = COMMON + ["--grid", "alpha=1.0,2.2", "--grid", "gamma=2", "--episodes", "2",
                      "--budget", "3", "--isolated", "--out", str(root / "sweep")]
    assert sweep_commands.main(_args(sweep_commands, sweep)) == 0
    ablate = COMMON + ["--table", "4", "--rows", "ace,no-dp,no-ahs,no-vfr,no-hlp", "--episodes",
                       "2", "--budget", "3", "--out", str(root / "ablate")]
    assert ablation_commands.main(_args(ablation_commands, ablate)) == 0
    vlm = COMMON + ["--vlm-set", "sim:strong@gpt-4o,sim:weak", "--episodes", "1", "--budget", "2",
                    "--out", str(root / "vlm")]
    assert ablation_commands.main(_args(ablation_commands, vlm)) == 0
    return root, sweep


def _kinds(rec):
    return {k: sum(v.values()) for k, v in rec["vlm_sources"].items()}


def test_sweep_rows_costs_and_plots(runs):
    root, _ = runs
    out = root / "sweep"
    doc = json.loads((out / "sweep.json").read_text())
    rows = doc["rows"]
    assert [r["config"] for r in rows] == ["alpha=1,gamma=2", "alpha=2.2,gamma=2"]
    for r in rows:
        assert r["episodes"] == 2 and r["params"]["gamma"] == 2.0
        lo, hi = r["llm_match_ci"]
        assert lo <= r["llm_match"] <= hi
        assert r["vlm_requests"] == r["vlm_sent"] + r["vlm_saved"] > 0
    records = read_records(out / "episodes.jsonl")
    assert len(records) == 4
    # per-episode attribution accounts for every request the queue answered, exactly once
    counters = json.loads((out / "vlm_counters.json").read_text())["kinds"][-1]
    assert sum(r["vlm_sent"] for r in rows) == counters["sent"]
    assert sum(r["vlm_requests"] for r in rows) == counters["requests"]
    for rec in records:
        assert _kinds(rec) == {k: v for k, v in rec["vlm"].items() if k != "fallbacks"}
    # the configurations share requests: together they pay less than twice the isolated run
    cost = json.loads((out / "cost.json").read_text())
    iso = read_records(out / "isolated" / "episodes.jsonl")
    assert cost["isolated"]["sent"] == sum(sum(v["sent"] for v in r["vlm_sources"].values())
                                           for r in iso) > 0
    assert cost["sweep"]["sent"] < 2 * cost["isolated"]["sent"]
    assert cost["paid_ratio_vs_isolated"] == pytest.approx(
        cost["sweep"]["sent"] / 2 / cost["isolated"]["sent"])
    png = out / "plots" / "sweep_eqa.png"
    assert png.read_bytes()[:4] == b"\x89PNG"
    with open(out / "sweep.csv") as f:
        assert len(list(csv.DictReader(f))) == 2


def test_sweep_resume_reproduces_and_refuses_another_grid(runs):
    root, argv = runs
    out = root / "sweep"
    before = json.loads((out / "sweep.json").read_text())["rows"]
    assert sweep_commands.main(_args(sweep_commands, argv + ["--resume"])) == 0
    assert json.loads((out / "sweep.json").read_text())["rows"] == before
    other = [a if a != "gamma=2" else "gamma=3" for a in argv] + ["--resume"]
    with pytest.raises(RunFolderError, match=r"other settings than the run's "
                                             r"\(configs: changed\)"):
        sweep_commands.main(_args(sweep_commands, other))


def test_decisions_carry_end_points_and_feedback(runs):
    root, _ = runs
    records = read_records(root / "ablate" / "episodes.jsonl")
    seen = 0
    for rec in records:
        assert rec["stop"] in ("commit", "budget", "no_frontier")
        assert set(rec["funnel"]) == {"screens", "cells", "crop_checks", "crops_passed"}
        ds = rec["decisions"]
        for a, b in zip(ds, ds[1:]):
            assert a["steps"] >= 1
            if b["step"] == a["step"] + a["steps"]:
                assert a["end_pos"] == b["pos"]  # H_t closes a move where the next one starts
                assert isinstance(a["evidence"], bool)
                seen += 1
        if ds and rec["stop"] == "budget":
            assert "end_pos" in ds[-1]
    assert seen > 0
    no_dp = [r for r in records if r["config"] == "no-dp"]
    # w/o DP never verifies crops; its region screens are only its Eq. 17 feedback
    assert all(r["funnel"]["crop_checks"] == 0 for r in no_dp)


def test_ablation_table_4(runs):
    root, _ = runs
    out = root / "ablate"
    t = json.loads((out / "tables.json").read_text())["tables"][0]
    assert t["table"] == 4 and t["task"] == "eqa"
    rows = {r["method"]: r for r in t["rows"]}
    assert list(rows) == ["ace", "no-dp", "no-ahs", "no-vfr", "no-hlp"]
    for m in ("no-dp", "no-ahs", "no-vfr", "no-hlp"):
        r = rows[m]
        assert r["ref"] == "ace" and r["matched"] == 2
        assert r["llm_match_delta"] == pytest.approx(r["llm_match"] - rows["ace"]["llm_match"],
                                                     abs=0.02)
    md = (out / "table4_eqa.md").read_text()
    assert "w/o HLP" in md and "LLM-Match SPL" in md
    assert (out / "table4_eqa.png").read_bytes()[:4] == b"\x89PNG"


def test_ablation_pools_simulator_seeds_and_compares_with_the_paper(runs, tmp_path):
    runs  # after the module's runs: the program is compiled
    out = tmp_path / "seeds"
    argv = COMMON + ["--table", "4", "--rows", "ace,no-hlp", "--episodes", "2", "--budget", "2",
                     "--out", str(out)]
    assert ablation_commands.main(_args(ablation_commands, argv + ["--vlm-seeds", "3"])) == 0
    first = (out / "seed-3" / "episodes.jsonl").read_text()
    # a resume that names a seed the run has not reached yet starts that seed
    assert ablation_commands.main(_args(ablation_commands,
                                        argv + ["--vlm-seeds", "3,4", "--resume"])) == 0
    assert (out / "seed-3" / "episodes.jsonl").read_text() == first  # nothing re-run
    per_seed = {sd: read_records(out / f"seed-{sd}" / "episodes.jsonl") for sd in (3, 4)}
    assert all(len(r) == 4 for r in per_seed.values())  # 2 questions x 2 rows per seed
    assert json.loads((out / "seed-4" / "run.json").read_text())["vlm_seed"] == 4
    doc = json.loads((out / "tables.json").read_text())
    assert doc["seeds"] == [3, 4] and doc["wall_s"] > 0 and doc["device"]
    t = doc["tables"][0]
    rows = {r["method"]: r for r in t["rows"]}
    assert rows["ace"]["units"] == 4 and rows["no-hlp"]["matched"] == 4
    for sd in (3, 4):  # each seed's own figure is its records' mean
        want = 100 * sum(r["llm_match"] for r in per_seed[sd] if r["config"] == "ace") / 2
        assert rows["ace"]["llm_match_by_seed"][str(sd)] == pytest.approx(want, abs=0.01)
    (c_lm, c_spl) = t["paper_comparison"]
    assert c_lm["method"] == "no-hlp" and c_lm["paper_delta"] == -2.3
    assert c_lm["delta"] == rows["no-hlp"]["llm_match_delta"]
    assert "w/o HLP" in (out / "table4_eqa_paper.md").read_text()


def test_vlm_replacement_table(runs):
    root, _ = runs
    doc = json.loads((root / "vlm" / "table7.json").read_text())
    rows = doc["rows"]
    # the invocation (here pytest's own argv, as for tables.json), its wall time and device
    assert doc["wall_s"] > 0 and doc["device"].startswith("cpu") and isinstance(doc["argv"], list)
    assert [r["vlm"] for r in rows] == ["sim:strong", "sim:weak"]
    strong, weak = rows
    assert strong["priced_as"] == "gpt-4o" and strong["tokens_in"] > 0
    assert strong["cost_usd"] == pytest.approx(
        (5.0 * strong["tokens_in"] + 15.0 * strong["tokens_out"]) / 1e6, abs=1e-6)
    assert weak["cost_usd"] is None and weak["model"] == "simulated-weak"
    # each backend ran on its own cache: the weak model paid for its own requests
    assert weak["sent"] > 0
    assert (root / "vlm" / "vlm" / "sim-weak" / "episodes.jsonl").exists()


def test_analyze_compares_ace_with_each_ablation(runs, tmp_path):
    root, _ = runs
    args = _args(analysis_commands, [str(root / "ablate"), "--out", str(tmp_path), "--k-max", "4"])
    res = analysis_commands.run_analysis(args)
    doc = res["json"]
    assert doc["pairs"] == {"dp": ["ace", "no-dp"], "ahs": ["ace", "no-ahs"],
                            "vfr": ["ace", "no-vfr"], "hlp": ["ace", "no-hlp"]}
    ace = doc["groups"]["ace"]
    assert ace["sources"]["stop"] == "recorded" and ace["budget"]["eqa"] == 3
    assert ace["steps_scores"]["n"] == 2 and len(ace["weak_rtc"]["rate"]) == 4
    assert ace["funnel"]["answer"]["source"] == "recorded"
    pr = doc["comparisons"]["pr"]
    assert pr["a"] == "ace" and pr["b"] == "no-hlp" and pr["k_test"] == 4
    for name in ("steps_scores", "weak_rtc", "reselection"):
        assert (tmp_path / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    report = (tmp_path / "report.md").read_text()
    assert "Weak-RTC commitment" in report and "PR(K), Eq. 32" in report
    # --against: one configuration of each run, matched by episode
    args = _args(analysis_commands, [str(root / "ablate"), "--config", "ace", "--against",
                                     str(root / "ablate"), "--against-config", "no-hlp", "--out",
                                     str(tmp_path / "b"), "--k-max", "3"])
    doc = analysis_commands.run_analysis(args)["json"]
    assert set(doc["groups"]) == {"ablate:ace", "ablate:no-hlp"}  # run folder:config
    assert doc["comparisons"]["pr"]["per_k"][0]["n"] == 2


class _Crash(RuntimeError):
    pass


def test_resume_attributes_every_request_once(runs, tmp_path):
    """Killed one step after a checkpoint and resumed, a run records the same per-episode
    request sources and paid tokens as an uninterrupted run: the requests paid in the step
    after the checkpoint are replayed from the cache, and the paid log (OUT/paid.jsonl, its
    length in the checkpoint) still counts them as paid by the jobs that paid them."""
    from acejax.config import CameraConfig, SimConfig
    from acejax.run.commands import build_queue, jobs_for
    from acejax.run.driver import RunSettings
    from acejax.run.driver import Evaluator
    from acejax.tasks.suites import build_suite
    sim = SimConfig(camera=CameraConfig(width=64, height=64))
    suite = build_suite("demo", sim)
    configs, jobs = jobs_for(suite, ["ace"], 2)
    settings = RunSettings(batch=3, budget_eqa=4, checkpoint_every=2, progress=False)

    class Crashing(Evaluator):
        def step(self):
            if self.global_step == 3:
                raise _Crash
            super().step()

    def run(cls, out, resume=False):
        queue = build_queue("sim", suite.bank, None, None, 0, out / "cache.sqlite")
        try:
            return cls(jobs, configs, queue, suite.bank, sim, out, settings).run(resume=resume)
        finally:
            queue.close()

    whole = run(Evaluator, tmp_path / "a")
    with pytest.raises(_Crash):
        run(Crashing, tmp_path / "b")
    resumed = run(Evaluator, tmp_path / "b", resume=True)
    key = lambda recs: {r["job_id"]: r for r in recs}
    assert key(resumed) == key(whole)
    assert all(r["vlm_sources"] for r in whole)


def _seed_script():
    import importlib.util
    from pathlib import Path
    path = Path(__file__).resolve().parents[2] / "experiments" / "seed_ablate_folder.py"
    spec = importlib.util.spec_from_file_location("seed_ablate_folder", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_a_seeded_ablate_folder_runs_only_the_rows_no_source_holds(runs, tmp_path):
    root, _ = runs
    src = root / "ablate"  # rows ace, no-dp, no-ahs, no-vfr, no-hlp of Table 4
    out = tmp_path / "seeded"
    seed = _seed_script()
    counts = seed.seed(out, 4, [src], set(), ["dp", "ace", "no-hlp"])
    assert counts == {"dp": 0, "ace": 2, "no-hlp": 2}
    with pytest.raises(SystemExit, match="already holds a run"):
        seed.seed(out, 4, [src], set(), ["ace"])
    argv = COMMON + ["--table", "4", "--rows", "dp,ace,no-hlp", "--episodes", "2", "--budget",
                     "3", "--out", str(out), "--resume"]
    assert ablation_commands.main(_args(ablation_commands, argv)) == 0
    strip = lambda r: {k: v for k, v in r.items() if k != "config_index"}
    before = {r["job_id"]: strip(r) for r in read_records(src / "episodes.jsonl")}
    after = read_records(out / "episodes.jsonl")
    assert sorted(r["config"] for r in after) == ["ace", "ace", "dp", "dp", "no-hlp", "no-hlp"]
    for r in after:  # the sources' records kept; their indices those of this run's methods
        assert r["config_index"] == ["dp", "ace", "no-hlp"].index(r["config"])
        if r["config"] != "dp":
            assert strip(r) == before[r["job_id"]]
    t = json.loads((out / "tables.json").read_text())["tables"][0]
    assert [r["method"] for r in t["rows"]] == ["dp", "ace", "no-hlp"]
    # sources must agree on the settings their records depend on
    other = tmp_path / "other"
    other.mkdir()
    (other / "run.json").write_text(json.dumps({**json.loads((src / "run.json").read_text()),
                                                "budget": 5}))
    (other / "episodes.jsonl").write_text("")
    with pytest.raises(SystemExit, match="other settings"):
        seed.seed(tmp_path / "x", 4, [src, other], set(), ["ace"])
    # records of another simulator version only where the caller vouches for them
    run = json.loads((src / "run.json").read_text())
    run["provenance"] = {"vlm_backend": {"version": -1}}
    old = tmp_path / "old"
    old.mkdir()
    (old / "run.json").write_text(json.dumps(run))
    (old / "episodes.jsonl").write_text((src / "episodes.jsonl").read_text())
    with pytest.raises(SystemExit, match="version"):
        seed.seed(tmp_path / "y", 4, [old], set(), ["ace"])
    assert seed.seed(tmp_path / "z", 4, [old], {-1}, ["ace"]) == {"ace": 2}
