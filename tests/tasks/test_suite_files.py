"""Real episode files over scans: a procedural house exported to GLB with a GOAT-Bench scene
file and an HM3D-OVON file (HM3D names and layout), run end to end through the Evaluator
(camera, batch and budget as tests/run/test_driver.py's, so the programs compiled there are
reused in one pytest process; only the mesh observe compiles anew)."""

import gzip
import json
import math

import numpy as np
import pytest

from acejax.config import CameraConfig, SimConfig
from acejax.run.commands import build_queue, jobs_for
from acejax.run.driver import Evaluator, RunSettings
from acejax.tasks.navigation import goat_scene, ovon_episodes, scene_key
from acejax.tasks.suites import SuiteError, read_episode_files, suite_from_files
from acejax.world.house import generate_house
from acejax.world.mesh import SceneFileError, export_glb
from acejax.world.navgrid import navgrid
from acejax.world.viewpoints import view_points

SIM = SimConfig(camera=CameraConfig(width=64, height=64))
SCAN = "S2ab"  # an HM3D-like scene hash


def _rename(data: dict, old: str, goals_key: str) -> dict:
    for e in data["episodes"]:
        e["scene_id"] = f"hm3d/val/00002-{SCAN}/{SCAN}.basis.glb"
    data[goals_key] = {k.replace(old, f"{SCAN}.basis.glb"): v for k, v in data[goals_key].items()}
    return data


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    root = tmp_path_factory.mktemp("hm3d")
    house = generate_house(2)
    nav = navgrid(house)
    vps = view_points(house, nav)
    scan_dir = root / "scans" / "val" / f"00002-{SCAN}"
    scan_dir.mkdir(parents=True)
    export_glb(house, scan_dir / f"{SCAN}.basis.glb")
    goat = goat_scene(house, nav, vps, n_episodes=1, seed=0)
    goat["episodes"][0]["tasks"] = goat["episodes"][0]["tasks"][:2]
    ep = root / "episodes"
    ep.mkdir()
    (ep / f"{SCAN}.json").write_text(json.dumps(_rename(goat, scene_key(house), "goals")))
    ovon = _rename(ovon_episodes(house, nav, vps, n_episodes=2, seed=1), scene_key(house),
                   "goals_by_category")
    ovon["episodes"][1]["start_position"] = [40.0, 0.0, 40.0]  # off the scan: left out
    with gzip.open(ep / f"{SCAN}-ovon.json.gz", "wt") as f:
        json.dump(ovon, f)
    return root, house


def test_episode_files_run_end_to_end(files, tmp_path):
    root, house = files
    suite = suite_from_files([root / "episodes"], scene_dir=root / "scans", sim=SIM, budget=3)
    try:
        key = f"{SCAN}.basis.glb"
        assert suite.bank.keys == [key] and suite.bank.renderer == "mesh"
        assert len(suite.goat) == 1 and len(suite.ovon) == 1 and not suite.questions
        assert len(suite.dropped) == 1 and "no floor under the start" in suite.dropped[0]
        scene = suite.bank[key]
        # goal categories of the files name the record's instances
        for g in suite.goat[0].goals + suite.ovon[0].goals:
            for name in g.instance_ids:
                iid = int(name.rsplit("_", 1)[1])
                assert scene.house.instances[iid].category == g.category
        configs, jobs = jobs_for(suite, ["ace"])
        queue = build_queue("sim", suite.bank, None, None, 0, tmp_path / "cache.sqlite")
        try:
            ev = Evaluator(jobs, configs, queue, suite.bank, SIM, tmp_path / "out",
                           RunSettings(batch=3, budget_eqa=3, budget_goal=3, progress=False))
            recs = ev.run()
        finally:
            queue.close()
        assert sorted(r["task"] for r in recs) == ["goat", "ovon"]
        lines = (tmp_path / "out" / "episodes.jsonl").read_text().splitlines()
        assert len(lines) == 2
        for r in recs:
            assert r["scene"] == key and len(r["subtasks"]) == (2 if r["task"] == "goat" else 1)
            assert math.isfinite(r["sr"]) and math.isfinite(r["spl"])
            for s in r["subtasks"]:
                assert s["steps"] <= 3 and 0.0 <= s["spl"] <= float(s["success"])
                assert s["shortest_m"] is not None and math.isfinite(s["shortest_m"])
                assert isinstance(s["distance_m"], float)
            assert sum(v for k, v in r["vlm"].items() if k != "fallbacks") > 0
        walked = [len(r["trajectory"]) > 1 for r in recs]
        assert any(walked), "some agent moved"
    finally:
        suite.bank.close()


def test_file_suite_errors(files, tmp_path):
    root, _ = files
    with pytest.raises(SuiteError, match="--scene-dir"):
        suite_from_files([root / "episodes"], sim=SIM)
    with pytest.raises(SceneFileError, match=f"no mesh for scene '{SCAN}.basis.glb'"):
        suite_from_files([root / "episodes"], scene_dir=tmp_path, sim=SIM)
    from acejax.tasks.loaders import EpisodeFileError
    (tmp_path / "odd.json").write_text(json.dumps({"something": 1}))
    with pytest.raises(EpisodeFileError, match="odd.json"):
        read_episode_files([tmp_path / "odd.json"])
    with pytest.raises(EpisodeFileError, match="no such file"):
        read_episode_files([tmp_path / "missing.json"])


def test_run_command_checks_its_file_arguments(files, tmp_path):
    from acejax.cli import main
    root, _ = files
    out = str(tmp_path / "o")
    with pytest.raises(SystemExit, match="--episodes-file"):
        main(["run", "--suite", "files", "--out", out])
    with pytest.raises(SystemExit, match="no mesh for scene"):
        main(["run", "--suite", "files", "--episodes-file", str(root / "episodes"),
              "--scene-dir", str(tmp_path), "--out", out])
    with pytest.raises(SystemExit, match="go with --suite files"):
        main(["run", "--suite", "demo", "--scene-dir", str(tmp_path), "--out", out])
