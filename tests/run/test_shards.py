"""Splitting a job list into shards, the stored plan, and merging shard records (no Ray; see
tests/run/test_distributed.py for runs on a local Ray cluster)."""

import json

import numpy as np
import pytest

from acejax.run import shards as sh
from acejax.run.jobs import Job
from acejax.tasks.episodes import Goal

GOAL = Goal("chair", "object", ("1",), np.zeros((1, 3)), np.zeros((1, 3)))


def job(config, eid, task="eqa", goals=1):
    return Job(f"{config}/{eid}", 0, config, task, eid, "house-0", np.zeros(2, np.float32), 0.0,
               goals=(GOAL,) * goals if task != "eqa" else ())


def test_cost_is_budget_times_subtasks():
    assert sh.job_cost(job("a", "q"), 7, 11) == 7
    assert sh.job_cost(job("a", "o", "ovon"), 7, 11) == 11
    assert sh.job_cost(job("a", "g", "goat", goals=5), 7, 11) == 55


def test_split_is_longest_first_to_the_least_loaded_shard():
    # costs (budget 10): goat 50, ovon 10 x2, eqa 10 x4 = 110 over 3 shards.
    jobs = [job("a", "g", "goat", 5), job("a", "o1", "ovon"), job("a", "o2", "ovon")] + [
        job("a", f"q{i}") for i in range(4)]
    parts = sh.split_jobs(jobs, 3, 10, 10)
    ids = [[j.episode_id for j in p] for p in parts]
    # LPT by hand: g -> 0 (50); o1 -> 1; o2 -> 2; q0 -> 1; q1 -> 2; q2 -> 1; q3 -> 2.
    assert ids == [["g"], ["o1", "q0", "q2"], ["o2", "q1", "q3"]]
    flat = [j.job_id for p in parts for j in p]
    assert sorted(flat) == sorted(j.job_id for j in jobs) and len(set(flat)) == len(jobs)
    assert sh.split_jobs(jobs, 3, 10, 10) == parts  # deterministic


def test_split_keeps_the_configurations_of_an_episode_together():
    jobs = [job(c, f"q{i}") for i in range(5) for c in ("x", "y", "z")]
    parts = sh.split_jobs(jobs, 2, 10, 10)
    for p in parts:
        eps = {j.episode_id for j in p}
        assert len(p) == 3 * len(eps)  # whole episodes only
        pos = [jobs.index(j) for j in p]
        assert pos == sorted(pos)  # the full list's order inside a shard
    assert sorted(len(p) for p in parts) == [6, 9]
    # fewer episodes than shards: jobs are split instead, still each exactly once
    parts = sh.split_jobs(jobs[:3], 2, 10, 10)
    assert [len(p) for p in parts] == [2, 1]
    assert len(sh.split_jobs(jobs[:2], 5, 10, 10)) == 2  # never an empty shard


def test_split_rejects_bad_input():
    with pytest.raises(sh.ShardError, match="shards=0"):
        sh.split_jobs([job("a", "q")], 0, 10, 10)
    with pytest.raises(sh.ShardError, match="unique"):
        sh.split_jobs([job("a", "q"), job("a", "q")], 2, 10, 10)


def _plan(n=2, settings=None):
    jobs = [job("a", f"q{i}") for i in range(5)]
    return sh.make_plan(jobs, sh.split_jobs(jobs, n, 10, 10), settings or {"batch": 2}), jobs


def test_plan_round_trips_and_resume_must_match(tmp_path):
    plan, jobs = _plan()
    sh.check_plan(tmp_path, plan, resume=False)
    stored = json.loads(sh.plan_path(tmp_path).read_text())
    assert sh.ShardPlan.from_json(stored) == plan
    assert sh.stored_shard_count(tmp_path) == 2
    sh.check_plan(tmp_path, plan, resume=True)  # the same plan resumes
    with pytest.raises(sh.ShardError, match="--resume to"):
        sh.check_plan(tmp_path, plan, resume=False)
    with pytest.raises(sh.ShardError, match=r"different settings \(batch\)"):
        sh.check_plan(tmp_path, _plan(settings={"batch": 4})[0], resume=True)
    with pytest.raises(sh.ShardError, match="split the jobs differently"):
        sh.check_plan(tmp_path, _plan(n=3)[0], resume=True)
    with pytest.raises(sh.ShardError, match="exactly one shard"):
        sh.ShardPlan(("a", "b"), (("a",), ("a", "b")), {})


def _records(plan):
    return {k: [{"job_id": j, "x": i} for i, j in enumerate(s)] for k, s in enumerate(plan.shards)}


def test_merge_gives_every_job_once_in_run_order():
    plan, jobs = _plan()
    merged = sh.merge_records(plan, _records(plan))
    assert [r["job_id"] for r in merged] == [j.job_id for j in jobs]
    assert sh.shard_complete(plan, 0, _records(plan)[0])
    assert not sh.shard_complete(plan, 0, _records(plan)[0][1:])


def test_merge_refuses_duplicates_missing_and_strays():
    plan, _ = _plan()
    where = lambda k: f"OUT/shards/{k}/episodes.jsonl"
    recs = _records(plan)
    recs[1].append(dict(recs[1][0]))
    with pytest.raises(sh.ShardMergeError, match=r"shards/1/episodes.jsonl: job 'a/q\d' recorded twice"):
        sh.merge_records(plan, recs, where)
    recs = _records(plan)
    lost = recs[0].pop()["job_id"]
    with pytest.raises(sh.ShardMergeError, match=f"1 job.*without a record \\({lost}\\) in OUT/shards/0"):
        sh.merge_records(plan, recs, where)
    recs = _records(plan)
    recs[0].append(dict(recs[1][0]))
    with pytest.raises(sh.ShardMergeError, match="belongs to shard 1"):
        sh.merge_records(plan, recs, where)
    recs = _records(plan)
    recs[0].append({"job_id": "b/q9"})
    with pytest.raises(sh.ShardMergeError, match="no job of this run"):
        sh.merge_records(plan, recs, where)
    with pytest.raises(sh.ShardMergeError, match=r"no results for shard\(s\) \[1\]"):
        sh.merge_records(plan, {0: _records(plan)[0]}, where)


def test_records_written_atomically_read_back(tmp_path):
    from acejax.run.records import read_records
    recs = [{"job_id": "a/1", "v": 1.5}, {"job_id": "a/2", "v": [1, 2]}]
    sh.write_records_atomic(tmp_path / "x" / "episodes.jsonl", recs)
    assert read_records(tmp_path / "x" / "episodes.jsonl") == recs
    assert not (tmp_path / "x" / "episodes.jsonl.tmp").exists()
