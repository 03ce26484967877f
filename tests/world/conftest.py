"""Shared fixtures: a few generated houses, built once per test session."""

import pytest

from acejax.world.house import generate_house

SEEDS = tuple(range(50))


@pytest.fixture(scope="session")
def houses():
    return {s: generate_house(s) for s in SEEDS}


@pytest.fixture(scope="session")
def house(houses):
    return houses[3]


def box_house(parts):
    """A House of boxes [(category, lo, hi), ...]: instance k is box k (no rooms, no supports
    set); a synthetic scan when made a mesh (``house_mesh``) or a file (``export_glb``)."""
    import numpy as np

    from acejax.world.types import BoxSet, House, Instance

    lo = np.array([p[1] for p in parts], np.float32)
    hi = np.array([p[2] for p in parts], np.float32)
    k = len(parts)
    insts = [Instance(id=i, category=c, room_id=-1, box_ids=(i,))
             for i, (c, _, _) in enumerate(parts)]
    boxes = BoxSet(lo, hi, np.arange(k, dtype=np.int32), np.full((k, 3), 150, np.uint8))
    return House(-1, [], insts, boxes, (lo.min(0).astype(np.float64), hi.max(0).astype(np.float64)),
                 np.array([4.0, 3.0], np.float32), 0.0)


def storey(z, top):
    """One 8 x 6 m storey with its floor slab's top at z and walls up to top: a big bed in a
    corner (top z + 0.5, 5.3 m²), a large table in the open (top z + 0.8, 4.5 m²), a chair
    and a tv on a tv stand."""
    return [("floor", (0, 0, z - 0.1), (8, 6, z)),
            ("wall", (0, 0, z), (8, 0.1, top)), ("wall", (0, 5.9, z), (8, 6, top)),
            ("wall", (0, 0, z), (0.1, 6, top)), ("wall", (7.9, 0, z), (8, 6, top)),
            ("bed", (0.1, 0.1, z), (2.5, 2.3, z + 0.5)),
            ("table", (4.0, 3.5, z), (7.0, 5.0, z + 0.8)),
            ("chair", (2.0, 4.0, z), (2.5, 4.5, z + 0.9)),
            ("tv stand", (5.0, 0.5, z), (6.2, 0.9, z + 0.5)),
            ("tv", (5.2, 0.6, z + 0.5), (6.0, 0.8, z + 1.1))]


@pytest.fixture(scope="session")
def two_storeys():
    """Two storeys 3 m apart (slab tops at 0 and 3; the upper slab roofs the lower storey) under
    a flat roof."""
    return box_house(storey(0.0, 2.9) + storey(3.0, 5.6) + [("ceiling", (0, 0, 5.6), (8, 6, 5.7))])
