"""Validated answers -> NumPy arrays for the device side (one row per request).

The host step hands these to the compiled decision code: scores r, h (Eq. 18-19), place
types ℓ as indices into ``config.PLACE_TYPES`` (Eq. 16, 24), visual points as
image-normalised u_k (Eq. 11, ready for Eq. 12-13) and the ``reliable`` mask, so device code
can treat fallbacks differently if a configuration asks for it.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from acejax.config import PLACE_TYPES
from acejax.perception.errors import RequestError
from acejax.perception.regions import box_center, cell_point_to_image

_PLACE_INDEX = {p: i for i, p in enumerate(PLACE_TYPES)}


def _of_kind(responses, kinds: tuple[str, ...]):
    for i, r in enumerate(responses):
        if r.kind not in kinds:
            raise RequestError(f"responses[{i}].kind={r.kind!r}: expected one of {kinds}")
    return responses


def reliable(responses: Sequence) -> np.ndarray:
    """bool [N]: False where the answer is a fallback."""
    return np.array([r.reliable for r in responses], dtype=bool)


def scores(responses: Sequence) -> np.ndarray:
    """float32 [N] of task_cue (r, Eq. 18) or hidden_space (h, Eq. 19) answers."""
    _of_kind(responses, ("task_cue", "hidden_space"))
    return np.array([r.value["score"] for r in responses], dtype=np.float32)


def place_indices(responses: Sequence) -> np.ndarray:
    """int32 [N]: place_type answers as indices into ``config.PLACE_TYPES`` (Eq. 16)."""
    _of_kind(responses, ("place_type",))
    return np.array([_PLACE_INDEX[r.value["place"]] for r in responses], dtype=np.int32)


def visual_points(responses: Sequence) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """visual_point / point_verify answers -> (found bool [N], cell int32 [N] (-1 if none),
    uv float32 [N, 2] image-normalised u_k (Eq. 11; NaN if none), image int32 [N] (the view
    index of point_verify, 0 for visual_point, -1 if none))."""
    _of_kind(responses, ("visual_point", "point_verify"))
    n = len(responses)
    found = np.zeros(n, bool)
    cell = np.full(n, -1, np.int32)
    uv = np.full((n, 2), np.nan, np.float32)
    image = np.full(n, -1, np.int32)
    for i, r in enumerate(responses):
        v = r.value
        if v.get("found", v.get("verified")):
            found[i] = True
            cell[i] = v["cell"]
            uv[i] = cell_point_to_image(v["cell"], *v["point"])
            image[i] = v.get("image") or 0
    return found, cell, uv, image


def bbox_points(responses: Sequence) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """bbox_localize answers -> (found bool [N], box float32 [N, 4], centre uv float32 [N, 2]
    (the point "ACE w. bbox" projects; NaN if none))."""
    _of_kind(responses, ("bbox_localize",))
    n = len(responses)
    found = np.zeros(n, bool)
    box = np.full((n, 4), np.nan, np.float32)
    uv = np.full((n, 2), np.nan, np.float32)
    for i, r in enumerate(responses):
        if r.value["found"]:
            found[i] = True
            box[i] = r.value["bbox"]
            uv[i] = box_center(r.value["bbox"])
    return found, box, uv
