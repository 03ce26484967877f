import numpy as np
import pytest

from acejax.render.types import SceneError, pack_scenes
from acejax.world.types import BoxSet

from .scenes import two_rooms


def box_set(n, offset=0.0):
    lo = np.arange(n * 3, dtype=np.float32).reshape(n, 3) + offset
    return BoxSet(lo=lo, hi=lo + 1, instance=np.arange(n, dtype=np.int32),
                  rgb=np.full((n, 3), 9, np.uint8))


def test_pack_pads_to_a_shared_capacity_with_a_valid_mask():
    a, b = box_set(3), box_set(70, offset=5.0)
    scene = pack_scenes([a, b])
    assert scene.num_scenes == 2 and scene.capacity == 128  # 70 rounded up to 64s
    np.testing.assert_array_equal(scene.valid.sum(1), [3, 70])
    np.testing.assert_array_equal(scene.lo[0, :3], a.lo)
    np.testing.assert_array_equal(scene.hi[1, :70], b.hi)
    np.testing.assert_array_equal(scene.instance[0, 3:], -1)
    np.testing.assert_array_equal(scene.rgb[1, :70], b.rgb)
    assert pack_scenes([a], k_max=3).capacity == 3


def test_pack_rejects_bad_box_sets_naming_the_field():
    good = two_rooms()
    flat = BoxSet(lo=good.lo.copy(), hi=good.hi.copy(), instance=good.instance, rgb=good.rgb)
    flat.hi[4, 2] = flat.lo[4, 2]
    with pytest.raises(SceneError, match=r"box_sets\[1\]\.hi.*box 4"):
        pack_scenes([good, flat])
    short = BoxSet(lo=good.lo, hi=good.hi, instance=good.instance[:-1], rgb=good.rgb)
    with pytest.raises(SceneError, match=r"box_sets\[0\]\.instance"):
        pack_scenes([short])
    with pytest.raises(SceneError, match=r"box_sets\[0\]\.lo"):
        pack_scenes([BoxSet(lo=good.lo[:, :2], hi=good.hi, instance=good.instance, rgb=good.rgb)])
    with pytest.raises(SceneError, match="k_max=4"):
        pack_scenes([good], k_max=4)
    with pytest.raises(SceneError, match="empty"):
        pack_scenes([])
