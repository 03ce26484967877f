"""Category names of real scans (HM3D semantic annotations, benchmark goal names) in the
package's vocabulary (:data:`acejax.world.vocab.CATEGORY_NAMES`).

Annotators name the same kind of object many ways ("couch", "sofa"; "kitchen cabinet",
"cabinet"); the detector stand-in and the simulated VLM know the vocabulary's names, so a scan's
names are mapped onto it where one clearly means the other, and kept (lower-cased) otherwise.
Structure (floor, wall, ceiling, door) and walkable surfaces get the names the navigable grid
and view points treat specially.
"""

from __future__ import annotations

from acejax.world.vocab import CATEGORY_NAMES, WALKABLE_CATEGORIES

# raw name -> vocabulary name (only where the two mean the same kind of object)
ALIASES: dict[str, str] = {
    "couch": "sofa", "sofa chair": "armchair", "television": "tv", "tv screen": "tv",
    "fridge": "refrigerator", "painting": "picture", "poster": "picture",
    "framed picture": "picture", "photo": "picture", "bedside table": "nightstand",
    "night stand": "nightstand", "bookcase": "bookshelf", "book shelf": "bookshelf",
    "closet": "wardrobe", "kitchen cabinet": "cabinet", "cupboard": "cabinet",
    "chest of drawers": "dresser", "washer": "washing machine", "oven": "stove",
    "kitchen counter": "counter", "countertop": "counter", "bathroom counter": "counter",
    "garbage can": "trash can", "trash bin": "trash can", "bin": "trash can",
    "plant": "potted plant", "flower pot": "potted plant", "bath tub": "bathtub",
    "tub": "bathtub", "toilet seat": "toilet", "shower stall": "shower",
    "table lamp": "lamp", "desk lamp": "lamp", "standing lamp": "floor lamp",
    "carpet": "rug", "floor mat": "rug", "bath mat": "rug", "doormat": "rug", "mat": "rug",
    "window frame": "window", "curtains": "curtain", "drape": "curtain", "drapes": "curtain",
    "dining chair": "chair", "computer monitor": "monitor", "remote control": "remote",
    "dinner table": "dining table", "kitchen table": "dining table", "coffee maker":
    "coffee machine", "teddy bear": "stuffed animal", "pillows": "pillow", "cushion": "pillow",
    "towels": "towel", "books": "book", "flooring": "floor", "floor tile": "floor",
    "ceiling tile": "ceiling", "wall panel": "wall", "door frame": "door",
}
STRUCTURE = ("floor", "wall", "ceiling", "door")
_KNOWN = frozenset(CATEGORY_NAMES) | frozenset(STRUCTURE)


def canonical_category(raw: str) -> str:
    """The vocabulary's name for a scan's category name (lower-cased and stripped; names the
    vocabulary lacks are returned as they are, lower-cased)."""
    name = " ".join(str(raw).strip().lower().replace("_", " ").split())
    if name in _KNOWN:
        return name
    return ALIASES.get(name, name)


def is_walkable(category: str) -> bool:
    """Surfaces one walks on (never obstacles): floors and rugs."""
    return canonical_category(category) in WALKABLE_CATEGORIES
