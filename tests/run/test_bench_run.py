"""acejax bench run: a row per (scene, B) with slot-steps, phases and the run's own counts."""

import argparse
import json

import pytest

from acejax.config import ConfigError
from acejax.run import bench
from acejax.run.phases import PHASES


def run(argv):
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    return bench.main(parser.parse_args(argv))


def test_bench_run_writes_a_row(tmp_path, capsys):
    """On the demo suite at the golden demo run's shapes (B = 3, 64²: test_driver), whose
    programs that test has compiled."""
    out = tmp_path / "bench_run.json"
    assert run(["--suite", "demo", "--batch", "3", "--resolution", "64", "--jobs", "2",
                "--budget", "2", "--task", "ovon", "--device-name", "dev",
                "--out", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert [(r["scene"], r["batch"], r["device"]) for r in rows] == [("procedural", 3, "dev")]
    for r in rows:
        assert r["jobs"] == 2 and r["task"] == "ovon" and r["method"] == "ace"
        assert r["resolution"] == 64 and r["houses"] == "demo"
        # two single-goal jobs of at most 2 steps: every step of every job is a slot-step
        assert 2 <= r["slot_steps"] <= 4 and r["steps"] >= r["slot_steps"] / r["batch"]
        assert set(r["phase_s"]) == set(PHASES) | {"compile"}
        assert sum(r["phase_s"].values()) <= r["wall_s"] + 1e-3
        assert r["slot_steps_per_s"] == round(r["slot_steps"] / r["wall_s"], 3)
        assert r["vlm_requests"] > 0
    assert "| procedural | 3 |" in capsys.readouterr().out


def test_the_default_suite_is_procedural_and_sized_by_the_jobs():
    def name(argv):
        p = argparse.ArgumentParser()
        bench.add_arguments(p)
        return bench._suite_name(p.parse_args(argv), 8)

    assert name(["--task", "ovon"]) == "procedural:ovon=8,houses=4,seed=7"
    assert name(["--houses", "2", "--seed", "3"]) == "procedural:eqa=8,houses=2,seed=3"
    assert name(["--suite", "demo"]) == "demo"


@pytest.mark.parametrize("argv, match", [
    (["--suite", "demo", "--houses", "2"], "not with --suite"),
    (["--resolution", "4"], "--resolution"),
    (["--suite", "demo-eqa", "--task", "goat"], "no goat episodes"),
])
def test_bad_arguments_are_refused(argv, match, tmp_path):
    with pytest.raises(ConfigError, match=match):
        run(argv + ["--batch", "1", "--out", str(tmp_path / "b.json")])
