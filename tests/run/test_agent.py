"""The host agent's frontier-decision lifecycle (Algorithm 1 lines 10-23): a chosen frontier is
executed until it is done, then closed with its Eq. 17 feedback; driven by hand, no VLM."""

import math

import numpy as np

from acejax.config import ACEConfig, CameraConfig
from acejax.perception.render_keys import RenderKey
from acejax.run.agent import COMMIT_MATCH_M, SlotAgent, SlotView
from acejax.run.jobs import eqa_job
from acejax.tasks.episodes import EQAQuestion

M = 4
CAM = CameraConfig(width=32, height=32)
QUESTION = EQAQuestion("q0", "house-0", "What colour is the sofa?", "red", "attribute recognition",
                       np.zeros(3, np.float32), 0.0)


def _agent(**cfg) -> SlotAgent:
    # Baseline-2-like probing (one sufficiency check) keeps the request rounds short.
    return SlotAgent(eqa_job(QUESTION, 0, "x"), ACEConfig(dp=False, **cfg), CAM)


def _view(centroids, walked=1.0, remaining=3.0) -> SlotView:
    valid = np.zeros(M, bool)
    cen = np.zeros((M, 2), np.float32)
    valid[:len(centroids)] = True
    cen[:len(centroids)] = np.reshape(centroids, (-1, 2))
    return SlotView(step=0, pose=np.array([0.0, 0.0, 0.0], np.float32),
                    view_keys=[RenderKey.from_pose("house-0", [0.0, 0.0], 0.0, CAM, width=32, height=32)],
                    depth=np.zeros((1, 32, 32), np.float32), K=np.eye(3, dtype=np.float32),
                    T_c2w=np.tile(np.eye(4, dtype=np.float32), (1, 1, 1)), frontier_valid=valid,
                    frontier_centroid=cen, need_place=np.zeros(M, bool), snapshots=[],
                    new_snapshot=[], object_valid=np.zeros(0, bool), object_label=[],
                    object_position=np.zeros((0, 3), np.float32),
                    object_confidence=np.zeros(0, np.float32), detected=[], remaining_m=remaining,
                    walked_m=walked)


class _Resp:
    def __init__(self, kind, value):
        self.kind, self.value = kind, value


def _drive(agent, view, sufficient=False):
    """Run one think() and answer every request; returns (plan, kinds asked)."""
    gen, kinds, send = agent.think(view), [], None
    try:
        while True:
            reqs = gen.send(send)
            kinds += [r.kind for r in reqs]
            send = [_Resp(r.kind, {"sufficient": sufficient, "answer": "red"} if r.kind == "sufficiency"
                          else {"score": 0.5}) for r in reqs]
    except StopIteration as stop:
        return stop.value, kinds


def test_a_chosen_frontier_is_followed_to_its_fixed_target_while_it_persists():
    a = _agent()
    a.begin_decision([3.0, 0.0], [2.6, 0.1])
    plan, kinds = _drive(a, _view([[3.4, 0.2], [-2.0, 1.0]]))  # moved, still within 1 m
    assert plan.follow == (2.6, 0.1) and plan.decisive is None and a.pending
    assert "task_cue" not in kinds  # no frontier scoring while the decision goes on
    # The frontier drifts on; the match is against the decision's centroid, not the last one.
    plan, _ = _drive(a, _view([[3.0 + COMMIT_MATCH_M + 0.2, 0.0]]))
    assert plan.follow is None and plan.decisive is False and not a.pending
    assert plan.r is not None


def test_the_decision_closes_on_arrival_or_when_the_agent_cannot_move():
    for view in (_view([[3.0, 0.0]], remaining=0.0), _view([[3.0, 0.0]], walked=0.0)):
        a = _agent()
        a.begin_decision([3.0, 0.0], [2.6, 0.1])
        plan, kinds = _drive(a, view)
        assert plan.follow is None and plan.decisive is False and not a.pending
        assert "task_cue" in kinds


def test_evidence_seen_during_the_decision_is_its_eq17_feedback():
    a = _agent()
    a.begin_decision([3.0, 0.0], [2.6, 0.1])
    a.evidence_seen = True  # e.g. an earlier step's new snapshot exposed a relevant region
    plan, _ = _drive(a, _view([]))  # frontier revealed away
    assert plan.decisive is True and not a.evidence_seen


def test_stopping_on_evidence_closes_the_open_decision():
    a = _agent()
    a.begin_decision([3.0, 0.0], [2.6, 0.1])
    plan, _ = _drive(a, _view([[3.0, 0.0]]), sufficient=True)
    assert plan.stop and plan.answer == "red" and plan.decisive is True
    assert not a.pending and a.commit is None


def test_without_commitment_every_step_decides():
    a = _agent(commit_frontier=False)
    a.begin_decision([3.0, 0.0], [2.6, 0.1])
    assert a.commit is None
    plan, kinds = _drive(a, _view([[3.0, 0.0]]))
    assert plan.follow is None and plan.decisive is False and "task_cue" in kinds


def test_agent_state_round_trips_through_json_mid_decision():
    a = _agent()
    a.begin_decision([3.0, 0.0], [2.6, 0.1])
    a.evidence_seen = True
    b = SlotAgent.from_json(a.to_json(), a.job, a.config, CAM)
    assert b.commit == a.commit and b.pending and b.evidence_seen
    assert math.isclose(_drive(b, _view([[3.0, 0.0]]))[0].follow[0], 2.6)
