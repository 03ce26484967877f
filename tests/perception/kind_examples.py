"""One example per request kind: a typed request, a valid reply, the value it validates to,
and invalid replies with the JSON path the validator must name."""

from __future__ import annotations

from dataclasses import dataclass

from acejax.perception import kinds as K

from .helpers import solid

Q = K.Task("question", "What colour is the sofa in the living room?",
           structured={"answer": "blue", "category": "attribute recognition"})
GOAL = K.Task("object", "armchair", structured={"target": "armchair", "instance": 17})
DESC = K.Task("description", "the small wooden stool next to the bed")
IMG_GOAL = K.Task("image", "", image=solid(99))


@dataclass
class Example:
    request: K.KindRequest
    reply: str
    value: dict
    invalid: list  # (reply text, path)


def examples() -> dict[str, Example]:
    cand = lambda label, snap=None, i=0: K.ObjectCandidate(label, snap, solid(50 + i))
    return {
        "region_screen": Example(
            K.RegionScreenRequest(Q, solid(1)), '{"cells": [4, 5]}', {"cells": [4, 5]},
            [('{"cells": [9]}', "$.cells[0]"), ('{"cells": [1, 1]}', "$.cells"),
             ('{"cell": 1}', "$.cells"), ('{"cells": 4}', "$.cells")]),
        "crop_verify": Example(
            K.CropVerifyRequest(Q, solid(2)), '{"sufficient": true, "answer": " Blue "}',
            {"sufficient": True, "answer": "Blue"},
            [('{"sufficient": true, "answer": ""}', "$.answer"),
             ('{"sufficient": true}', "$.answer"), ('{"sufficient": "yes"}', "$.sufficient")]),
        "answer_arbitrate": Example(
            K.AnswerArbitrationRequest(Q, ("blue", "navy blue"), (solid(3), solid(4))),
            '{"consistent": true, "answer": "blue", "support": [0, 1]}',
            {"consistent": True, "answer": "blue", "support": [0, 1]},
            [('{"consistent": true, "answer": "blue", "support": [2]}', "$.support[0]"),
             ('{"consistent": true, "answer": "blue", "support": []}', "$.support"),
             ('{"consistent": true, "answer": "", "support": [0]}', "$.answer")]),
        "object_select": Example(
            K.ObjectSelectRequest(GOAL, (solid(5), solid(6)),
                                  (cand("chair", 0), cand("armchair", 1, 1), cand("sofa", 1, 2))),
            '{"choice": 1}', {"choice": 1},
            [('{"choice": 3}', "$.choice"), ('{"choice": -2}', "$.choice"),
             ('{"choice": "1"}', "$.choice")]),
        "object_verify": Example(
            K.ObjectVerifyRequest(GOAL, (solid(7),), cand("armchair"), (cand("chair", None, 1),)),
            '{"decision": "switch", "switch_to": 0}', {"decision": "switch", "switch_to": 0},
            [('{"decision": "switch"}', "$.switch_to"),
             ('{"decision": "switch", "switch_to": 1}', "$.switch_to"),
             ('{"decision": "maybe"}', "$.decision")]),
        "visual_point": Example(
            K.VisualPointRequest(DESC, solid(8)),
            '{"found": true, "cell": 7, "point": [0.4, 0.65]}',
            {"found": True, "cell": 7, "point": [0.4, 0.65]},
            [('{"found": true, "cell": 7}', "$.point"),
             ('{"found": true, "cell": 9, "point": [0.5, 0.5]}', "$.cell"),
             ('{"found": true, "cell": 1, "point": [0.5, 1.5]}', "$.point[1]"),
             ('{"found": true, "cell": 1, "point": [0.5]}', "$.point")]),
        "point_verify": Example(
            K.PointVerifyRequest(IMG_GOAL, (solid(9), solid(10)), solid(11), (0.3, 0.7)),
            '{"verified": true, "image": 1, "cell": 4, "point": [0.5, 0.3]}',
            {"verified": True, "image": 1, "cell": 4, "point": [0.5, 0.3]},
            [('{"verified": true, "cell": 4, "point": [0.5, 0.3]}', "$.image"),
             ('{"verified": true, "image": 2, "cell": 4, "point": [0.5, 0.3]}', "$.image")]),
        "task_cue": Example(
            K.TaskCueRequest(GOAL, solid(12)), '{"score": 0.3}', {"score": 0.3},
            [('{"score": 1.3}', "$.score"), ('{"score": -0.01}', "$.score"),
             ('{"score": null}', "$.score"), ('{"r": 0.3}', "$.score")]),
        "hidden_space": Example(
            K.HiddenSpaceRequest(solid(13)), '{"score": 1}', {"score": 1.0},
            [('{"score": 2}', "$.score"), ('{"score": true}', "$.score")]),
        "place_type": Example(
            K.PlaceTypeRequest(solid(14)), '{"place": "Kitchen"}', {"place": "kitchen"},
            [('{"place": "garage"}', "$.place"), ('{"place": 3}', "$.place")]),
        "frontier_evidence": Example(
            K.FrontierEvidenceRequest(GOAL, (solid(15), solid(16)), ("chair", "table")),
            '{"useful": false}', {"useful": False}, [('{"useful": "no"}', "$.useful")]),
        "holistic_choice": Example(
            K.HolisticChoiceRequest(Q, (solid(17),), (solid(18), solid(19))),
            '{"choice": "snapshot", "index": 0, "answer": "blue"}',
            {"choice": "snapshot", "index": 0, "answer": "blue", "object": None},
            [('{"choice": "snapshot", "index": 1, "answer": "blue"}', "$.index"),
             ('{"choice": "snapshot", "index": 0}', "$.answer"),
             ('{"choice": "frontier", "index": 2}', "$.index"),
             ('{"choice": "stop", "index": 0}', "$.choice")]),
        "sufficiency": Example(
            K.SufficiencyRequest(GOAL, (solid(20), solid(21))),
            '{"sufficient": true, "image": 1, "answer": ""}',
            {"sufficient": True, "image": 1, "answer": ""},
            [('{"sufficient": true}', "$.image"),
             ('{"sufficient": true, "image": 5}', "$.image")]),
        "final_answer": Example(
            K.FinalAnswerRequest(Q, (solid(22),)), '{"answer": "Blue"}', {"answer": "Blue"},
            [('{"answer": ""}', "$.answer"), ('{"answer": 5}', "$.answer")]),
        "bbox_localize": Example(
            K.BBoxRequest(GOAL, solid(23)), '{"found": true, "bbox": [0.1, 0.2, 0.5, 0.9]}',
            {"found": True, "bbox": [0.1, 0.2, 0.5, 0.9]},
            [('{"found": true, "bbox": [0.5, 0.2, 0.1, 0.9]}', "$.bbox"),
             ('{"found": true, "bbox": [0.1, 0.2, 0.5]}', "$.bbox"),
             ('{"found": true}', "$.bbox")]),
        "llm_match": Example(
            K.LLMMatchRequest("What colour is the sofa?", "blue", "navy blue", ("dark blue",)),
            '{"score": 4}', {"score": 4},
            [('{"score": 0}', "$.score"), ('{"score": 6}', "$.score"),
             ('{"score": 4.5}', "$.score")]),
    }
