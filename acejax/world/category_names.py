"""Category names of real scans (HM3D semantic annotations, benchmark goal names) in the
package's vocabulary (:data:`acejax.world.vocab.CATEGORY_NAMES`).

Annotators name the same kind of object many ways ("couch", "sofa"; "kitchen cabinet",
"cabinet"; "nightstand", "night stand", "nighstand"); the detector stand-in and the simulated
VLM know the vocabulary's names, so a scan's names are mapped onto it where one clearly means
the other, and kept otherwise. The same mapping is applied to a scan's ``.semantic.txt`` and
to the goal categories of episode files, so both name an instance alike.

:func:`canonical_category` resolves a raw name in this order:

1. Spelling: lower case, ``_`` as a space, runs of spaces as one, quotes stripped.
2. HM3D annotator notes are dropped: a trailing ``/otherroom``, ``/outside`` or ``/w …``
   ("chair /otherroom", "shelf /w clutter") and a leading ``unknown/ probably``
   ("unknown/ probably sofa").
3. A vocabulary or structure name is itself.
4. :data:`ALIASES`: synonyms and frequent misspellings of one kind of object.
5. A plural whose singular resolves by 3-4 ("pillows", "boxes").
6. A room, size, shape or material word in front of a name that resolves by 3-5
   (:data:`MODIFIERS`: "bathroom mirror", "kitchen sink", "small table lamp").
7. Anything else is not in the vocabulary and is kept as spelt by 1-2; :func:`is_known`
   tells such names apart, and callers list them once per file with their counts.

Sources. :data:`ALIASES` was built by reading, for each vocabulary category, the raw names
that two public HM3D / Matterport tables put in the same class, keeping those a person would
call by the vocabulary's name and leaving out those that only share a coarse class:

- ``facebookresearch/habitat-sim``, ``data/hm3d_semantics/hm3dsem_category_mappings.tsv``:
  each HM3DSem raw category with its cleaned name and its mpcat40 class (the source of the
  misspellings, of "bureau" -> chest of drawers, "mattress" -> bed, "pouffe" -> seating, …);
- ``niessner/Matterport``, ``metadata/mpcat40.tsv``: the 40 Matterport3D classes those
  mpcat40 labels refer to (e.g. ``chest_of_drawers``, ``tv_monitor``, ``cushion``).

The table is ours (no file is copied): a coarse mpcat40 class is never used as a name by
itself ("ceiling lamp" and "chandelier" share "lighting" with "table lamp", but the
vocabulary's lamp stands on a support, so they stay unknown; "side table" is not a dining
table). Structure (floor, wall, ceiling, door) and walkable surfaces get the names the
navigable grid and view points treat specially.
"""

from __future__ import annotations

import re
from collections import Counter
from typing import Iterable

from acejax.world.vocab import CATEGORY_NAMES, ROOM_TYPES, WALKABLE_CATEGORIES

STRUCTURE = ("floor", "wall", "ceiling", "door")

# raw name (after steps 1-2) -> vocabulary name; grouped by the vocabulary name
_SYNONYMS: dict[str, tuple[str, ...]] = {
    "bed": ("bunk bed", "bedframe", "bed frame", "mattress", "bed base"),
    "nightstand": ("bedside table", "bedside cabinet", "night stand", "night table",
                   "nighstand", "nightsand", "nigtstand", "beside table"),
    "wardrobe": ("closet", "armoire", "wadrobe", "wardeobe", "warderobe", "wardobe"),
    "dresser": ("chest of drawers", "chest of drawer", "chest drawers", "chest of drawres",
                "chest of dreawers", "bureau", "dreser"),
    "sofa": ("couch", "l-shaped sofa", "sofa set", "circular sofa", "chaise longue",
             "loveseat", "love seat", "sectional sofa"),
    "armchair": ("arm chair", "aemchair", "armchir", "sofa chair", "easy chair", "recliner",
                 "lounge chair", "soft chair"),
    "coffee table": ("coffe table", "coffy table", "coffiee table"),
    "tv stand": ("tv cabinet", "tv table", "tv console", "media console",
                 "entertainment center"),
    "dining table": ("dinner table", "kitchen table", "dining room table"),
    "chair": ("dining chair", "dinner chair", "kitchen chair", "cair", "chiar",
              "folding chair", "folded chair", "table chair"),
    "office chair": ("affice chair", "computer chair", "desk chair", "swivel chair"),
    "desk": ("computer desk", "writing desk", "office table", "office desk"),
    "bookshelf": ("bookcase", "book shelf", "book rack", "book cabinet"),
    "cabinet": ("cupboard", "kitchen cabinet", "lower cabinet", "upper cabinet",
                "wall cabinet", "storage cabinet", "file cabinet", "filing cabinet",
                "sink cabinet", "cabidet", "cabient", "cabiinet", "cebinet"),
    "counter": ("countertop", "kitchen counter", "kitchen countertop", "kitchen island",
                "island", "kitchen top", "worktop", "washbasin counter"),
    "refrigerator": ("fridge", "refridgerator", "refrigearator", "mini fridge"),
    "stove": ("oven", "cooker", "coocker", "stovetop", "induction hob", "hob",
              "oven and stove", "stove and oven"),
    "sink": ("basin", "washbasin", "wash basin", "vessel sink"),
    "dishwasher": ("dish washer", "dishawasher", "dishwasher machine"),
    "washing machine": ("washer", "laundry machine", "washer dryer", "washer-dryer",
                        "washing machine and dryer"),
    "toilet": ("toilet seat", "toilet bowl", "tailet", "toiled", "toilete", "toliet",
               "tolilet"),
    "bathtub": ("bath tub", "tub", "bath", "bathtube", "bath tube", "bat tube", "shower tub"),
    "shower": ("shower stall", "shower cabin", "shower cabine", "shower cockpit"),
    "shelf": ("shelving", "shelves", "shelve", "shalf", "shlef", "wall shelf"),
    "shoe rack": ("shoes rack", "shoe shelf", "rack with shoes"),
    "coat rack": ("coat stand", "hat stand"),
    "trash can": ("garbage can", "trash bin", "trashcan", "trash", "bin", "dustbin",
                  "dust bin", "waste bin", "wastebasket", "recycle bin", "trascan"),
    "floor lamp": ("standing lamp", "foor lamp"),
    "potted plant": ("flower pot", "flowerpot", "houseplant", "house plant"),
    "rug": ("carpet", "cerpet", "floor mat", "floormat", "bath mat", "bathmat", "doormat",
            "door mat", "mat", "shower mat", "fur carpet"),
    "radiator": ("radfiator",),
    "piano": ("grand piano", "upright piano"),
    "ottoman": ("pouffe", "pouf", "poufe", "footstool", "footrest", "foot rest"),
    "fireplace": ("wood burner", "mantel", "mantle"),
    "stool": ("bar stool", "step stool", "stoo"),
    "laundry basket": ("lundry basket", "clothes hamper", "hamper"),
    "window": ("window frame", "window pane", "window sill", "windowsill", "skylight",
               "windo", "windor", "winndow"),
    "curtain": ("drape", "window curtain", "shower curtain", "bath curtain", "courtain",
                "curatin"),
    "picture": ("painting", "poster", "framed picture", "picture frame", "photo",
                "framed photo", "photograph", "art", "artwork", "art work", "image",
                "portrait", "wall painting", "paiting", "paintng", "paintning", "painiting",
                "peinting", "psinting", "pictrure", "picure"),
    "mirror": ("miror", "framed mirror", "wall mirror"),
    "clock": ("wall clock", "alarm clock", "grandfather clock"),
    "towel": ("hand towel", "towell"),
    "tv": ("television", "tv screen", "plasma tv", "led tv", "ledtv", "flat screen tv",
           "wall tv", "tv led"),
    "pillow": ("cushion", "throw pillow", "cushiom", "piillow", "pilllow"),
    "mug": ("coffee mug", "thermal mug"),
    "bottle": ("water bottle", "wine bottle", "bootles", "bottlels"),
    "book": ("cookbook", "cook book"),
    "remote": ("remote control", "remote controller", "tv remote", "tv remote control"),
    "monitor": ("computer monitor", "computer screen"),
    "keyboard": ("computer keyboard",),
    "microwave": ("microwave oven", "microvawe", "microweave", "miocrowave", "mircowave"),
    "toaster": ("toester", "toster"),
    "coffee machine": ("coffee maker", "coffe machine", "coffie machine", "coffiee machine",
                       "cooffe machine", "espresso machine"),
    "vase": ("flower vase",),
    "plant": ("flower", "decorative plant", "ornamental plant"),
    "lamp": ("table lamp", "desk lamp", "bedside lamp", "bed lamp", "night lamp", "lmap"),
    "candle": ("candel",),
    "box": ("cardboard box", "carboard box", "cardboardbox", "storage box"),
    "basket": ("bascet",),
    "soap": ("bar soap", "hand soap", "liquid soap"),
    "toilet paper": ("toilet paper roll", "rolls of toilet paper", "toiled paper"),
    "shoes": ("shoe", "pair of shoes"),
    "stuffed animal": ("teddy bear", "plush toy", "cuddly toy", "stuffed toy",
                       "stuffed duck"),
    "floor": ("flooring", "floor tile", "tiled floor", "floer", "florr"),
    "wall": ("wall panel", "tiled wall", "wal", "walll"),
    "ceiling": ("ceiling tile", "ceiling panel", "ceiiling", "ceiilng", "ceiliing",
                "ceilling", "celing", "cieling"),
    "door": ("door frame", "doorframe", "sliding door", "dorr"),
}
ALIASES: dict[str, str] = {raw: name for name, raws in _SYNONYMS.items() for raw in raws}

# Words that say where an object is or what it looks like, not what it is: stripped from the
# front of a name when the rest resolves ("bathroom cabinet" -> cabinet). "wall" and
# "ceiling" are not among them: a wall lamp or a ceiling fan is another kind of object.
MODIFIERS: tuple[str, ...] = tuple(sorted(set(ROOM_TYPES) | {
    "bath", "toilet", "kitchen", "bedroom", "bathroom", "living room", "dining room",
    "small", "big", "large", "tall", "low", "round", "square", "rectangular", "wooden",
    "wood", "metal", "glass", "plastic", "white", "black", "double", "single", "lower",
    "upper", "decorative", "antique", "old", "modern", "electric"}, key=lambda w: -len(w)))

_KNOWN = frozenset(CATEGORY_NAMES) | frozenset(STRUCTURE)


def _validate() -> None:
    """The table maps names outside the vocabulary onto it, each raw name once."""
    raws = [r for rs in _SYNONYMS.values() for r in rs]
    assert len(raws) == len(set(raws)), "a raw name listed twice"
    for raw, name in ALIASES.items():
        assert name in _KNOWN and raw not in _KNOWN, (raw, name)


_validate()

_NOTE = re.compile(r"\s*/\s*(?:otherroom|otheroom|outside|w\b.*)$")
_PROBABLY = re.compile(r"^unknown\s*/+\s*(?:probably|proably|probaby)\s+")


# What HM3D's annotators wrote where they did not name an object: no name at all.
PLACEHOLDERS = frozenset({"unknown", "unlabeled", "unlabelled", "no label", "object"})


def _spelling(raw) -> str:
    """Steps 1-2 of the module docstring."""
    name = " ".join(str(raw).strip().strip('"').lower().replace("_", " ").split())
    name = _PROBABLY.sub("", name)
    return _NOTE.sub("", name).strip()


def _resolve(name: str) -> str | None:
    """Steps 3-5: the vocabulary name ``name`` stands for, or None."""
    if name in _KNOWN:
        return name
    if name in ALIASES:
        return ALIASES[name]
    for cut in ("es", "s"):
        if name.endswith(cut) and len(name) > len(cut) + 2:
            single = name[: -len(cut)]
            if single in _KNOWN:
                return single
            if single in ALIASES:
                return ALIASES[single]
    return None


def canonical_category(raw: str) -> str:
    """The vocabulary's name for a scan's or an episode file's category name (see the module
    docstring); a name the vocabulary lacks comes back spelt as steps 1-2 leave it, and an
    annotator's placeholder (:data:`PLACEHOLDERS`, e.g. HM3D's "unknown") as "" (no name).
    Idempotent: ``canonical_category(canonical_category(x)) == canonical_category(x)``."""
    name = _spelling(raw)
    if name in PLACEHOLDERS:
        return ""
    found = _resolve(name)
    if found is not None:
        return found
    rest = name
    while True:  # step 6, possibly several words ("small wooden chair")
        word = next((w for w in MODIFIERS if rest.startswith(w + " ")), None)
        if word is None:
            return name
        rest = rest[len(word) + 1:]
        found = _resolve(rest)
        if found is not None:
            return found


def is_known(category: str) -> bool:
    """Whether a name resolves to a vocabulary or structure name."""
    return canonical_category(category) in _KNOWN


def unknown_names(categories: Iterable[str]) -> Counter:
    """Count of each name (as :func:`canonical_category` spells it) that is not in the
    vocabulary; empty names (no annotation) are not counted."""
    out: Counter = Counter()
    for c in categories:
        name = canonical_category(c) if c else ""
        if name and name not in _KNOWN:
            out[name] += 1
    return out


def describe_unknown(counts: Counter) -> str:
    """``"shower dial ×3, foo ×1"``: most frequent first, then by name."""
    return ", ".join(f"{n} ×{k}" for n, k in sorted(counts.items(), key=lambda x: (-x[1], x[0])))


def is_walkable(category: str) -> bool:
    """Surfaces one walks on (never obstacles): floors and rugs."""
    return canonical_category(category) in WALKABLE_CATEGORIES
