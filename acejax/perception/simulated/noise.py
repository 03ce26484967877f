"""What the simulated perception can see: recognition curves, confusion tables, strength presets.

Shared by the simulated VLM (:mod:`acejax.perception.simulated`) and the detector stand-in
(:mod:`acejax.perception.detector`). Nothing here is tuned to reproduce a result table: every
number below is set from how images are seen, and the reasoning is written next to it.

Recognition curve
-----------------
The chance that a model names an object's category from an image rises with the object's
apparent size. We use a logistic in log pixel area,

    p(A) = p_max · σ((ln A − ln A50) / s),

with A the number of pixels the object covers in the image the model is shown. Why these
parameters:

- A50 (area of 50 % recognition). Vision encoders of current VLMs cut a 360² prompt image into
  14-px patches (CLIP/SigLIP ViT-L/14, Qwen2-VL's 14-px patches, merged 2x2 into 28-px
  tokens). An object covering about one patch (≈ 200 px) is on the edge of recognisability for
  a strong model; one that needs a merged token (28² ≈ 800 px) to carry its shape is on the
  edge for a small model. So A50 = 200 px (strong), 400 px (medium), 800 px (weak), at 360².
  The same scale is where detectors fail: COCO's "small" objects (< 32² px at ≈ 640 px, i.e.
  < 320 px at 360) are detected at about a third of the AP of large ones.
- s (log-area width). Psychophysics of object size and detector recall curves both go from
  near floor to near ceiling over about a 3x change in linear size, a 9x change in area:
  10 % → 90 % of the ceiling spans e^(4.39 s), so s = ln 9 / 4.39 ≈ 0.5.
- p_max (ceiling for a large, clear object): 0.97 / 0.93 / 0.85, the zero-shot accuracy
  range of strong, mid-size and small VLMs on everyday object categories.

Attributes and states need more pixels than categories: naming a colour needs several patches
of the object's own surface away from its edges and shading (≈ 3x the category's area; 4x for
the weak model, whose colour naming is coarser); a state (a door ajar, a lamp lit, a laptop
lid, a toilet seat) lives on a part about a quarter to a sixth of the object's extent, hence
6x / 8x / 10x the category area. One uniform draw u per (image, instance) decides all three,
u < p_cat(A), u < p_colour(A), u < p_state(A), so a model that reads an object's colour has
also recognised it.

Confusions
----------
A recognised object is given a confusable category (:data:`CONFUSABLE`: same silhouette,
same place in a room) with probability c(A) = c_max · (1 − σ((ln A − ln 4·A50) / s)): up to
c_max when small, vanishing once the object is several times the recognition size (its details
then separate cabinet from dresser). c_max = 0.25 / 0.35 / 0.5: at the weak end the choice
among two or three look-alikes is close to a coin flip. Colour names are confused with
neighbouring names (:data:`COLOR_NEIGHBOURS`: shading moves "beige" towards "cream", "navy"
towards "blue") with the same size law and c_max = 0.15 / 0.25 / 0.35.

Distance and viewing angle
--------------------------
Pixel count is most of what decides recognition, but not all: a surface seen at a grazing
angle shows a distorted silhouette and little of its face, and a far one loses texture and
shading contrast to the sensor, compression and resizing. The area entering the curves is the
effective area times :func:`detail_factor` = clip(facing / 0.5, 0.3, 1) · min(1, 5 m / d):
no loss from face-on down to 60° off the normal (mean |cos| 0.5), then in proportion, to at
most 0.3; and none within 5 m, then in proportion to distance. (Apparent area already falls
with distance and foreshortening; these terms are the loss of detail per pixel.)

Depth
-----
A VLM sees no depth buffer: it judges distances from perspective, with a scale error shared
by the whole image (monocular depth estimators' typical relative error of 10-25 %). Depths
the simulated VLM uses (open space for h, apparent sizes) are scaled by exp(ε) with
ε ~ N(0, σ_depth) drawn once per source view: σ_depth = 0.1 / 0.15 / 0.25.

Identity and relations
----------------------
The simulated VLM sees no instance identity across images: two percepts are taken for the
same object when they look alike (same category named, colours not contradicting, apparent
sizes within a factor 1.5 and, when both are seen resting on something, the same kind of
support) — so look-alike objects near each other are confused, as a real VLM confuses them.
An object is "on" another only when the image shows it resting on it (``rests_on`` of
:mod:`.pixels`: along its lower outline, within 0.25 m of depth, on half the outline).

Front door
----------
A door is taken for the house's front door from what surrounds it in the image: through an
open front door one sees the outside (pixels with no surface behind the doorway); entrance
fixtures (shoe rack, coat rack, shoes) suggest the entrance hall. The chance of calling a
recognised door the front door: 0.9 / 0.85 / 0.75 with the outside in view through it, 0.6 /
0.5 / 0.4 with entrance fixtures in view, else 0.05 / 0.08 / 0.12 (a model names an ordinary
door "the front door" now and then).

Scores and points
-----------------
Asked for a number in [0, 1], models answer in coarse steps with a spread of about a tenth
between near-identical inputs: scores get Gaussian noise σ = 0.05 / 0.08 / 0.12 and are
rounded to 0.05. Room-type judgements add Gumbel noise of scale τ = 0.25 / 0.4 / 0.6 to their
evidence logits. Pointing models miss an object's centre by a fraction of its size: a point
is jittered by σ = 0.15 / 0.25 / 0.35 of the object's radius (sqrt(area / π)), so small
objects' points drift off them, as the paper's §IV-A warns. Weak models claim an answer is
visible when it is not (they guess from priors) more often: when the asked-about object is
seen but its asked attribute is not, a preset claims sufficiency with probability
0.05 / 0.12 / 0.25 and answers with its prior guess.
"""

from __future__ import annotations

import hashlib
import math
import struct
from dataclasses import asdict, dataclass

import numpy as np

from acejax.world import vocab  # names only: categories and colours the tables may use

REFERENCE_PROMPT_AREA = 360 * 360  # presets' pixel areas are at the paper's prompt size


def sigmoid(x):
    return 1.0 / (1.0 + np.exp(-np.asarray(x, np.float64)))


def recognition_probability(area, a50: float, slope: float, p_max: float):
    """p(A) = p_max · σ((ln A − ln A50) / slope); 0 where A <= 0. Broadcasts over ``area``."""
    a = np.asarray(area, np.float64)
    safe = np.maximum(a, 1e-9)
    return np.where(a > 0, p_max * sigmoid((np.log(safe) - math.log(a50)) / slope), 0.0)


def confusion_probability(area, a50: float, slope: float, c_max: float):
    """c(A) = c_max · (1 − σ((ln A − ln 4·A50) / slope)): chance of a look-alike label."""
    a = np.maximum(np.asarray(area, np.float64), 1e-9)
    return c_max * (1.0 - sigmoid((np.log(a) - math.log(4.0 * a50)) / slope))


GRAZING_COS = 0.5  # mean |cos| below which a surface shows less detail per pixel
MIN_FACING_FACTOR = 0.3
SHARP_DISTANCE_M = 5.0  # beyond this, detail per pixel falls in proportion to distance


def detail_factor(depth_m, facing):
    """Multiplier of the effective area for viewing distance and angle (module docstring)."""
    d = np.maximum(np.asarray(depth_m, np.float64), 1e-6)
    f = np.clip(np.asarray(facing, np.float64) / GRAZING_COS, MIN_FACING_FACTOR, 1.0)
    return f * np.minimum(1.0, SHARP_DISTANCE_M / d)


@dataclass(frozen=True)
class SimPreset:
    """Strength of the simulated VLM (see the module docstring for where each number comes
    from). Areas are pixels at 360² prompt resolution."""

    name: str
    a50_px: float  # 50 % category recognition
    slope: float  # log-area width of the logistic
    p_max: float  # ceiling for large objects
    color_factor: float  # colour needs this times the category's area
    state_factor: float  # states need this times the category's area
    confusion_max: float  # look-alike category at small sizes
    color_confusion_max: float  # neighbouring colour name at small sizes
    score_noise: float  # σ of r and h answers
    place_temperature: float  # Gumbel scale on room-type evidence
    point_jitter: float  # σ of a pointed location, in object radii
    overclaim: float  # P(claims an unseen attribute is visible)
    depth_sigma: float  # σ of the per-view log depth-scale error
    front_door_outside: float  # P(a door is called the front door | outside seen through it)
    front_door_fixtures: float  # ... | entrance fixtures in view
    front_door_base: float  # ... | nothing entrance-like in view

    def identity(self) -> dict:
        return asdict(self)


PRESETS: dict[str, SimPreset] = {p.name: p for p in (
    SimPreset("strong", 200.0, 0.5, 0.97, 3.0, 6.0, 0.25, 0.15, 0.05, 0.25, 0.15, 0.05,
              0.10, 0.90, 0.60, 0.05),
    SimPreset("medium", 400.0, 0.5, 0.93, 3.0, 8.0, 0.35, 0.25, 0.08, 0.40, 0.25, 0.12,
              0.15, 0.85, 0.50, 0.08),
    SimPreset("weak", 800.0, 0.5, 0.85, 4.0, 10.0, 0.50, 0.35, 0.12, 0.60, 0.35, 0.25,
              0.25, 0.75, 0.40, 0.12),
)}


def perceived_depth_scale(p: "SimPreset", seed: int, source_key: str) -> float:
    """exp(ε), ε ~ N(0, σ_depth): the depth scale the VLM perceives in one source view."""
    return float(np.exp(rng_for(seed, p.name, source_key, "depth").normal(0.0, p.depth_sigma)))


def front_door_probability(p: "SimPreset", outside_through_it: bool, fixtures: bool) -> float:
    """P(a recognised door is called the front door) from what the image shows around it."""
    if outside_through_it:
        return p.front_door_outside
    return p.front_door_fixtures if fixtures else p.front_door_base


def preset(name_or_preset: str | SimPreset) -> SimPreset:
    if isinstance(name_or_preset, SimPreset):
        return name_or_preset
    try:
        return PRESETS[name_or_preset]
    except KeyError:
        raise ValueError(f"simulated VLM preset {name_or_preset!r}: one of "
                         f"{sorted(PRESETS)}") from None


# Categories that look alike (same silhouette class, same place in a room). Read as "an X may
# be taken for one of these"; the detector and the VLM share the table.
CONFUSABLE: dict[str, tuple[str, ...]] = {
    "cabinet": ("dresser", "nightstand", "tv stand", "shelf"),
    "dresser": ("cabinet", "nightstand", "wardrobe"),
    "nightstand": ("cabinet", "dresser"),
    "wardrobe": ("dresser", "cabinet", "refrigerator"),
    "bookshelf": ("shelf", "cabinet"),
    "shelf": ("bookshelf", "cabinet", "shoe rack"),
    "shoe rack": ("shelf", "bench"),
    "tv stand": ("cabinet", "dresser"),
    "sofa": ("armchair", "bench"),
    "armchair": ("sofa", "chair", "office chair"),
    "chair": ("armchair", "office chair", "stool"),
    "office chair": ("chair", "armchair"),
    "stool": ("chair", "ottoman"),
    "ottoman": ("stool", "bench"),
    "bench": ("ottoman", "coffee table"),
    "coffee table": ("dining table", "ottoman"),
    "dining table": ("desk", "coffee table"),
    "desk": ("dining table", "counter"),
    "counter": ("desk", "cabinet"),
    "stove": ("dishwasher", "counter"),
    "dishwasher": ("washing machine", "stove"),
    "washing machine": ("dishwasher",),
    "refrigerator": ("wardrobe",),
    "bathtub": ("shower",),
    "shower": ("bathtub",),
    "floor lamp": ("coat rack", "lamp"),
    "coat rack": ("floor lamp",),
    "lamp": ("floor lamp", "vase"),
    "potted plant": ("plant",),
    "plant": ("potted plant", "vase"),
    "picture": ("window", "mirror", "tv"),
    "mirror": ("window", "picture"),
    "window": ("picture", "mirror"),
    "curtain": ("towel",),
    "towel": ("curtain",),
    "tv": ("monitor", "picture"),
    "monitor": ("tv", "laptop"),
    "laptop": ("keyboard", "book"),
    "keyboard": ("laptop",),
    "cup": ("mug", "vase", "candle"),
    "mug": ("cup",),
    "bowl": ("plate", "pot"),
    "plate": ("bowl",),
    "pot": ("bowl", "kettle"),
    "kettle": ("coffee machine", "pot"),
    "coffee machine": ("kettle", "toaster", "microwave"),
    "toaster": ("microwave",),
    "microwave": ("toaster",),
    "bottle": ("vase", "candle"),
    "vase": ("bottle", "cup", "candle"),
    "candle": ("cup", "bottle"),
    "book": ("box", "remote"),
    "box": ("basket", "book"),
    "basket": ("box", "laundry basket"),
    "laundry basket": ("basket", "trash can"),
    "trash can": ("laundry basket",),
    "remote": ("book",),
    "soap": ("bottle",),
    "toilet paper": ("cup",),
    "shoes": ("box",),
    "stuffed animal": ("pillow",),
    "pillow": ("stuffed animal",),
    "piano": ("cabinet", "desk"),
    "fireplace": ("cabinet",),
    "radiator": ("cabinet",),
}

# Colour names a shaded surface of one colour may be called.
COLOR_NEIGHBOURS: dict[str, tuple[str, ...]] = {
    "white": ("cream", "silver"),
    "cream": ("white", "beige"),
    "beige": ("cream", "light wood"),
    "gray": ("dark gray", "silver"),
    "dark gray": ("gray", "black"),
    "silver": ("gray", "white"),
    "black": ("dark gray",),
    "brown": ("dark brown", "light wood"),
    "dark brown": ("brown", "black"),
    "light wood": ("beige", "brown"),
    "red": ("orange", "pink"),
    "orange": ("red", "yellow"),
    "yellow": ("orange", "cream"),
    "green": ("dark green", "olive"),
    "dark green": ("green", "olive"),
    "olive": ("green", "dark green"),
    "blue": ("navy", "light blue", "teal"),
    "navy": ("blue", "purple"),
    "light blue": ("blue",),
    "teal": ("blue", "green"),
    "purple": ("navy", "pink"),
    "pink": ("red", "purple"),
}

# Categories a box-world detector finds poorly beyond their size: flat on the floor or a wall
# (little silhouette), reflective, or thin. (A50 multiplier, ceiling.)
HARD_TO_DETECT: dict[str, tuple[float, float]] = {
    "rug": (3.0, 0.6),
    "mirror": (2.0, 0.7),
    "curtain": (2.0, 0.75),
    "towel": (2.0, 0.75),
    "window": (1.5, 0.8),
    "radiator": (2.0, 0.7),
    "remote": (2.0, 0.7),
    "keyboard": (2.0, 0.75),
    "soap": (1.5, 0.75),
}


def _check_tables() -> None:
    names = set(vocab.CATEGORY_NAMES)
    for k, vs in CONFUSABLE.items():
        if k not in names or not set(vs) <= names or k in vs:
            raise AssertionError(f"CONFUSABLE[{k!r}] names unknown categories or itself")
    for k, vs in COLOR_NEIGHBOURS.items():
        if k not in vocab.COLORS or not set(vs) <= set(vocab.COLORS):
            raise AssertionError(f"COLOR_NEIGHBOURS[{k!r}] names unknown colours")
    for k in HARD_TO_DETECT:
        if k not in names:
            raise AssertionError(f"HARD_TO_DETECT[{k!r}]: unknown category")


_check_tables()


def confusable_with(category: str) -> tuple[str, ...]:
    return CONFUSABLE.get(category, ())


def could_be_taken_for(true_category: str, label: str) -> bool:
    """Whether a perceived ``label`` is possible for an instance of ``true_category``."""
    return label == true_category or label in CONFUSABLE.get(true_category, ())


# --------------------------------------------------------------------------- deterministic noise


def stable_hasher(*parts, base=None):
    """The sha256 state after the parts' reprs (str, int, float, bytes), continuing ``base``
    (a state from this function, left as it was): draws that share leading parts hash them
    once."""
    h = hashlib.sha256() if base is None else base.copy()
    h.update(b"".join(map(_encoded, parts)))  # one update: the same digest as one per part
    return h


def _encoded(p) -> bytes:
    """A part as stable_hasher hashes it: its length (4 bytes) and bytes."""
    if isinstance(p, bytes):
        b = p
    elif isinstance(p, float):
        b = struct.pack("<d", p)
    else:
        b = str(p).encode()
    return len(b).to_bytes(4, "little") + b


def stable_hash(*parts, base=None) -> bytes:
    """sha256 over the parts' reprs (after ``base``'s): the seed of every draw."""
    return stable_hasher(*parts, base=base).digest()


def seed_for(*parts, base=None) -> bytes:
    """The 16 bytes of :func:`stable_hash` that seed :func:`rng_for`'s Generator."""
    return stable_hash(*parts, base=base)[:16]


def rng_for(*parts, base=None) -> np.random.Generator:
    """A numpy Generator seeded by :func:`stable_hash` of ``parts``."""
    return np.random.default_rng(int.from_bytes(seed_for(*parts, base=base), "little"))


# NumPy's seeding of default_rng(int) (SeedSequence: hash mixing of the int's 32-bit words into
# a pool of 4, then 8 output words) and PCG64 (a 128-bit LCG with XSL-RR output), as integer
# array code over many seeds: ``uniform_streams`` gives what ``rng_for(...).random(n)`` gives,
# bit for bit, without building a Generator per seed (~20 µs each).
_U32 = np.uint64(0xFFFFFFFF)
_PCG_MULT = 0x2360ED051FC65DA44385DF649FCCF645  # PCG's default 128-bit multiplier


def _hash_constants(init: int, mult: int, n: int) -> list[np.uint64]:
    """SeedSequence's hash constant before each of n+1 successive uses (init, init·mult, ...)."""
    out, h = [], init
    for _ in range(n + 1):
        out.append(np.uint64(h))
        h = (h * mult) & 0xFFFFFFFF
    return out


_POOL_CONSTS = _hash_constants(0x43B0D7E5, 0x931E8875, 16)  # 4 + 12 hashmix calls
_STATE_CONSTS = _hash_constants(0x8B51F9DD, 0x58F38DED, 8)  # 8 output words
_MULT_LIMBS = [np.uint64((_PCG_MULT >> (32 * k)) & 0xFFFFFFFF) for k in range(4)]


def _hashmix(v, k: int):
    v = ((v ^ _POOL_CONSTS[k]) * _POOL_CONSTS[k + 1]) & _U32
    return v ^ (v >> np.uint64(16))


def _mix(x, y):
    r = (np.uint64(0xCA01F9DD) * x - np.uint64(0x4973F715) * y) & _U32
    return r ^ (r >> np.uint64(16))


def _lcg_step(st: list, inc: list) -> list:
    """st · mult + inc mod 2¹²⁸, on 4 little-endian 32-bit limbs (uint64 arrays)."""
    acc = [inc[k].copy() for k in range(4)]
    for i in range(4):
        for j in range(4 - i):
            p = st[i] * _MULT_LIMBS[j]  # < 2⁶⁴: exact
            acc[i + j] += p & _U32
            if i + j < 3:
                acc[i + j + 1] += p >> np.uint64(32)
    out, carry = [], np.uint64(0)
    for k in range(4):
        a = acc[k] + carry
        out.append(a & _U32)
        carry = a >> np.uint64(32)
    return out


def uniform_streams(seeds, n: int) -> np.ndarray:
    """[len(seeds), n] float64: row k is ``np.random.default_rng(int.from_bytes(seeds[k],
    "little")).random(n)`` (seeds: 16-byte strings, e.g. :func:`seed_for`'s), bit for bit."""
    w = np.frombuffer(b"".join(seeds), dtype="<u4").reshape(-1, 4).astype(np.uint64)
    # SeedSequence's pool: the 4 words hashed, then every word mixed into every other
    pool = [_hashmix(w[:, i], i) for i in range(4)]
    k = 4
    for src in range(4):
        for dst in range(4):
            if src != dst:
                pool[dst] = _mix(pool[dst], _hashmix(pool[src], k))
                k += 1
    words = []
    for i in range(8):  # generate_state(4, uint64): 8 words from the pool, cycled
        v = ((pool[i % 4] ^ _STATE_CONSTS[i]) * _STATE_CONSTS[i + 1]) & _U32
        words.append(v ^ (v >> np.uint64(16)))
    # PCG64 seeding: state (words 0-3) and stream (4-7), each as two uint64 high word first
    seed = [words[2], words[3], words[0], words[1]]
    raw = [words[6], words[7], words[4], words[5]]
    inc = [((raw[k] << np.uint64(1)) | (raw[k - 1] >> np.uint64(31) if k else np.uint64(1)))
           & _U32 for k in range(4)]
    st = _lcg_step([np.zeros_like(w[:, 0])] * 4, inc)
    acc, carry = [], np.uint64(0)
    for k in range(4):
        a = st[k] + seed[k] + carry
        acc.append(a & _U32)
        carry = a >> np.uint64(32)
    st = _lcg_step(acc, inc)
    out = np.empty((len(w), n), np.float64)
    for col in range(n):
        st = _lcg_step(st, inc)
        x = ((st[3] << np.uint64(32)) | st[2]) ^ ((st[1] << np.uint64(32)) | st[0])
        r = st[3] >> np.uint64(26)  # the state's top 6 bits
        x = (x >> r) | (x << ((np.uint64(64) - r) & np.uint64(63)))
        out[:, col] = (x >> np.uint64(11)).astype(np.float64) * (1.0 / 9007199254740992.0)
    return out


def uniform_for(*parts, base=None) -> float:
    """One uniform in [0, 1) determined by ``parts``."""
    return int.from_bytes(stable_hash(*parts, base=base)[:8], "little") / 2.0 ** 64
