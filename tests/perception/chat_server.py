"""A local HTTP server speaking the chat-completions protocol, for end-to-end tests with the
real ``openai`` client.

Each test tells it how to behave: ``responder(body) -> str`` gives the reply text of a normal
answer; ``plan(actions, match=...)`` queues actions consumed, in order, by requests whose user
text contains ``match`` (all requests when None). Actions: :class:`Reply` (optionally after a
delay, e.g. past the client's timeout), :class:`Status` (429, 500, ... with an optional
Retry-After) and :class:`Drop` (close the connection without answering). The server records
every request body, the Authorization header, the decoded size of every image, and the most
requests it ever had in flight at once.
"""

from __future__ import annotations

import base64
import json
import socket
import threading
import time
from collections import deque
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Callable

import cv2
import numpy as np


@dataclass(frozen=True)
class Reply:
    text: str | None = None  # None: ask the responder
    delay_s: float = 0.0


@dataclass(frozen=True)
class Status:
    code: int
    retry_after: str | None = None


@dataclass(frozen=True)
class Drop:
    pass


def user_text(body: dict) -> str:
    """All text of the user messages of a request body."""
    out = []
    for m in body.get("messages", []):
        if m.get("role") != "user":
            continue
        c = m.get("content")
        if isinstance(c, str):
            out.append(c)
        else:
            out += [p.get("text", "") for p in c if p.get("type") == "text"]
    return "\n".join(out)


class ChatServer:
    PROMPT_TOKENS = 100
    COMPLETION_TOKENS = 10

    def __init__(self):
        self.responder: Callable[[dict], str] = lambda body: "{}"
        self.delay_s = 0.0  # delay of every normal reply
        self.bodies: list[dict] = []
        self.auth: list[str] = []
        self.image_shapes: list[tuple[int, ...]] = []
        self.in_flight = 0
        self.max_in_flight = 0
        self._plans: list[tuple[str | None, deque]] = []
        self._lock = threading.Lock()
        server = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, *args):  # keep test output clean
                pass

            def do_POST(self):
                n = int(self.headers.get("Content-Length", 0))
                body = json.loads(self.rfile.read(n))
                with server._lock:
                    server.in_flight += 1
                    server.max_in_flight = max(server.max_in_flight, server.in_flight)
                    server.bodies.append(body)
                    server.auth.append(self.headers.get("Authorization", ""))
                try:
                    server._record_images(body)
                    server._handle(self, body)
                except (BrokenPipeError, ConnectionResetError):
                    pass  # the client gave up (timeout); nothing to answer
                finally:
                    with server._lock:
                        server.in_flight -= 1

        self._httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self._httpd.daemon_threads = True
        self._thread = threading.Thread(target=self._httpd.serve_forever, args=(0.02,),
                                        daemon=True)

    # ----------------------------------------------------------------- control

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self._httpd.server_address[1]}/v1"

    def start(self) -> "ChatServer":
        self._thread.start()
        return self

    def stop(self) -> None:
        self._httpd.shutdown()
        self._httpd.server_close()

    def plan(self, actions, match: str | None = None) -> None:
        with self._lock:
            self._plans.append((match, deque(actions)))

    @property
    def calls(self) -> int:
        return len(self.bodies)

    # ----------------------------------------------------------------- handling

    def _next_action(self, body: dict):
        text = user_text(body)
        with self._lock:
            for match, actions in self._plans:
                if actions and (match is None or match in text):
                    return actions.popleft()
        return Reply()

    def _record_images(self, body: dict) -> None:
        for m in body.get("messages", []):
            c = m.get("content")
            if isinstance(c, list):
                for p in c:
                    if p.get("type") == "image_url":
                        data = p["image_url"]["url"].split(",", 1)[1]
                        img = cv2.imdecode(np.frombuffer(base64.b64decode(data), np.uint8),
                                           cv2.IMREAD_COLOR)
                        with self._lock:
                            self.image_shapes.append(img.shape)

    def _handle(self, h: BaseHTTPRequestHandler, body: dict) -> None:
        action = self._next_action(body)
        if isinstance(action, Drop):
            h.close_connection = True
            h.connection.shutdown(socket.SHUT_RDWR)
            return
        if isinstance(action, Status):
            payload = json.dumps({"error": {"message": f"status {action.code}",
                                            "type": "test", "code": action.code}}).encode()
            h.send_response(action.code)
            if action.retry_after is not None:
                h.send_header("Retry-After", action.retry_after)
            self._send(h, payload)
            return
        delay = action.delay_s or self.delay_s
        if delay:
            time.sleep(delay)
        text = action.text if action.text is not None else self.responder(body)
        payload = json.dumps({
            "id": "chatcmpl-test", "object": "chat.completion", "created": 0,
            "model": body.get("model", ""),
            "choices": [{"index": 0, "finish_reason": "stop",
                         "message": {"role": "assistant", "content": text}}],
            "usage": {"prompt_tokens": self.PROMPT_TOKENS,
                      "completion_tokens": self.COMPLETION_TOKENS,
                      "total_tokens": self.PROMPT_TOKENS + self.COMPLETION_TOKENS},
        }).encode()
        h.send_response(200)
        self._send(h, payload)

    @staticmethod
    def _send(h: BaseHTTPRequestHandler, payload: bytes) -> None:
        h.send_header("Content-Type", "application/json")
        h.send_header("Content-Length", str(len(payload)))
        h.end_headers()
        h.wfile.write(payload)
        h.wfile.flush()
