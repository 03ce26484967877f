"""The scene vocabulary: room types, colours and object categories of procedural houses.

Each :class:`Category` fixes how an object of that kind is sized (metres), coloured, mounted
(on the floor against a wall, free-standing, on a wall, or standing on a support), which states
it can take, and how likely it is to occur in each room type (room-object co-occurrence priors,
shaped after the counts one sees in HM3D-like homes). The geometry of each category (which boxes
compose it) lives in :mod:`acejax.world.furniture`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

ROOM_TYPES: tuple[str, ...] = (
    "living room",
    "kitchen",
    "bedroom",
    "bathroom",
    "hallway",
    "dining room",
    "office",
    "closet",
)

# Named colours; an object's colour name is the one a person would use for its dominant part.
COLORS: dict[str, tuple[int, int, int]] = {
    "white": (236, 236, 232),
    "black": (34, 34, 36),
    "gray": (128, 128, 130),
    "light gray": (196, 196, 198),
    "dark gray": (72, 72, 76),
    "silver": (190, 192, 196),
    "beige": (214, 196, 160),
    "cream": (240, 228, 200),
    "brown": (120, 78, 44),
    "dark brown": (74, 48, 30),
    "light wood": (196, 154, 104),
    "red": (178, 40, 36),
    "orange": (222, 122, 40),
    "yellow": (230, 196, 54),
    "green": (64, 140, 70),
    "dark green": (34, 88, 44),
    "olive": (120, 120, 50),
    "blue": (52, 92, 170),
    "navy": (30, 40, 90),
    "light blue": (150, 190, 222),
    "teal": (40, 128, 128),
    "purple": (110, 60, 140),
    "pink": (222, 140, 170),
}

# Surface colours of the structure (not objects).
FLOOR_COLORS: dict[str, tuple[str, ...]] = {
    "living room": ("light wood", "brown", "beige"),
    "kitchen": ("gray", "white", "beige"),
    "bedroom": ("light wood", "beige", "brown"),
    "bathroom": ("white", "light blue", "gray"),
    "hallway": ("light wood", "gray", "brown"),
    "dining room": ("light wood", "brown"),
    "office": ("gray", "light wood", "beige"),
    "closet": ("beige", "gray"),
}
WALL_COLORS: tuple[str, ...] = ("white", "cream", "beige", "light blue", "light gray")

# How an object is mounted.
FLOOR_WALL = "wall"  # on the floor, back against a wall
FLOOR_FREE = "free"  # on the floor, free-standing (tables, rugs)
WALL_MOUNT = "mount"  # hung on a wall (pictures, mirrors, windows)
ON_SUPPORT = "on"  # stands on a support's surface (small objects)
PLACEMENTS = (FLOOR_WALL, FLOOR_FREE, WALL_MOUNT, ON_SUPPORT)


@dataclass(frozen=True)
class Category:
    """One object category.

    size:     ((w_min, w_max), (d_min, d_max), (h_min, h_max)) in metres; w along the wall it
              backs on (or its longer side), d front-to-back, h height.
    colors:   colour names it comes in (keys of COLORS).
    rooms:    co-occurrence prior: room type -> probability that a room of that type holds one.
    placement: one of PLACEMENTS.
    states:   the states it can take ("" when it has none); the first is the most common.
    support:  small objects can stand on it.
    supports: for ON_SUPPORT categories, the categories it may stand on.
    walkable: flat on the floor (a rug): does not block navigation.
    count:    (min, max) number per room when it occurs.
    mount_z:  for WALL_MOUNT, (min, max) height of the object's bottom edge above the floor.
    """

    name: str
    size: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]
    colors: tuple[str, ...]
    rooms: dict[str, float] = field(default_factory=dict)
    placement: str = FLOOR_WALL
    states: tuple[str, ...] = ()
    support: bool = False
    supports: tuple[str, ...] = ()
    walkable: bool = False
    count: tuple[int, int] = (1, 1)
    mount_z: tuple[float, float] = (0.0, 0.0)

    @property
    def is_small(self) -> bool:
        return self.placement == ON_SUPPORT


WOODS = ("light wood", "brown", "dark brown", "white", "black")
FABRICS = ("gray", "beige", "blue", "navy", "green", "brown", "red", "dark gray", "cream")
APPLIANCE = ("white", "silver", "black")

_CATEGORY_LIST: tuple[Category, ...] = (
    # --- large furniture on the floor -------------------------------------------------------
    Category("bed", ((1.4, 1.8), (1.95, 2.1), (0.5, 0.6)), ("white", "gray", "beige", "blue", "cream"),
             {"bedroom": 1.0}, support=True),
    Category("nightstand", ((0.42, 0.55), (0.36, 0.44), (0.5, 0.6)), WOODS,
             {"bedroom": 0.85}, support=True, count=(1, 2)),
    Category("wardrobe", ((0.9, 1.6), (0.55, 0.62), (1.9, 2.2)), WOODS,
             {"bedroom": 0.7, "closet": 0.4, "hallway": 0.15}),
    Category("dresser", ((0.8, 1.4), (0.45, 0.52), (0.75, 0.95)), WOODS,
             {"bedroom": 0.55, "closet": 0.2}, support=True),
    Category("sofa", ((1.6, 2.4), (0.85, 0.98), (0.8, 0.92)), FABRICS,
             {"living room": 1.0, "office": 0.1}, support=True),
    Category("armchair", ((0.72, 0.9), (0.75, 0.9), (0.8, 0.98)), FABRICS,
             {"living room": 0.6, "bedroom": 0.15, "office": 0.15}, count=(1, 2)),
    Category("coffee table", ((0.9, 1.3), (0.5, 0.7), (0.4, 0.48)), WOODS + ("silver",),
             {"living room": 0.85}, placement=FLOOR_FREE, support=True),
    Category("tv stand", ((1.2, 1.8), (0.4, 0.48), (0.45, 0.6)), WOODS,
             {"living room": 0.8, "bedroom": 0.15}, support=True),
    Category("dining table", ((1.2, 1.8), (0.8, 1.0), (0.74, 0.78)), WOODS,
             {"dining room": 1.0, "kitchen": 0.25}, placement=FLOOR_FREE, support=True),
    Category("chair", ((0.42, 0.5), (0.44, 0.52), (0.85, 1.0)), WOODS + ("red", "gray"),
             {"kitchen": 0.1, "bedroom": 0.1}),
    Category("desk", ((1.0, 1.6), (0.55, 0.7), (0.72, 0.76)), WOODS,
             {"office": 1.0, "bedroom": 0.25}, support=True),
    Category("office chair", ((0.56, 0.64), (0.56, 0.64), (0.92, 1.1)), ("black", "gray", "blue", "red")),
    Category("bookshelf", ((0.7, 1.2), (0.3, 0.36), (1.6, 2.0)), WOODS,
             {"office": 0.8, "living room": 0.4, "bedroom": 0.2}, support=True),
    Category("cabinet", ((0.6, 1.2), (0.4, 0.5), (0.8, 1.0)), WOODS,
             {"living room": 0.3, "dining room": 0.5, "hallway": 0.3, "office": 0.3, "bathroom": 0.2},
             support=True),
    Category("counter", ((0.8, 2.4), (0.6, 0.62), (0.9, 0.92)), ("white", "gray", "light wood", "dark gray"),
             {"kitchen": 1.0}, support=True),
    Category("refrigerator", ((0.6, 0.85), (0.66, 0.74), (1.7, 1.9)), APPLIANCE, {"kitchen": 1.0}),
    Category("stove", ((0.6, 0.76), (0.6, 0.62), (0.9, 0.92)), APPLIANCE, {"kitchen": 1.0}, support=True),
    Category("sink", ((0.6, 0.9), (0.5, 0.6), (0.85, 0.9)), ("white", "gray", "light wood"),
             {"kitchen": 0.9, "bathroom": 1.0}, support=True),
    Category("dishwasher", ((0.6, 0.6), (0.6, 0.6), (0.85, 0.88)), APPLIANCE, {"kitchen": 0.4}),
    Category("washing machine", ((0.6, 0.6), (0.6, 0.62), (0.85, 0.88)), ("white", "silver"),
             {"bathroom": 0.3, "closet": 0.3, "kitchen": 0.15}, support=True),
    Category("toilet", ((0.38, 0.45), (0.66, 0.74), (0.75, 0.8)), ("white",), {"bathroom": 1.0},
             states=("down", "up")),
    Category("bathtub", ((1.5, 1.7), (0.7, 0.8), (0.5, 0.58)), ("white", "cream"), {"bathroom": 0.55}),
    Category("shower", ((0.8, 1.0), (0.8, 1.0), (2.0, 2.1)), ("white", "gray"), {"bathroom": 0.5}),
    Category("shelf", ((0.6, 1.0), (0.3, 0.38), (0.8, 1.2)), WOODS + ("silver",),
             {"closet": 0.8, "kitchen": 0.2, "bathroom": 0.3, "hallway": 0.2, "office": 0.2},
             support=True),
    Category("shoe rack", ((0.6, 1.0), (0.28, 0.34), (0.4, 0.6)), WOODS, {"hallway": 0.5, "closet": 0.3},
             support=True),
    Category("coat rack", ((0.4, 0.5), (0.4, 0.5), (1.65, 1.8)), ("black", "brown", "silver"),
             {"hallway": 0.4, "closet": 0.15}),
    Category("bench", ((1.0, 1.4), (0.35, 0.45), (0.44, 0.48)), WOODS,
             {"hallway": 0.3, "dining room": 0.15, "bedroom": 0.15}),
    Category("trash can", ((0.26, 0.34), (0.26, 0.34), (0.4, 0.6)), ("silver", "black", "white", "gray"),
             {"kitchen": 0.7, "office": 0.4, "bathroom": 0.5}),
    Category("floor lamp", ((0.3, 0.36), (0.3, 0.36), (1.5, 1.8)), ("black", "white", "silver", "brown"),
             {"living room": 0.5, "bedroom": 0.2, "office": 0.3}, states=("off", "on")),
    Category("potted plant", ((0.35, 0.5), (0.35, 0.5), (0.8, 1.4)), ("green", "dark green"),
             {"living room": 0.5, "hallway": 0.3, "office": 0.3, "dining room": 0.3}),
    Category("rug", ((1.4, 2.4), (1.0, 1.7), (0.01, 0.01)), ("red", "beige", "blue", "gray", "green", "purple"),
             {"living room": 0.6, "bedroom": 0.4, "dining room": 0.3, "hallway": 0.3},
             placement=FLOOR_FREE, walkable=True),
    Category("radiator", ((0.6, 1.2), (0.1, 0.12), (0.5, 0.6)), ("white", "silver"),
             {"living room": 0.25, "bedroom": 0.25, "bathroom": 0.25, "office": 0.25}),
    Category("piano", ((1.4, 1.5), (0.58, 0.62), (1.15, 1.25)), ("black", "dark brown"), {"living room": 0.1}),
    Category("ottoman", ((0.5, 0.7), (0.5, 0.7), (0.4, 0.45)), FABRICS, {"living room": 0.2},
             placement=FLOOR_FREE),
    Category("fireplace", ((1.2, 1.6), (0.4, 0.45), (1.0, 1.2)), ("white", "gray", "red"),
             {"living room": 0.15}),
    Category("stool", ((0.34, 0.38), (0.34, 0.38), (0.62, 0.68)), WOODS + ("silver",),
             {"kitchen": 0.35, "office": 0.05}, count=(1, 2)),
    Category("laundry basket", ((0.42, 0.5), (0.32, 0.38), (0.45, 0.55)), ("white", "beige", "blue"),
             {"closet": 0.3, "bathroom": 0.25, "bedroom": 0.05}),
    # --- on walls -----------------------------------------------------------------------------
    Category("window", ((0.8, 1.6), (0.04, 0.04), (1.0, 1.3)), ("white", "black", "light wood"),
             {"living room": 0.95, "kitchen": 0.8, "bedroom": 0.9, "bathroom": 0.5, "dining room": 0.9,
              "office": 0.9, "hallway": 0.2}, placement=WALL_MOUNT, mount_z=(0.85, 1.0), count=(1, 2)),
    Category("curtain", ((1.2, 2.2), (0.12, 0.12), (1.3, 1.8)), ("white", "beige", "blue", "red", "gray", "green"),
             {}, placement=WALL_MOUNT, states=("open", "closed")),
    Category("picture", ((0.4, 1.0), (0.03, 0.03), (0.3, 0.8)), ("blue", "red", "green", "yellow", "orange", "purple", "teal"),
             {"living room": 0.8, "bedroom": 0.6, "hallway": 0.5, "dining room": 0.6, "office": 0.4},
             placement=WALL_MOUNT, mount_z=(1.15, 1.45), count=(1, 2)),
    Category("mirror", ((0.5, 0.8), (0.03, 0.03), (0.6, 1.0)), ("silver",),
             {"bathroom": 0.9, "bedroom": 0.3, "hallway": 0.3}, placement=WALL_MOUNT, mount_z=(1.0, 1.2)),
    Category("clock", ((0.28, 0.36), (0.05, 0.05), (0.28, 0.36)), ("white", "black", "brown", "silver"),
             {"kitchen": 0.3, "living room": 0.25, "office": 0.3, "dining room": 0.2},
             placement=WALL_MOUNT, mount_z=(1.6, 1.9)),
    Category("towel", ((0.35, 0.5), (0.05, 0.05), (0.5, 0.7)), ("white", "blue", "green", "pink", "beige"),
             {"bathroom": 0.95, "kitchen": 0.2}, placement=WALL_MOUNT, mount_z=(0.8, 1.0)),
    # --- small objects on supports -------------------------------------------------------------
    Category("tv", ((0.9, 1.4), (0.08, 0.1), (0.55, 0.85)), ("black",), {"living room": 1.0, "bedroom": 1.0},
             placement=ON_SUPPORT, states=("off", "on"), supports=("tv stand", "dresser")),
    Category("pillow", ((0.45, 0.6), (0.3, 0.38), (0.12, 0.16)), FABRICS + ("white",),
             {"bedroom": 1.0, "living room": 1.0}, placement=ON_SUPPORT, supports=("bed", "sofa")),
    Category("cup", ((0.08, 0.09), (0.08, 0.09), (0.09, 0.11)), ("white", "blue", "red", "black"),
             {"kitchen": 0.7, "living room": 0.3, "dining room": 0.5, "office": 0.3},
             placement=ON_SUPPORT, supports=("counter", "dining table", "coffee table", "desk", "shelf")),
    Category("mug", ((0.1, 0.11), (0.08, 0.09), (0.1, 0.11)), ("white", "blue", "red", "yellow", "green"),
             {"kitchen": 0.6, "office": 0.4, "living room": 0.2},
             placement=ON_SUPPORT, supports=("counter", "desk", "coffee table", "dining table")),
    Category("bowl", ((0.16, 0.22), (0.16, 0.22), (0.06, 0.09)), ("white", "blue", "green", "brown"),
             {"kitchen": 0.7, "dining room": 0.6}, placement=ON_SUPPORT,
             supports=("counter", "dining table", "shelf")),
    Category("plate", ((0.24, 0.27), (0.24, 0.27), (0.02, 0.03)), ("white", "blue", "cream"),
             {"kitchen": 0.5, "dining room": 0.7}, placement=ON_SUPPORT, supports=("dining table", "counter")),
    Category("bottle", ((0.07, 0.09), (0.07, 0.09), (0.25, 0.32)), ("green", "blue", "white", "orange"),
             {"kitchen": 0.6, "dining room": 0.4, "living room": 0.1}, placement=ON_SUPPORT,
             supports=("counter", "dining table", "shelf")),
    Category("book", ((0.15, 0.22), (0.2, 0.28), (0.03, 0.06)), ("red", "blue", "green", "yellow", "black", "white", "orange"),
             {"office": 0.9, "living room": 0.6, "bedroom": 0.6}, placement=ON_SUPPORT,
             supports=("bookshelf", "desk", "nightstand", "coffee table", "shelf"), count=(1, 4)),
    Category("remote", ((0.05, 0.06), (0.17, 0.2), (0.02, 0.03)), ("black", "gray", "silver"),
             {"living room": 0.7, "bedroom": 0.2}, placement=ON_SUPPORT,
             supports=("coffee table", "tv stand", "nightstand", "sofa")),
    Category("laptop", ((0.32, 0.36), (0.22, 0.25), (0.02, 0.025)), ("silver", "black", "gray"),
             {"office": 0.5, "bedroom": 0.2, "living room": 0.15, "dining room": 0.1},
             placement=ON_SUPPORT, states=("open", "closed"),
             supports=("desk", "coffee table", "dining table", "bed")),
    Category("monitor", ((0.5, 0.6), (0.18, 0.2), (0.4, 0.46)), ("black",), {"office": 0.8},
             placement=ON_SUPPORT, supports=("desk",)),
    Category("keyboard", ((0.42, 0.46), (0.13, 0.15), (0.025, 0.03)), ("black", "white"), {"office": 0.7},
             placement=ON_SUPPORT, supports=("desk",)),
    Category("microwave", ((0.45, 0.52), (0.35, 0.4), (0.27, 0.31)), APPLIANCE, {"kitchen": 0.7},
             placement=ON_SUPPORT, supports=("counter",)),
    Category("toaster", ((0.26, 0.3), (0.16, 0.19), (0.18, 0.21)), APPLIANCE + ("red",), {"kitchen": 0.4},
             placement=ON_SUPPORT, supports=("counter",)),
    Category("kettle", ((0.18, 0.22), (0.15, 0.18), (0.22, 0.27)), APPLIANCE + ("red",), {"kitchen": 0.5},
             placement=ON_SUPPORT, supports=("counter", "stove")),
    Category("coffee machine", ((0.22, 0.28), (0.28, 0.34), (0.32, 0.38)), ("black", "silver", "red"),
             {"kitchen": 0.4}, placement=ON_SUPPORT, supports=("counter",)),
    Category("pot", ((0.24, 0.3), (0.24, 0.3), (0.14, 0.18)), ("silver", "black", "red"), {"kitchen": 0.5},
             placement=ON_SUPPORT, supports=("stove", "counter")),
    Category("vase", ((0.1, 0.14), (0.1, 0.14), (0.22, 0.36)), ("white", "blue", "green", "red", "yellow"),
             {"living room": 0.4, "dining room": 0.5, "hallway": 0.2, "bedroom": 0.15},
             placement=ON_SUPPORT,
             supports=("dining table", "coffee table", "cabinet", "dresser", "shelf", "tv stand")),
    Category("plant", ((0.14, 0.24), (0.14, 0.24), (0.22, 0.4)), ("green", "dark green"),
             {"living room": 0.3, "kitchen": 0.25, "office": 0.3, "bathroom": 0.2, "bedroom": 0.15},
             placement=ON_SUPPORT, supports=("counter", "desk", "shelf", "cabinet", "dresser", "nightstand")),
    Category("lamp", ((0.22, 0.3), (0.22, 0.3), (0.4, 0.55)), ("white", "beige", "black", "blue"),
             {"bedroom": 0.8, "living room": 0.4, "office": 0.5}, placement=ON_SUPPORT, states=("off", "on"),
             supports=("nightstand", "desk", "dresser", "cabinet")),
    Category("candle", ((0.06, 0.08), (0.06, 0.08), (0.1, 0.16)), ("white", "red", "cream"),
             {"dining room": 0.3, "living room": 0.2, "bathroom": 0.15}, placement=ON_SUPPORT,
             supports=("dining table", "coffee table", "cabinet", "shelf")),
    Category("box", ((0.2, 0.4), (0.16, 0.3), (0.1, 0.25)), ("brown", "white", "beige"),
             {"closet": 0.8, "office": 0.2, "hallway": 0.1}, placement=ON_SUPPORT,
             supports=("shelf", "bookshelf", "cabinet"), count=(1, 3)),
    Category("basket", ((0.28, 0.36), (0.22, 0.3), (0.16, 0.24)), ("brown", "beige", "white"),
             {"bathroom": 0.3, "closet": 0.4, "living room": 0.1}, placement=ON_SUPPORT,
             supports=("shelf", "cabinet", "washing machine")),
    Category("soap", ((0.06, 0.08), (0.06, 0.08), (0.15, 0.19)), ("white", "green", "pink", "blue"),
             {"bathroom": 0.8, "kitchen": 0.5}, placement=ON_SUPPORT, supports=("sink",)),
    Category("toilet paper", ((0.1, 0.12), (0.1, 0.12), (0.1, 0.11)), ("white",), {"bathroom": 0.6},
             placement=ON_SUPPORT, supports=("shelf", "cabinet", "washing machine")),
    Category("shoes", ((0.22, 0.3), (0.26, 0.32), (0.1, 0.12)), ("black", "white", "brown", "blue", "red"),
             {"hallway": 1.0, "closet": 0.8}, placement=ON_SUPPORT, supports=("shoe rack",)),
    Category("stuffed animal", ((0.18, 0.26), (0.14, 0.2), (0.22, 0.3)), ("brown", "pink", "white", "blue"),
             {"bedroom": 0.25}, placement=ON_SUPPORT, supports=("bed", "shelf", "dresser")),
)

CATEGORIES: dict[str, Category] = {c.name: c for c in _CATEGORY_LIST}
CATEGORY_NAMES: tuple[str, ...] = tuple(CATEGORIES)
SUPPORT_CATEGORIES: tuple[str, ...] = tuple(c.name for c in _CATEGORY_LIST if c.support)
SMALL_CATEGORIES: tuple[str, ...] = tuple(c.name for c in _CATEGORY_LIST if c.is_small)
LARGE_CATEGORIES: tuple[str, ...] = tuple(
    c.name for c in _CATEGORY_LIST if c.placement in (FLOOR_WALL, FLOOR_FREE))
WALKABLE_CATEGORIES: tuple[str, ...] = ("floor",) + tuple(c.name for c in _CATEGORY_LIST if c.walkable)


def _validate() -> None:
    for c in _CATEGORY_LIST:
        assert c.placement in PLACEMENTS, c.name
        assert all(col in COLORS for col in c.colors), c.name
        assert all(r in ROOM_TYPES for r in c.rooms), c.name
        assert all(s in CATEGORIES and CATEGORIES[s].support for s in c.supports), c.name
        assert (c.placement == ON_SUPPORT) == bool(c.supports), c.name
        for lo, hi in c.size:
            assert 0 < lo <= hi, c.name


_validate()
