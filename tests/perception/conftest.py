import pytest

from .chat_server import ChatServer


@pytest.fixture
def chat_server():
    """A fresh local chat-completions server per test (random free port on 127.0.0.1)."""
    server = ChatServer().start()
    yield server
    server.stop()
