"""Shards on a local Ray cluster of two worker processes: `acejax run --ray` and `acejax sweep
--ray` give the records and summaries of a single-process run; a killed shard resumes. The
same without Ray (`--ray processes`).

Tiny runs (budget 3, 64² renders, B = 2). The Ray tests' single-process baselines run first as
subprocesses and fill a JAX compilation cache that the Ray workers (started by this module with
the same environment) reuse, so the shards do not compile again. The `--ray processes` run has
the golden demo run's settings (B = 3, budget 4) and is checked against its records.
"""

import argparse
import io
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from acejax.run import commands, sweep_commands
from acejax.run.records import read_records

ROOT = Path(__file__).resolve().parents[2]
COMMON = ["--batch", "2", "--budget", "3", "--resolution", "64", "--no-progress"]
RUN = ["run", "--suite", "demo-ovon", "--methods", "ace", "--episodes", "2"] + COMMON
SWEEP = (["sweep", "--suite", "demo-eqa", "--grid", "alpha=1.0,2.2", "--episodes", "2",
          "--checkpoint-every", "1"] + COMMON)
# who paid for a request (sent / cache hit / deduplicated) depends on which jobs share a
# cache and a step; every other field of a record must match
PAYMENT = ("vlm_sources", "vlm_tokens")


def _args(module, argv):
    p = argparse.ArgumentParser()
    module.add_arguments(p)
    return p.parse_args(argv)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    ray = pytest.importorskip("ray")
    env = {"JAX_COMPILATION_CACHE_DIR": str(tmp_path_factory.mktemp("jax-cache")),
           "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0", "PYTHONUNBUFFERED": "1"}
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)  # the workers inherit the environment of the cluster's start
    ray.init(num_cpus=2, object_store_memory=100 * 2**20, include_dashboard=False)
    try:
        yield {**os.environ}
    finally:
        ray.shutdown()
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _baseline(argv, out, env):
    subprocess.run([sys.executable, "-m", "acejax.cli"] + argv + ["--out", str(out)],
                   check=True, env=env, cwd=ROOT, capture_output=True)


def _by_id(records, drop=()):
    return {r["job_id"]: {k: v for k, v in r.items() if k not in drop} for r in records}


def test_run_in_two_shards_matches_one_process(cluster, tmp_path):
    from acejax.perception.cache import ResponseCache
    base, sharded = tmp_path / "base", tmp_path / "sharded"
    _baseline(RUN, base, cluster)
    args = _args(commands, RUN[1:] + ["--out", str(sharded), "--ray", "auto", "--shards", "2",
                                      "--shard-cache", "per-shard"])
    assert commands.main(args) == 0
    want, got = read_records(base / "episodes.jsonl"), read_records(sharded / "episodes.jsonl")
    assert len(got) == len({r["job_id"] for r in got}) == 2
    assert _by_id(got) == _by_id(want)
    assert json.loads((sharded / "summary.json").read_text()) == json.loads(
        (base / "summary.json").read_text())
    assert (sharded / "summary.md").read_text() == (base / "summary.md").read_text()
    plan = json.loads((sharded / "shards" / "plan.json").read_text())
    assert [len(s) for s in plan["shards"]] == [1, 1]
    for k in range(2):  # each shard ran as an ordinary run in its own folder
        assert len(read_records(sharded / "shards" / str(k) / "episodes.jsonl")) == len(
            plan["shards"][k])
    # the per-shard caches, united, hold exactly the replies the single process cached
    with ResponseCache(base / "vlm-cache.sqlite") as a, ResponseCache(
            sharded / "vlm-cache.sqlite") as b:
        assert {r[0]: r[3] for r in b.rows()} == {r[0]: r[3] for r in a.rows()}
    # the same run again finds everything done and changes nothing
    args.resume = True
    assert commands.main(args) == 0
    assert read_records(sharded / "episodes.jsonl") == got


def _kill_when_checkpointed(folder: Path, box: dict) -> None:
    deadline = time.time() + 300
    while time.time() < deadline:
        ck, worker = folder / "checkpoints", folder / "worker.json"
        if worker.exists() and ck.exists() and any(p.name.isdigit() for p in ck.iterdir()):
            pid = json.loads(worker.read_text())["pid"]
            box["records_at_kill"] = len(read_records(folder / "episodes.jsonl"))
            os.kill(pid, signal.SIGKILL)
            box["killed"] = pid
            return
        time.sleep(0.02)


def test_sweep_shard_killed_then_resumed_matches_one_process(cluster, tmp_path):
    base, sharded = tmp_path / "base", tmp_path / "sharded"
    _baseline(SWEEP, base, cluster)
    argv = SWEEP[1:] + ["--out", str(sharded), "--ray", "auto", "--shards", "2",
                        "--shard-retries", "0"]
    box = {}
    watcher = threading.Thread(target=_kill_when_checkpointed,
                               args=(sharded / "shards" / "1", box), daemon=True)
    watcher.start()
    with pytest.raises(SystemExit, match=r"1 of 2 shards failed \(shard 1 .*--resume"):
        sweep_commands.main(_args(sweep_commands, argv))
    watcher.join(timeout=5)
    assert "killed" in box and box["records_at_kill"] < 2
    assert not (sharded / "episodes.jsonl").exists()  # nothing merged from a partial run
    with pytest.raises(SystemExit, match="sharded run"):  # its progress is in the shards
        sweep_commands.main(_args(sweep_commands, SWEEP[1:] + ["--out", str(sharded),
                                                               "--resume"]))

    assert sweep_commands.main(_args(sweep_commands, argv + ["--resume"])) == 0
    w = [json.loads((sharded / "shards" / str(k) / "worker.json").read_text()) for k in (0, 1)]
    assert [x["attempt"] for x in w] == [1, 2]  # shard 0 was kept, shard 1 resumed
    want, got = read_records(base / "episodes.jsonl"), read_records(sharded / "episodes.jsonl")
    assert len(got) == len({r["job_id"] for r in got}) == 4
    assert _by_id(got, PAYMENT) == _by_id(want, PAYMENT)
    assert json.loads((sharded / "summary.json").read_text()) == json.loads(
        (base / "summary.json").read_text())
    paid = ("vlm_sent", "vlm_cache_hits", "vlm_deduped", "vlm_saved", "tokens_in", "tokens_out")
    rows = lambda p: [{k: v for k, v in r.items() if k not in paid}
                      for r in json.loads((p / "sweep.json").read_text())["rows"]]
    assert rows(sharded) == rows(base)
    # OUT's queue counters are the shards' summed; the shard that was never killed accounts
    # for every request its episodes made (the killed invocation's counters died with it)
    total = lambda p: json.loads(p.read_text())["kinds"][-1]["requests"]
    shard = [sharded / "shards" / str(k) for k in (0, 1)]
    assert total(sharded / "vlm_counters.json") == sum(total(d / "vlm_counters.json") for d in shard)
    sources = [s for r in read_records(shard[0] / "episodes.jsonl") for s in r["vlm_sources"].values()]
    assert total(shard[0] / "vlm_counters.json") == sum(sum(s.values()) for s in sources) > 0


def test_without_ray_the_error_says_what_to_install(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` fails as if not installed
    from acejax.run.distributed import RayUnavailableError, require_ray
    with pytest.raises(RayUnavailableError, match=r"acejax\[ray\]"):
        require_ray()
    args = _args(commands, RUN[1:] + ["--out", str(tmp_path / "r"), "--ray", "auto"])
    with pytest.raises(RayUnavailableError, match=r"--ray needs Ray.*acejax\[ray\]"):
        commands.main(args)  # (acejax.cli prints it as one line "acejax run: ...")
    args = _args(sweep_commands, SWEEP[1:] + ["--out", str(tmp_path / "s"), "--ray", "auto"])
    with pytest.raises(SystemExit, match=r"acejax sweep: --ray needs Ray"):
        sweep_commands.main(args)
    assert not (tmp_path / "r").exists() and not (tmp_path / "s").exists()


def test_shard_options_are_checked():
    from acejax.config import ConfigError
    from acejax.run.distributed import RayOptions, ray_options
    assert ray_options({"ray": None}) is None
    o = ray_options({"ray": "auto", "shards": 3, "shard_gpus": 0.5})
    assert (o.address, o.shards, o.gpus, o.cpus, o.cache, o.retries) == ("auto", 3, 0.5, 1.0,
                                                                          "auto", 2)
    for kw, match in [({"shards": 0}, "--shards"), ({"gpus": -1.0}, "--shard-gpus"),
                      ({"cpus": 0.0}, "--shard-cpus"), ({"cache": "nfs"}, "--shard-cache"),
                      ({"retries": -1}, "--shard-retries")]:
        with pytest.raises(ConfigError, match=match):
            RayOptions(**kw)


# ---------------------------------------------------------------- --ray processes (no Ray)


def test_run_as_two_processes_of_this_machine_matches_one_process(monkeypatch, tmp_path):
    """Without Ray, and with Ray unavailable: the shards run as two spawned processes sharing
    one VLM cache, and the merged records and summary are a single process's: those of the
    golden demo records (tests/data), whose settings these are."""
    from demo_records import PATH as GOLDEN
    monkeypatch.setitem(sys.modules, "ray", None)
    out, ref = tmp_path / "sharded", tmp_path / "ref"
    args = _args(commands, ["--suite", "demo", "--methods", "ace", "--episodes", "2", "--batch",
                            "3", "--budget", "4", "--resolution", "64", "--no-progress",
                            "--out", str(out), "--ray", "processes", "--shards", "2"])
    assert commands.main(args) == 0
    got = read_records(out / "episodes.jsonl")
    want = [r for r in read_records(GOLDEN) if r["job_id"] in {r["job_id"] for r in got}]
    assert len(got) == len({r["job_id"] for r in got}) == len(want) == 2
    assert _by_id(got, PAYMENT) == _by_id(want, PAYMENT)
    ref.mkdir()
    commands.write_summary(ref, want)  # the same summary, less the run's judge
    summary = json.loads((out / "summary.json").read_text())
    assert summary.pop("judge")["identity"]["backend"] == "simulated-vlm"
    assert summary == json.loads((ref / "summary.json").read_text())
    workers = [json.loads((out / "shards" / str(k) / "worker.json").read_text())
               for k in (0, 1)]
    assert len({w["pid"] for w in workers} | {os.getpid()}) == 3  # a process each
    assert not (out / "shards" / "0" / "vlm-cache.sqlite").exists()  # one shared cache


def _dies_once(work, task):
    """A shard body whose first run kills its process (as the OOM killer would)."""
    from acejax.run.distributed import ShardResult
    mark = Path(task.folder) / "ran-once"
    if not mark.exists():
        Path(task.folder).mkdir(parents=True, exist_ok=True)
        mark.write_text("")
        os._exit(9)
    return ShardResult(task.index, [], [], None, "here", os.getpid(), 2, 0.0, 1.0)


def test_a_shard_whose_process_died_runs_again(monkeypatch, tmp_path):
    from acejax.run import distributed as D
    from acejax.run.distributed import RayOptions, ShardFailedError
    parts = [["a"], ["b"]]
    local = {k: tmp_path / str(k) for k in (0, 1)}
    info = {k: {"index": k} for k in (0, 1)}
    work = D.ShardWork(None, None, (), None, D.VLMSpec())
    monkeypatch.setattr(D, "run_shard", _dies_once)  # spawned children import it by name
    log = io.StringIO()
    D._run_processes(work, parts, local, [0, 1], RayOptions(D.PROCESSES, retries=1),
                     tmp_path / "c.sqlite", info, log)
    assert log.getvalue().count("its process died (exit code 9); running it again") == 2
    assert all(info[k]["attempt"] == 2 for k in (0, 1))
    for k in (0, 1):
        (local[k] / "ran-once").unlink()
    with pytest.raises(ShardFailedError, match=r"2 of 2 shards failed.*its process died "
                                               r"\(exit code 9\)"):
        D._run_processes(work, parts, local, [0, 1], RayOptions(D.PROCESSES, retries=0),
                         tmp_path / "c.sqlite", info, io.StringIO())
