"""Property: the simulated VLM reads only the instances visible in a request's images.

Over 1,000 random requests of every kind, in random houses, from random and object-facing
views and their Crop+ windows, the scene's instance table is read (``SceneTable.attributes``,
its only door to the scene) for no id outside the pixels of that request's images; and every
positive claim about a goal rests on a visible instance that is the goal or a documented
look-alike of it (``noise.CONFUSABLE``).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from acejax.perception import kinds as K
from acejax.perception.images import ImageRef
from acejax.perception.prompting import PromptLibrary
from acejax.perception.render_keys import RenderKey, SceneRenderer, parse_key
from acejax.perception.simulated import SimulatedVLM
from acejax.perception.simulated import seeing
from acejax.perception.simulated.noise import could_be_taken_for, perceived_depth_scale
from acejax.tasks.eqa import aeqa_category_counts, generate_questions
from acejax.world.house import generate_house
from acejax.world.navgrid import navgrid

SEEDS = (31, 32, 33)
SIZE = 128  # source and prompt size: the rules are the same at any size, the test is faster
N_REQUESTS = 1000
LIB = PromptLibrary()


@pytest.fixture(scope="module")
def world():
    houses = {f"house-{s}": generate_house(s) for s in SEEDS}
    renderer = SceneRenderer(houses, cache_size=4096, min_batch=16, max_batch=16)
    navs = {k: navgrid(h) for k, h in houses.items()}
    return houses, renderer, navs


def _views(rng, scene, house, nav, n):
    """n keys: half from random reachable cells with random headings, half facing a random
    object from a reachable cell within 3 m."""
    cells = np.argwhere(nav.reachable)
    objs = house.objects
    out = []
    for i in range(n):
        xy = nav.spec.to_world(cells[rng.integers(len(cells))][None])[0]
        yaw = rng.uniform(-math.pi, math.pi)
        if i % 2:
            b = house.boxes
            o = objs[rng.integers(len(objs))]
            ids = list(o.box_ids)
            c = (b.lo[ids].min(0) + b.hi[ids].max(0)) / 2.0
            near = cells[np.linalg.norm(nav.spec.to_world(cells) - c[:2], axis=1) < 3.0]
            if len(near):
                xy = nav.spec.to_world(near[rng.integers(len(near))][None])[0]
                yaw = math.atan2(c[1] - xy[1], c[0] - xy[0])
        out.append(RenderKey.from_pose(scene, xy, yaw, width=SIZE, height=SIZE))
    return out


def _tasks(rng, scene, house, nav, keys):
    qs = generate_questions(house, scene, aeqa_category_counts(14), seed=0, nav=nav,
                            with_paths=False)
    tasks = [K.Task("question", q.question, structured={
        k: v for k, v in q.structured.items()
        if k not in ("answer", "evidence_instance_ids", "anchor_instance_ids")}) for q in qs]
    present = sorted({o.category for o in house.objects})
    for cat in rng.choice(present, 6, replace=False):
        tasks.append(K.Task("object", str(cat), structured={"target_category": str(cat)}))
    for o in rng.choice(house.objects, 4, replace=False):
        tasks.append(K.Task("description", f"the {o.color_name} {o.category}",
                            structured={"target_category": o.category}))
    for k in keys[1:4:2]:
        tasks.append(K.Task("image", "", image=ImageRef(render_key=k.encode())))
    return tasks


def _request(rng, kind, task, question, goal, imgs):
    """A random typed request of ``kind``: about ``question`` or ``goal`` where the kind needs
    one of them, else about ``task``."""
    pick = lambda n=1: tuple(imgs[int(i)] for i in rng.choice(len(imgs), n, replace=False))
    cand = lambda label, snap=None: K.ObjectCandidate(label, snap, pick()[0])
    if kind == "region_screen":
        return K.RegionScreenRequest(question, pick()[0])
    if kind == "crop_verify":
        return K.CropVerifyRequest(question, pick()[0])
    if kind == "answer_arbitrate":
        return K.AnswerArbitrationRequest(question, ("blue", "red"), pick(2))
    if kind == "object_select":
        return K.ObjectSelectRequest(goal, pick(2), (cand("chair", 0), cand("cup", 1)))
    if kind == "object_verify":
        return K.ObjectVerifyRequest(goal, pick(2), cand("chair"), (cand("cup"),))
    if kind == "visual_point":
        return K.VisualPointRequest(goal, pick()[0])
    if kind == "point_verify":
        return K.PointVerifyRequest(goal, pick(2), pick()[0], (0.5, 0.5))
    if kind == "task_cue":
        return K.TaskCueRequest(task, pick()[0])
    if kind == "hidden_space":
        return K.HiddenSpaceRequest(pick()[0])
    if kind == "place_type":
        return K.PlaceTypeRequest(pick()[0])
    if kind == "frontier_evidence":
        return K.FrontierEvidenceRequest(goal, pick(2), ())
    if kind == "holistic_choice":
        return K.HolisticChoiceRequest(task, pick(2), pick(2))
    if kind == "sufficiency":
        return K.SufficiencyRequest(task, pick(3))
    if kind == "final_answer":
        return K.FinalAnswerRequest(question, pick(int(rng.integers(0, 3))))
    assert kind == "bbox_localize"
    return K.BBoxRequest(goal, pick()[0])


KINDS = ("region_screen", "crop_verify", "answer_arbitrate", "object_select", "object_verify",
         "visual_point", "point_verify", "task_cue", "hidden_space", "place_type",
         "frontier_evidence", "holistic_choice", "sufficiency", "final_answer",
         "bbox_localize")


def _random_requests(world, rng, n_requests):
    """(scene, VLMRequest) of random kinds over the houses' random and object-facing views and
    their Crop+ windows, about their questions, goals and tasks."""
    houses, renderer, navs = world
    pools = {}
    for scene, house in houses.items():
        keys = _views(rng, scene, house, navs[scene], 40)
        keys += [k.crop_plus(int(c)) for k, c in zip(keys[:20], rng.integers(0, 9, 20))]
        tasks = _tasks(rng, scene, house, navs[scene], keys)
        pools[scene] = (keys, tasks)
    for n in range(n_requests):
        scene = list(houses)[n % len(houses)]
        keys, tasks = pools[scene]
        questions = [t for t in tasks if t.is_question]
        goals = [t for t in tasks if not t.is_question]
        task = tasks[int(rng.integers(len(tasks)))]
        question = questions[int(rng.integers(len(questions)))]
        goal = goals[int(rng.integers(len(goals)))]
        imgs = [ImageRef(render_key=k.encode()) for k in keys]
        kind = KINDS[int(rng.integers(len(KINDS)))]
        yield scene, LIB.build(_request(rng, kind, task, question, goal, imgs))


class OneImageAtATime(SimulatedVLM):
    """The per-request simulated VLM: every image rendered on its own through the host path
    (``SceneRenderer.render``) and counted in a batch of one (``seeing.visible_instances``)."""

    def _statistics(self, keys):
        out = []
        for k in keys:
            view = self.renderer.render([k], self.prompt_size)[0]
            scale = perceived_depth_scale(self.preset, self.seed, seeing.source_key(k))
            out.append(seeing.visible_instances(k, parse_key(k).scene, view.instance,
                                                view.depth, view.source_scale, scale))
        return out


def test_batched_replies_equal_per_request_replies(world):
    """A round's requests answered together (all their images rendered and counted in
    batches on the device, :meth:`SimulatedVLM.see_many`) get byte-identical replies to the
    same requests answered one at a time, each image alone."""
    houses, renderer, navs = world
    batched = SimulatedVLM(renderer, "strong", seed=3, prompt_size=SIZE)
    alone = OneImageAtATime(renderer, "strong", seed=3, prompt_size=SIZE)
    requests = list(_random_requests(world, np.random.default_rng(1), N_REQUESTS))
    for r in range(0, len(requests), 50):  # rounds of 50 requests
        round_ = [req for _, req in requests[r:r + 50]]
        batched.see_many([im for req in round_ for im in req.images])
        for req in round_:
            assert json.dumps(batched.answer(req)) == json.dumps(alone.answer(req)), req.kind
    assert batched.stats["images_perceived"] == alone.stats["images_perceived"] > 100


def test_reads_only_instances_visible_in_the_request(world, monkeypatch):
    houses, renderer, navs = world
    reads: list[int] = []
    original = seeing.SceneTable.attributes

    def spy(self, instance_id):
        reads.append(int(instance_id))
        return original(self, instance_id)

    monkeypatch.setattr(seeing.SceneTable, "attributes", spy)
    sim = SimulatedVLM(renderer, "weak", seed=7, prompt_size=SIZE)
    claims = checked = 0
    kinds_seen = set()
    for scene, request in _random_requests(world, np.random.default_rng(0), N_REQUESTS):
        kinds_seen.add(request.kind)
        reads.clear()
        value = sim.answer(request)
        shown = set()
        for im in request.images:
            inst = renderer.render([im.render_key], SIZE)[0].instance
            shown |= set(np.unique(inst[inst >= 0]).tolist())
        assert set(reads) <= shown, (request.kind, sorted(set(reads) - shown))
        # a positive claim about a goal rests on a visible goal or a look-alike of it
        claim = ((request.kind in ("visual_point", "bbox_localize") and value["found"])
                 or (request.kind == "point_verify" and value["verified"])
                 or (request.kind == "frontier_evidence" and value["useful"]))
        if claim:
            goal = sim.target(request.spec.task).category
            if goal is not None:
                claims += 1
                cats = {houses[scene].instances[i].category for i in shown}
                assert any(could_be_taken_for(c, goal) for c in cats), (request.kind, goal)
        checked += 1
    assert checked == N_REQUESTS and kinds_seen == set(KINDS)
    assert claims >= 10  # the claim branch is exercised
