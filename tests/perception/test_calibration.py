"""Calibration against a real VLM (acejax.perception.calibration): the set's format, the
agreement measures, the committed frozen set (loads, covers every kind, the simulator answers
all of it validly) and the real side end to end against the local chat server."""

import json
import types

import numpy as np
import pytest

from acejax.perception import calibration as C
from acejax.perception.kinds import KINDS, validate_reply
from acejax.perception.prompting import PromptLibrary

from . import kind_examples as X
from .helpers import TEST_KEY

LIB = PromptLibrary()


def _digest(scene):
    return "d0"


def test_every_kind_round_trips_through_the_set_format(tmp_path):
    """Written and read back, each example request builds the same prompt, captions and
    overlays; its images come back as the stored JPEG (prompt size, lossy)."""
    ex = X.examples()
    picked = [e.request for e in ex.values()]
    man = C.write_set(tmp_path, picked, render=None, suite="demo", scene_digest=_digest)
    assert set(man["kinds"]) == set(KINDS) and man["scenes"] == {}
    cset = C.load_set(tmp_path)
    assert cset.kinds() == {k: 1 for k in sorted(KINDS)}
    for item, req in zip(cset.items, picked):
        for side in ("sim", "real"):
            back = cset.request(item, side)
            a, b = LIB.build(req), LIB.build(back)
            assert (a.kind, a.prompt, a.system) == (b.kind, b.prompt, b.system)
            assert [(i.caption, i.overlay) for i in a.images] == \
                [(i.caption, i.overlay) for i in b.images]
            assert all(i.pixels is not None and i.pixels.dtype == np.uint8 for i in b.images)
        assert back.context() == req.context()


def test_render_keys_go_to_the_simulator_and_pixels_to_the_real_model(tmp_path):
    from acejax.perception import kinds as K
    from acejax.perception.images import ImageRef, Overlay
    key = "view/1 scene=h1 x=1 y=2 z=1.5 yaw=0 pitch=-30 hfov=90 size=1280x1280"
    view = ImageRef(render_key=key, caption="Observation", overlay=Overlay(grid=True))
    req = K.TaskCueRequest(K.Task("question", "Where is the sofa?"), view)
    red = np.zeros((360, 360, 3), np.uint8)
    red[..., 0] = 200
    C.write_set(tmp_path, [req], render=lambda k: red, suite="demo",
                scene_digest=lambda s: f"digest-{s}")
    cset = C.load_set(tmp_path)
    assert cset.manifest["scenes"] == {"h1": "digest-h1"}
    (item,) = cset.items
    sim_view = cset.request(item, "sim").view
    assert sim_view.render_key == key and sim_view.overlay == Overlay(grid=True)
    real_view = cset.request(item, "real").view
    assert real_view.render_key is None and real_view.pixels.shape == (360, 360, 3)
    assert abs(int(real_view.pixels[..., 0].mean()) - 200) <= 3  # JPEG, quality 60
    C.check_scenes(cset, lambda s: f"digest-{s}")
    with pytest.raises(C.CalibrationSetError, match="changed since the set was recorded"):
        C.check_scenes(cset, lambda s: "other")


def test_a_broken_set_names_the_file_and_line(tmp_path):
    with pytest.raises(C.CalibrationSetError, match="manifest.json: missing"):
        C.load_set(tmp_path)
    C.write_set(tmp_path, [X.examples()["hidden_space"].request], render=None,
                suite="demo", scene_digest=_digest)
    with open(tmp_path / "requests.jsonl", "a") as f:
        f.write('{"id": "x", "kind": "nope", "request": {}}\n')
    with pytest.raises(C.CalibrationSetError, match=r"requests.jsonl:2: unknown kind 'nope'"):
        C.load_set(tmp_path)


def test_pick_spreads_the_requests_over_kinds():
    rec = [types.SimpleNamespace(kind=k, i=i) for i, k in
           enumerate(["a"] * 50 + ["b"] * 3 + ["c"] * 20)]
    got = C.pick(rec, 30, seed=0)
    kinds = [r.kind for r in got]
    # b has only 3; the other 27 split 13 / 14 between a and c.
    assert kinds.count("b") == 3 and sorted([kinds.count("a"), kinds.count("c")]) == [13, 14]
    assert C.pick(rec, 30, seed=0) == got  # seeded


def test_pick_spreads_a_kind_over_its_outcomes():
    # 40 views without the goal, 4 with it: a share of 10 takes all 4 found and 6 not found.
    rec = [types.SimpleNamespace(kind="visual_point", i=i) for i in range(44)]
    groups = ["found=False"] * 40 + ["found=True"] * 4
    got = C.pick(rec, 10, seed=1, groups=groups)
    assert sum(r.i >= 40 for r in got) == 4 and len(got) == 10
    assert [r.i for r in got] == sorted(r.i for r in got)
    assert C.outcome_group({"found": True, "cell": 3}) == "found=True"
    assert C.outcome_group({"score": 0.55}) == "score>=0.5:True"
    assert C.outcome_group({"score": 2}) == "mark>=3:False"


def _reply(kind, **value):
    return C.Reply(validate_reply(kind, value), True)


def test_agreement_measures_hand_computed():
    assert C.box_iou((0, 0, 0.5, 0.5), (0.25, 0.25, 0.75, 0.75)) == pytest.approx(1 / 7)
    items = [C.CalibrationItem(f"{k}-{i}", k, {}) for k, i in
             [("region_screen", 0), ("region_screen", 1), ("task_cue", 0),
              ("bbox_localize", 0), ("final_answer", 0), ("final_answer", 1),
              ("visual_point", 0), ("place_type", 0)]]
    sim = {"region_screen-0": _reply("region_screen", cells=[1, 2]),
           "region_screen-1": _reply("region_screen", cells=[]),
           "task_cue-0": _reply("task_cue", score=0.8),
           "bbox_localize-0": _reply("bbox_localize", found=True, bbox=[0, 0, 0.5, 0.5]),
           "final_answer-0": _reply("final_answer", answer="couch"),
           "final_answer-1": _reply("final_answer", answer="in the kitchen"),
           "visual_point-0": _reply("visual_point", found=True, cell=4, point=[0.5, 0.5]),
           "place_type-0": _reply("place_type", place="kitchen")}
    real = {"region_screen-0": _reply("region_screen", cells=[2, 3, 4]),
            "region_screen-1": _reply("region_screen", cells=[]),
            "task_cue-0": _reply("task_cue", score=0.5),
            "bbox_localize-0": _reply("bbox_localize", found=True,
                                      bbox=[0.25, 0.25, 0.75, 0.75]),
            "final_answer-0": _reply("final_answer", answer="sofa"),
            "final_answer-1": _reply("final_answer", answer="in the bedroom"),
            "visual_point-0": _reply("visual_point", found=True, cell=4, point=[0.8, 0.9]),
            "place_type-0": C.Reply({"place": "unknown"}, False)}
    rows = {(r["kind"], r["measure"]): r for r in C.agreement(items, sim, real)}
    # cells: {1,2} vs {2,3,4}: 1/4; both empty: 1 -> mean 0.625
    assert rows[("region_screen", "cells IoU")]["value"] == 0.625
    assert rows[("task_cue", "score abs Δ")]["value"] == pytest.approx(0.3)
    assert rows[("bbox_localize", "box IoU")]["value"] == pytest.approx(1 / 7, abs=1e-4)
    assert rows[("bbox_localize", "found")]["value"] == 1.0
    assert rows[("final_answer", "answer (judge)")]["value"] == 0.5  # couch = sofa; rooms differ
    assert rows[("visual_point", "cell")]["value"] == 1.0
    assert rows[("visual_point", "point abs Δ in cell")]["value"] == 0.5  # (0.3, 0.4)
    pt = rows[("place_type", "place")]
    assert pt["fallbacks"] == 1 and pt["n"] == 0 and pt["value"] is None
    assert "| place_type | place | 1 | 0 | 1 | — |" in C.table(list(rows.values()))


# ------------------------------------------------------------------ the committed set


@pytest.fixture(scope="module")
def committed():
    return C.load_set(C.DEFAULT_SET)


def test_committed_set_is_small_and_covers_every_kind(committed):
    kinds = committed.kinds()
    assert set(kinds) == set(KINDS), sorted(set(KINDS) - set(kinds))
    assert 250 <= len(committed.items) <= 350
    assert committed.manifest["kinds"] == kinds
    size = sum(f.stat().st_size for f in C.DEFAULT_SET.rglob("*") if f.is_file())
    assert size < 10.5e6, size  # ~1,200 images at 360², JPEG 60
    used = {ref for it in committed.items for ref in _image_ids(it.request)}
    assert used == set(committed.images)  # every stored image is used, none is missing


def _image_ids(value):
    if isinstance(value, dict):
        if "$image" in value:
            yield value["$image"]
        for v in value.values():
            yield from _image_ids(v)
    elif isinstance(value, list):
        for v in value:
            yield from _image_ids(v)


@pytest.fixture(scope="module")
def simulator(committed):
    from acejax.perception.calibration_commands import _simulator, _suite
    suite, _ = _suite(committed.manifest["suite"])
    return _simulator(suite.bank, "strong", 0)


@pytest.fixture(scope="module")
def sim_answers(committed, simulator):
    """The simulator's responses to the first 4 items of every kind of the committed set, by
    item id (the whole set, 300 items, is a minute more of rendering: `acejax calibrate`)."""
    from acejax.perception.calibration_commands import answer_all
    C.check_scenes(committed, simulator.scene_digest)  # the houses are the recorded ones
    items = committed.first_of_each_kind(4)
    resp = answer_all(simulator, [committed.request(it, "sim") for it in items])
    return {it.id: r for it, r in zip(items, resp)}


def test_simulator_answers_every_kind_of_the_committed_set_schema_valid(committed, sim_answers):
    bad = [(i, r.error) for i, r in sim_answers.items() if not r.reliable]
    assert not bad, bad[:5]
    assert {it.kind for it in committed.items if it.id in sim_answers} == set(KINDS)
    for it in committed.items:
        if it.id not in sim_answers:
            continue
        r = sim_answers[it.id]
        assert r.kind == it.kind
        validate_reply(it.kind, r.value, committed.request(it, "sim").context())


def test_calibrate_against_a_fake_real_model(committed, sim_answers, chat_server, monkeypatch,
                                            tmp_path, capsys):
    """`acejax calibrate --vlm openai --base-url URL`: the fake model answers every request
    with the simulator's reply where its prompt text is unique among the requests checked (so
    those kinds must agree fully), and with a fixed valid reply otherwise."""
    from acejax.cli import main
    monkeypatch.setenv("OPENAI_API_KEY", TEST_KEY)
    items = committed.first_of_each_kind(2)
    texts = [LIB.build(committed.request(it, "sim")).prompt for it in items]
    by_text = {}
    for t, it in zip(texts, items):
        by_text.setdefault(t, []).append(sim_answers[it.id].value)
    fixed = {k: e.reply for k, e in X.examples().items()}
    kind_of = dict(zip(texts, [it.kind for it in items]))

    def responder(body):
        from .chat_server import user_text
        text = user_text(body)
        hit = next(t for t in by_text if t in text)
        vals = by_text[hit]
        return json.dumps(vals[0]) if len(vals) == 1 else fixed[kind_of[hit]]

    chat_server.responder = responder
    out = tmp_path / "cal.json"
    assert main(["calibrate", "--vlm", "openai", "--model", "fake-vlm", "--base-url",
                 chat_server.url, "--per-kind", "2", "--out", str(out)]) == 0
    report = json.loads(out.read_text())
    assert report["requests"] == len(items) == 2 * len(KINDS)
    assert report["checked"]["model"] == "fake-vlm"
    assert {b["model"] for b in chat_server.bodies} == {"fake-vlm"}
    unique = {kind_of[t] for t in by_text} - {kind_of[t] for t, v in by_text.items()
                                                if len(v) > 1}
    assert unique  # some kinds are checked for full agreement
    for row in report["rows"]:
        if row["kind"] in unique and row["n"]:
            best = 1.0 if row["sense"] == "agree" else 0.0
            assert row["value"] == best, row
    assert {r["kind"] for r in report["rows"]} == set(KINDS)
    printed = capsys.readouterr().out
    assert "| kind | measure |" in printed and "fake-vlm" in printed
