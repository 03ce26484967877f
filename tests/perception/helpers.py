"""Shared test data."""

import numpy as np

from acejax.perception.images import ImageRef

TEST_KEY = "sk-test-4f9c0a7e1b2d-do-not-leak"


def solid(value: int, size: int = 96, caption: str = "") -> ImageRef:
    """A distinct small random image per ``value`` (content keys differ by pixels)."""
    rng = np.random.default_rng(value)
    px = rng.integers(0, 256, (size, size, 3), dtype=np.uint8)
    return ImageRef(px, caption=caption)
