import argparse
import json
import sys

import pytest

from acejax.render import bench

KEYS = {"impl", "device", "batch", "resolution", "frames_per_s", "rays_per_s"}


def run(argv):
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    return bench.main(parser.parse_args(argv))


def test_bench_writes_rows_and_merges_runs(tmp_path, capsys):
    out = tmp_path / "bench_render.json"
    common = ["--batch", "1", "--resolution", "16", "12", "--repeats", "1", "--min-seconds", "0",
              "--out", str(out)]
    assert run(["--impl", "jax-box", "--device-name", "dev-a"] + common) == 0
    rows = json.loads(out.read_text())["rows"]
    assert [(r["impl"], r["batch"], r["resolution"]) for r in rows] == [
        ("jax-box", 1, 16), ("jax-box", 1, 12)]
    for r in rows:
        assert KEYS <= set(r) and r["device"] == "dev-a" and r["boxes"] > 0
        assert r["frames_per_s"] > 0
        side = r["resolution"]
        assert r["rays_per_s"] == pytest.approx(r["frames_per_s"] * side * side, rel=1e-4)
    assert "jax-box" in capsys.readouterr().out  # the printed table
    # A run on another device adds its rows; rerunning a device replaces its own.
    run(["--impl", "jax-box", "--device-name", "dev-b", "--batch", "1", "--resolution", "16",
         "--repeats", "1", "--min-seconds", "0", "--out", str(out)])
    run(["--impl", "jax-box", "--device-name", "dev-a"] + common)
    rows = json.loads(out.read_text())["rows"]
    assert sorted((r["device"], r["resolution"]) for r in rows) == [
        ("dev-a", 12), ("dev-a", 16), ("dev-b", 16)]
    assert not list(tmp_path.glob(".bench_render.*"))  # no temporary file left behind


def test_bench_skips_warp_rows_when_warp_is_missing(tmp_path, capsys, monkeypatch):
    import acejax.render

    monkeypatch.setitem(sys.modules, "acejax.render.mesh", None)  # import fails like no warp
    monkeypatch.delattr(acejax.render, "mesh", raising=False)
    out = tmp_path / "b.json"
    assert run(["--impl", "jax-box", "warp-mesh", "--batch", "1", "--resolution", "16",
                "--repeats", "1", "--min-seconds", "0", "--out", str(out)]) == 0
    assert {r["impl"] for r in json.loads(out.read_text())["rows"]} == {"jax-box"}
    assert "warp-mesh: skipped" in capsys.readouterr().err
