import jax.numpy as jnp
import numpy as np
import pytest

from acejax.config import CameraConfig, SimConfig
from acejax.mapping.state import init_map
from acejax.run.bank import SceneBank, SceneKeyError
from acejax.run.device import geodesic_to, navigate, observe

SIM = SimConfig(camera=CameraConfig(width=64, height=64, views=4))


@pytest.fixture(scope="module")
def bank():
    """The demo suite's houses: with B = 4 slots (the bucket of the golden demo run's B = 3,
    test_driver) the steps below are that run's programs, loaded from the compile cache."""
    return SceneBank(["house-0", "house-1", "house-2"], SIM)


def _origins(bank, idx):
    lo, hi = bank.bounds_lo[idx], bank.bounds_hi[idx]
    return init_map((lo, hi), SIM.map)


def test_bank_grid_matches_the_map_grid(bank):
    maps = _origins(bank, np.array([0, 1]))
    for s, scene in enumerate(bank.scenes):
        assert scene.nav.spec.shape == maps.explored.shape[1:]
        np.testing.assert_allclose(scene.nav.spec.origin, np.asarray(maps.origin[s, :2]), atol=1e-5)
        snapped = scene.snap(scene.house.start_xy)
        assert np.linalg.norm(snapped - scene.house.start_xy) <= 0.1
        start = scene.nav.spec.to_cell(snapped)
        assert scene.nav.reachable[start[0], start[1]]
    with pytest.raises(SceneKeyError, match="procedural"):
        SceneBank(["00800-TEEsavR23oF"])


def test_observe_then_navigate(bank):
    idx = jnp.array([0, 1, 0, 2], jnp.int32)
    maps = _origins(bank, np.asarray(idx))
    starts = np.stack([bank.scenes[int(s)].snap(bank.scenes[int(s)].house.start_xy) for s in idx])
    pose = jnp.asarray(np.c_[starts, np.zeros(4)], jnp.float32)
    obs, maps, fr = observe(bank.boxes, maps, idx, pose, jnp.full((4,), 3.5), SIM.camera)
    assert obs.depth.shape == (4, 4, 64, 64)
    assert bool(np.asarray(maps.explored).any(axis=(1, 2)).all())
    # go 1 m towards a reachable cell 3 m away (geodesically), on slot 0 and 2 only
    s0 = bank.scenes[0].nav
    cells = np.argwhere(s0.reachable)
    origin = np.asarray(maps.origin[:, :2])
    target = s0.spec.to_world(cells[len(cells) // 2])
    targets = jnp.asarray(np.stack([target] * 4), jnp.float32)
    pose2, walked, remaining = navigate(bank.reachable, idx, jnp.asarray(origin), pose, targets,
                                        jnp.zeros(4), jnp.array([True, False, True, False]),
                                        cell_m=0.1, step_length_m=1.0)
    w = np.asarray(walked)
    assert 0.85 < w[0] <= 1.0 + 1e-6 and w[1] == 0.0
    np.testing.assert_array_equal(np.asarray(pose2)[1], np.asarray(pose)[1])
    # the geodesic distance to the target fell by exactly the walked length
    src = np.zeros((4,) + s0.reachable.shape, bool)
    c = s0.spec.to_cell(target)
    src[:, c[0], c[1]] = True
    field = np.asarray(geodesic_to(bank.reachable, idx, jnp.asarray(src), cell_m=0.1))
    start_cell = s0.spec.to_cell(starts[0])
    assert np.isclose(field[0][start_cell[0], start_cell[1]] - float(remaining[0]), w[0], atol=1e-4)


@pytest.mark.parametrize("target_xy", [(2.95, 0.45), (2.93, 0.41)])
def test_navigate_is_the_same_for_every_batch_size(target_xy):
    """A slot's move does not depend on the other slots (regression: under jit(vmap) at B=2
    the nearest-cell sources of an exact-target goal came out empty and no slot moved)."""
    bank = SceneBank(["house-2"], SIM)
    sc = bank.scenes[0]
    start, goal = sc.snap([2.6, -1.2]), np.asarray(target_xy, np.float32)
    maps = _origins(bank, np.zeros(3, np.int64))
    outs = []
    for B in (1, 2, 3):
        pose = jnp.asarray(np.tile([start[0], start[1], 0.0], (B, 1)), jnp.float32)
        out = navigate(bank.reachable, jnp.zeros(B, jnp.int32), maps.origin[:B, :2], pose,
                       jnp.asarray(np.tile(goal, (B, 1))), jnp.zeros(B),
                       jnp.asarray([True] + [False] * (B - 1)), cell_m=0.1, step_length_m=1.0)
        outs.append([np.asarray(o)[0] for o in out])
    assert outs[0][1] > 0.8
    for o in outs[1:]:
        np.testing.assert_array_equal(o[0], outs[0][0])
        assert o[1] == outs[0][1] and o[2] == outs[0][2]
