"""LLM-Match grading for the simulated backend: OpenEQA's 1-5 rubric made deterministic.

The rubric (OpenEQA's LLM-Match prompts, ``prompts/mmbench.txt`` and
``prompts/mmbench-extra.txt`` in facebookresearch/open-eqa, applied by
``openeqa/evaluation/llm_match.py``): the judge gives one integer from 1 to 5; 5 when the
response matches the reference answer or any of the extra answers, 1 when it is completely
different from all of them, and grades between for partly right responses. Its worked examples
give a yes/no polarity error 1 and the same yes/no 5.

Without a language model, "partly right" needs lexical evidence, so the rules are:

- 5: the normalised prediction equals a normalised reference, or uses the same words in
  another order ("white and brown" / "brown and white"); synonyms count as the same word
  (:data:`SYNONYMS`: "couch" / "sofa", "grey" / "gray").
- yes/no: when the reference or the prediction is a polarity answer, the first word decides:
  the same polarity 5, anything else 1 ("yes, it is" / "yes" gets 5; a leading "not" reads
  as "no").
- 3: the two share a *content word*: a word that names a thing, place, colour, material or
  use. Function words (prepositions, articles, conjunctions, pronouns, auxiliaries), generic
  nouns that name nothing in particular ("room", "thing", "object", "area") and bare
  modifiers ("light", "dark", "small") are not content words, so "in the bedroom" against
  "in the living room" shares nothing and gets 1. Room names are one term ("living room",
  "dining room"), so two different rooms never share a word through "room".
- 1: everything else, and in particular:
  - an empty prediction or a non-answer ("unknown", "(no answer)", "I don't know");
  - a hedge: a prediction that offers alternatives ("red or blue"), or lists more colours than
    the reference names with some of them absent from it ("white, gray, black" against
    "white"): naming every candidate is not an answer.

Where the rubric is lenient beyond words (its example grades "Jessica" against "woman" 3), this
judge gives 1: it cannot know that one word names a kind of the other. Grades 2 and 4 are not
used; the judge tells identical, overlapping and disjoint answers apart, not degrees between.

Normalisation: lower case, punctuation dropped, articles and filler words ("a", "the", "it
is", "there is") dropped, simple plurals singularised, synonyms mapped to one canonical word.
"""

from __future__ import annotations

import re
from functools import lru_cache

# Phrases mapped to one canonical spelling (applied after lower-casing, longest first).
SYNONYMS: dict[str, str] = {
    "couch": "sofa", "settee": "sofa", "television": "tv", "tv set": "tv",
    "fridge": "refrigerator", "garbage can": "trash can", "trash bin": "trash can",
    "waste bin": "trash can", "bin": "trash can", "painting": "picture", "artwork": "picture",
    "framed picture": "picture", "bedside table": "nightstand", "night stand": "nightstand",
    "grey": "gray", "dark grey": "dark gray", "carpet": "rug", "bookcase": "bookshelf",
    "book shelf": "bookshelf", "closet": "wardrobe", "washer": "washing machine",
    "coffee maker": "coffee machine", "countertop": "counter", "kitchen counter": "counter",
    "oven": "stove", "cooker": "stove", "range": "stove", "basin": "sink", "tub": "bathtub",
    "bath tub": "bathtub", "toilet roll": "toilet paper", "remote control": "remote",
    "computer screen": "monitor", "screen": "monitor", "notebook computer": "laptop",
    "houseplant": "potted plant", "house plant": "potted plant", "sofa chair": "armchair",
    "lounge chair": "armchair", "dinner table": "dining table", "desk lamp": "lamp",
    "table lamp": "lamp", "cupboard": "cabinet", "chest of drawers": "dresser",
    "teddy bear": "stuffed animal", "plush toy": "stuffed animal", "yeah": "yes",
    "yep": "yes", "nope": "no", "turned on": "on", "switched on": "on", "turned off": "off",
    "switched off": "off", "shut": "closed", "lit": "on", "lounge": "living room",
    "two": "2", "three": "3", "four": "4", "five": "5", "six": "6", "seven": "7",
    "eight": "8", "nine": "9", "ten": "10",
}
_SYN_ORDER = sorted(SYNONYMS, key=len, reverse=True)
_FILLER = {"a", "an", "the", "it", "is", "it's", "its", "there", "are", "this", "that",
           "one", "some", "of", "i", "think", "looks", "like", "appears", "to", "be"}
_NOT_PLURAL = {"glass", "dress", "grass", "bus", "gas", "yes", "shoes", "is", "was", "this",
               "less", "cross", "press", "series", "lens"}

# Words that carry no referent of their own (after normalisation): sharing only these is no
# evidence that two answers name the same thing.
FUNCTION_WORDS = frozenset("""
    in on at by for from with without into onto inside outside under underneath below beneath
    above over behind beside besides near next between against along across around toward
    towards up down off out left right front back top bottom middle corner side
    and or but nor not no yes so than then also too very quite just only
    he she they them their his her we you your my our me us which what where who whom whose
    when why how there here
    was were been being am do does did has have had can could would should will may might must
    other another each every all any both either neither few many much more most several
    """.split())
GENERIC_WORDS = frozenset("""
    room area space place spot part piece thing object item stuff kind type sort something
    anything nothing house home
    """.split())
MODIFIERS = frozenset("""
    light dark pale bright deep small large big little tall short long wide narrow old new
    """.split())
# Common colour names as any person knows them (after normalisation: "grey" is "gray").
COLOUR_WORDS = frozenset("""
    white black gray silver brown beige cream tan ivory red orange yellow gold green olive
    teal turquoise blue navy purple violet pink magenta maroon burgundy wood wooden
    """.split())
NON_ANSWERS = frozenset({
    "", "no answer", "unknown", "not sure", "don't know", "do not know", "dont know",
    "cannot tell", "can't tell", "cannot say", "can't say", "unclear", "not visible",
    "cannot determine", "can't determine", "none given", "n a",
})
_POLARITY = ("yes", "no")


def _singular(w: str) -> str:
    if w in _NOT_PLURAL or len(w) <= 3:
        return w
    if w.endswith("ies") and len(w) > 4:
        return w[:-3] + "y"
    if w.endswith(("ches", "shes", "xes", "sses")):
        return w[:-2]
    if w.endswith("s") and not w.endswith("ss"):
        return w[:-1]
    return w


def normalize_answer(text: str) -> str:
    """Canonical form of an answer (see the module docstring)."""
    return _normalized(str(text))


# A suite build grades every common-sense guess against every answer of its houses (tens of
# thousands of pairs over a few hundred strings): both are pure functions of strings.
@lru_cache(maxsize=1 << 16)
def _normalized(text: str) -> str:
    s = " " + re.sub(r"[^a-z0-9' ]+", " ", text.lower()) + " "
    s = re.sub(r"\s+", " ", s)
    for phrase in _SYN_ORDER:
        s = s.replace(f" {phrase} ", f" {SYNONYMS[phrase]} ")
    words = [_singular(w) for w in s.split() if w not in _FILLER]
    s = " " + " ".join(words) + " "
    for phrase in _SYN_ORDER:  # again: singularising may have exposed a synonym
        s = s.replace(f" {phrase} ", f" {SYNONYMS[phrase]} ")
    return " ".join(s.split())


def terms(normalised: str) -> list[str]:
    """The words of a normalised answer, with "<x> room" joined into one term (a room name)."""
    words = normalised.split()
    out: list[str] = []
    for w in words:
        if w == "room" and out and out[-1] not in FUNCTION_WORDS | GENERIC_WORDS | MODIFIERS:
            out[-1] = f"{out[-1]} room"
        else:
            out.append(w)
    return out


def content_terms(normalised: str) -> set[str]:
    """Terms that name something (see the module docstring)."""
    return {t for t in terms(normalised)
            if t not in FUNCTION_WORDS and t not in GENERIC_WORDS and t not in MODIFIERS}


def _colours(normalised: str) -> set[str]:
    return {t for t in terms(normalised) if t in COLOUR_WORDS}


def _is_hedge(p: str, r: str) -> bool:
    """The prediction offers alternatives instead of one answer (see the module docstring)."""
    pw = p.split()
    if "or" in pw:
        i = pw.index("or")
        if 0 < i < len(pw) - 1 and pw[:i] != pw[i + 1:]:
            return True
    pc, rc = _colours(p), _colours(r)
    return len(pc) > max(len(rc), 1) and bool(pc - rc)


def match_score(prediction: str, reference: str) -> int:
    """5 / 3 / 1 of one prediction against one reference answer (module docstring)."""
    return _match_score(normalize_answer(prediction), normalize_answer(reference))


@lru_cache(maxsize=1 << 16)
def _match_score(p: str, r: str) -> int:
    """:func:`match_score` of two normalised answers."""
    if p in NON_ANSWERS or not r:
        return 1
    pw, rw = p.split(), r.split()
    if pw[0] in _POLARITY or rw[0] in _POLARITY:
        polarity = "no" if pw[0] == "not" else pw[0]  # "not open" answers "no"
        return 5 if polarity == rw[0] else 1
    if p == r or sorted(set(pw)) == sorted(set(rw)):
        return 5
    if _is_hedge(p, r):
        return 1
    return 3 if content_terms(p) & content_terms(r) else 1


def grade(prediction: str, answer: str, extra_answers=()) -> int:
    """LLM-Match score 1-5: the best match against the answer and the extra answers."""
    return max(match_score(prediction, a) for a in (answer, *tuple(extra_answers)))


def same_answer(a: str, b: str) -> bool:
    """Two answers name the same thing (score 5 either way)."""
    return match_score(a, b) == 5 and match_score(b, a) == 5
