"""End-to-end runs of the batched loop on the demo suites (tiny budgets, small images)."""

import json
import signal
import subprocess
import sys
import time

import pytest

from acejax.config import CameraConfig, SimConfig
from acejax.run.commands import build_queue, jobs_for
from acejax.run.driver import Evaluator, RunSettings
from acejax.tasks.suites import build_suite
from demo_records import METHODS, PATH as GOLDEN, SIM as GOLDEN_SIM, demo_records

SIM = SimConfig(camera=CameraConfig(width=64, height=64))
SETTINGS = dict(batch=3, budget_eqa=3, budget_goal=3, progress=False)
PAYMENT = ("vlm_sources", "vlm_tokens")  # who paid for a request: see the kill test


@pytest.fixture(scope="module")
def demo():
    return build_suite("demo", GOLDEN_SIM)


def _run(suite, out, methods=("ace", "baseline-2"), episodes=None, **kw):
    configs, jobs = jobs_for(suite, list(methods), episodes)
    queue = build_queue("sim", suite.bank, None, None, 0, out / "cache.sqlite")
    try:
        ev = Evaluator(jobs, configs, queue, suite.bank, SIM, out, RunSettings(**{**SETTINGS, **kw}))
        return ev.run(), jobs
    finally:
        queue.close()


def _strip(records, drop=()):
    return {r["job_id"]: {k: v for k, v in r.items() if k not in drop} for r in records}


def test_demo_runs_every_task_and_keeps_its_records(demo, tmp_path):
    """Every job once, sane metrics, and exactly the records kept in
    tests/data/demo_records.jsonl (made before the loop's speed-ups: batch 3 runs in a
    4-slot compile bucket now): a speed-up must change no record."""
    recs = demo_records(tmp_path, demo)
    by_id = _strip(recs)
    configs, jobs = jobs_for(demo, list(METHODS))
    assert set(by_id) == {j.job_id for j in jobs}  # every job exactly once
    assert len(recs) == len(jobs)
    tasks = {r["task"] for r in recs}
    assert tasks == {"eqa", "ovon", "goat"}
    for r in recs:
        if r["task"] == "eqa":
            assert 1 <= r["llm_score"] <= 5 and 0.0 <= r["llm_match_spl"] <= r["llm_match"] <= 1.0
            assert r["steps"] <= 4 and r["prediction"]
        else:
            n = 5 if r["task"] == "goat" else 1
            assert len(r["subtasks"]) == n
            for s in r["subtasks"]:
                assert s["steps"] <= 4 and 0.0 <= s["spl"] <= float(s["success"])
        assert sum(v for k, v in r["vlm"].items() if k != "fallbacks") > 0
        assert "fallbacks" not in r["vlm"]  # the simulated VLM always answers validly
    ace = [r for r in recs if r["config"] == "ace" and r["decisions"]]
    assert ace, "ACE explored at least once"
    d = ace[0]["decisions"][0]
    assert len(d["r"]) == len(d["h"]) == len(d["kappa"]) == len(d["frontiers"])
    kept = [json.loads(line) for line in GOLDEN.read_text().splitlines()]
    assert [json.loads(json.dumps(r, sort_keys=True)) for r in recs] == kept


def test_refuses_to_overwrite_a_finished_run(demo, tmp_path):
    _run(demo, tmp_path, methods=("baseline-2",), episodes=1)
    with pytest.raises(FileExistsError, match="--resume"):
        _run(demo, tmp_path, methods=("baseline-2",), episodes=1)


def test_sigkill_and_resume_give_the_uninterrupted_results(tmp_path):
    """A run killed with SIGKILL after its first checkpoints, resumed with --resume, ends with
    every episode exactly once and the records of an uninterrupted run: the golden records of
    ACE's first 6 episodes, whose settings these are (the golden test has compiled their
    programs). Who paid for a request depends on the jobs it shared a cache and a step with
    (the golden run has three methods), so payment is checked for consistency here, and for
    equality across a resume in test_commands_e2e."""
    args = [sys.executable, "-m", "acejax.cli", "run", "--suite", "demo", "--methods", "ace",
            "--episodes", "6", "--batch", "3", "--budget", "4", "--resolution", "64",
            "--checkpoint-every", "2", "--no-progress"]
    killed = tmp_path / "killed"
    proc = subprocess.Popen(args + ["--out", str(killed)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.time() + 600
    ck = killed / "checkpoints"
    while time.time() < deadline and proc.poll() is None:
        if ck.exists() and any(p.name.isdigit() and int(p.name) >= 4 for p in ck.iterdir()):
            break
        time.sleep(0.2)
    assert proc.poll() is None, "the run ended before it could be killed"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    kept = killed / "episodes.jsonl"
    assert (sum(1 for _ in open(kept)) if kept.exists() else 0) < 6
    subprocess.run(args + ["--out", str(killed), "--resume"], check=True, capture_output=True)
    got = [json.loads(line) for line in open(killed / "episodes.jsonl")]
    assert len(got) == len({r["job_id"] for r in got}) == 6
    golden = _strip(map(json.loads, GOLDEN.read_text().splitlines()), PAYMENT)
    assert _strip(got, PAYMENT) == {j: golden[j] for j in _strip(got)}
    for r in got:  # every request of an episode attributed once
        assert {k: sum(v.values()) for k, v in r["vlm_sources"].items()} == {
            k: v for k, v in r["vlm"].items() if k != "fallbacks"}


def test_a_request_the_agent_cannot_form_is_counted_and_the_run_goes_on(demo, tmp_path,
                                                                         monkeypatch):
    """A RequestError in one slot's step (a state the agent cannot turn into a valid request)
    is logged and counted in that episode's record; the slot steps on blind, the batch too."""
    from acejax.perception.errors import RequestError
    from acejax.run.agent import SlotAgent
    think, calls = SlotAgent.think, {"n": 0}

    def flaky(self, v):
        calls["n"] += 1
        if calls["n"] == 2:
            raise RequestError("synthetic: no valid candidate")
        return (yield from think(self, v))

    monkeypatch.setattr(SlotAgent, "think", flaky)
    recs, jobs = _run(demo, tmp_path, methods=("ace",), episodes=2)
    assert len(recs) == len(jobs) == 2
    assert sum(r["vlm"].get("request_errors", 0) for r in recs) == 1
