"""acejax.perception: VLM request kinds, prompts, backends, the batching queue and its cache.

Host-side only (files, network, NumPy images); device code hands requests over as arrays and
gets answers back as arrays, once per step.

Typical use::

    from acejax.perception import (VLMQueue, OpenAIBackend, Task, TaskCueRequest, ImageRef)
    queue = VLMQueue(OpenAIBackend(), cache="runs/vlm-cache.sqlite")
    [resp] = queue.answer([TaskCueRequest(Task("object", "sofa"), ImageRef(rgb))])
    resp.value["score"], resp.reliable
"""

from acejax.perception.backend import Backend, Completion, Decoding, Repair, VLMRequest
from acejax.perception.cache import CacheEntry, ResponseCache, content_key
from acejax.perception.errors import (BackendError, BackendFatalError, PerceptionConfigError,
                                      PerceptionError, ReplyError, RequestError)
from acejax.perception.images import ImageRef, Overlay, prompt_shape
from acejax.perception.kinds import (KINDS, AnswerArbitrationRequest, BBoxRequest,
                                     CropVerifyRequest, FinalAnswerRequest,
                                     FrontierEvidenceRequest, HiddenSpaceRequest,
                                     HolisticChoiceRequest, KindRequest, LLMMatchRequest,
                                     ObjectCandidate, ObjectSelectRequest, ObjectVerifyRequest,
                                     PlaceTypeRequest, PointVerifyRequest, RegionScreenRequest,
                                     SufficiencyRequest, Task, TaskCueRequest,
                                     VisualPointRequest, fallback_value, parse_reply,
                                     validate_reply)
from acejax.perception.pricing import Price, PriceTable
from acejax.perception.prompting import PromptLibrary
from acejax.perception.queue import KindCounters, Response, VLMQueue

__all__ = [
    "AnswerArbitrationRequest", "BBoxRequest", "Backend", "BackendError", "BackendFatalError",
    "CacheEntry", "Completion", "CropVerifyRequest", "Decoding", "FinalAnswerRequest",
    "FrontierEvidenceRequest", "HiddenSpaceRequest", "HolisticChoiceRequest", "ImageRef",
    "KINDS", "KindCounters", "KindRequest", "LLMMatchRequest", "ObjectCandidate",
    "ObjectSelectRequest", "ObjectVerifyRequest", "OpenAIBackend", "OpenAISettings", "Overlay",
    "PerceptionConfigError", "PerceptionError", "PlaceTypeRequest", "PointVerifyRequest",
    "Price", "PriceTable", "PromptLibrary", "RegionScreenRequest", "Repair", "ReplyError",
    "RequestError", "Response", "ResponseCache", "SufficiencyRequest", "Task",
    "TaskCueRequest", "VLMQueue", "VLMRequest", "VisualPointRequest", "content_key",
    "fallback_value", "parse_reply", "prompt_shape", "validate_reply",
]


def __getattr__(name):
    # The openai client is imported on first use, so the rest of the package stays light
    # (cache-only tools, the simulated VLM, subprocesses).
    if name in ("OpenAIBackend", "OpenAISettings"):
        from acejax.perception import openai_backend
        return getattr(openai_backend, name)
    raise AttributeError(f"module 'acejax.perception' has no attribute {name!r}")
