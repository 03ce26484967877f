"""The simulated VLM's draws as array code: ``uniform_streams`` against NumPy's own Generators,
and :func:`perceive` against a reference that builds one Generator per recognised instance (as
the simulator did before), so drawing them for many views at once moved none of them."""

import numpy as np
import pytest

from acejax.perception.simulated.noise import (COLOR_NEIGHBOURS, PRESETS, confusable_with,
                                               confusion_probability, detail_factor,
                                               perceived_depth_scale, recognition_probability,
                                               rng_for, stable_hasher, uniform_for,
                                               uniform_streams)
from acejax.perception.simulated.seeing import (STRUCTURE, SceneTable, VisibleInstances,
                                                perceive, perceive_many)
from acejax.world.house import generate_house


def test_uniform_streams_are_numpys_generators_bit_for_bit():
    rng = np.random.default_rng(0)
    edges = [0, 1, 2**31, 2**32 - 1, 2**32, 2**64 - 1, 2**96 + 7, 2**128 - 1]
    seeds = [rng.bytes(16) for _ in range(3000)] + [e.to_bytes(16, "little") for e in edges]
    for n in (1, 4, 7):
        got = uniform_streams(seeds, n)
        want = np.stack([np.random.default_rng(int.from_bytes(s, "little")).random(n)
                         for s in seeds])
        assert got.shape == (len(seeds), n)
        np.testing.assert_array_equal(got.view(np.uint64), want.view(np.uint64))
    assert uniform_streams([], 3).shape == (0, 3)


def _pick(options, u):
    return options[min(int(u * len(options)), len(options) - 1)]


def _reference(vis, table, p, seed):
    """Every row's Percept fields but the front door, with a Generator per recognised
    instance."""
    depth_scale = perceived_depth_scale(p, seed, vis.source_key)
    seen = vis.effective_area() * detail_factor(vis.depth * depth_scale, vis.facing)
    p_cat = recognition_probability(seen, p.a50_px, p.slope, p.p_max)
    p_col = recognition_probability(seen, p.a50_px * p.color_factor, p.slope, p.p_max)
    p_st = recognition_probability(seen, p.a50_px * p.state_factor, p.slope, p.p_max)
    c_cat = confusion_probability(seen, p.a50_px, p.slope, p.confusion_max)
    c_col = confusion_probability(seen, p.a50_px * p.color_factor, p.slope,
                                  p.color_confusion_max)
    size_m = np.sqrt(vis.count.astype(np.float64)) * vis.depth * depth_scale / vis.focal_px
    view = stable_hasher(seed, p.name, vis.source_key)
    out = []
    for r in range(vis.n):
        iid, a = int(vis.ids[r]), table.attributes(int(vis.ids[r]))
        row = (r, iid, float(vis.effective_area()[r]), float(size_m[r]), int(vis.rests_on[r]))
        if a.category in STRUCTURE:
            out.append(row + (True, a.category, None, None, True))
            continue
        u = uniform_for(iid, "see", base=view)
        if u >= p_cat[r]:
            out.append(row + (False, None, None, None, False))
            continue
        g = rng_for(iid, "read", base=view)
        label, color = a.category, None
        alts = confusable_with(a.category)
        if alts and g.random() < c_cat[r]:
            label = _pick(alts, g.random())
        if u < p_col[r] and a.color:
            color = a.color
            nb = COLOR_NEIGHBOURS.get(color, ())
            if nb and g.random() < c_col[r]:
                color = _pick(nb, g.random())
        out.append(row + (True, label, color, a.state if (u < p_st[r] and a.state) else None,
                          False))
    return out


def _views(house, n_views, rng):
    """Synthetic images of the house's instances: ids, pixel counts along the whole
    recognition curve, depths and angles."""
    n_inst = len(house.instances)
    for v in range(n_views):
        ids = np.sort(rng.choice(n_inst, size=min(n_inst, 40), replace=False)).astype(np.int32)
        n = len(ids)
        yield VisibleInstances(
            key=f"synthetic-{v}", source_key=f"synthetic-{v}", scene="house-2",
            shape=(360, 360), focal_px=180.0, ids=ids,
            count=np.exp(rng.uniform(np.log(20), np.log(40000), n)).astype(np.int64),
            bbox=np.zeros((n, 4), np.int32), cells=np.zeros((n, 9), np.int32),
            anchor=np.zeros((n, 2), np.int32),
            depth=rng.uniform(0.5, 6.0, n).astype(np.float32),
            facing=rng.uniform(0.05, 1.0, n).astype(np.float32),
            rests_on=np.full(n, -1, np.int32), no_hit=0.0, far_share=0.0)


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_perceive_draws_what_a_generator_per_instance_draws(preset):
    house = generate_house(2)
    table, p = SceneTable(house), PRESETS[preset]
    rng = np.random.default_rng(1)
    recognised = confused = coloured = 0
    for seed in (0, 3):
        for vis in _views(house, 40, rng):
            got = [(pc.row, pc.instance, pc.area, pc.size_m, pc.rests_on, pc.recognized,
                    pc.label, pc.color, pc.state, pc.structure)
                   for pc in perceive(vis, table, p, seed)]
            want = _reference(vis, table, p, seed)
            assert got == want
            for (*_, rec, label, color, _, _), r in zip(want, range(vis.n)):
                a = table.attributes(int(vis.ids[r]))
                if rec and a.category not in STRUCTURE:
                    recognised += 1
                    confused += label != a.category or (color not in (None, a.color))
                    coloured += color is not None
    # the comparison covered every branch: recognitions, confusions and colours read
    assert recognised >= 1000 and confused >= 20 and coloured >= 200


def test_perceive_many_is_perceive_of_each_view():
    houses = [generate_house(2), generate_house(3)]
    tables = [SceneTable(h) for h in houses]
    rng = np.random.default_rng(2)
    views = [list(_views(h, 12, rng)) for h in houses]
    mixed = [v for pair in zip(*views) for v in pair]  # the two houses' views interleaved
    which = [0, 1] * 12
    many = perceive_many(mixed, [tables[i] for i in which], PRESETS["strong"], 7)
    assert many == [perceive(v, tables[i], PRESETS["strong"], 7) for v, i in zip(mixed, which)]
    assert perceive_many([], [], PRESETS["strong"], 7) == []
