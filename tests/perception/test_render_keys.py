import dataclasses
import math

import numpy as np
import pytest

from acejax.perception.images import ImageRef
from acejax.perception.openai_backend import OpenAIBackend
from acejax.perception.regions import crop_plus_bounds
from acejax.perception.render_keys import RenderKey, RenderKeyError, SceneRenderer
from acejax.render.camera import camera_pose

from . import sim_helpers as H


def test_encode_parse_round_trip_and_rounding():
    k = RenderKey("house-2", 1.23456789, -0.00001, 1.5, 190.0, -30.0, 120.0, 1280, 1280,
                  (0.1, 0.2, 0.7, 0.8))
    s = k.encode()
    assert s == ("view/1 scene=house-2 x=1.2346 y=0.0000 z=1.5000 yaw=-170.000 pitch=-30.000 "
                 "hfov=120.000 size=1280x1280 crop=0.100000,0.200000,0.700000,0.800000")
    assert RenderKey.parse(s) == k and RenderKey.parse(s).encode() == s
    # equal cameras give equal strings, whatever float noise built them
    a = RenderKey.from_pose("s", (1.0, 2.0), math.radians(90.0) + 1e-9)
    b = RenderKey.from_pose("s", (1.0 + 1e-7, 2.0), math.pi / 2)
    assert a.encode() == b.encode()
    assert RenderKey.parse(a.encode()).crop is None
    assert a.with_crop((0, 0, 1, 1)).crop is None  # the whole image is no crop


def test_parsed_keys_are_shared_and_texts_formatted_once():
    """Keys are immutable, so a run's repeated parses of one string share a key, and a key's
    text is formatted once; a changed copy formats its own."""
    s = "view/1 scene=h x=1.0000 y=2.0000 z=1.5000 yaw=90.000 pitch=-30.000 hfov=90.000 size=8x8"
    a, b = RenderKey.parse(s), RenderKey.parse(s)
    assert a is b and a.encode() == s and a.encode() is a.encode()
    moved = dataclasses.replace(a, x=3.0)
    assert moved.encode() == s.replace("x=1.0000", "x=3.0000") and a.encode() == s
    assert moved == RenderKey.parse(moved.encode())
    with pytest.raises(RenderKeyError):
        RenderKey.parse(None)


@pytest.mark.parametrize("bad", [
    "view/2 scene=a x=0 y=0 z=1 yaw=0 pitch=0 hfov=90 size=8x8",
    "view/1 scene=a x=zero y=0 z=1 yaw=0 pitch=0 hfov=90 size=8x8",
    "view/1 scene=a x=0 y=0 z=1 yaw=0 pitch=0 hfov=190 size=8x8",
    "view/1 scene=a x=0 y=0 z=1 yaw=0 pitch=0 hfov=90 size=8x8 crop=0.5,0,0.2,1",
    "view/1 scene=a x=0 y=0 z=1 yaw=0 pitch=0 hfov=90 size=8x8 crop=0,0,1",
    "",
])
def test_parse_errors_name_the_key(bad):
    with pytest.raises(RenderKeyError) as e:
        RenderKey.parse(bad)
    assert isinstance(e.value, ValueError)


def test_bad_scene_id():
    with pytest.raises(RenderKeyError, match="scene"):
        RenderKey("a b", 0, 0, 1, 0, 0, 90, 8, 8)


def test_crop_plus_matches_regions_and_crop_around():
    k = RenderKey.from_pose("s", (0, 0), 0.0, width=1280, height=1280)
    for cell in range(9):
        x0, y0, x1, y1 = crop_plus_bounds(cell, 1280, 1280)
        assert k.crop_plus(cell).crop == pytest.approx((x0 / 1280, y0 / 1280, x1 / 1280,
                                                        y1 / 1280), abs=1e-6)
    c = k.crop_around((0.9, 0.4, 1.0, 0.5), margin=0.5).crop
    assert c[2] == pytest.approx(1.0) and c[2] - c[0] == pytest.approx(c[3] - c[1])
    assert c[0] <= 0.9 and c[1] <= 0.4 and c[3] >= 0.5


def test_crop_intrinsics_sample_the_source_pixels():
    """A crop rendered at its native size sees exactly the sub-window of the full image."""
    k = RenderKey.from_pose("s", (0, 0), 0.3, width=360, height=360)
    c = k.with_crop((120 / 360, 0.0, 240 / 360, 120 / 360))
    Kf, Kc = k.K(360, 360), c.K(120, 120)
    # pixel (j, i) of the crop = pixel (120 + j, i) of the full image
    for j, i in [(0, 0), (59.5, 59.5), (119, 7)]:
        ray_c = np.linalg.solve(Kc, [j, i, 1.0])
        ray_f = np.linalg.solve(Kf, [120 + j, i, 1.0])
        # the crop is stored to 1e-6 of the image: rays agree to ~1e-4 px
        np.testing.assert_allclose(ray_c, ray_f, atol=1e-5)
    assert k.yaw_deg == 17.189  # 0.3 rad, stored to 0.001 deg: the key names its own camera
    T = np.asarray(camera_pose(np.array([0.0, 0.0], np.float32), np.float32(k.yaw_rad), 1.5,
                               -30.0))
    np.testing.assert_allclose(k.T_c2w(), T, atol=1e-6)


def test_render_batch_crops_cache_and_upsampling():
    r = H.renderer()
    k = H.look_at(H.objects_of("sofa")[0].id, size=360)
    crop = k.with_crop((120 / 360, 120 / 360, 240 / 360, 240 / 360))
    calls = r.device_calls
    full, native = r.render([k, crop], size=None)
    assert r.device_calls - calls == 2  # two shapes (360², 120²): one call each
    assert full.rgb.shape == (360, 360, 3) and native.instance.shape == (120, 120)
    assert np.mean(full.instance[120:240, 120:240] != native.instance) < 1e-3
    np.testing.assert_allclose(full.depth[120:240, 120:240], native.depth, atol=1e-3)
    # at prompt size the crop is rendered at 360² from a 360 source: scaled up, no new detail
    up = r.render([crop])[0]
    assert up.instance.shape == (360, 360) and up.source_scale == pytest.approx(1 / 3)
    # (rendered in the corner of a 360² image, whose program differs from a 120² image's:
    # depths agree to float rounding, and an exact coplanar tie may pick the other box)
    np.testing.assert_allclose(up.depth[::3, ::3], native.depth, rtol=1e-6)
    assert np.mean(up.instance[::3, ::3] != native.instance) < 1e-3
    # cached: no device call for keys seen before, in any order and with duplicates
    calls = r.device_calls
    again = r.render([crop, k, k], size=None)
    assert r.device_calls == calls and r.hits >= 3
    assert again[1] is full and again[0] is native


def test_device_buffers_one_call_per_output_shape_equal_to_host_views():
    """render_on_device renders every source size of an output shape in one call (a coarse
    crop fills the corner of an output-sized image) and gives exactly what render() gives."""
    r = H.renderer()
    k = H.look_at(H.objects_of("sofa")[0].id, size=H.SOURCE)
    keys = [k] + [k.with_crop((0.3, 0.3, 0.3 + s, 0.3 + s)) for s in (0.05, 0.11, 0.2, 0.5)]
    assert len({c.render_shape() for c in keys}) == 4  # 360 (two keys), 64, 141, 256
    assert {c.output_shape() for c in keys} == {(360, 360)}
    calls = r.device_calls
    out = list(r.render_on_device(keys))
    assert r.device_calls - calls == 1 and len(out) == 1
    rows, inst, depth, K, scales = out[0]
    views = r.render(keys)
    for j, i in enumerate(rows):
        np.testing.assert_array_equal(np.asarray(inst[j]), views[i].instance)
        np.testing.assert_array_equal(np.asarray(depth[j]), views[i].depth)
        np.testing.assert_allclose(K[j], views[i].K)
        assert scales[j] == pytest.approx(views[i].source_scale)


def test_unpadded_calls_cut_the_rest_in_powers_of_two_and_render_the_same():
    """pad=False renders what the full chunks leave in calls of descending powers of two
    (no padded view is rendered) and gives each key exactly what the padded calls give."""
    from acejax.perception.render_keys import _calls
    assert [len(c) for c in _calls(list(range(37)), 16, False)] == [16, 16, 4, 1]
    assert [len(c) for c in _calls(list(range(37)), 16, True)] == [16, 16, 5]
    assert sum(_calls(list(range(13)), 16, False), []) == list(range(13))
    r = SceneRenderer({H.SCENE: H.house()}, min_batch=1, max_batch=16)
    objs = H.seeable(H.house().instances)
    keys = [H.look_at(o.id, size=H.SOURCE) for o in objs[:7]]
    per_key = {}
    for pad in (True, False):
        calls = r.device_calls
        out = list(r.render_on_device(keys, 64, chunk=4, pad=pad))
        assert [len(rows) for rows, *_ in out] == ([4, 3] if pad else [4, 2, 1])
        assert [a[1].shape[0] for a in out] == ([4, 4] if pad else [4, 2, 1])
        assert r.device_calls - calls == len(out)
        for rows, inst, depth, K, scales in out:
            for j, i in enumerate(rows):
                per_key.setdefault(i, []).append((np.asarray(inst[j]), np.asarray(depth[j])))
    for i in range(len(keys)):
        (ia, da), (ib, db) = per_key[i]
        np.testing.assert_array_equal(ia, ib)
        np.testing.assert_array_equal(da, db)


def test_colour_views_of_every_crop_size_share_one_call_and_equal_native_renders():
    """render() (the real-VLM path) renders crops of four source sizes in one call at their
    output shape, each exactly as rendered alone at its own size and scaled up: one compiled
    program per output shape, not one per crop size."""
    import cv2
    r = H.renderer()
    k = H.look_at(H.objects_of("sofa")[0].id, size=H.SOURCE)
    keys = [k.with_crop((0.2, 0.25, 0.2 + s, 0.25 + s)) for s in (0.05, 0.11, 0.2, 0.5, 0.7)]
    assert len({c.render_shape() for c in keys}) == 4
    calls = r.device_calls
    views = r.render(keys)
    assert r.device_calls - calls == 1
    for key, v in zip(keys, views):
        rh, rw = key.render_shape()
        alone = r._render_obs([key], rh, rw, True)
        rgb, depth, inst = (np.asarray(a[0, 0]) for a in (alone.rgb, alone.depth, alone.instance))
        if (rh, rw) != (360, 360):
            rgb = cv2.resize(rgb, (360, 360), interpolation=cv2.INTER_LINEAR)
            idx = np.minimum(((np.arange(360) + 0.5) * rh / 360).astype(np.int64), rh - 1)
            depth, inst = depth[idx][:, idx], inst[idx][:, idx]
        # the same rays in another program: depths agree to float rounding, a coplanar tie
        # (two boxes' faces at one depth) may go to the other box (box.py), and the colours
        # differ at most by a level of rounding elsewhere
        np.testing.assert_allclose(v.depth, depth, rtol=1e-6)
        tie = v.instance != inst
        assert tie.mean() < 1e-3
        diff = np.abs(v.rgb.astype(int) - rgb.astype(int))[~tie]
        assert diff.max() <= 1 and (diff > 0).mean() < 1e-2
        np.testing.assert_array_equal(v.T_c2w, np.asarray(alone.T_c2w[0, 0]))


def test_many_keys_one_call_and_openai_callable():
    r = H.renderer()
    keys = H.tour(5)
    calls = r.device_calls
    views = r.render(keys)
    assert r.device_calls - calls == 1
    for k, v in zip(keys, views):
        assert v.key == k.encode() and v.rgb.shape == (360, 360, 3) and v.source_scale == 1.0
        assert v.instance.min() >= -1 and (v.instance >= 0).mean() > 0.5
    calls = r.device_calls
    r.render(H.tour(20, seed=11))  # more than max_batch (16): split into two calls
    assert r.device_calls - calls == 2
    backend = OpenAIBackend(api_key="EMPTY", render=r.rgb)
    px = backend.image_pixels(ImageRef(render_key=keys[0].encode()))
    np.testing.assert_array_equal(px, views[0].rgb)


def test_unknown_scene_and_bad_config():
    r = H.renderer()
    with pytest.raises(RenderKeyError, match="unknown scene"):
        r.render([RenderKey.from_pose("nowhere", (0, 0), 0.0)])
    with pytest.raises(RenderKeyError):
        SceneRenderer({})
    with pytest.raises(RenderKeyError):
        SceneRenderer({"has space": H.house()})


def test_mesh_geometry_renders_the_same_views():
    """Keys of a mesh scene render through Warp (geometry=MeshScene) and show what the box
    renderer shows of the same house: same ids, depth and colours on almost every pixel."""
    from acejax.render.mesh import pack_meshes, release_meshes
    from acejax.world.mesh import house_mesh
    scene = pack_meshes([house_mesh(H.house())])
    try:
        mesh = SceneRenderer({H.SCENE: H.house()}, geometry=scene)
        keys = [k.with_crop(None) for k in H.tour(3, size=96)]
        got, want = mesh.render(keys, size=None), H.renderer().render(keys, size=None)
        for a, b in zip(got, want):
            assert a.instance.shape == (96, 96)
            assert np.mean(a.instance == b.instance) >= 0.99
            hit = b.depth > 0
            assert np.median(np.abs(a.depth[hit] - b.depth[hit])) < 1e-3
        with pytest.raises(RenderKeyError, match="holds 1 scenes for 2 houses"):
            SceneRenderer({"a": H.house(), "b": H.house()}, geometry=scene)
    finally:
        release_meshes(scene)


def test_appearance_changes_with_colours_and_keys_real_model_replies():
    """What a colour render depends on besides the pose: the same houses give the same digest,
    a recoloured box or mesh face another; a real model's content keys carry it."""
    import dataclasses

    from acejax.perception.cache import content_key
    from acejax.perception.kinds import Task, TaskCueRequest
    from acejax.perception.prompting import PromptLibrary
    from acejax.render.mesh import pack_meshes, release_meshes
    from acejax.world.mesh import house_mesh
    house = H.house()
    a = SceneRenderer({H.SCENE: house}).appearance(H.SCENE)
    assert SceneRenderer({H.SCENE: house, "other": H.house()}).appearance(H.SCENE) == a
    rgb = np.array(house.boxes.rgb, copy=True)
    rgb[5] = 255 - rgb[5]
    recoloured = dataclasses.replace(house, boxes=dataclasses.replace(house.boxes, rgb=rgb))
    assert SceneRenderer({H.SCENE: recoloured}).appearance(H.SCENE) != a
    m = house_mesh(house)
    frgb = np.array(m.face_rgb, copy=True)
    frgb[0] = 255 - frgb[0]
    digests = []
    for mesh in (m, dataclasses.replace(m, face_rgb=frgb)):
        scene = pack_meshes([mesh])
        try:
            digests.append(SceneRenderer({H.SCENE: house}, geometry=scene).appearance(H.SCENE))
        finally:
            release_meshes(scene)
    assert digests[0] != digests[1]
    req = PromptLibrary().build(TaskCueRequest(Task("object", "bed"),
                                               ImageRef(render_key=H.tour(1)[0].encode())))
    keys = []
    for d in (a, digests[0]):
        backend = OpenAIBackend(api_key="EMPTY", appearance=lambda scene, d=d: d)
        assert backend.key_extra(req) == {"scenes": {H.SCENE: d}}
        keys.append(content_key(req, backend.identity(), backend.key_extra(req)))
    assert keys[0] != keys[1]
