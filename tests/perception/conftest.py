import numpy as np
import pytest

from acejax.perception.images import ImageRef

from .chat_server import ChatServer

TEST_KEY = "sk-test-4f9c0a7e1b2d-do-not-leak"


@pytest.fixture
def chat_server():
    server = ChatServer().start()
    yield server
    server.stop()


def solid(value: int, size: int = 96, caption: str = "") -> ImageRef:
    """A distinct small image per ``value`` (content keys differ by pixels)."""
    rng = np.random.default_rng(value)
    px = rng.integers(0, 256, (size, size, 3), dtype=np.uint8)
    return ImageRef(px, caption=caption)
