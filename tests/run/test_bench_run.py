"""acejax bench run: a row per (scene, B) with slot-steps, phases and the run's own counts."""

import argparse
import json

from acejax.run import bench
from acejax.run.phases import PHASES


def run(argv):
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    return bench.main(parser.parse_args(argv))


def test_bench_run_writes_a_row(tmp_path, capsys):
    out = tmp_path / "bench_run.json"
    assert run(["--batch", "2", "--jobs", "2", "--budget", "2", "--houses", "1",
                "--task", "ovon", "--device-name", "dev", "--out", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert [(r["scene"], r["batch"], r["device"]) for r in rows] == [("procedural", 2, "dev")]
    for r in rows:
        assert r["jobs"] == 2 and r["task"] == "ovon" and r["method"] == "ace"
        # two single-goal jobs of at most 2 steps: every step of every job is a slot-step
        assert 2 <= r["slot_steps"] <= 4 and r["steps"] >= r["slot_steps"] / r["batch"]
        assert set(r["phase_s"]) == set(PHASES) | {"compile"}
        assert sum(r["phase_s"].values()) <= r["wall_s"] + 1e-3
        assert r["slot_steps_per_s"] == round(r["slot_steps"] / r["wall_s"], 3)
        assert r["vlm_requests"] > 0
    assert "| procedural | 2 |" in capsys.readouterr().out
