"""EQA questions from house ground truth: category mix, answerability, determinism."""

import math

import numpy as np
import pytest

from acejax.tasks.eqa import (AEQA_184_COUNTS, ELECTRIC, FUNCTIONS, USES, EQAGenerationError,
                              aeqa_category_counts, generate_questions, generate_suite)
from acejax.tasks.episodes import EQA_CATEGORIES, EQAQuestion
from acejax.world import vocab
from acejax.world.house import generate_house
from acejax.world.navgrid import navgrid
from acejax.world.viewpoints import object_view_points

SEEDS = (2, 3, 4)


@pytest.fixture(scope="module")
def houses():
    return {f"house-{s}": generate_house(s) for s in SEEDS}


@pytest.fixture(scope="module")
def suite(houses):
    return generate_suite(houses, 28, seed=0)


def test_category_counts_follow_aeqa_184():
    assert aeqa_category_counts(184) == AEQA_184_COUNTS
    for n in (0, 7, 28, 41, 100):
        c = aeqa_category_counts(n)
        assert sum(c.values()) == n and list(c) == list(EQA_CATEGORIES)
        for cat, k in AEQA_184_COUNTS.items():
            assert abs(c[cat] - n * k / 184) < 1.0
    with pytest.raises(EQAGenerationError):
        aeqa_category_counts(-1)


def test_suite_has_the_requested_mix(suite):
    assert len(suite) == 28
    got = {c: sum(q.category == c for q in suite) for c in EQA_CATEGORIES}
    assert got == aeqa_category_counts(28)
    assert len({q.question_id for q in suite}) == 28
    assert all(isinstance(q, EQAQuestion) for q in suite)


def _room(house, inst):
    return {r.id: r.type for r in house.rooms}[inst.room_id]


def _support(house, inst):
    return house.instances[inst.support_id].category if inst.support_id >= 0 else None


def _matching(house, target):
    """Objects of the house that fit a question's target descriptor."""
    out = []
    ent = house.extras["entrance"]["door"]
    for o in house.instances:
        if target["entrance"]:
            if o.id == ent:
                out.append(o)
            continue
        if not o.is_object:
            continue
        if target["category"] is not None and o.category != target["category"]:
            continue
        if target["color"] is not None and o.color_name != target["color"]:
            continue
        if target["room"] is not None and _room(house, o) != target["room"]:
            continue
        if target["support"] is not None and _support(house, o) != target["support"]:
            continue
        if target["furniture"] and o.category not in vocab.LARGE_CATEGORIES:
            continue
        out.append(o)
    return out


def test_every_question_is_answerable_from_ground_truth(houses, suite):
    for q in suite:
        house = houses[q.scene_id]
        s = q.structured
        assert s["answer"] == q.answer and s["category"] == q.category
        ev = [house.instances[int(i)] for i in q.evidence_ids]
        assert ev and [int(i) for i in q.evidence_ids] == s["evidence_instance_ids"]
        t = s["target"]
        e = ev[0]
        # the evidence is visible from somewhere the agent can reach
        nav = navgrid(house)
        assert any(len(object_view_points(house, o.id, nav)) for o in ev), q.question
        assert q.reference_path_m is not None and math.isfinite(q.reference_path_m)
        start = np.asarray(q.start_position[:2])
        assert q.reference_path_m >= 0.0
        ask = s["ask"]
        if s["type"] == "functional":
            assert all(o.category == q.answer for o in ev)
            want = q.question[len("Where can I "):-1]
            assert FUNCTIONS[want] == q.answer
            assert {o.id for o in _matching(house, t)} == {o.id for o in ev}
            continue
        if s["type"] == "spatial":
            anchor = house.instances[s["anchor_instance_ids"][0]]
            assert q.answer == e.category
            if t["support"] is not None:
                assert e.support_id == anchor.id and anchor.category == t["support"]
            else:
                assert anchor.category == t["above"]
            continue
        # the descriptor names exactly one instance: the evidence
        assert [o.id for o in _matching(house, t)] == [e.id], q.question
        if ask == "color":
            assert q.answer == e.color_name
        elif ask == "category":
            assert q.answer == e.category
        elif ask == "state":
            assert q.answer == ("yes" if e.state == s["state_query"] else "no")
        elif ask == "location":
            room, sup = _room(house, e), _support(house, e)
            assert q.answer == (f"on the {sup} in the {room}" if sup else f"in the {room}")
        elif ask == "use":
            assert q.answer == USES[e.category]
        elif ask == "electric":
            assert q.answer == ("yes" if ELECTRIC[e.category] else "no")
        else:
            raise AssertionError(f"unknown ask {ask!r}")
        assert np.all(np.isfinite(start))


def test_yes_no_answers_are_balanced(houses):
    qs = generate_suite(houses, 60, seed=1,
                        counts={"object state recognition": 12}, with_paths=False)
    yes = sum(q.answer == "yes" for q in qs)
    assert len(qs) == 12 and 3 <= yes <= 9


def test_deterministic_per_seed(houses):
    h = houses["house-2"]
    counts = aeqa_category_counts(14)
    a = generate_questions(h, "house-2", counts, seed=5, with_paths=False)
    b = generate_questions(h, "house-2", counts, seed=5, with_paths=False)
    c = generate_questions(h, "house-2", counts, seed=6, with_paths=False)
    key = lambda qs: [(q.question_id, q.question, q.answer, q.structured) for q in qs]
    assert key(a) == key(b)
    assert key(a) != key(c)


def test_bad_arguments(houses):
    with pytest.raises(EQAGenerationError, match="unknown categories"):
        generate_questions(houses["house-2"], "house-2", {"trivia": 3})
    with pytest.raises(EQAGenerationError, match="empty"):
        generate_suite({}, 3)
    with pytest.raises(EQAGenerationError, match="cannot supply"):
        generate_suite({"house-2": houses["house-2"]}, 0,
                       counts={"spatial understanding": 500}, with_paths=False)
