"""The blind and oracle controls (issue 12): the agent's side (scripted VLM), the oracle's ground
truth (acejax.run.oracle) and both through the batched driver on the demo suites."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

from acejax.config import CameraConfig, SimConfig
from acejax.perception.images import ImageRef
from acejax.perception.kinds import FinalAnswerRequest
from acejax.perception.render_keys import RenderKey
from acejax.run.agent import DONE, ORACLE_WALK, SlotAgent
from acejax.run.bank import SceneBank
from acejax.run.commands import build_queue, jobs_for
from acejax.run.driver import Evaluator, RunSettings
from acejax.run.jobs import eqa_job, nav_job
from acejax.run.methods import method
from acejax.run.oracle import OracleHint, evidence_views, nearest_source, object_centre, oracle_hint
from acejax.tasks.suites import build_suite
from acejax.world.geodesic import distance_field

from scripted_vlm import CAM, Scripted, key, view
from test_agent_probing import EPISODE, QUESTION


@pytest.fixture
def vlm():
    s = Scripted()
    yield s
    s.close()


# ----------------------------------------------------------------------------- agent


def test_blind_stops_at_once_without_looking_and_answers_from_no_image(vlm):
    a = SlotAgent(eqa_job(QUESTION, 0, "blind"), method("blind"), CAM)
    plan, rounds = vlm.think(a, view(snapshots=[(key((1.0, 0.0)), [])]))
    assert rounds == [] and plan.stop and not plan.observed and a.phase == DONE
    vlm.set(final_answer={"answer": "red"})
    answer, rounds = vlm.run(a.final_answer(view(snapshots=[(key((1.0, 0.0)), [])])))
    assert rounds == [["final_answer"]] and vlm.asked[0].views == () and answer == "red"


def test_blind_navigation_stops_where_it_starts(vlm):
    a = SlotAgent(nav_job(EPISODE, "ovon", 0, "blind"), method("blind"), CAM)
    plan, rounds = vlm.think(a, view())
    assert rounds == [] and plan.stop and not plan.observed and plan.target is None


def test_the_final_answer_prompt_is_the_same_with_and_without_views(vlm):
    task = SlotAgent(eqa_job(QUESTION, 0, "x"), method("ace"), CAM).task
    lib = vlm.queue.prompts
    seen = lib.build(FinalAnswerRequest(task, views=(ImageRef(render_key=key().encode()),)))
    blind = lib.build(FinalAnswerRequest(task, views=()))
    assert seen.prompt == blind.prompt and len(seen.images) == 1 and blind.images == ()


def test_oracle_walks_exactly_to_its_view_point_and_answers_from_the_evidence_views(vlm):
    views = (key((2.0, 1.0), 0.5).encode(), key((2.5, 1.0), 1.0).encode())
    a = SlotAgent(eqa_job(QUESTION, 0, "oracle"), method("oracle"), CAM)
    a.oracle = OracleHint((2.0, 1.0), views)
    plan, rounds = vlm.think(a, view())
    assert rounds == [] and plan.target == (2.0, 1.0) and plan.radius == 0.0
    assert a.phase == ORACLE_WALK and not plan.stop and plan.observed
    plan, rounds = vlm.think(a, view(pose=(1.0, 0.5, 0.0), walked=1.0, remaining=1.1))
    assert rounds == [] and plan.target == (2.0, 1.0)
    plan, rounds = vlm.think(a, view(pose=(2.0, 1.0, 0.0), walked=1.1, remaining=0.0))
    assert rounds == [] and plan.stop and a.phase == DONE
    vlm.set(final_answer={"answer": "red"})
    _, rounds = vlm.run(a.final_answer(view(snapshots=[(key((1.0, 0.0)), [])])))
    assert [v.render_key for v in vlm.asked[0].views] == list(views)


@pytest.mark.parametrize("hint, pose, walked, remaining", [
    (OracleHint(None), (0.0, 0.0, 0.0), 0.0, math.inf),       # no reachable view point
    (OracleHint((0.0, 0.0)), (0.0, 0.0, 0.0), 0.0, math.inf),  # starts on it
])
def test_oracle_stops_at_once_when_there_is_nowhere_to_go(vlm, hint, pose, walked, remaining):
    a = SlotAgent(nav_job(EPISODE, "ovon", 0, "oracle"), method("oracle"), CAM)
    a.oracle = hint
    plan, rounds = vlm.think(a, view(pose=pose, walked=walked, remaining=remaining))
    assert rounds == [] and plan.stop


def test_oracle_stops_when_it_cannot_move_on(vlm):
    a = SlotAgent(nav_job(EPISODE, "ovon", 0, "oracle"), method("oracle"), CAM)
    a.oracle = OracleHint((3.0, 0.0))
    vlm.think(a, view())
    plan, _ = vlm.think(a, view(walked=0.0, remaining=math.inf))
    assert plan.stop


# ----------------------------------------------------------------------------- ground truth


def test_nearest_source_follows_the_geodesic_not_the_straight_line():
    free = np.ones((7, 7), bool)
    free[0:6, 3] = False  # a wall with a gap at the bottom row
    src = np.zeros((7, 7), bool)
    src[0, 4] = True  # 2 cells away in a straight line, ~12 around the wall
    src[3, 0] = True  # 3 rows down, 2 columns left: 2 diagonal + 1 axis move
    field = np.asarray(distance_field(jnp.asarray(free), jnp.asarray(src), 0.1))
    assert field[0, 2] == pytest.approx(0.1 * (1 + 2 * math.sqrt(2)), abs=1e-5)
    assert nearest_source(field, (0, 2), 0.1).tolist() == [3, 0]
    assert nearest_source(field, (0, 5), 0.1).tolist() == [0, 4]
    assert nearest_source(field, (0, 3), 0.1) is None  # on the wall: unreachable


@pytest.fixture(scope="module")
def house_bank():
    return SceneBank(["house-0"], SimConfig(camera=CameraConfig(width=32, height=32)))


def test_oracle_hint_is_the_nearest_view_point_and_faces_the_evidence(house_bank):
    scene = house_bank["house-0"]
    objs = [o.id for o in scene.house.objects if len(scene.view_point_cells([o.id]))]
    ids = objs[:2]
    cells = scene.view_point_cells(ids)
    src = np.zeros(scene.nav.reachable.shape, bool)
    src[cells[:, 0], cells[:, 1]] = True
    field = np.asarray(distance_field(jnp.asarray(scene.nav.reachable), jnp.asarray(src), 0.1))
    start = scene.snap(scene.house.start_xy)
    hint = oracle_hint(scene, field, ids, start, CAM, answer_oriented=True)
    t_cell = scene.nav.spec.to_cell(np.asarray(hint.target))
    assert any((cells == t_cell).all(1))  # a goal view point ...
    # ... at the geodesic distance L* from the start (the field's value there)
    back = np.zeros_like(src)
    back[t_cell[0], t_cell[1]] = True
    from_target = np.asarray(distance_field(jnp.asarray(scene.nav.reachable), jnp.asarray(back),
                                            0.1))
    s_cell = scene.nav.spec.to_cell(start)
    assert from_target[s_cell[0], s_cell[1]] == pytest.approx(field[s_cell[0], s_cell[1]], abs=1e-4)
    # per object a close view, a crop of it around the object and a context view
    assert 2 <= len(hint.views) <= 6
    crops = 0
    for k in hint.views:
        rk = RenderKey.parse(k)
        crops += rk.crop is not None
        vp = scene.nav.spec.to_cell(np.array([rk.x, rk.y]))
        owners = [i for i in ids if any((scene.view_point_cells([i]) == vp).all(1))]
        assert owners  # taken from a view point of an evidence object
        c = object_centre(scene.house, owners[0])
        yaw = math.degrees(math.atan2(c[1] - rk.y, c[0] - rk.x))
        assert rk.yaw_deg == pytest.approx(yaw, abs=1e-2) and rk.width == CAM.source_size
    assert crops >= 1
    # goals get no views; questions about unseeable objects none either
    assert oracle_hint(scene, field, ids, start, CAM, answer_oriented=False).views == ()
    assert evidence_views(scene, [], start, CAM) == ()


# ----------------------------------------------------------------------------- driver

SIM = SimConfig(camera=CameraConfig(width=64, height=64))


def _run(task, methods, out, budget=20):
    """The methods on the demo suite's first episode of ``task``, at the golden demo run's
    shapes (B = 3, 64²: test_driver), so the compiled programs are shared."""
    suite = build_suite("demo", SIM)
    configs, jobs = jobs_for(suite, list(methods))
    first = next(j.episode_id for j in jobs if j.task == task)
    jobs = [j for j in jobs if j.episode_id == first]
    queue = build_queue("sim", suite.bank, None, None, 0, out / "cache.sqlite")
    try:
        ev = Evaluator(jobs, configs, queue, suite.bank, SIM, out,
                       RunSettings(batch=3, budget_eqa=budget, budget_goal=budget, progress=False))
        return ev.run()
    finally:
        queue.close()


def test_controls_run_through_the_driver_on_eqa(tmp_path):
    recs = _run("eqa", ["blind", "oracle"], tmp_path)
    assert len(recs) == 2
    for r in recs:
        assert r["vlm"] == {"final_answer": 1, "llm_match": 1} and r["prediction"]
        assert r["stop"] == "commit" and r["decisions"] == []
        if r["config"] == "blind":
            assert r["steps"] == 0 and r["path_m"] == 0.0 and len(r["trajectory"]) == 1
        else:  # the shortest path to the nearest evidence view point, walked
            assert r["path_m"] == pytest.approx(r["shortest_m"], abs=1e-3) and r["steps"] > 0
            assert r["llm_match_spl"] == pytest.approx(r["llm_match"])


def test_controls_run_through_the_driver_on_navigation(tmp_path):
    recs = _run("ovon", ["blind", "oracle"], tmp_path)
    assert len(recs) == 2
    for r in recs:
        (s,) = r["subtasks"]
        assert r["vlm"] == {} and s["stop"] == "commit"
        if r["config"] == "blind":
            assert s["steps"] == 0 and s["path_m"] == 0.0
            assert s["distance_m"] == pytest.approx(s["shortest_m"], abs=1e-3)
        else:
            assert s["distance_m"] == 0.0 and s["success"] and s["spl"] == pytest.approx(1.0)
            assert s["path_m"] == pytest.approx(s["shortest_m"], abs=1e-3)
