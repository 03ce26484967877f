"""Every evidence-probing branch of the agent (paper §IV-A, §V-E, §VI-A.2), driven by a scripted
VLM through the real queue: the request kinds issued, in rounds, and the resulting phase, plan
and stop.

Answer-oriented DP: screen (Eq. 7) → Crop⁺ verify (Eq. 8) → arbitrate; goal-oriented EVPLV:
select (Eq. 9) → lock → approach → confirm / switch / reject (Eq. 10), and EVP (Eq. 11) →
back-project (Eq. 12-13) → approach → verify (Eq. 14); the rows without DP; the Eq. 17 feedback.
"""

import math

import numpy as np
import pytest

from acejax.config import ACEConfig
from acejax.run.agent import (APPROACH_OBJECT, APPROACH_POINT, APPROACH_RADIUS_M, DONE, EXPLORE,
                              SlotAgent)
from acejax.run.jobs import eqa_job, nav_job
from acejax.run.methods import method
from acejax.tasks.episodes import EQAQuestion, Goal, NavEpisode

from scripted_vlm import CAM, SCORING, Scripted, key, view

QUESTION = EQAQuestion("q0", "house-0", "What colour is the sofa?", "red", "attribute recognition",
                       np.zeros(3, np.float32), 0.0)
GOAL = Goal("chair", "object", ("chair_7",), np.zeros((1, 3), np.float32),
            np.zeros((1, 3), np.float32))
EPISODE = NavEpisode("e0", "house-0", np.zeros(3, np.float32), 0.0, (GOAL,))
SCORE_KINDS = ["task_cue", "hidden_space", "place_type"]  # one frontier, full ACE


@pytest.fixture
def vlm():
    s = Scripted()
    yield s
    s.close()


def eqa_agent(cfg: ACEConfig = ACEConfig()) -> SlotAgent:
    return SlotAgent(eqa_job(QUESTION, 0, "x"), cfg, CAM)


def goal_agent(cfg: ACEConfig = ACEConfig()) -> SlotAgent:
    return SlotAgent(nav_job(EPISODE, "ovon", 0, "x"), cfg, CAM)


S0, S1 = key((1.0, 0.0), 0.3), key((2.0, 1.0), -1.2)  # snapshot cameras


def screen(cells_by_key):
    """region_screen reply: the cells listed for the screened snapshot's key."""
    return lambda spec: {"cells": cells_by_key.get(spec.snapshot.render_key, [])}


# ----------------------------------------------------------------------------- EQA, DP


def test_screen_then_one_verified_crop_commits_its_answer(vlm):
    a = eqa_agent()
    a.begin_decision([3.0, 0.0], [2.6, 0.0])  # the decision that led here closes with evidence
    vlm.set(region_screen=screen({S0.encode(): [4]}),
            crop_verify={"sufficient": True, "answer": "red"})
    plan, rounds = vlm.think(a, view(snapshots=[(S0, []), (S1, [])], frontiers=()))
    assert rounds == [["region_screen", "region_screen"], ["crop_verify"]]
    (crop,) = [r.crop for r in vlm.asked if r.kind == "crop_verify"]
    assert crop.render_key == S0.crop_plus(4).encode()  # Crop⁺ of the proposed cell
    assert plan.stop and plan.answer == "red" and a.phase == DONE
    assert plan.decisive is True and not a.pending


def test_several_verified_crops_are_arbitrated(vlm):
    vlm.set(region_screen=screen({S0.encode(): [1, 4], S1.encode(): [8]}),
            crop_verify=lambda spec: {"sufficient": True, "answer": "red"},
            answer_arbitrate={"consistent": True, "answer": "dark red", "support": [0, 1, 2]})
    a = eqa_agent()
    plan, rounds = vlm.think(a, view(snapshots=[(S0, []), (S1, [])], frontiers=()))
    assert rounds == [["region_screen"] * 2, ["crop_verify"] * 3, ["answer_arbitrate"]]
    arb = vlm.asked[-1]
    assert arb.answers == ("red", "red", "red")
    assert [c.render_key for c in arb.crops] == [S0.crop_plus(1).encode(),
                                                 S0.crop_plus(4).encode(),
                                                 S1.crop_plus(8).encode()]
    assert plan.stop and plan.answer == "dark red"


def test_inconsistent_crops_are_insufficient_but_count_as_evidence(vlm):
    vlm.set(region_screen=screen({S0.encode(): [1, 4]}),
            crop_verify=lambda spec: {"sufficient": True, "answer": (
                "red" if spec.crop.render_key == S0.crop_plus(1).encode() else "blue")},
            answer_arbitrate={"consistent": False, "answer": "", "support": []}, **SCORING)
    a = eqa_agent()
    a.begin_decision([3.0, 0.0], [2.6, 0.0])
    plan, rounds = vlm.think(a, view(snapshots=[(S0, [])], frontiers=[(5.0, 0.0)]))
    assert rounds == [["region_screen"], ["crop_verify"] * 2, ["answer_arbitrate"], SCORE_KINDS]
    assert not plan.stop and plan.target is None and a.phase == EXPLORE
    assert plan.decisive is True  # the frontier revealed verified (if inconsistent) evidence
    assert plan.r[0] == pytest.approx(0.4) and plan.h[0] == pytest.approx(0.6)


@pytest.mark.parametrize("new, decisive", [([True, False], True), ([False, True], False)])
def test_screened_cells_on_a_new_snapshot_are_the_eq17_feedback(vlm, new, decisive):
    vlm.set(region_screen=screen({S0.encode(): [2]}),
            crop_verify={"sufficient": False, "answer": ""}, **SCORING)
    a = eqa_agent()
    a.begin_decision([3.0, 0.0], [2.6, 0.0])
    plan, rounds = vlm.think(a, view(snapshots=[(S0, []), (S1, [])], new=new,
                                     frontiers=[(5.0, 0.0)]))
    assert rounds == [["region_screen"] * 2, ["crop_verify"], SCORE_KINDS]
    assert not plan.stop and plan.decisive is decisive


def test_nothing_screened_explores(vlm):
    vlm.set(region_screen={"cells": []}, **SCORING)
    plan, rounds = vlm.think(eqa_agent(), view(snapshots=[(S0, [])], frontiers=[(5.0, 0.0)]))
    assert rounds == [["region_screen"], SCORE_KINDS]
    assert not plan.stop and plan.decisive is None  # no decision was open


def test_dp_without_verify_answers_from_the_screened_crops(vlm):
    vlm.set(region_screen=screen({S0.encode(): [0, 1, 2, 3]}), final_answer={"answer": "red"})
    a = eqa_agent(method("dp-no-verify"))
    plan, rounds = vlm.think(a, view(snapshots=[(S0, [])], frontiers=()))
    assert rounds == [["region_screen"], ["final_answer"]]
    fa = vlm.asked[-1]
    assert [v.render_key for v in fa.views] == [S0.crop_plus(c).encode() for c in (0, 1, 2)]
    assert plan.stop and plan.answer == "red"


# ----------------------------------------------------------------------------- EQA, no DP


@pytest.mark.parametrize("name", ["no-dp", "baseline-2"])
def test_without_dp_a_sufficient_view_stops(vlm, name):
    vlm.set(sufficiency={"sufficient": True, "image": 0, "answer": "red"})
    a = eqa_agent(method(name))
    a.begin_decision([3.0, 0.0], [2.6, 0.0])
    plan, rounds = vlm.think(a, view(snapshots=[(S0, [])], frontiers=[(5.0, 0.0)]))
    assert rounds == [["sufficiency"]]
    assert plan.stop and plan.answer == "red" and plan.decisive is True


@pytest.mark.parametrize("name", ["no-dp", "baseline-2"])
@pytest.mark.parametrize("cells, decisive", [([5], True), ([], False)])
def test_without_dp_eq17_screens_the_snapshots_new_during_the_decision(vlm, name, cells,
                                                                         decisive):
    """§IV-B's answer-oriented feedback for the rows that do not screen to stop: the snapshots
    the executed frontier acquired are screened once, when the decision closes."""
    vlm.set(sufficiency={"sufficient": False, "image": None, "answer": ""},
            region_screen=screen({S1.encode(): cells}), **SCORING)
    a = eqa_agent(method(name))
    a.begin_decision([3.0, 0.0], [2.6, 0.0])
    # Step 1: walking on (the frontier persists); S0 is new. No screening yet.
    plan, rounds = vlm.think(a, view(snapshots=[(S0, [])], frontiers=[(3.2, 0.0)], walked=1.0,
                                     remaining=2.0))
    assert rounds == [["sufficiency"]] and plan.follow == (2.6, 0.0) and plan.decisive is None
    # Step 2: arrived; S1 is new, S0 old. Both acquired during the decision are screened.
    plan, rounds = vlm.think(a, view(snapshots=[(S0, []), (S1, [])], new=[False, True],
                                     frontiers=[(5.0, 0.0)], walked=1.0, remaining=0.0))
    scoring = ["task_cue"] if name == "baseline-2" else SCORE_KINDS  # Baseline-2: r alone
    assert rounds == [["sufficiency"], ["region_screen", "region_screen"], scoring]
    assert {r.snapshot.render_key for r in vlm.asked if r.kind == "region_screen"} == {
        S0.encode(), S1.encode()}
    assert plan.decisive is decisive and not a.pending and a.fresh == []


def test_without_dp_a_decision_that_acquired_no_snapshot_is_not_decisive(vlm):
    vlm.set(sufficiency={"sufficient": False, "image": None, "answer": ""}, **SCORING)
    a = eqa_agent(method("no-dp"))
    a.begin_decision([3.0, 0.0], [2.6, 0.0])
    plan, rounds = vlm.think(a, view(snapshots=[(S0, [])], new=[False], frontiers=[(5.0, 0.0)],
                                     walked=1.0, remaining=0.0))
    assert rounds == [["sufficiency"], SCORE_KINDS] and plan.decisive is False


# ----------------------------------------------------------------------------- goals, EVPLV

CHAIR, SOFA = (2.0, 0.0, 0.5), (2.5, 1.0, 0.4)
OBJECTS = [("chair", CHAIR, 0.9), ("sofa", SOFA, 0.8)]
SNAP = [(S0, [0, 1])]


def lock(vlm, agent, choice=0):
    vlm.set(object_select={"choice": choice})
    plan, rounds = vlm.think(agent, view(objects=OBJECTS, snapshots=SNAP))
    assert rounds == [["object_select"]]
    return plan


def arrive(**kw):
    return view(pose=(2.0, 0.5, 0.0), objects=OBJECTS, snapshots=SNAP, remaining=0.0,
                walked=0.5, **kw)


def test_a_selected_object_is_locked_and_approached(vlm):
    a = goal_agent()
    plan = lock(vlm, a, choice=1)  # candidates by confidence: chair, sofa
    sel = vlm.asked[0]
    assert [c.label for c in sel.candidates] == ["chair", "sofa"]
    assert all(c.snapshot == 0 and c.crop is not None for c in sel.candidates)
    assert a.phase == APPROACH_OBJECT and a.locked == 1
    assert plan.target == (2.5, 1.0) and plan.radius == APPROACH_RADIUS_M and not plan.stop


def test_on_arrival_the_locked_object_is_confirmed(vlm):
    a = goal_agent()
    lock(vlm, a)
    vlm.set(object_verify={"decision": "confirm"})
    plan, rounds = vlm.think(a, arrive())
    assert rounds == [["object_verify"]]
    ver = vlm.asked[0]
    assert ver.locked.label == "chair" and [c.label for c in ver.nearby] == ["sofa"]
    assert len(ver.views) == 3  # facing the target and ± the fan
    assert plan.stop and a.phase == DONE


def test_verification_can_switch_to_a_nearby_candidate(vlm):
    a = goal_agent()
    lock(vlm, a)
    vlm.set(object_verify={"decision": "switch", "switch_to": 0})
    plan, rounds = vlm.think(a, arrive())
    assert rounds == [["object_verify"]]
    assert a.phase == APPROACH_OBJECT and a.locked == 1 and plan.target == (2.5, 1.0)
    assert not plan.stop


def test_a_rejected_object_is_never_offered_again(vlm):
    a = goal_agent()
    lock(vlm, a)
    vlm.set(object_verify={"decision": "reject"}, object_select={"choice": -1},
            visual_point={"found": False}, frontier_evidence={"useful": False}, **SCORING)
    plan, rounds = vlm.think(a, arrive())
    assert rounds == [["object_verify"], ["object_select"], ["visual_point"] * 2, SCORE_KINDS]
    sel = [r for r in vlm.asked if r.kind == "object_select"][0]
    assert [c.label for c in sel.candidates] == ["sofa"]
    assert a.rejected == [0] and a.phase == EXPLORE and plan.r is not None


def test_an_unreachable_target_is_given_up_without_verifying(vlm):
    a = goal_agent()
    lock(vlm, a)
    vlm.set(object_select={"choice": -1}, visual_point={"found": False}, **SCORING)
    plan, rounds = vlm.think(a, view(objects=OBJECTS, snapshots=SNAP, remaining=math.inf,
                                     walked=0.0))
    assert "object_verify" not in rounds[0] and rounds[0] == ["object_select"]
    assert a.rejected == [0] and a.phase == EXPLORE


def test_an_evidential_visual_point_is_back_projected_and_approached(vlm):
    a = goal_agent()
    # View 1 faces yaw = π; the cell-4 centre is the image centre, at 2 m depth.
    vlm.set(visual_point=lambda spec: (
        {"found": True, "cell": 4, "point": [0.5, 0.5]} if spec.view.render_key == key(
            (0.0, 0.0), math.pi).encode() else {"found": False}))
    plan, rounds = vlm.think(a, view())
    assert rounds == [["visual_point", "visual_point"]]
    # Eq. 13 by hand: camera at (0, 0, 1.5), forward (cos(-30°)·cos π, 0, sin(-30°)); 2 m along.
    c, s = math.cos(math.radians(-30)), math.sin(math.radians(-30))
    assert plan.target == pytest.approx((-2 * c, 0.0), abs=1e-4)
    assert a.target[2] == pytest.approx(1.5 + 2 * s, abs=1e-4)
    assert a.phase == APPROACH_POINT and a.proposal["uv"] == [0.5, 0.5]


def test_an_off_centre_point_back_projects_through_the_view_camera(vlm):
    a = goal_agent()
    vlm.set(visual_point=lambda spec: (
        {"found": True, "cell": 0, "point": [0.3, 0.6]} if spec.view.render_key == key(
            (0.0, 0.0), 0.0).encode() else {"found": False}))
    v = view()
    plan, _ = vlm.think(a, v)
    u, vv = 0.1 * (CAM.width - 1), 0.2 * (CAM.height - 1)  # Eq. 12: cell 0, (0.3, 0.6) / 3
    d = float(v.depth[0, round(vv), round(u)])
    p = v.T_c2w[0, :3, :3] @ (d * np.linalg.solve(v.K, [u, vv, 1.0])) + v.T_c2w[0, :3, 3]
    assert np.allclose(a.target, p, atol=1e-4)


def test_a_point_without_depth_is_no_proposal(vlm):
    vlm.set(visual_point={"found": True, "cell": 4, "point": [0.5, 0.5]}, **SCORING)
    a = goal_agent()
    plan, rounds = vlm.think(a, view(depth=0.0))
    assert rounds == [["visual_point"] * 2, SCORE_KINDS] and a.phase == EXPLORE


@pytest.mark.parametrize("verified, phase", [(True, DONE), (False, EXPLORE)])
def test_on_arrival_the_point_is_verified(vlm, verified, phase):
    a = goal_agent()
    vlm.set(visual_point={"found": True, "cell": 4, "point": [0.5, 0.5]})
    vlm.think(a, view())
    proposal = dict(a.proposal)
    reply = ({"verified": True, "image": 0, "cell": 4, "point": [0.5, 0.5]} if verified
             else {"verified": False})
    vlm.set(point_verify=reply, visual_point={"found": False}, **SCORING)
    plan, rounds = vlm.think(a, view(pose=(-1.5, 0.0, math.pi), remaining=0.0, walked=1.0))
    assert rounds[0] == ["point_verify"]
    pv = vlm.asked[0]
    assert pv.proposal.render_key == proposal["view"] and pv.proposal_point == (0.5, 0.5)
    assert plan.stop is verified and a.phase == phase
    if not verified:
        assert rounds[1:] == [["visual_point"] * 2, SCORE_KINDS] and a.proposal is None


def test_ace_with_bbox_approaches_the_box_centre(vlm):
    a = goal_agent(method("ace-bbox"))
    vlm.set(bbox_localize=lambda spec: (
        {"found": True, "bbox": [0.4, 0.3, 0.6, 0.7]} if spec.view.render_key == key(
            (0.0, 0.0), math.pi).encode() else {"found": False}))
    plan, rounds = vlm.think(a, view())
    assert rounds == [["bbox_localize", "bbox_localize"]]
    assert a.proposal["uv"] == pytest.approx([0.5, 0.5]) and a.phase == APPROACH_POINT
    assert plan.target == pytest.approx((-2 * math.cos(math.radians(30)), 0.0), abs=1e-4)


@pytest.mark.parametrize("phase_kind", ["object", "point"])
def test_evplv_without_verify_stops_on_arrival(vlm, phase_kind):
    a = goal_agent(method("dp-no-verify"))
    if phase_kind == "object":
        lock(vlm, a)
    else:
        vlm.set(visual_point={"found": True, "cell": 4, "point": [0.5, 0.5]})
        vlm.think(a, view())
    vlm.set()  # nothing may be asked
    plan, rounds = vlm.think(a, arrive())
    assert rounds == [] and plan.stop and a.phase == DONE


# ----------------------------------------------------------------------------- goals, no EVPLV


def test_without_evplv_objects_are_still_selected_and_verified(vlm):
    """§VI-A.2: "w/o EVPLV" keeps object-level evidence and its close-range verification."""
    a = goal_agent(method("no-dp"))
    plan = lock(vlm, a)
    assert a.phase == APPROACH_OBJECT and plan.target == (2.0, 0.0)
    vlm.set(object_verify={"decision": "confirm"})
    plan, rounds = vlm.think(a, arrive())
    assert rounds == [["object_verify"]] and plan.stop


def test_without_evplv_no_visual_point_is_asked_and_eq17_is_asked_on_closing(vlm):
    vlm.set(object_select={"choice": -1}, frontier_evidence={"useful": True}, **SCORING)
    a = goal_agent(method("no-dp"))
    a.begin_decision([3.0, 0.0], [2.6, 0.0])
    plan, rounds = vlm.think(a, view(objects=OBJECTS, snapshots=SNAP, remaining=0.0, walked=1.0))
    assert rounds == [["object_select"], ["frontier_evidence"], SCORE_KINDS]
    assert plan.decisive is True and a.phase == EXPLORE


def test_baseline2_goal_approaches_the_nearest_detected_match_and_stops_unverified(vlm):
    vlm.set(sufficiency={"sufficient": True, "image": 1, "answer": ""})
    a = goal_agent(method("baseline-2"))
    objs = [("chair", (4.0, 0.0, 0.5), 0.9), ("sofa", SOFA, 0.8), ("chair", (1.0, 1.0, 0.5), 0.5)]
    plan, rounds = vlm.think(a, view(objects=objs))
    assert rounds == [["sufficiency"]]
    assert a.locked == 2 and plan.target == (1.0, 1.0) and a.phase == APPROACH_OBJECT
    vlm.set()
    plan, rounds = vlm.think(a, view(pose=(1.0, 0.5, 0.0), objects=objs, remaining=0.0,
                                     walked=1.0))
    assert rounds == [] and plan.stop


def test_baseline2_goal_insufficient_scores_frontiers_by_r_only(vlm):
    vlm.set(sufficiency={"sufficient": False, "image": None, "answer": ""},
            frontier_evidence={"useful": False}, task_cue={"score": 0.7})
    a = goal_agent(method("baseline-2"))
    a.begin_decision([3.0, 0.0], [2.6, 0.0])
    plan, rounds = vlm.think(a, view(remaining=0.0, walked=1.0))
    assert rounds == [["sufficiency"], ["frontier_evidence"], ["task_cue"]]
    assert plan.decisive is False and plan.r[0] == pytest.approx(0.7)


# ----------------------------------------------------------------------------- Baseline-1


def test_baseline1_a_chosen_snapshot_answers(vlm):
    vlm.set(holistic_choice={"choice": "snapshot", "index": 0, "answer": "red"})
    plan, rounds = vlm.think(eqa_agent(method("baseline-1")), view(snapshots=[(S0, [])]))
    assert rounds == [["holistic_choice"]] and plan.stop and plan.answer == "red"


def test_baseline1_eq17_screens_the_new_snapshots_when_its_frontier_decision_closes(vlm):
    vlm.set(holistic_choice={"choice": "frontier", "index": 1, "answer": ""},
            region_screen={"cells": [3]}, task_cue={"score": 0.2})
    a = eqa_agent(method("baseline-1"))
    a.begin_decision([3.0, 0.0], [2.6, 0.0])
    plan, rounds = vlm.think(a, view(snapshots=[(S0, [])], frontiers=[(5.0, 0.0), (0.0, 4.0)],
                                     walked=1.0, remaining=0.0))
    # the holistic pick replaces r; frontier scoring asks nothing more for Baseline-1
    assert rounds == [["holistic_choice"], ["region_screen"]]
    assert plan.external_choice == 1 and plan.decisive is True


def test_baseline1_goal_eq17_asks_the_frontier_evidence_on_closing(vlm):
    vlm.set(holistic_choice={"choice": "frontier", "index": 0, "answer": ""},
            frontier_evidence={"useful": False})
    a = goal_agent(method("baseline-1"))
    a.begin_decision([3.0, 0.0], [2.6, 0.0])
    plan, rounds = vlm.think(a, view(frontiers=[(5.0, 0.0)], walked=1.0, remaining=0.0))
    assert rounds == [["holistic_choice"], ["frontier_evidence"]]
    assert plan.external_choice == 0 and plan.decisive is False


def test_baseline1_goal_snapshot_choice_walks_to_the_named_object_and_stops_unverified(vlm):
    """3D-Mem's "Snapshot i, Object j": the snapshots' objects are offered (by confidence,
    with crops), and the named object is approached whatever its detector label; on arrival
    Baseline-1 stops without verifying."""
    vlm.set(holistic_choice={"choice": "snapshot", "index": 0, "object": 1, "answer": ""})
    a = goal_agent(method("baseline-1"))
    plan, rounds = vlm.think(a, view(objects=OBJECTS, snapshots=SNAP, frontiers=[(5.0, 0.0)]))
    req = vlm.asked[0]
    assert rounds == [["holistic_choice"]]
    assert [(c.label, c.snapshot) for c in req.objects] == [("chair", 0), ("sofa", 0)]
    assert all(c.crop is not None for c in req.objects)
    assert a.phase == APPROACH_OBJECT and plan.target == (2.5, 1.0)  # the sofa, not a chair
    vlm.set()
    plan, rounds = vlm.think(a, arrive())
    assert rounds == [] and plan.stop


def test_baseline1_goal_snapshot_choice_without_a_valid_object_falls_back_to_exploring(vlm):
    """A reply naming an object of another snapshot fails validation; after the repair retry
    the counted fallback keeps exploring (frontier 0) instead of ending the subtask."""
    vlm.set(holistic_choice={"choice": "snapshot", "index": 1, "object": 0, "answer": ""},
            frontier_evidence={"useful": False})
    a = goal_agent(method("baseline-1"))
    snaps = [(S0, [0]), (S1, [1])]
    plan, rounds = vlm.think(a, view(objects=OBJECTS, snapshots=snaps, frontiers=[(5.0, 0.0)]))
    assert rounds[0] == ["holistic_choice"]
    assert a.phase == EXPLORE and not plan.stop and plan.external_choice == 0
