"""MapState layout: init_map placement, batching, bounds errors, storage size."""

import numpy as np
import pytest

from acejax.config import ConfigError, MapConfig
from acejax.mapping.state import MapBoundsError, MapSpec, init_map, select_slots

from .conftest import ROOM_BOUNDS, SMALL


def test_grid_is_centred_on_the_scene_and_starts_below_the_floor():
    m = init_map(ROOM_BOUNDS, SMALL)
    assert m.spec.shape == (80, 80, 32)
    np.testing.assert_allclose(np.asarray(m.origin), [3.0 - 4.0, 2.5 - 4.0, -0.1], atol=1e-6)
    assert m.tsdf.dtype == np.int8 and m.weight.dtype == np.uint8
    assert not np.any(np.asarray(m.weight)) and not np.any(np.asarray(m.explored))
    gs = m.grid_spec()
    assert gs.shape == (80, 80) and gs.cell_m == pytest.approx(0.1)
    # the room centre lies in the middle cells
    assert tuple(gs.to_cell(np.array([3.0, 2.5]))) == (40, 40)


def test_bands_in_voxels():
    spec = MapSpec.from_config(MapConfig())
    # voxel k centre height above the floor: -0.1 + (k + 0.5) 0.1
    assert spec.body_band == (3, 17)  # 0.25 .. 1.55 m within [0.2, 1.6]
    assert spec.coverage_band == (1, 17)  # 0.05 .. 1.55 m within [0.0, 1.6]
    assert spec.tsdf_half == 18 and spec.coverage_half == 36 and spec.reveal_half == 36
    assert spec.truncation_m == pytest.approx(0.5)


def test_batched_init_has_a_leading_slot_axis():
    lo = np.stack([ROOM_BOUNDS[0], ROOM_BOUNDS[0] + [1.0, 0.0, 0.0]])
    hi = np.stack([ROOM_BOUNDS[1], ROOM_BOUNDS[1] + [1.0, 0.0, 0.0]])
    m = init_map((lo, hi), SMALL)
    assert m.tsdf.shape == (2, 80, 80, 32) and m.explored.shape == (2, 80, 80)
    np.testing.assert_allclose(np.asarray(m.origin[1] - m.origin[0]), [1.0, 0.0, 0.0])


def test_scene_larger_than_the_grid_is_rejected():
    with pytest.raises(MapBoundsError, match="extent_xy_m"):
        init_map((np.zeros(3), np.array([9.0, 1.0, 2.0])), SMALL)
    with pytest.raises(MapBoundsError, match="bounds"):
        init_map((np.zeros(2), np.ones(2)), SMALL)


def test_default_state_fits_8_mb_per_slot():
    m = init_map(ROOM_BOUNDS, MapConfig())
    nbytes = sum(int(np.asarray(a).nbytes) for a in
                 (m.origin, m.tsdf, m.weight, m.explored, m.obstacle, m.coverage, m.island,
                  m.agent_cell))
    assert nbytes == m.spec.bytes_per_slot()
    assert nbytes <= 8 * 1024 * 1024
    assert nbytes == 256 * 256 * 32 * 2 + 4 * 256 * 256 + 12 + 8


def test_select_slots_resets_only_masked_slots():
    lo = np.stack([ROOM_BOUNDS[0]] * 3)
    hi = np.stack([ROOM_BOUNDS[1]] * 3)
    old = init_map((lo, hi), SMALL)
    old = type(old)(**{**old.__dict__, "explored": old.explored.at[:, 5, 5].set(True)})
    new = init_map((lo, hi), SMALL)
    out = select_slots(np.array([True, False, True]), new, old)
    assert np.asarray(out.explored[:, 5, 5]).tolist() == [False, True, False]


@pytest.mark.parametrize("field,value", [("max_frontiers", 200), ("max_weight", 300),
                                         ("truncation_voxels", 0.0), ("coverage_band_m", (1, 1)),
                                         ("max_frontier_cells", 0)])
def test_map_config_validation_names_the_field(field, value):
    with pytest.raises(ConfigError, match=field):
        MapConfig(**{field: value})
