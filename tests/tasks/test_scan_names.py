"""HM3D names and honest errors for real episode files over scans: raw category names of
``.semantic.txt`` and of episode files resolve through one table, names outside the
vocabulary are listed once per file with counts, and each episode a scan cannot hold is left
out with one line naming the file, the episode and why (positions in the file's frame).

The scan is built here: a walled floor and five boxes as an HM3D ``<stem>.semantic.glb`` (instance
colours per vertex, y-up) with its ``<stem>.semantic.txt`` (ids from 1, as HM3D numbers them).
"""

import io
import json

import numpy as np
import pytest
import trimesh

from acejax.config import CameraConfig, SimConfig
from acejax.run.commands import print_file_diagnostics
from acejax.tasks.habitat import position_to_habitat
from acejax.tasks.loaders import parse_goat_scene, parse_ovon
from acejax.tasks.suites import NoEpisodeError, suite_from_files
from acejax.world.category_names import (ALIASES, canonical_category, describe_unknown,
                                         is_known, unknown_names)
from acejax.world.mesh import Z_TO_Y, boxes_to_triangles
from acejax.world.mesh_scene import MeshLevel, MeshSceneSource
from acejax.world.scene_files import find_scene_files
from acejax.world.vocab import CATEGORY_NAMES

SIM = SimConfig(camera=CameraConfig(width=64, height=64))
STEM = "S1"
KEY = f"{STEM}.basis.glb"
BOXES = {  # id: (raw category, lo, hi), acejax z-up metres; no id 2, none is 0
    1: ("floor", (-4, -4, -0.1), (4, 4, 0.0)),
    3: ("toilet", (-2.2, -2.3, 0), (-1.8, -1.7, 0.8)),
    4: ("couch", (-3, 1.5, 0), (-1, 2.4, 0.8)),
    5: ("bed", (1, 1, 0), (3, 2.6, 0.5)),
    6: ("shower dial", (3.0, -3.0, 1.2), (3.1, -2.9, 1.3)),
    7: ("Shower_Dial", (3.0, -2.0, 1.2), (3.1, -1.9, 1.3)),
    # walls round the floor: a floor level is an enclosed slab (acejax.world.mesh_levels)
    8: ("wall", (-4.1, -4.1, 0), (4.1, -4.0, 2.5)),
    9: ("wall", (-4.1, 4.0, 0), (4.1, 4.1, 2.5)),
    10: ("wall", (-4.1, -4.0, 0), (-4.0, 4.0, 2.5)),
    11: ("wall", (4.0, -4.0, 0), (4.1, 4.0, 2.5)),
}
START = [0.5, 0.0, 0.5]  # Habitat y-up: acejax (0.5, -0.5, 0), on the floor, clear


def _colour(i):
    return (i * 40 % 256, 255 - i * 30, 17 * i)


def _write_scan(root, labelled=True):
    """The scan's folder in HM3D's layout: <root>/00001-S1/S1.semantic.glb + .semantic.txt,
    or (labelled=False) S1.basis.glb alone, the same geometry without instance colours."""
    vs, fs, cs = [], [], []
    for i, (_, lo, hi) in BOXES.items():
        v, f = boxes_to_triangles(np.array([lo], np.float32), np.array([hi], np.float32))
        fs.append(f + sum(len(x) for x in vs))
        vs.append(v)
        cs.append(np.tile(_colour(i) + (255,), (len(v), 1)))
    m = trimesh.Trimesh(np.concatenate(vs).astype(np.float64) @ Z_TO_Y.T, np.concatenate(fs),
                        process=False)
    d = root / f"00001-{STEM}"
    d.mkdir(parents=True)
    if not labelled:
        (d / KEY).write_bytes(m.export(file_type="glb"))
        return d
    m.visual = trimesh.visual.ColorVisuals(m, vertex_colors=np.concatenate(cs).astype(np.uint8))
    (d / f"{STEM}.semantic.glb").write_bytes(m.export(file_type="glb"))
    lines = ["HM3D Semantic Annotations"] + [
        '{},{:02X}{:02X}{:02X},"{}",0'.format(i, *_colour(i), c) for i, (c, *_) in BOXES.items()]
    (d / f"{STEM}.semantic.txt").write_text("\n".join(lines) + "\n")
    return d


def _centre(object_id: str) -> list[float]:
    """The Habitat position of a goal object (the origin for ids the scan lacks)."""
    iid = object_id.rsplit("_", 1)[-1]
    if not iid.isdigit() or int(iid) not in BOXES:
        return [0.0, 0.0, 0.0]
    _, lo, hi = BOXES[int(iid)]
    return position_to_habitat(np.add(lo, hi) / 2).tolist()


def _ovon(episodes):
    """An HM3D-OVON file: episodes (id, category, [object ids], start), goals per category."""
    goals, eps = {}, []
    for eid, cat, objs, start in episodes:
        eps.append({"episode_id": eid, "scene_id": f"hm3d/val/00001-{STEM}/{KEY}",
                    "start_position": start, "start_rotation": [0, 0, 0, 1],
                    "object_category": cat, "info": {}})
        goals[f"{KEY}_{cat}"] = [{"object_id": o, "position": _centre(o), "view_points": []}
                                 for o in objs]
    return {"episodes": eps, "goals_by_category": goals}


# --- the table ----------------------------------------------------------------------------


def test_hm3d_raw_names_resolve_to_the_vocabulary():
    for raw, want in [("Couch", "sofa"), ("kitchen_cabinet", "cabinet"), ("  Picture ", "picture"),
                      ("chair /otherroom", "chair"), ("shelf /w clutter", "shelf"),
                      ("unknown/ probably sofa", "sofa"), ("nighstand", "nightstand"),
                      ("chest of drawers", "dresser"), ("pillows", "pillow"), ("boxes", "box"),
                      ("bathroom mirror", "mirror"), ("kitchen lower cabinet", "cabinet"),
                      ("small table lamp", "lamp"), ("painting", "picture"), ("carpet", "rug"),
                      ("kitchen table", "dining table"), ("door frame", "door"),
                      ('"tv"', "tv"), ("flooring", "floor")]:
        assert canonical_category(raw) == want, raw
    # an annotator's placeholder names nothing: such instances are unnamed, not "unknown"s
    for raw in ("unknown", "Unknown", " UNKNOWN ", "unlabeled", ""):
        assert canonical_category(raw) == "", raw
    assert unknown_names(["unknown", "couch", "shower dial"]) == {"shower dial": 1}
    # names no vocabulary kind means are kept, spelt in lower case with single spaces
    for raw, kept in [("shower dial", "shower dial"), ("Ceiling  Lamp", "ceiling lamp"),
                      ("wall lamp", "wall lamp"), ("side table", "side table"),
                      ("table", "table"), ("glasses", "glasses"), ("cabinet door", "cabinet door")]:
        assert canonical_category(raw) == kept and not is_known(raw), raw
    for name in list(ALIASES) + list(CATEGORY_NAMES) + ["shower dial", "kitchen stuff"]:
        once = canonical_category(name)
        assert canonical_category(once) == once, name
    counts = unknown_names(["table", "Side_Table", "table", "couch", "", "floor"])
    assert counts == {"table": 2, "side table": 1}
    assert describe_unknown(counts) == "table ×2, side table ×1"


def test_episode_goal_names_resolve_and_key_the_raw_tables():
    data = _ovon([("0", "couch", ["couch_4"], START)])
    (ep,) = parse_ovon(data)
    assert ep.goals[0].category == "sofa" and ep.goals[0].instance_ids == ("couch_4",)
    goat = {"episodes": [{"episode_id": 1, "scene_id": KEY, "start_position": START,
                          "start_rotation": [0, 0, 0, 1],
                          "tasks": [["Bath Tub", "object", None],
                                    ["couch", "description", "couch_4"]]}],
            "goals": {f"{KEY}_Bath Tub": [{"object_id": "tub_8", "position": [0, 0, 0]}],
                      f"{KEY}_couch": [{"object_id": "couch_4", "position": [0, 0, 0],
                                        "lang_desc": "the grey couch"}]}}
    (g,) = parse_goat_scene(goat)
    assert [x.category for x in g.goals] == ["bathtub", "sofa"]


def test_semantic_txt_names_resolve_and_skipped_ids_are_no_objects(tmp_path, caplog):
    _write_scan(tmp_path)
    mesh = find_scene_files(KEY, tmp_path).load()
    # no textured partner: its colours are labels, and the user is told once
    (warn,) = [r.getMessage() for r in caplog.records if "false colour" in r.getMessage()]
    assert warn.startswith(str(tmp_path / f"00001-{STEM}" / f"{STEM}.semantic.glb"))
    assert mesh.instances[4]["category"] == "couch"  # the file's own name, as read
    level = MeshLevel(MeshSceneSource(mesh, np.array([[0.5, -0.5, 0.0]])), extent_m=12.0)
    cats = {o.id: o.category for o in level.house.instances}
    assert cats == {0: "", 1: "floor", 2: "", 3: "toilet", 4: "sofa", 5: "bed",
                    6: "shower dial", 7: "shower dial", 8: "wall", 9: "wall", 10: "wall",
                    11: "wall"}
    # ids 0 and 2 only hold the record's places (instances[i] is id i): no objects
    assert sorted(o.id for o in level.house.objects) == [3, 4, 5, 6, 7]


def test_read_semantic_txt_keeps_quoted_commas(tmp_path):
    from acejax.world.mesh import read_semantic_txt
    p = tmp_path / "a.semantic.txt"
    p.write_text('HM3D Semantic Annotations\n1,FF0000,"table, round",0\n2,00ff00,"chair",1\n')
    assert read_semantic_txt(p) == {(255, 0, 0): (1, "table, round"), (0, 255, 0): (2, "chair")}


# --- file suites: what is left out, and why -----------------------------------------------


@pytest.fixture(scope="module")
def scan(tmp_path_factory):
    root = tmp_path_factory.mktemp("scans")
    _write_scan(root)
    return root


def test_goals_the_scan_cannot_hold_are_left_out_one_line_each(scan, tmp_path):
    ovon = tmp_path / "ovon.json"
    ovon.write_text(json.dumps(_ovon([
        ("0", "couch", ["couch_4"], START),                  # raw name: resolves to sofa
        ("1", "toilet", ["toilet_3", "toilet_999"], START),  # no 999: toilet_3 alone
        ("2", "bed", ["toilet_5"], START),                   # fine: 5 is the bed
        ("3", "toilet ", ["toilet_5"], START),               # 5 is the bed, not a toilet
        ("4", "shower dial", ["shower dial_6", "shower dial_7"], START),  # unknown name, kept
        ("5", "sofa", ["couch4"], START),                    # malformed object id
        ("6", "couch", ["couch_4"], [40.0, 0.0, -3.0]),      # off the scan
    ])))
    suite = suite_from_files([ovon], scene_dir=scan, sim=SIM)
    try:
        txt = scan / f"00001-{STEM}" / f"{STEM}.semantic.txt"
        assert suite.dropped == [
            f"{ovon}: ovon {KEY}/3: goal 0: object 'toilet_5': instance 5 is a 'bed' in {txt}, "
            "not a 'toilet'",
            f"{ovon}: ovon {KEY}/5: goal 0: object id 'couch4' is not of the form "
            "<category>_<instance id>",
            # the file's own y-up frame, as written there (acejax's z-up would be [40, 3, 0])
            f"{ovon}: ovon {KEY}/6: no floor under the start (start at [40.0, 0.0, -3.0] in the "
            "file's frame)",
        ]
        assert [e.episode_id for e in suite.ovon] == ["0", "1", "2", "4"]
        assert [e.goals[0].category for e in suite.ovon] == ["sofa", "toilet", "bed",
                                                             "shower dial"]
        (one,) = [e for e in suite.ovon if e.episode_id == "1"]
        assert one.goals[0].instance_ids == ("toilet_3",) and len(one.goals[0].positions) == 1
        house = suite.bank[KEY].house
        assert house.instances[4].category == "sofa" and house.instances[5].category == "bed"
        assert suite.notes == [
            f"{ovon}: names outside the vocabulary (kept as named), goals per name: "
            "shower dial ×1",
            f"{txt}: names outside the vocabulary (kept as named), instances per name: "
            "shower dial ×2",
            f"{ovon}: ovon {KEY}/1: goal 0: an instance left out (1 of 2 kept): object "
            "'toilet_999': the scene has no instance 999",
        ]
        out = io.StringIO()
        print_file_diagnostics(suite.notes, suite.dropped, len(suite), out)
        lines = out.getvalue().splitlines()
        assert lines[:3] == [f"acejax run: {n}" for n in suite.notes]
        assert lines[3:6] == [f"acejax run: left out {d}" for d in suite.dropped]
        assert lines[6:] == ["acejax run: 3 of 7 episodes left out, reasons above"]
    finally:
        suite.bank.close()


def test_a_level_that_cannot_be_built_leaves_out_its_episodes_only(scan, tmp_path):
    """A start on the floor but under the bed: its level has no navigable cell near any start.
    Its episodes are left out with the reason (positions in the file's frame), not the run."""
    ovon = tmp_path / "ovon.json"
    ovon.write_text(json.dumps(_ovon([("0", "sofa", ["couch_4"], [2.0, 0.0, -1.8])])))
    with pytest.raises(NoEpisodeError) as e:
        suite_from_files([ovon], scene_dir=scan, sim=SIM)
    assert e.value.dropped == [
        f"{ovon}: ovon {KEY}/0: start at [2.0, 0.0, -1.8] in the file's frame, its level cannot "
        f"be simulated: {KEY}: no navigable cell within 0.5 m of any start (first start "
        "[2.0, 1.8], level frame)"]


def test_an_instance_the_scan_leaves_unnamed_takes_one_name(tmp_path):
    """Labelled faces without a category table (an OBJ with instance_<id> objects): the goal
    names the instance; a second goal may not name it otherwise."""
    from acejax.tasks.suites import _check_goals
    from acejax.world.scene_files import SceneFiles
    (a,) = parse_ovon(_ovon([("a", "couch", ["couch_4"], START)]))
    (b,) = parse_ovon(_ovon([("b", "bed", ["bed_4"], START)]))
    given = {}
    sf = SceneFiles(tmp_path / "x.obj")
    ok, why, notes = _check_goals(a, sf, {1, 4}, {}, given)
    assert ok == a and why is None and notes == [] and given == {4: "sofa"}
    assert _check_goals(b, sf, {1, 4}, {}, given) == (None, (
        "goal 0: object 'bed_4': instance 4 is a 'sofa' in another goal of the files, "
        "not a 'bed'"), [])
    assert given == {4: "sofa"}


def test_goals_on_a_scan_without_labels_refuse_with_every_reason(tmp_path, capsys):
    """Only S1.basis.glb (no .semantic pair): every goal is left out, and the run stops with
    the reasons on stderr and one line for the refusal, no traceback."""
    from acejax.cli import main
    scans = tmp_path / "scans"
    d = _write_scan(scans, labelled=False)
    ovon = tmp_path / "ovon.json"
    ovon.write_text(json.dumps(_ovon([("0", "couch", ["couch_4"], START),
                                      ("1", "bed", ["bed_5"], START)])))
    why = (f"scene {KEY} has no instance labels ({d / KEY} labels no face), so no goal can be "
           "found in it; HM3D keeps them in <scene>.semantic.glb with <scene>.semantic.txt")
    with pytest.raises(NoEpisodeError) as e:
        suite_from_files([ovon], scene_dir=scans, sim=SIM)
    assert e.value.dropped == [f"{ovon}: ovon {KEY}/0: {why}", f"{ovon}: ovon {KEY}/1: {why}"]
    assert str(e.value) == (f"no episode of {ovon} can be simulated: all 2 left out; the first: "
                            f"{ovon}: ovon {KEY}/0: {why}")
    rc = main(["run", "--suite", "files", "--episodes-file", str(ovon), "--scene-dir",
               str(scans), "--out", str(tmp_path / "out"), "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert err == [f"acejax run: left out {ovon}: ovon {KEY}/0: {why}",
                   f"acejax run: left out {ovon}: ovon {KEY}/1: {why}",
                   f"acejax run: {e.value}"]
