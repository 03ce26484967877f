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
from acejax.tasks.navigation import goat_scene, instance_id_of, ovon_episodes, scene_key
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


def test_run_command_checks_its_file_arguments(files, tmp_path, capsys):
    from acejax.cli import main
    root, _ = files
    out = str(tmp_path / "o")
    for argv, match in (
            (["run", "--suite", "files", "--out", out], "--episodes-file"),
            (["run", "--suite", "files", "--episodes-file", str(root / "episodes"),
              "--scene-dir", str(tmp_path), "--out", out], "no mesh for scene"),
            (["run", "--suite", "demo", "--scene-dir", str(tmp_path), "--out", out],
             "go with --suite files")):
        assert main(argv) == 2  # one line on stderr
        err = capsys.readouterr().err.strip().splitlines()
        assert err[-1].startswith("acejax run: ") and match in err[-1]


def _write_obj(path, mesh):
    """A labelled OBJ (one object ``instance_<id>`` per instance)."""
    lines = [f"v {x:.5f} {y:.5f} {z:.5f}" for x, y, z in mesh.vertices]
    for iid in np.unique(mesh.face_instance):
        lines.append(f"o instance_{iid}")
        lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.faces[mesh.face_instance == iid]]
    path.write_text("\n".join(lines) + "\n")


def test_a_two_storey_scan_becomes_one_scene_per_level(tmp_path):
    """Episodes starting on two floors of one scan: scenes <key>:L0 and <key>:L1, each in its
    own level frame (floor at z = 0), goal poses moved with them."""
    from acejax.world.mesh import SceneMesh, house_mesh
    house = generate_house(6)
    nav = navgrid(house)
    m = house_mesh(house)
    up = m.vertices + np.array([0, 0, 3.0], np.float32)
    two = SceneMesh(np.concatenate([m.vertices, up]), np.concatenate([m.faces, m.faces + len(up)]),
                    np.concatenate([m.face_instance, m.face_instance + 1000]))
    _write_obj(tmp_path / "T.obj", two)
    data = goat_scene(house, nav, view_points(house, nav), n_episodes=2, seed=0)
    data = {"episodes": data["episodes"], "goals": {k.replace(scene_key(house), "T.basis.glb"): v
                                                    for k, v in data["goals"].items()}}
    for e in data["episodes"]:
        e["scene_id"] = "T.basis.glb"
        e["tasks"] = [t for t in e["tasks"] if t[1] == "image"][:1] or e["tasks"][:1]
    hab = np.asarray(data["episodes"][1]["start_position"])
    data["episodes"][1]["start_position"] = (hab + [0, 3.0, 0]).tolist()  # y-up: 3 m higher

    def raised(v):  # a goal's record moved onto the upper storey (ids + 1000, 3 m higher)
        if isinstance(v, list):
            return [raised(x) for x in v]
        if not isinstance(v, dict):
            return v
        out = {k: raised(x) for k, x in v.items()}
        if isinstance(out.get("position"), list) and len(out["position"]) == 3:
            out["position"] = [out["position"][0], out["position"][1] + 3.0, out["position"][2]]
        if isinstance(out.get("object_id"), str):
            cat, i = out["object_id"].rsplit("_", 1)
            out["object_id"] = f"{cat}_{int(i) + 1000}"
        return out

    for objs in data["goals"].values():
        objs += raised(objs)
    up_tasks = [list(t) for t in data["episodes"][1]["tasks"]]
    for t in up_tasks:
        if t[2] is not None:
            cat, i = t[2].rsplit("_", 1)
            t[2] = f"{cat}_{int(i) + 1000}"
    # the upper start with its goal on the lower floor: left out (levels have no stairs)
    data["episodes"].append({**data["episodes"][1], "episode_id": 99})
    data["episodes"][1]["tasks"] = up_tasks
    (tmp_path / "T.json").write_text(json.dumps(data))
    suite = suite_from_files([tmp_path / "T.json"], scenes={"T.basis.glb": tmp_path / "T.obj"},
                             sim=SIM)
    try:
        assert suite.bank.keys == ["T.basis.glb:L0", "T.basis.glb:L1"]
        lo, hi = suite.goat
        (why,) = suite.dropped
        assert why.endswith("T.json: goat T.basis.glb/99: goal 0: no navigable cell of level "
                            "T.basis.glb:L1 sees 'book_403' (on another floor, or out of sight "
                            "of the floor); scan levels have no stairs")
        assert (lo.scene_id, hi.scene_id) == ("T.basis.glb:L0", "T.basis.glb:L1")
        assert abs(lo.start_position[2]) < 0.1 and abs(hi.start_position[2]) < 0.1
        assert suite.bank["T.basis.glb:L1"].level.floor_z == pytest.approx(3.0, abs=1e-5)
        for ep in (lo, hi):
            sc = suite.bank[ep.scene_id]
            assert sc.nav.reachable[tuple(sc.nav.spec.to_cell(sc.snap(ep.start_position[:2])))]
            g = ep.goals[0]
            # the file's goal heights are above this floor (the upper goal's 3 m more)
            floor = float(house.bounds[0][2]) + (3.0 if ep is hi else 0.0)
            if g.image_pose is not None:  # goal poses move with the level
                want = floor + 1.25 - sc.level.floor_z
                assert g.image_pose[0][2] == pytest.approx(want, abs=1e-4)
            np.testing.assert_allclose(g.view_points[:, 2], floor - sc.level.floor_z, atol=1e-4)
            assert len(sc.view_point_cells([instance_id_of(n) for n in g.instance_ids]))
    finally:
        suite.bank.close()
