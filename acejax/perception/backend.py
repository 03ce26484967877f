"""The contract between the VLM queue and a backend (OpenAI-compatible server, simulated VLM).

A typed request of :mod:`acejax.perception.kinds` is rendered by
:class:`acejax.perception.prompting.PromptLibrary` into one :class:`VLMRequest`: the kind, the
system and user prompt text, the images (pixels or render keys, with captions and overlays),
the decoding settings, the task's structured form (``task``) and the typed request itself
(``spec``). Every backend receives this same object. The OpenAI backend reads only the text
and the images; the simulated, scene-grounded VLM may read ``task`` and ``spec`` (candidate
lists, cells) but must answer about the scene only from the images it is given.

A backend returns the reply *text* (:class:`Completion`); parsing, schema validation, the
repair retry, retries, caching and counting are the queue's job, identical for all backends.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from acejax.perception.errors import RequestError
from acejax.perception.images import ImageRef


@dataclass(frozen=True)
class Decoding:
    """Sampling settings of one request; they enter the content key."""

    temperature: float = 0.0
    max_tokens: int = 256
    top_p: float | None = None
    seed: int | None = None

    def __post_init__(self) -> None:
        if not 0.0 <= self.temperature <= 2.0:
            raise RequestError(f"Decoding.temperature={self.temperature}: must be in [0, 2]")
        if self.max_tokens < 1:
            raise RequestError(f"Decoding.max_tokens={self.max_tokens}: must be >= 1")
        if self.top_p is not None and not 0.0 < self.top_p <= 1.0:
            raise RequestError(f"Decoding.top_p={self.top_p}: must be in (0, 1]")

    def as_dict(self) -> dict:
        return {"temperature": self.temperature, "max_tokens": self.max_tokens,
                "top_p": self.top_p, "seed": self.seed}


@dataclass(frozen=True, eq=False)
class VLMRequest:
    """One rendered request, as every backend receives it.

    kind: request kind (``acejax.perception.kinds.KINDS``).
    prompt: the user prompt text (placeholders filled).
    images: images sent after the prompt, in order, each preceded by its caption.
    decoding: sampling settings.
    system: system prompt text, or None for none.
    task: the task's structured form (JSON values), for backends that answer from it (the
        simulated VLM); the OpenAI backend ignores it.
    spec: the typed request this was built from (a ``kinds.*Request``), or None.
    """

    kind: str
    prompt: str
    images: tuple[ImageRef, ...] = ()
    decoding: Decoding = Decoding()
    system: str | None = None
    task: Mapping[str, Any] | None = None
    spec: Any = None

    def key_material(self) -> dict:
        """The request's content as JSON values (images by digest or render key); the
        content key (``acejax.perception.cache.content_key``) hashes this."""
        return {
            "kind": self.kind,
            "system": self.system,
            "prompt": self.prompt,
            "images": [im.key_material() for im in self.images],
            "decoding": self.decoding.as_dict(),
        }


@dataclass(frozen=True)
class Repair:
    """Context of the one repair retry: the reply that failed validation and why."""

    reply: str
    error: str


@dataclass(frozen=True)
class Completion:
    """A backend's raw reply text and its token use (0 where the backend does not know)."""

    text: str
    tokens_in: int = 0
    tokens_out: int = 0


class Backend(abc.ABC):
    """A VLM the queue can ask. Subclasses implement :meth:`complete`; the rest is optional.

    Attributes:
        model: model name, used for pricing and shown in counters.

    Errors: raise :class:`acejax.perception.errors.BackendError` for a failed call
    (``retryable=True`` for timeouts, rate limits, server errors, dropped connections) and
    :class:`acejax.perception.errors.BackendFatalError` when no request can succeed (bad
    credentials, unknown model). Anything else propagates as a bug.
    """

    model: str = "unknown"
    # True for a backend that answers inside this process without I/O (the simulated VLM):
    # the queue then calls it in order, without tasks, a semaphore or a timeout per call,
    # which cost more than its answers; retries, repairs and fallbacks work as for any other.
    in_process: bool = False

    def identity(self) -> dict:
        """JSON values naming everything about the backend that changes its answers (model,
        image size, simulator preset and seed, ...). Enters every content key, so two backends
        with the same identity share cached answers. Never include credentials."""
        return {"backend": type(self).__name__, "model": self.model}

    def endpoint(self) -> str:
        """Where the backend's calls go (a URL for servers), for error messages."""
        return f"{type(self).__name__} (model {self.model})"

    def key_extra(self, request: VLMRequest) -> Any:
        """Extra JSON values of ``request`` that this backend's answer depends on beyond the
        rendered text and images (the simulated VLM: ``request.task``). Default: none."""
        return None

    async def prepare(self, requests: Sequence[VLMRequest]) -> None:
        """Called once per queue step with all requests about to be sent (cache misses,
        deduplicated), before any :meth:`complete`; a chance to batch work such as rendering
        every render key in one device call. Default: nothing."""

    @abc.abstractmethod
    async def complete(self, request: VLMRequest, *, repair: Repair | None = None,
                       timeout_s: float | None = None) -> Completion:
        """Answer ``request``. With ``repair``, this is the repair retry: the backend is shown
        its invalid reply and the validation error and asked for valid JSON. ``timeout_s`` is
        the per-request limit (the queue also enforces it)."""

    async def aclose(self) -> None:
        """Release connections. Default: nothing."""
