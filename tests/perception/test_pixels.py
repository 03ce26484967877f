"""The simulated VLM's pixel statistics (device kernel) against a plain NumPy reference."""

import numpy as np
import pytest

from acejax.perception.simulated import pixels
from acejax.perception.simulated.pixels import image_statistics

GRID = 3


def reference(instance, depth, K, far_depth, n_ids, max_visible=pixels.MAX_VISIBLE):
    """Loops over instances and pixels in float64 (the module doc's definitions)."""
    H, W = instance.shape
    out = {k: np.zeros(n_ids, np.int64) for k in ("count", "depth_cm", "facing_q", "facing_n")}
    out["bbox"] = np.zeros((n_ids, 4), np.int64)
    out["cells"] = np.zeros((n_ids, 9), np.int64)
    out["anchor"] = np.zeros((n_ids, 2), np.int64)
    out["rests_on"] = np.full(n_ids, -1, np.int64)
    z = depth.astype(np.float64)
    for i in np.unique(instance[instance >= 0]):
        ys, xs = np.nonzero(instance == i)
        c = len(xs)
        out["count"][i] = c
        out["bbox"][i] = [xs.min(), ys.min(), xs.max(), ys.max()]
        for x, y in zip(xs, ys):
            cell = min(y * GRID // (H - 1), GRID - 1) * GRID + min(x * GRID // (W - 1), GRID - 1)
            out["cells"][i, cell] += 1
        rx, ry = np.floor(xs.sum() / c + 0.5), np.floor(ys.sum() / c + 0.5)
        d2 = (xs - rx) ** 2 + (ys - ry) ** 2
        k = np.flatnonzero(d2 == d2.min())[0]  # np.nonzero is in raster order
        out["anchor"][i] = [xs[k], ys[k]]
        out["depth_cm"][i] = np.round(depth[ys, xs].astype(np.float64) * 100).sum()
    for y in range(H - 1):
        for x in range(W - 1):
            i = instance[y, x]
            if i < 0 or instance[y, x + 1] != i or instance[y + 1, x] != i or z[y, x] <= 0:
                continue
            P = lambda yy, xx: np.array([(xx - K[0, 2]) * z[yy, xx] / K[0, 0],
                                         (yy - K[1, 2]) * z[yy, xx] / K[1, 1], z[yy, xx]])
            p = P(y, x)
            n = np.cross(P(y, x + 1) - p, P(y + 1, x) - p)
            cos = abs(n @ p) / max(np.linalg.norm(n) * np.linalg.norm(p), 1e-12)
            out["facing_q"][i] += round(cos * 1024)
            out["facing_n"][i] += 1
    visible = np.flatnonzero(out["count"])
    if len(visible) <= max_visible:
        for a in visible:
            ys, xs = np.nonzero((instance[:-1] == a) & (instance[1:] != a))
            below = instance[ys + 1, xs]
            step = depth[ys + 1, xs] - depth[ys, xs]  # float32, as the kernel
            ok = (below >= 0) & (np.abs(step) <= pixels.SUPPORT_DEPTH_STEP_M)
            if not ok.any():
                continue
            ids, n = np.unique(below[ok], return_counts=True)
            best = ids[np.argmax(n)]
            if 2 * n.max() >= len(xs):
                out["rests_on"][a] = best
    hit = depth > 0
    out["no_hit"] = int((~hit).sum())
    out["far"] = out["no_hit"] + int((hit & (depth > far_depth)).sum())
    return out


def _image(rng, H=36, W=48):
    """Blocky instances with noise, a shelf of ids resting on others, holes with no hit."""
    blocks = rng.integers(-1, 7, (4, 6)).repeat(9, 0).repeat(8, 1)[:H, :W]
    inst = np.where(rng.random((H, W)) < 0.05, rng.integers(-1, 9, (H, W)), blocks)
    depth = np.where(inst >= 0, 1.0 + 0.1 * inst + 0.05 * rng.random((H, W)), 0.0)
    depth[rng.random((H, W)) < 0.02] = 0.0
    inst = np.where(depth > 0, inst, -1)
    return inst.astype(np.int32), depth.astype(np.float32)


@pytest.mark.parametrize("max_visible", [256, 4])
def test_statistics_equal_the_numpy_reference(max_visible):
    rng = np.random.default_rng(3)
    imgs = [_image(rng) for _ in range(6)]
    K = np.array([[30.0, 0, 23.5], [0, 31.0, 17.5], [0, 0, 1]], np.float32)
    far = np.array([1.5, 2.0, 2.5, 3.0, 1.0, 9.0], np.float32)
    got = image_statistics(np.stack([i for i, _ in imgs]), np.stack([d for _, d in imgs]),
                           np.stack([K] * 6), far, n_ids=64, max_visible=max_visible)
    got = {k: np.asarray(v) for k, v in got.items()}
    for n, (inst, depth) in enumerate(imgs):
        ref = reference(inst, depth, K.astype(np.float64), far[n], 64, max_visible)
        seen = ref["count"] > 0  # rows of absent ids are not defined
        for key in ("count", "bbox", "cells", "anchor", "rests_on", "facing_n"):
            np.testing.assert_array_equal(got[key][n][seen], ref[key][seen], err_msg=key)
        np.testing.assert_array_equal(got["count"][n], ref["count"])
        assert (got["no_hit"][n], got["far"][n]) == (ref["no_hit"], ref["far"])
        # float32 on the device: a pixel's rounding may land one unit off
        assert np.all(np.abs(got["depth_cm"][n] - ref["depth_cm"]) <= 0.01 * ref["count"] + 1)
        assert np.all(np.abs(got["facing_q"][n] - ref["facing_q"]) <= 0.01 * ref["facing_n"] + 1)
        assert bool(got["overflow"][n]) == (np.count_nonzero(ref["count"]) > max_visible)
    assert any((r >= 0).any() for r in got["rests_on"]) == (max_visible > 8)  # found at all


def test_an_empty_image_has_no_instances():
    inst = np.full((1, 8, 8), -1, np.int32)
    got = image_statistics(inst, np.zeros((1, 8, 8), np.float32), np.eye(3, dtype=np.float32)[None],
                           np.array([3.5], np.float32), n_ids=64)
    assert int(np.asarray(got["count"]).sum()) == 0
    assert int(got["no_hit"][0]) == int(got["far"][0]) == 64
