"""The driver's (sub)task outcome: success by the paper's rule and by the benchmark's, counted
only where the agent stopped (Evaluator._subtask_outcome, hand-computed distances)."""

from types import SimpleNamespace

import numpy as np
import pytest

from acejax.config import SimConfig
from acejax.run.agent import DONE
from acejax.run.driver import Evaluator, RunSettings

BUDGET = 5


def _outcome(task, field, stop, pose=(0.0, 0.0), trajectory=((0.0, 0.0),), sub_from=0,
             path_m=4.0, shortest_m=2.0) -> dict:
    """Evaluator._subtask_outcome on a stand-in evaluator whose goal field reads
    ``field(xy)`` metres; ``stop``: "commit" (the agent's goal commit), "no_frontier" (it
    stops with nothing left to explore) or "budget" (the step budget ran out)."""
    ev = SimpleNamespace(state=SimpleNamespace(pose=np.array([[*pose, 0.0]], np.float32)),
                         sim=SimConfig(), settings=RunSettings(budget_goal=BUDGET),
                         _field_at=lambda slot, xy: field(np.asarray(xy)[:2]))
    ev._budget = lambda slot: Evaluator._budget(ev, slot)
    ev._stop_reason = lambda slot: Evaluator._stop_reason(ev, slot)
    job = SimpleNamespace(task=task, answer_oriented=False,
                          goals=[SimpleNamespace(category="chair", goal_type="object")])
    agent = SimpleNamespace(subtask=0, phase=DONE if stop == "commit" else "explore")
    slot = SimpleNamespace(job=job, agent=agent, t=BUDGET if stop == "budget" else 2,
                           path_m=path_m, shortest_m=shortest_m,
                           trajectory=[list(p) for p in trajectory], sub_from=sub_from,
                           account=SimpleNamespace(take_funnel=lambda: {}))
    out = Evaluator._subtask_outcome(ev, slot, 0)
    assert out["stop"] == stop
    return out


def outcome(task: str, d: float, stop: str, path_m=4.0, shortest_m=2.0) -> dict:
    """The outcome where the goal field reads ``d`` metres everywhere."""
    return _outcome(task, lambda xy: d, stop, path_m=path_m, shortest_m=shortest_m)


def test_closest_distance_is_over_this_subtasks_positions():
    """closest_m (§VI-A.2's "passed near the target"): the least goal distance over the
    positions since the subtask began and the stop, not over an earlier subtask's."""
    out = _outcome("goat", lambda xy: float(np.hypot(*xy)), "commit", pose=(6.0, 8.0),
                   trajectory=((0.3, 0.4), (3.0, 4.0), (6.0, 8.0)), sub_from=1)
    assert out["distance_m"] == 10.0 and out["closest_m"] == 5.0  # 0.5 m was the last subtask


@pytest.mark.parametrize("task", ["ovon", "goat"])
def test_a_stop_within_1_m_succeeds_by_the_paper_rule(task):
    o = outcome(task, 0.6, "commit")
    assert o["success"] and o["spl"] == 0.5  # 2 m shortest / 4 m walked
    assert not o["success_official"] and o["spl_official"] == 0.0  # 0.6 m is not < 0.25 m
    o = outcome(task, 1.0, "no_frontier")  # the agent's own stop, exactly 1.0 m
    assert o["success"] and not o["success_official"]


@pytest.mark.parametrize("task", ["ovon", "goat"])
def test_budget_exhaustion_within_1_m_is_no_success(task):
    for d in (0.0, 0.2, 0.9):
        o = outcome(task, d, "budget")
        assert not o["success"] and not o["success_official"]
        assert o["spl"] == 0.0 and o["spl_official"] == 0.0


@pytest.mark.parametrize("task", ["ovon", "goat"])
def test_official_rule_by_distance_to_the_view_points(task):
    # 0.2 m (two 0.1 m cells) < 0.25 m: success by both; 0.25 m is not below it.
    o = outcome(task, 0.2, "commit", path_m=5.0, shortest_m=4.0)
    assert o["success_official"] and o["spl_official"] == 0.8 and o["spl"] == 0.8
    assert not outcome(task, 0.25, "commit")["success_official"]
    o = outcome(task, float("inf"), "commit")  # the goal is unreachable from here
    assert not o["success"] and not o["success_official"]
