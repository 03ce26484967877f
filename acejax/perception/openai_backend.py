"""OpenAI-compatible chat-completions backend (GPT-4o by default; Qwen or any model served by
vLLM through its base URL).

Settings come from :class:`OpenAISettings` and the environment: the API key from
``OPENAI_API_KEY`` (or another variable named in the settings), the base URL from the
settings or ``OPENAI_BASE_URL``. A missing key is an error at construction, before any work;
servers without authentication (a local vLLM) accept any value, e.g. ``EMPTY``.

Images go out as base64 JPEG data URLs (OpenCV), scaled so the longer side is the prompt size
(360, paper §V-A), with the request's overlay drawn at that resolution. Render keys are
turned into pixels by the ``render`` callable given at construction.

The key lives only inside the ``openai`` client: it is not an attribute of this object, not
in its repr, not in the backend identity (so not in cache keys or entries), and error texts
are scrubbed of it before they reach logs or results. The client's own retries are disabled;
the queue retries, so that every attempt is counted.
"""

from __future__ import annotations

import asyncio
import base64
import os
from dataclasses import dataclass
from typing import Callable

import numpy as np
import openai

from acejax.perception.backend import Backend, Completion, Repair, VLMRequest
from acejax.perception.errors import (BackendError, BackendFatalError, PerceptionConfigError,
                                      RequestError)
from acejax.perception.images import (PROMPT_SIZE, ImageRef, draw_overlay, encode_jpeg,
                                      resize_for_prompt)
from acejax.perception.render_keys import parse_key

REPAIR_TEXT = ("Your previous reply could not be used: {error}. Reply again with one JSON "
               "object in exactly the requested format and nothing else.")
_FATAL_STATUS = (401, 403, 404)
STRUCTURED = ("auto", "json_schema", "json_object", "off")


@dataclass(frozen=True)
class OpenAISettings:
    """Model and transport settings of :class:`OpenAIBackend`.

    model: model name at the server ("gpt-4o", "Qwen/Qwen3-VL-32B-Instruct", ...).
    base_url: API base URL; None: ``$OPENAI_BASE_URL``, else the OpenAI API.
    api_key_env: environment variable holding the key.
    image_size: longer image side sent to the model (paper: 360).
    jpeg_quality: JPEG quality 1-100.
    image_detail: OpenAI's image "detail" ("low", "high", "auto"), or None to omit it.
    structured: structured output through ``response_format``: "auto" (default) sends each
        kind's reply schema (``json_schema``, derived from ``acejax.perception.schemas``) and,
        if the server refuses the field with HTTP 400, stops sending it for the rest of the
        run; "json_schema" always sends it; "json_object" asks only for some JSON object; "off"
        sends nothing. The LLM-Match judge keeps its protocol's free-text mark.
    """

    model: str = "gpt-4o"
    base_url: str | None = None
    api_key_env: str = "OPENAI_API_KEY"
    image_size: int = PROMPT_SIZE
    jpeg_quality: int = 90
    image_detail: str | None = None
    structured: str = "auto"

    def __post_init__(self):
        if not self.model:
            raise PerceptionConfigError("OpenAISettings.model: must not be empty")
        if self.image_size < 16:
            raise PerceptionConfigError(f"OpenAISettings.image_size={self.image_size}: >= 16")
        if not 1 <= self.jpeg_quality <= 100:
            raise PerceptionConfigError(
                f"OpenAISettings.jpeg_quality={self.jpeg_quality}: must be in 1..100")
        if self.structured not in STRUCTURED:
            raise PerceptionConfigError(
                f"OpenAISettings.structured={self.structured!r}: one of {', '.join(STRUCTURED)}")
        if self.image_detail not in (None, "low", "high", "auto"):
            raise PerceptionConfigError(
                f"OpenAISettings.image_detail={self.image_detail!r}: low, high, auto or None")


def require_api_key(env: str | None = "OPENAI_API_KEY") -> str:
    """The key in ``$env``; a missing or blank one is an error (checked before any work)."""
    key = os.environ.get(env, "") if env else ""
    if not key.strip():
        raise PerceptionConfigError(
            f"OpenAI backend: no API key; set ${env or 'OPENAI_API_KEY'} (any non-empty value, "
            "e.g. EMPTY, for a local server without authentication)")
    return key


class OpenAIBackend(Backend):
    """Chat completions through ``openai.AsyncOpenAI``.

    Args:
        settings: model and transport settings.
        api_key: the key; None reads ``settings.api_key_env`` from the environment.
        render: ``render(render_key) -> uint8 [H, W, 3]`` for images given by render key.
        appearance: ``appearance(scene) -> digest`` of what a scene's colour renders depend on
            (``SceneRenderer.appearance``); enters the content keys of requests whose images are
            render keys, so cached replies never outlive the pixels they were given.
        http_client: an ``httpx`` async client for the openai client (proxies, tests).
    """

    def __init__(self, settings: OpenAISettings | None = None, *, api_key: str | None = None,
                 render: Callable[[str], np.ndarray] | None = None,
                 appearance: Callable[[str], str] | None = None, http_client=None):
        self.settings = settings or OpenAISettings()
        key = api_key if api_key is not None else require_api_key(self.settings.api_key_env)
        if not key.strip():
            raise PerceptionConfigError("OpenAI backend: the api_key given is empty")
        self.model = self.settings.model
        self.base_url = self.settings.base_url or os.environ.get("OPENAI_BASE_URL") or None
        self._render = render
        self._appearance = appearance
        kwargs = {"api_key": key.strip(), "base_url": self.base_url, "max_retries": 0}
        if http_client is not None:
            kwargs["http_client"] = http_client
        self._client = openai.AsyncOpenAI(**kwargs)
        # Scrubbing needs the key; a closure keeps it out of attributes and reprs.
        secret = key.strip()
        self._scrub = lambda text: str(text).replace(secret, "[key]")
        self.schemas_refused = False  # "auto": the server answered 400 to a json_schema

    def __repr__(self) -> str:
        return f"OpenAIBackend(model={self.model!r}, base_url={self.base_url!r})"

    def endpoint(self) -> str:
        return self.base_url or "https://api.openai.com/v1"

    def identity(self) -> dict:
        # The base URL is left out: one model served at two addresses answers alike.
        s = self.settings
        return {"backend": "openai-chat", "model": s.model, "image_size": s.image_size,
                "jpeg_quality": s.jpeg_quality, "image_detail": s.image_detail,
                "structured": s.structured}

    def key_extra(self, request: VLMRequest):
        if self._appearance is None:
            return None
        scenes = sorted({parse_key(im.render_key).scene for im in request.images
                         if im.render_key is not None})
        return {"scenes": {sc: self._appearance(sc) for sc in scenes}} if scenes else None

    # ----------------------------------------------------------------- messages

    def image_pixels(self, image: ImageRef) -> np.ndarray:
        """The RGB uint8 image as sent: resolved, resized to the prompt size, overlaid."""
        if image.pixels is not None:
            px = image.pixels
        else:
            if self._render is None:
                raise PerceptionConfigError(
                    f"OpenAI backend: image {image.caption or image.render_key!r} is a render "
                    "key but no render function was given")
            px = np.asarray(self._render(image.render_key))
            if px.dtype != np.uint8 or px.ndim != 3 or px.shape[2] != 3:
                raise RequestError(f"render({image.render_key!r}): need uint8 [H, W, 3], got "
                                   f"{px.dtype} {px.shape}")
        return draw_overlay(resize_for_prompt(px, self.settings.image_size), image.overlay)

    def image_part(self, image: ImageRef) -> dict:
        jpeg = encode_jpeg(self.image_pixels(image), self.settings.jpeg_quality)
        url = {"url": "data:image/jpeg;base64," + base64.b64encode(jpeg).decode("ascii")}
        if self.settings.image_detail is not None:
            url["detail"] = self.settings.image_detail
        return {"type": "image_url", "image_url": url}

    def messages(self, request: VLMRequest, repair: Repair | None = None) -> list[dict]:
        """Chat messages of ``request`` (and of its repair retry)."""
        content: list[dict] = [{"type": "text", "text": request.prompt}]
        for im in request.images:
            if im.caption:
                content.append({"type": "text", "text": f"[{im.caption}]"})
            content.append(self.image_part(im))
        msgs = [{"role": "system", "content": request.system}] if request.system else []
        msgs.append({"role": "user", "content": content if request.images else request.prompt})
        if repair is not None:
            msgs.append({"role": "assistant", "content": repair.reply})
            msgs.append({"role": "user", "content": REPAIR_TEXT.format(error=repair.error)})
        return msgs

    # ----------------------------------------------------------------- calls

    async def complete(self, request: VLMRequest, *, repair: Repair | None = None,
                       timeout_s: float | None = None) -> Completion:
        d = request.decoding
        # Decoding, resizing and JPEG-encoding images is CPU work (OpenCV releases the GIL):
        # keep it off the event loop so other requests stay in flight meanwhile.
        messages = await asyncio.to_thread(self.messages, request, repair)
        kwargs = {"model": self.model, "messages": messages,
                  "temperature": d.temperature, "max_tokens": d.max_tokens}
        if d.top_p is not None:
            kwargs["top_p"] = d.top_p
        if d.seed is not None:
            kwargs["seed"] = d.seed
        fmt = self.response_format(request.kind)
        if fmt is not None:
            kwargs["response_format"] = fmt
        if timeout_s is not None:
            kwargs["timeout"] = timeout_s
        try:
            resp = await self._create(kwargs)
        except BackendError as e:
            if not (self.settings.structured == "auto" and fmt is not None
                    and e.reason.startswith("HTTP 400")):
                raise
            # Perhaps a server without structured output: ask again without the schema; if
            # that is answered, stop sending schemas to this server.
            del kwargs["response_format"]
            resp = await self._create(kwargs)
            self.schemas_refused = True
        choices = getattr(resp, "choices", None) or []
        text = (choices[0].message.content or "") if choices else ""
        usage = getattr(resp, "usage", None)
        return Completion(text=text, tokens_in=int(getattr(usage, "prompt_tokens", 0) or 0),
                          tokens_out=int(getattr(usage, "completion_tokens", 0) or 0))

    def response_format(self, kind: str) -> dict | None:
        """The ``response_format`` sent with a request of ``kind`` (None: none)."""
        mode = self.settings.structured
        if mode == "off" or kind == "llm_match" or (mode == "auto" and self.schemas_refused):
            return None
        if mode == "json_object":
            return {"type": "json_object"}
        from acejax.perception.kinds import kind_spec
        return {"type": "json_schema",
                "json_schema": {"name": kind, "schema": kind_spec(kind).schema.json_schema()}}

    async def _create(self, kwargs: dict):
        try:
            return await self._client.chat.completions.create(**kwargs)
        except openai.APITimeoutError:
            raise BackendError("request timed out", retryable=True, category="timeout") from None
        except openai.APIConnectionError as e:
            raise BackendError(f"connection failed: {self._scrub(e)}"[:300], retryable=True,
                               category="connection") from None
        except openai.APIStatusError as e:
            raise self._status_error(e) from None
        except openai.OpenAIError as e:  # e.g. a response body the client cannot read
            raise BackendError(f"unreadable response: {self._scrub(e)}"[:300], retryable=True,
                               category="server") from None

    def _status_error(self, e: "openai.APIStatusError") -> Exception:
        status = int(getattr(e, "status_code", 0) or 0)
        if status in _FATAL_STATUS:
            # The body may echo part of the key; report only the status.
            return BackendFatalError(
                f"OpenAI backend: HTTP {status} from {self.endpoint()} for "
                f"model {self.model!r}; check ${self.settings.api_key_env}, the model name and "
                "the base URL")
        retry_after = None
        headers = getattr(getattr(e, "response", None), "headers", None) or {}
        try:
            retry_after = float(headers.get("retry-after")) if headers.get("retry-after") else None
        except (TypeError, ValueError):
            retry_after = None
        reason = f"HTTP {status}: {self._scrub(getattr(e, 'message', e))}"[:300]
        if status == 429:
            return BackendError(reason, retryable=True, category="rate_limit",
                                retry_after_s=retry_after)
        if status >= 500:
            return BackendError(reason, retryable=True, category="server",
                                retry_after_s=retry_after)
        return BackendError(reason, retryable=False, category="request")

    async def aclose(self) -> None:
        await self._client.close()
