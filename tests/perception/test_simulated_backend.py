"""The simulated VLM's perception: size law, Crop+, grounding, determinism, presets."""

import hashlib
from functools import lru_cache

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from acejax.perception import kinds as K
from acejax.perception.images import ImageRef
from acejax.perception.prompting import PromptLibrary
from acejax.perception.regions import cell_point_to_image
from acejax.perception.simulated.backend import SimulatedVLM, Target
from acejax.perception.simulated.priors import ANYWHERE, cooccurrence, typicality
from acejax.perception.simulated.noise import (CONFUSABLE, PRESETS, SimPreset,
                                                could_be_taken_for, recognition_probability,
                                                rng_for, stable_hash, stable_hasher,
                                                uniform_for)
from acejax.world import vocab

from . import sim_helpers as H

LIB = PromptLibrary()


def img(key) -> ImageRef:
    return ImageRef(render_key=key.encode())


@pytest.fixture(scope="module")
def views():
    """24 random views of the house at the paper's source size, perceived once."""
    keys = H.tour(24, seed=1)
    H.renderer().prefetch(keys)
    return keys


def records(sim, keys):
    """(effective area, recognised) of every object instance over the views."""
    out = []
    for seen in sim.see_many([img(k) for k in keys]):
        out += [(p.area, p.recognized) for p in seen.percepts if not p.structure]
    return np.array(out)


def test_recognition_curve_shape():
    p = PRESETS["medium"]
    a = np.array([0.0, 50.0, p.a50_px, 4 * p.a50_px, 1e6])
    r = recognition_probability(a, p.a50_px, p.slope, p.p_max)
    assert r[0] == 0.0 and np.all(np.diff(r) > 0)
    assert r[2] == pytest.approx(p.p_max / 2) and r[4] == pytest.approx(p.p_max, abs=1e-6)
    # presets are ordered: stronger models recognise smaller things
    s, m, w = (PRESETS[n] for n in ("strong", "medium", "weak"))
    assert s.a50_px < m.a50_px < w.a50_px and s.p_max > m.p_max > w.p_max
    for q in (s, m, w):
        assert 1 < q.color_factor < q.state_factor


def test_recognition_rate_rises_with_apparent_size(views):
    rec = records(SimulatedVLM(H.renderer(), "medium", seed=3), views)
    a50 = PRESETS["medium"].a50_px
    edges = [0, a50 / 4, a50, 4 * a50, np.inf]
    rates, counts = [], []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (rec[:, 0] > lo) & (rec[:, 0] <= hi)
        counts.append(int(sel.sum()))
        rates.append(rec[sel, 1].mean())
    assert min(counts) >= 15, counts
    assert all(b > a for a, b in zip(rates, rates[1:])), rates
    assert rates[0] < 0.2 and rates[-1] > 0.8, rates


def test_crop_plus_raises_recognition(views):
    """Objects too small in the snapshot become recognisable in the Crop+ of their cell."""
    sim = SimulatedVLM(H.renderer(), "medium", seed=5)
    full, crops, pairs = [], [], []
    for k, seen in zip(views, sim.see_many([img(k) for k in views])):
        for p in seen.percepts:
            if p.structure or not 20 < p.area < 2 * PRESETS["medium"].a50_px:
                continue
            u, v = seen.vis.normalized_point(p.row)
            cell = int(np.minimum(v * 3, 2)) * 3 + int(np.minimum(u * 3, 2))
            pairs.append((k.crop_plus(cell), p.instance))
            full.append(p.recognized)
    assert len(pairs) >= 40, len(pairs)
    seen_crops = sim.see_many([img(c) for c, _ in pairs])
    for (c, iid), s in zip(pairs, seen_crops):
        r = s.vis.row(iid)
        pc = s.percepts[r] if r >= 0 else None
        crops.append(pc is not None and pc.recognized)
        if pc is not None:  # the crop shows the object (2/3 of the side) 2.25x larger
            assert pc.area > 1.5 * 20
    assert np.mean(crops) > np.mean(full) + 0.2, (np.mean(full), np.mean(crops))


def test_stronger_preset_sees_more(views):
    strong = records(SimulatedVLM(H.renderer(), "strong", seed=0), views)
    weak = records(SimulatedVLM(H.renderer(), "weak", seed=0), views)
    assert strong[:, 1].mean() > weak[:, 1].mean() + 0.05


def test_percepts_come_only_from_the_image(views):
    """Every percept is of an instance whose pixels are in the image; its label is the true
    category or a look-alike; colours and states only for recognised instances."""
    sim = SimulatedVLM(H.renderer(), "weak", seed=2)
    house = H.house()
    for k, seen in zip(views, sim.see_many([img(k) for k in views])):
        inst = H.renderer().render([k])[0].instance
        ids = set(np.unique(inst[inst >= 0]).tolist())
        assert set(seen.vis.ids.tolist()) == ids
        for p in seen.percepts:
            true = house.instances[p.instance].category
            assert seen.vis.count[p.row] == np.sum(inst == p.instance)
            if p.structure:
                continue
            if p.recognized:
                assert could_be_taken_for(true, p.label)
            else:
                assert p.label is None and p.color is None and p.state is None
            if p.state is not None:
                assert p.state == house.instances[p.instance].state


GOALS = sorted(set(vocab.CATEGORY_NAMES))


@lru_cache(maxsize=None)
def _weak_sim(seed: int) -> SimulatedVLM:
    return SimulatedVLM(H.renderer(), "weak", seed=seed)


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(view=st.integers(0, 23), goal=st.sampled_from(GOALS), kind=st.sampled_from(
    ["object", "description"]))
def test_never_answers_about_an_absent_object(views, view, goal, kind):
    sim = _weak_sim(view)  # one per view: a view's pixel statistics are counted once
    k = views[view]
    inst = H.renderer().render([k])[0].instance
    shown = {H.house().instances[i].category for i in np.unique(inst[inst >= 0])}
    possible = any(could_be_taken_for(c, goal) for c in shown)
    task = K.Task(kind, goal if kind == "object" else f"the {goal} over there",
                  structured={"target_category": goal})
    im = img(k)
    ask = lambda req: sim.answer(LIB.build(req))
    vp = ask(K.VisualPointRequest(task, im))
    bb = ask(K.BBoxRequest(task, im))
    r = ask(K.TaskCueRequest(task, im))["score"]
    useful = ask(K.FrontierEvidenceRequest(task, (im,)))["useful"]
    suff = ask(K.SufficiencyRequest(task, (im,)))["sufficient"]
    pv = ask(K.PointVerifyRequest(task, (im,)))["verified"]
    if not possible:
        assert not vp["found"] and not bb["found"] and not useful and not suff and not pv
        assert r <= 0.5 + 4 * PRESETS["weak"].score_noise
    if vp["found"]:
        assert possible
        # the (un-jittered) anchor of the claimed object is one of its pixels, of a category
        # that may be taken for the goal
        u, v = cell_point_to_image(vp["cell"], *vp["point"])
        assert 0 <= u <= 1 and 0 <= v <= 1


def test_pointing_without_jitter_lands_on_the_target():
    exact = SimPreset(**{**PRESETS["strong"].identity(), "name": "exact", "point_jitter": 0.0})
    sim = SimulatedVLM(H.renderer(), exact, seed=0)
    hits = 0
    for o in H.objects_of("bed") + H.objects_of("sofa") + H.objects_of("refrigerator"):
        k = H.look_at(o.id, size=360)
        res = sim.answer(LIB.build(K.VisualPointRequest(K.Task("object", o.category),
                                                        img(k))))
        if not res["found"]:
            continue
        u, v = cell_point_to_image(res["cell"], *res["point"])
        inst = H.renderer().render([k])[0].instance
        hit = inst[int(round(v * 359)), int(round(u * 359))]
        assert could_be_taken_for(H.house().instances[hit].category, o.category)
        hits += 1
    assert hits >= 2


def test_stable_hash_continues_a_shared_prefix():
    """Draws that share leading parts may hash them once (``base``): the same digest, the same
    draws, and the shared state is left as it was."""
    one = (1).to_bytes(4, "little")
    assert stable_hash("a", 7) == hashlib.sha256(one + b"a" + one + b"7").digest()
    base = stable_hasher(3, "strong", "view/1 scene=h")
    before = base.digest()
    assert stable_hash(17, "see", base=base) == stable_hash(3, "strong", "view/1 scene=h", 17,
                                                           "see")
    assert uniform_for(17, "see", base=base) == uniform_for(3, "strong", "view/1 scene=h", 17,
                                                           "see")
    assert np.array_equal(rng_for(4, "read", base=base).random(5),
                          rng_for(3, "strong", "view/1 scene=h", 4, "read").random(5))
    assert base.digest() == before


def test_deterministic_in_seed_and_content(views):
    reqs = [LIB.build(K.TaskCueRequest(K.Task("object", c), img(k)))
            for k in views[:6] for c in ("bed", "sink", "book")]
    reqs += [LIB.build(K.HiddenSpaceRequest(img(k))) for k in views[:6]]

    def answers(seed):
        sim = SimulatedVLM(H.renderer(), "medium", seed=seed)
        sim.see_many([img(k) for k in views[:6]])  # the six views counted in one device call
        return [sim.answer(r) for r in reqs]

    a, b, c = answers(7), answers(7), answers(8)
    assert a == b
    assert a != c
    # a repeated request to the same backend gets the same reply (here each view is counted
    # when its first request comes)
    sim = SimulatedVLM(H.renderer(), "medium", seed=7)
    assert [sim.answer(r) for r in reqs] == [sim.answer(r) for r in reqs] == a


def test_opaque_pixels_show_nothing():
    sim = SimulatedVLM(H.renderer(), "strong", seed=0)
    px = H.renderer().render([H.look_at(H.objects_of("bed")[0].id)])[0].rgb
    res = sim.answer(LIB.build(K.VisualPointRequest(K.Task("object", "bed"), ImageRef(px))))
    assert res == {"found": False, "cell": None, "point": None}
    assert sim.stats["opaque_images"] >= 1


def test_confusion_table_is_consistent():
    for cat, alts in CONFUSABLE.items():
        assert cat in vocab.CATEGORIES and all(a in vocab.CATEGORIES for a in alts)


def test_task_cue_rises_with_target_and_cooccurring_objects():
    """r (Eq. 18): the target in view > views showing an object that shares its room >
    views of nothing related, over several goals. Views are looks at the house's objects,
    grouped by everything their pixels show (the houses are cluttered)."""
    sim = SimulatedVLM(H.renderer(), "strong", seed=0)
    house = H.house()
    room_of = {r.id: r.type for r in house.rooms}
    looks = [(o, H.look_at(o.id)) for o in H.seeable(house.objects)]
    shown_by = []  # the objects each look's pixels show, rendered once for every goal
    for _, view in zip(looks, H.renderer().render([k for _, k in looks])):
        inst = view.instance
        shown_by.append([x for x in (house.instances[int(i)] for i in np.unique(inst[inst >= 0]))
                         if x.is_object])
    vals = {"target": [], "context": [], "unrelated": []}
    for goal in ("toilet", "bed", "sofa", "desk", "refrigerator", "dining table"):
        goal_ids = [o.id for o in H.objects_of(goal)]
        groups = {"target": [], "context": [], "unrelated": []}
        for (o, k), objs in zip(looks, shown_by):
            if o.id in goal_ids:
                groups["target"].append(k)
            elif any(x.id in goal_ids for x in objs):
                continue  # the goal is in the picture after all
            elif cooccurrence(goal, o.category) >= 0.5:
                groups["context"].append(k)
            elif all(cooccurrence(goal, x.category) < 0.1 for x in objs) and all(
                    typicality(goal, room_of[x.room_id]) <= ANYWHERE for x in objs):
                groups["unrelated"].append(k)
        for g, ks in groups.items():
            ks = ks[:3]
            for k, seen in zip(ks, sim.see_many([img(k) for k in ks])):
                vals[g].append(sim.cue_score(seen, Target(category=goal)))
    assert all(len(v) >= 4 for v in vals.values()), {g: len(v) for g, v in vals.items()}
    mean = {g: float(np.mean(v)) for g, v in vals.items()}
    assert mean["target"] > 0.7 > mean["context"] > mean["unrelated"] + 0.1, mean
    assert mean["unrelated"] < 0.2  # common sense: unrelated rooms say little


def test_hidden_space_rises_with_open_depth_and_doorways(views):
    """h (Eq. 19) from the image: views with far depth or doorways score above closed-in
    ones (statistics taken from the rendered buffers, independently of the simulator)."""
    sim = SimulatedVLM(H.renderer(), "strong", seed=0)
    house = H.house()
    doors = {o.id for o in house.instances if o.category == "door"}
    floor_room = {o.id: o.room_id for o in house.instances if o.category == "floor"}
    open_, closed = [], []
    for k, seen in zip(views, sim.see_many([img(k) for k in views])):
        v = H.renderer().render([k])[0]
        far = np.mean((v.depth <= 0) | (v.depth > 3.5))
        door_px = np.isin(v.instance, list(doors)).mean()
        rooms = {floor_room[i] for i in np.unique(v.instance) if i in floor_room
                 and np.mean(v.instance == i) > 0.01}
        h = sim.hidden_score(seen)
        if far > 0.05 or door_px > 0.03 or len(rooms) > 1:
            open_.append(h)
        elif far < 0.01 and door_px == 0 and len(rooms) <= 1:
            closed.append(h)
    assert len(open_) >= 3 and len(closed) >= 3, (len(open_), len(closed))
    assert np.mean(open_) > np.mean(closed) + 0.2, (open_, closed)
    assert np.mean(closed) < 0.15


def test_place_type_from_visible_content(views):
    """The place type comes from what the image shows (objects and fixtures through common
    sense), never from the floor's room label: against the room whose floor fills most of a
    view, it is right far above chance (8 room types) where the view shows room-typical
    content, and a stronger model is right at least as often."""
    house = H.house()
    room_type = {r.id: r.type for r in house.rooms}
    floor_room = {o.id: room_type[o.room_id] for o in house.instances if o.category == "floor"}
    acc = {}
    for name in ("strong", "weak"):
        sim = SimulatedVLM(H.renderer(), name, seed=0)
        right = total = 0
        for k, seen in zip(views, sim.see_many([img(k) for k in views])):
            inst = H.renderer().render([k])[0].instance
            px = {}
            for i, n in zip(*np.unique(inst, return_counts=True)):
                if int(i) in floor_room:
                    px[floor_room[int(i)]] = px.get(floor_room[int(i)], 0) + n
            if not px or sum(px.values()) < 0.1 * inst.size or seen.place.place == "unknown":
                continue
            top = max(px, key=px.get)
            if px[top] < 0.8 * sum(px.values()):
                continue  # a view across two rooms: either answer is defensible
            total += 1
            right += seen.place.place == top
        acc[name] = right / max(total, 1)
        assert total >= 8
    assert acc["strong"] >= 0.45 and acc["strong"] >= acc["weak"], acc
