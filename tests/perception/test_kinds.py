import json

import pytest

from acejax.config import PLACE_TYPES
from acejax.perception import kinds as K
from acejax.perception.errors import ReplyError, RequestError

from .helpers import solid
from .kind_examples import DESC, GOAL, Q, examples

EX = examples()


def test_every_kind_has_an_example():
    assert set(EX) == set(K.KINDS)


@pytest.mark.parametrize("kind", sorted(K.KINDS))
def test_valid_reply_round_trip(kind):
    ex = EX[kind]
    ctx = ex.request.context()
    value = K.parse_reply(kind, ex.reply, ctx)
    assert value == ex.value
    # The validated value is itself valid and stable (what the cache stores and re-checks).
    assert K.validate_reply(kind, json.loads(json.dumps(value)), ctx) == value
    # Fenced and chatty replies give the same value.
    assert K.parse_reply(kind, f"Sure.\n```json\n{ex.reply}\n```", ctx) == value


def test_goal_holistic_choice_names_an_object_of_the_chosen_snapshot():
    """Baseline-1 on goal tasks (3D-Mem's "Snapshot i, Object j"): the listed objects are in
    the prompt with their crops, and a snapshot choice must name one of its own objects."""
    objs = (K.ObjectCandidate("chair", 0, solid(60)), K.ObjectCandidate("armchair", 1, solid(61)),
            K.ObjectCandidate("sofa", 1))
    req = K.HolisticChoiceRequest(GOAL, (solid(62), solid(63)), (solid(64),), objects=objs)
    ctx = req.context()
    ok = K.parse_reply("holistic_choice", '{"choice": "snapshot", "index": 1, "object": 1}', ctx)
    assert ok == {"choice": "snapshot", "index": 1, "answer": "", "object": 1}
    # a frontier choice carries no object, whatever the reply said
    front = K.parse_reply("holistic_choice", '{"choice": "frontier", "index": 0, "object": 2}', ctx)
    assert front["object"] is None
    for text in ('{"choice": "snapshot", "index": 1}',  # no object named
                 '{"choice": "snapshot", "index": 1, "object": 0}',  # object 0 is in Snapshot 0
                 '{"choice": "snapshot", "index": 0, "object": 3}'):  # no object 3
        with pytest.raises(ReplyError) as e:
            K.parse_reply("holistic_choice", text, ctx)
        assert e.value.path == "$.object", text
    captions = [im.caption for im in req.images()]
    assert captions == ["Snapshot 0", "Snapshot 1", "Object 0 crop", "Object 1 crop",
                        "Frontier 0"]
    with pytest.raises(RequestError):  # an object must name an offered snapshot
        K.HolisticChoiceRequest(GOAL, (solid(62),), objects=(K.ObjectCandidate("chair", 1),))
    with pytest.raises(RequestError):  # questions are answered, not walked to
        K.HolisticChoiceRequest(Q, (solid(62),), objects=(K.ObjectCandidate("chair", 0),))


@pytest.mark.parametrize("kind, text, path", [
    (k, text, path) for k in sorted(K.KINDS) for text, path in EX[k].invalid])
def test_invalid_reply_names_the_field(kind, text, path):
    with pytest.raises(ReplyError) as e:
        K.parse_reply(kind, text, EX[kind].request.context())
    assert e.value.path == path, str(e.value)


@pytest.mark.parametrize("kind", sorted(K.KINDS))
def test_unparseable_reply_is_an_error(kind):
    with pytest.raises(ReplyError):
        K.parse_reply(kind, "I cannot see the image.", EX[kind].request.context())


@pytest.mark.parametrize("kind", sorted(K.KINDS))
def test_fallback_is_conservative_and_fresh(kind):
    req = EX[kind].request
    a, b = K.fallback_value(kind, req), K.fallback_value(kind, req)
    assert a == b and a is not b
    assert set(a) == set(K.SCHEMAS[kind].fields)
    claims = {"cells": [], "sufficient": False, "consistent": False, "choice": -1,
              "decision": "reject", "found": False, "verified": False, "useful": False,
              "score": {"llm_match": 1}.get(kind, 0.0), "place": "unknown"}
    for name, v in a.items():
        if name in claims and not (kind == "holistic_choice" and name == "choice"):
            assert v == claims[name], (kind, name, v)
    if kind == "holistic_choice":
        assert a["choice"] == "frontier"  # keep exploring rather than commit


def test_place_type_fallback_is_never_suppressible():
    from acejax.config import DEFAULT_SUPPRESSIBLE
    assert K.fallback_value("place_type")["place"] not in DEFAULT_SUPPRESSIBLE
    assert K.fallback_value("place_type")["place"] in PLACE_TYPES


def test_negative_findings_clear_dependent_fields():
    assert K.parse_reply("visual_point", '{"found": false, "cell": 3, "point": [0.1, 0.1]}') == {
        "found": False, "cell": None, "point": None}
    assert K.parse_reply("object_verify", '{"decision": "confirm", "switch_to": 4}') == {
        "decision": "confirm", "switch_to": None}
    assert K.parse_reply("bbox_localize", '{"found": false}') == {"found": False, "bbox": None}


def test_single_view_index_defaults_to_zero():
    ctx = {"n_views": 1, "question": True}
    assert K.parse_reply("sufficiency", '{"sufficient": true, "answer": "red"}', ctx)["image"] == 0
    ctx = {"n_views": 1}
    v = K.parse_reply("point_verify", '{"verified": true, "cell": 2, "point": [0, 1]}', ctx)
    assert v["image"] == 0


def test_switch_without_nearby_candidates_is_invalid():
    req = K.ObjectVerifyRequest(GOAL, (solid(1),), K.ObjectCandidate("armchair"))
    with pytest.raises(ReplyError, match="no nearby candidate"):
        K.parse_reply("object_verify", '{"decision": "switch", "switch_to": 0}', req.context())


def test_holistic_choice_of_an_absent_option_is_invalid():
    req = K.HolisticChoiceRequest(GOAL, frontiers=(solid(1),))
    with pytest.raises(ReplyError, match="no snapshot"):
        K.parse_reply("holistic_choice", '{"choice": "snapshot", "index": 0}', req.context())
    assert K.fallback_value("holistic_choice", K.HolisticChoiceRequest(GOAL, (solid(2),)))[
        "index"] == -1


@pytest.mark.parametrize("text", ["Your mark: 4", "4", "Your mark: 4\nreason: close",
                                  "your mark:4"])
def test_llm_match_accepts_openeqa_mark_format(text):
    assert K.parse_reply("llm_match", text) == {"score": 4}


def test_llm_match_mark_out_of_range():
    with pytest.raises(ReplyError):
        K.parse_reply("llm_match", "Your mark: 7")


def test_requests_check_their_task_kind():
    with pytest.raises(RequestError, match="question"):
        K.RegionScreenRequest(GOAL, solid(1))
    with pytest.raises(RequestError, match="goal"):
        K.VisualPointRequest(Q, solid(1))
    with pytest.raises(RequestError):
        K.Task("question", "  ")
    with pytest.raises(RequestError):
        K.Task("image", "")  # an image goal needs its image
    with pytest.raises(RequestError):
        K.Task("object", "chair", structured={"bad": {1, 2}})
    with pytest.raises(RequestError):
        K.Task("sound", "x")


def test_requests_check_their_fields():
    with pytest.raises(RequestError):
        K.AnswerArbitrationRequest(Q, ("a",), (solid(1), solid(2)))
    with pytest.raises(RequestError, match="snapshot"):
        K.ObjectSelectRequest(GOAL, (solid(1),), (K.ObjectCandidate("chair", 1),))
    with pytest.raises(RequestError):
        K.HolisticChoiceRequest(Q)
    with pytest.raises(RequestError):
        K.PointVerifyRequest(GOAL, (solid(1),), solid(2))  # proposal without its point
    with pytest.raises(RequestError):
        K.PointVerifyRequest(GOAL, (solid(1),), solid(2), (1.5, 0.0))
    with pytest.raises(RequestError):
        K.CropVerifyRequest(Q, "not an image")
    with pytest.raises(RequestError):
        K.kind_spec("nope")


def test_images_are_captioned_and_overlaid_per_kind():
    imgs = EX["region_screen"].request.images()
    assert len(imgs) == 1 and imgs[0].overlay.grid
    imgs = EX["visual_point"].request.images()
    assert imgs[-1].overlay.grid
    imgs = EX["point_verify"].request.images()
    assert [i.caption for i in imgs][0] == "Goal image"
    assert imgs[1].overlay.point == (0.3, 0.7) and not imgs[1].overlay.grid
    assert all(i.overlay.grid for i in imgs[2:])
    imgs = EX["object_select"].request.images()
    assert [i.caption for i in imgs] == ["Snapshot 0", "Snapshot 1", "Candidate 0 crop",
                                         "Candidate 1 crop", "Candidate 2 crop"]
    assert EX["bbox_localize"].request.images()[0].overlay.empty
    assert EX["llm_match"].request.images() == ()


def test_description_task_goes_into_the_prompt_line():
    frag = {"task.description": 'Goal: "$text"'}
    assert DESC.prompt_line(frag) == 'Goal: "the small wooden stool next to the bed"'
