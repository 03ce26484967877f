"""The VLM queue: one call per decision step answers the requests of every slot.

``VLMQueue.answer(requests)`` (synchronous; runs its own asyncio loop on a private thread):

1. renders typed requests into :class:`~acejax.perception.backend.VLMRequest` envelopes;
2. computes each content key and deduplicates identical requests within the step;
3. looks the distinct keys up in the persistent cache (a cached value that no longer passes
   its schema is treated as a miss);
4. sends the misses to the backend concurrently, at most ``concurrency`` at a time, each with
   a timeout (a backend that answers in-process, ``Backend.in_process``, is called for them
   in order instead, without the tasks and timeouts); timeouts, rate limits (429), server
   errors (5xx) and dropped connections are retried with exponential backoff and jitter (a
   deterministic function of seed, key and attempt, so runs are reproducible whatever the
   completion order);
5. validates each reply against its kind's schema; an invalid reply gets one repair retry
   (the error is sent back asking for valid JSON); if that fails too, or the backend keeps
   failing, the kind's conservative fallback is returned, marked ``reliable=False``;
6. stores valid replies in the cache as soon as each arrives (a killed run loses nothing it
   already paid for) and counts everything per kind.

A run never dies for one bad reply; only :class:`~acejax.perception.errors.BackendFatalError`
(credentials refused, unknown model) stops it, because no later request could succeed, and
the circuit breaker, which raises :class:`~acejax.perception.errors.VLMUnavailableError`
naming the backend's URL when

* ``max_failures`` backend calls in a row failed in transport (timeouts, dropped or refused
  connections, HTTP 5xx; a success resets the count). Rate limits (429) are the server asking
  to slow down, which the retries honour, so only a request that ran out of retries on them
  counts, once; or
* more than ``max_fallback_rate`` of the requests sent fell back, once ``breaker_after`` were
  sent (a garbage-answering server).

so a broken server ends the run loudly instead of filling its table with fallbacks.
"""

from __future__ import annotations

import asyncio
import copy
import dataclasses
import hashlib
import logging
import sqlite3
import threading
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from acejax.perception.backend import Backend, Completion, Repair, VLMRequest
from acejax.perception.cache import CacheEntry, ResponseCache, content_key
from acejax.perception.errors import (BackendError, PerceptionConfigError, ReplyError,
                                      VLMUnavailableError)
from acejax.perception.kinds import KindRequest, fallback_value, parse_reply, validate_reply
from acejax.perception.pricing import PriceTable
from acejax.perception.prompting import PromptLibrary

log = logging.getLogger("acejax.perception")


@dataclass(frozen=True)
class Response:
    """The answer to one request.

    value: the validated reply (the kind's schema fields) or the kind's fallback.
    reliable: False for fallbacks (no valid reply was obtained).
    source: "backend", "cache" or "fallback".
    key: the request's content key.
    deduped: this request repeated another one of the same step and shares its answer.
    error: why a fallback was used.
    tokens_in, tokens_out: tokens spent on this answer in this step (0 for cache hits).
    """

    kind: str
    value: dict
    reliable: bool
    source: str
    key: str
    deduped: bool = False
    error: str | None = None
    tokens_in: int = 0
    tokens_out: int = 0


@dataclass
class KindCounters:
    """Counts for one request kind. ``requests = deduped + cache_hits + sent``."""

    requests: int = 0
    deduped: int = 0
    cache_hits: int = 0
    sent: int = 0  # distinct requests that went to the backend
    calls: int = 0  # backend calls, including retries and repairs
    retries: int = 0
    repairs: int = 0
    fallbacks: int = 0
    tokens_in: int = 0
    tokens_out: int = 0
    cost_usd: float = 0.0
    unpriced_calls: int = 0
    errors: Counter = field(default_factory=Counter)  # failed calls by category

    def add(self, other: "KindCounters") -> None:
        for f in dataclasses.fields(self):
            if f.name == "errors":
                self.errors.update(other.errors)
            else:
                setattr(self, f.name, getattr(self, f.name) + getattr(other, f.name))

    def as_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["errors"] = dict(sorted(self.errors.items()))
        return d


class _LoopThread:
    """A private event loop on a daemon thread, so ``answer`` works from any caller (plain
    scripts, Jupyter, other event loops) and network clients stay bound to one loop."""

    def __init__(self):
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()

    def run(self, coro):
        with self._lock:
            if self._loop is None:
                self._loop = asyncio.new_event_loop()
                self._thread = threading.Thread(target=self._loop.run_forever,
                                                name="acejax-vlm-queue", daemon=True)
                self._thread.start()
        return asyncio.run_coroutine_threadsafe(coro, self._loop).result()

    @property
    def started(self) -> bool:
        return self._loop is not None

    def close(self) -> None:
        with self._lock:
            if self._loop is None:
                return
            self._loop.call_soon_threadsafe(self._loop.stop)
            self._thread.join()
            self._loop.close()
            self._loop = self._thread = None


class VLMQueue:
    """Batching, deduplicating, caching, retrying front end of one :class:`Backend`.

    Args:
        backend: the VLM (``OpenAIBackend``, the simulated VLM, ...).
        cache: a :class:`ResponseCache`, a path for one, or None for no cache.
        prompts: the prompt library rendering typed requests (default: packaged prompts).
        concurrency: most backend calls in flight at once.
        timeout_s: limit of one backend call.
        max_retries: retries of a failing call (timeouts, 429, 5xx, dropped connections).
        backoff_s, backoff_max_s, jitter: retry k waits
            ``min(backoff_max_s, backoff_s * 2**(k-1)) * (1 + jitter * u)``, u in [0, 1)
            drawn from (seed, key, k); at least the server's Retry-After (capped).
        seed: seed of the jitter.
        max_failures: trip the breaker after this many consecutive transport failures (None:
            never).
        max_fallback_rate, breaker_after: trip it when more than this share of the requests
            sent fell back, once ``breaker_after`` were sent (None: never).
        prices: price table (default: the paper's); ``price_model`` prices tokens as another
            model (e.g. what a simulated run would have cost with "gpt-4o").
    """

    def __init__(self, backend: Backend, *, cache: ResponseCache | str | Path | None = None,
                 prompts: PromptLibrary | None = None, concurrency: int = 8,
                 timeout_s: float = 60.0, max_retries: int = 4, backoff_s: float = 0.5,
                 backoff_max_s: float = 30.0, jitter: float = 0.5, seed: int = 0,
                 max_failures: int | None = 5, max_fallback_rate: float | None = 0.05,
                 breaker_after: int = 100,
                 prices: PriceTable | None = None, price_model: str | None = None):
        if not isinstance(backend, Backend):
            raise PerceptionConfigError(f"VLMQueue.backend: needs a Backend, got "
                                        f"{type(backend).__name__}")
        for name, v, ok in (("concurrency", concurrency, concurrency >= 1),
                            ("timeout_s", timeout_s, timeout_s > 0),
                            ("max_retries", max_retries, max_retries >= 0),
                            ("backoff_s", backoff_s, backoff_s >= 0),
                            ("backoff_max_s", backoff_max_s, backoff_max_s >= 0),
                            ("jitter", jitter, jitter >= 0),
                            ("max_failures", max_failures, max_failures is None or max_failures >= 1),
                            ("max_fallback_rate", max_fallback_rate,
                             max_fallback_rate is None or 0 <= max_fallback_rate <= 1),
                            ("breaker_after", breaker_after, breaker_after >= 1)):
            if not ok:
                raise PerceptionConfigError(f"VLMQueue.{name}={v!r}: out of range")
        self.backend = backend
        self._owns_cache = cache is not None and not isinstance(cache, ResponseCache)
        self.cache = ResponseCache(cache) if self._owns_cache else cache
        self.prompts = prompts or PromptLibrary()
        self.concurrency = int(concurrency)
        self.timeout_s = float(timeout_s)
        self.max_retries = int(max_retries)
        self.backoff_s = float(backoff_s)
        self.backoff_max_s = float(backoff_max_s)
        self.jitter = float(jitter)
        self.seed = int(seed)
        self.max_failures = max_failures
        self.max_fallback_rate = max_fallback_rate
        self.breaker_after = int(breaker_after)
        self._failures_in_a_row = 0
        self._last_failure = ""
        self.prices = prices or PriceTable()
        self.price_model = price_model
        self.counters: dict[str, KindCounters] = {}
        self._sems: dict[asyncio.AbstractEventLoop, asyncio.Semaphore] = {}
        self._loop = _LoopThread()

    # ----------------------------------------------------------------- public API

    def answer(self, requests: Sequence[KindRequest | VLMRequest]) -> list[Response]:
        """Answers to ``requests``, in order (synchronous entry point for the host step)."""
        requests = list(requests)
        if not requests:
            return []
        return self._loop.run(self.answer_async(requests))

    async def answer_async(self, requests: Sequence[KindRequest | VLMRequest]) -> list[Response]:
        """:meth:`answer` for callers already inside an event loop (always the same one)."""
        envs = [r if isinstance(r, VLMRequest) else self.prompts.build(r) for r in requests]
        identity = self.backend.identity()
        keys = [content_key(e, identity, self.backend.key_extra(e)) for e in envs]
        first: dict[str, int] = {}
        for i, (env, key) in enumerate(zip(envs, keys)):
            c = self._counter(env.kind)
            c.requests += 1
            if key in first:
                c.deduped += 1
            else:
                first[key] = i
        hits = self.cache.get_many(first) if self.cache is not None else {}
        results: dict[str, Response] = {}
        misses: list[tuple[str, VLMRequest]] = []
        for key, i in first.items():
            env = envs[i]
            entry = hits.get(key)
            value = None
            if entry is not None:
                try:
                    value = validate_reply(env.kind, entry.value, _context(env))
                except ReplyError:
                    value = None  # written under an older schema: ask again
            if value is not None:
                self._counter(env.kind).cache_hits += 1
                results[key] = Response(env.kind, value, True, "cache", key)
            else:
                self._counter(env.kind).sent += 1
                misses.append((key, env))
        if misses:
            await self.backend.prepare([env for _, env in misses])
            if self.backend.in_process:
                for key, env in misses:
                    results[key] = await self._solve(env, key)
            else:
                try:
                    async with asyncio.TaskGroup() as tg:
                        tasks = {key: tg.create_task(self._solve(env, key))
                                 for key, env in misses}
                except BaseExceptionGroup as group:
                    raise group.exceptions[0]
                results.update({key: t.result() for key, t in tasks.items()})
            self._check_fallback_rate()
        out = []
        for i, key in enumerate(keys):
            r = results[key]
            out.append(r if first[key] == i else dataclasses.replace(
                r, value=copy.deepcopy(r.value), deduped=True, tokens_in=0, tokens_out=0))
        return out

    def totals(self) -> KindCounters:
        """Counters summed over kinds."""
        total = KindCounters()
        for c in self.counters.values():
            total.add(c)
        return total

    def counter_table(self) -> list[dict]:
        """One row per kind (sorted) plus a "total" row: counters as plain values."""
        rows = [{"kind": k, **self.counters[k].as_dict()} for k in sorted(self.counters)]
        return rows + [{"kind": "total", **self.totals().as_dict()}]

    def reset_counters(self) -> None:
        self.counters = {}

    def close(self) -> None:
        """Close the backend's connections, the private loop and an owned cache."""
        if self._loop.started:
            self._loop.run(self.backend.aclose())
            self._loop.close()
        if self._owns_cache and self.cache is not None:
            self.cache.close()

    def __enter__(self) -> "VLMQueue":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return (f"VLMQueue(backend={self.backend!r}, cache={self.cache!r}, "
                f"concurrency={self.concurrency}, timeout_s={self.timeout_s})")

    # ----------------------------------------------------------------- internals

    def _counter(self, kind: str) -> KindCounters:
        c = self.counters.get(kind)
        if c is None:
            c = self.counters[kind] = KindCounters()
        return c

    def _trip(self, why: str) -> VLMUnavailableError:
        return VLMUnavailableError(f"VLM at {self.backend.endpoint()}: {why}; the run stopped "
                                   "(episodes recorded so far are kept)")

    def _transport_failure(self, err: BackendError, counts: bool) -> None:
        self._last_failure = f"{err.category}: {err.reason}"
        if not counts:
            return
        self._failures_in_a_row += 1
        if self._failures_in_a_row == 1:  # the first of a streak: say so before the retries
            log.warning("VLM at %s: a call failed (%s); retrying%s", self.backend.endpoint(),
                        self._last_failure[:200], "" if self.max_failures is None else
                        f", the run stops after {self.max_failures} failures in a row")
        if self.max_failures is not None and self._failures_in_a_row >= self.max_failures:
            raise self._trip(f"{self._failures_in_a_row} calls in a row failed (last: "
                             f"{self._last_failure})"[:400])

    def _check_fallback_rate(self) -> None:
        if self.max_fallback_rate is None:
            return
        t = self.totals()
        if t.sent >= self.breaker_after and t.fallbacks > self.max_fallback_rate * t.sent:
            raise self._trip(f"{t.fallbacks} of {t.sent} requests sent fell back "
                             f"({100 * t.fallbacks / t.sent:.1f}% > "
                             f"{100 * self.max_fallback_rate:g}%; last: {self._last_failure})"[:400])

    def _semaphore(self) -> asyncio.Semaphore:
        loop = asyncio.get_running_loop()
        if loop not in self._sems:
            self._sems[loop] = asyncio.Semaphore(self.concurrency)
        return self._sems[loop]

    def backoff_delay(self, key: str, attempt: int, retry_after_s: float | None = None) -> float:
        """Seconds to wait before retry ``attempt`` (1, 2, ...) of the request ``key``."""
        base = min(self.backoff_max_s, self.backoff_s * 2.0 ** (attempt - 1))
        digest = hashlib.sha256(f"{self.seed}:{key}:{attempt}".encode()).digest()
        u = int.from_bytes(digest[:8], "big") / 2.0 ** 64
        delay = base * (1.0 + self.jitter * u)
        if retry_after_s is not None and retry_after_s > 0:
            delay = max(delay, min(retry_after_s, self.backoff_max_s))
        return delay

    async def _solve(self, env: VLMRequest, key: str) -> Response:
        c = self._counter(env.kind)
        ctx = _context(env)
        repair: Repair | None = None
        spent = [0, 0]
        while True:
            try:
                comp = await self._call(env, key, repair, spent)
            except BackendError as e:
                return self._fallback(env, key, f"{e.category}: {e.reason}", spent)
            try:
                value = parse_reply(env.kind, comp.text, ctx)
            except ReplyError as e:
                if repair is not None:
                    return self._fallback(env, key, f"invalid reply after repair: {e}", spent)
                c.repairs += 1
                repair = Repair(comp.text, str(e))
                continue
            self._store(CacheEntry(key, env.kind, self.backend.model, value, comp.text,
                                   comp.tokens_in, comp.tokens_out))
            return Response(env.kind, value, True, "backend", key, tokens_in=spent[0],
                            tokens_out=spent[1])

    async def _call(self, env: VLMRequest, key: str, repair: Repair | None,
                    spent: list[int]) -> Completion:
        c = self._counter(env.kind)
        attempt = 0
        while True:
            async with self._semaphore():
                c.calls += 1
                try:
                    call = self.backend.complete(env, repair=repair, timeout_s=self.timeout_s)
                    comp = await (call if self.backend.in_process
                                  else asyncio.wait_for(call, self.timeout_s))
                except TimeoutError:
                    err = BackendError(f"no reply within {self.timeout_s:g} s", retryable=True,
                                       category="timeout")
                except BackendError as e:
                    err = e
                else:
                    self._failures_in_a_row = 0
                    self._account(c, comp)
                    spent[0] += comp.tokens_in
                    spent[1] += comp.tokens_out
                    return comp
            c.errors[err.category] += 1
            last = not err.retryable or attempt >= self.max_retries
            if err.category in _TRANSPORT:
                self._transport_failure(err, counts=err.category != "rate_limit" or last)
            if last:
                raise err
            attempt += 1
            c.retries += 1
            await asyncio.sleep(self.backoff_delay(key, attempt, err.retry_after_s))

    def _account(self, c: KindCounters, comp: Completion) -> None:
        c.tokens_in += comp.tokens_in
        c.tokens_out += comp.tokens_out
        cost = self.prices.cost(self.price_model or self.backend.model, comp.tokens_in,
                                comp.tokens_out)
        if cost is None:
            c.unpriced_calls += 1
        else:
            c.cost_usd += cost

    def _fallback(self, env: VLMRequest, key: str, reason: str, spent: list[int]) -> Response:
        self._counter(env.kind).fallbacks += 1
        self._last_failure = reason
        log.warning("VLM %s at %s: using the fallback answer (%s)", env.kind,
                    self.backend.endpoint(), reason)
        return Response(env.kind, fallback_value(env.kind, env.spec), False, "fallback", key,
                        error=reason, tokens_in=spent[0], tokens_out=spent[1])

    def _store(self, entry: CacheEntry) -> None:
        if self.cache is None:
            return
        try:
            self.cache.put(entry)
        except sqlite3.Error as e:  # a full disk must not end the run; the answer stands
            self._counter(entry.kind).errors["cache"] += 1
            log.warning("reply cache %s: write failed (%s)", self.cache.path, e)


# Failure categories of the transport (the server or the way to it), as opposed to a request
# the server refused ("request").
_TRANSPORT = ("timeout", "connection", "server", "rate_limit")


def _context(env: VLMRequest) -> dict[str, Any]:
    return env.spec.context() if isinstance(env.spec, KindRequest) else {}
