"""Queue logic with an in-process backend (no network): the same interface the simulated
VLM implements."""

import asyncio
import json
import logging

import pytest

from acejax.perception import kinds as K
from acejax.perception.backend import Backend, Completion, VLMRequest
from acejax.perception.cache import ResponseCache
from acejax.perception.errors import BackendError, BackendFatalError, PerceptionConfigError
from acejax.perception.queue import VLMQueue

from .helpers import solid

GOAL = K.Task("object", "sofa", structured={"target": "sofa"})


class ScriptedBackend(Backend):
    """Answers ``{"score": s}`` for task_cue; ``script`` maps a call number to an override."""

    model = "gpt-4o"

    def __init__(self, script=None, delay_s=0.0, uses_task=False):
        self.script = dict(script or {})
        self.delay_s = delay_s
        self.uses_task = uses_task
        self.calls: list[tuple[VLMRequest, object]] = []
        self.prepared: list[list[VLMRequest]] = []
        self.in_flight = self.max_in_flight = 0
        self.closed = False

    def identity(self):
        return {"backend": "scripted", "model": self.model}

    def key_extra(self, request):
        return request.task if self.uses_task else None

    async def prepare(self, requests):
        self.prepared.append(list(requests))

    async def complete(self, request, *, repair=None, timeout_s=None):
        n = len(self.calls)
        self.calls.append((request, repair))
        self.in_flight += 1
        self.max_in_flight = max(self.max_in_flight, self.in_flight)
        try:
            if self.delay_s:
                await asyncio.sleep(self.delay_s)
            action = self.script.get(n)
            if isinstance(action, Exception):
                raise action
            if action == "hang":
                await asyncio.sleep(60)
            if isinstance(action, str):
                return Completion(action, 7, 3)
            score = int(request.images[0].digest[:6], 16) % 101 / 100.0
            return Completion(json.dumps({"score": score}), 7, 3)
        finally:
            self.in_flight -= 1

    async def aclose(self):
        self.closed = True


def cue(i: int) -> K.TaskCueRequest:
    return K.TaskCueRequest(GOAL, solid(i))


def make_queue(backend, **kw):
    kw.setdefault("backoff_s", 0.001)
    kw.setdefault("timeout_s", 2.0)
    return VLMQueue(backend, **kw)


def test_dedupe_within_a_step_and_order_of_answers():
    be = ScriptedBackend()
    with make_queue(be) as q:
        reqs = [cue(1), cue(2), cue(1), cue(3), cue(2)]
        out = q.answer(reqs)
    assert len(be.calls) == 3
    assert [r.deduped for r in out] == [False, False, True, False, True]
    assert out[0].value == out[2].value and out[1].value == out[4].value
    assert out[0].value is not out[2].value
    assert all(r.reliable and r.source == "backend" for r in out)
    c = q.counters["task_cue"]
    assert (c.requests, c.deduped, c.sent, c.calls) == (5, 2, 3, 3)
    assert len(be.prepared) == 1 and len(be.prepared[0]) == 3
    assert be.closed


def test_cache_hits_across_two_queues(tmp_path):
    path = tmp_path / "vlm.sqlite"
    be1 = ScriptedBackend()
    with make_queue(be1, cache=path) as q1:
        first = q1.answer([cue(1), cue(2)])
    be2 = ScriptedBackend()
    with make_queue(be2, cache=path) as q2:  # a "second run"
        second = q2.answer([cue(1), cue(2), cue(3)])
    assert len(be2.calls) == 1  # only cue(3) is new
    assert [r.source for r in second] == ["cache", "cache", "backend"]
    assert [r.value for r in second[:2]] == [r.value for r in first]
    c = q2.counters["task_cue"]
    assert (c.requests, c.cache_hits, c.sent, c.tokens_in) == (3, 2, 1, 7)


def test_backend_identity_and_extra_separate_cache_entries(tmp_path):
    path = tmp_path / "vlm.sqlite"
    with make_queue(ScriptedBackend(uses_task=True), cache=path) as q:
        q.answer([cue(1)])
    be = ScriptedBackend(uses_task=True)
    other = K.TaskCueRequest(K.Task("object", "sofa", structured={"target": "bed"}), solid(1))
    with make_queue(be, cache=path) as q:
        out = q.answer([cue(1), other])
    assert [r.source for r in out] == ["cache", "backend"]


def test_cached_value_failing_the_schema_is_asked_again(tmp_path):
    path = tmp_path / "vlm.sqlite"
    with make_queue(ScriptedBackend(), cache=path) as q:
        [r] = q.answer([cue(1)])
    db = ResponseCache(path)
    db._db.execute("UPDATE replies SET value = ?", (json.dumps({"score": 7}),))
    db.close()
    be = ScriptedBackend()
    with make_queue(be, cache=path) as q:
        [r2] = q.answer([cue(1)])
    assert r2.source == "backend" and len(be.calls) == 1


def test_repair_retry_then_success():
    be = ScriptedBackend({0: "The score is high."})
    with make_queue(be) as q:
        [r] = q.answer([cue(1)])
    assert r.reliable and r.source == "backend"
    assert len(be.calls) == 2
    repair = be.calls[1][1]
    assert repair.reply == "The score is high." and "no JSON object" in repair.error
    c = q.counters["task_cue"]
    assert (c.repairs, c.fallbacks, c.tokens_in, c.tokens_out) == (1, 0, 14, 6)
    assert r.tokens_in == 14


def test_invalid_after_repair_falls_back(caplog):
    be = ScriptedBackend({0: '{"score": 1.5}', 1: '{"score": -1}'})
    with caplog.at_level(logging.WARNING, "acejax.perception"), make_queue(be) as q:
        [r] = q.answer([cue(1)])
    assert not r.reliable and r.source == "fallback"
    assert r.value == {"score": 0.0}
    assert "outside" in r.error
    assert q.counters["task_cue"].fallbacks == 1
    assert "fallback" in caplog.text


def test_fallbacks_are_not_cached(tmp_path):
    path = tmp_path / "vlm.sqlite"
    with make_queue(ScriptedBackend({0: "x", 1: "y"}), cache=path) as q:
        [r] = q.answer([cue(1)])
    assert not r.reliable
    be = ScriptedBackend()
    with make_queue(be, cache=path) as q:
        [r] = q.answer([cue(1)])
    assert r.reliable and len(be.calls) == 1


def test_retryable_errors_are_retried_with_counts():
    be = ScriptedBackend({0: BackendError("429", retryable=True, category="rate_limit"),
                          1: BackendError("503", retryable=True, category="server")})
    with make_queue(be) as q:
        [r] = q.answer([cue(1)])
    assert r.reliable
    c = q.counters["task_cue"]
    assert (c.calls, c.retries) == (3, 2)
    assert dict(c.errors) == {"rate_limit": 1, "server": 1}


def test_non_retryable_error_falls_back_at_once():
    be = ScriptedBackend({0: BackendError("400 bad image", retryable=False)})
    with make_queue(be) as q:
        [r] = q.answer([cue(1)])
    assert not r.reliable and len(be.calls) == 1 and "bad image" in r.error


def test_timeout_is_enforced_by_the_queue_and_retried():
    be = ScriptedBackend({0: "hang"})
    with make_queue(be, timeout_s=0.05) as q:
        [r] = q.answer([cue(1)])
    assert r.reliable
    assert q.counters["task_cue"].errors["timeout"] == 1


def test_retries_exhausted_falls_back():
    err = BackendError("down", retryable=True, category="connection")
    be = ScriptedBackend({i: err for i in range(3)})
    with make_queue(be, max_retries=2) as q:
        [r] = q.answer([cue(1)])
        [r2] = q.answer([cue(2)])  # the next request is served normally
    assert not r.reliable and r.value == {"score": 0.0} and "connection: down" in r.error
    assert r2.reliable
    c = q.counters["task_cue"]
    assert (c.calls, c.retries, c.fallbacks, c.errors["connection"]) == (4, 2, 1, 3)


def test_fatal_error_stops_the_step():
    be = ScriptedBackend({0: BackendFatalError("HTTP 401")})
    with make_queue(be) as q:
        with pytest.raises(BackendFatalError):
            q.answer([cue(1)])


def test_concurrency_bound():
    be = ScriptedBackend(delay_s=0.02)
    with make_queue(be, concurrency=3) as q:
        q.answer([cue(i) for i in range(12)])
    assert be.max_in_flight == 3


class InProcessBackend(ScriptedBackend):
    in_process = True


def test_in_process_backend_is_called_in_order_with_repairs_and_retries():
    """An in-process backend (the simulated VLM) is asked one request at a time, in the order
    of the step, without tasks or timeouts; repairs, retries and fallbacks work as before,
    and the answers are those of the concurrent path."""
    be = InProcessBackend({1: "The score is high.",
                           3: BackendError("503", retryable=True, category="server"),
                           6: BackendError("400 bad image", retryable=False)})
    reqs = [cue(0), cue(1), cue(2), cue(1), cue(3), cue(4)]
    with make_queue(be, concurrency=4) as q:
        out = q.answer(reqs)
    digests = [call[0].images[0].digest for call in be.calls]
    order = [cue(i).view.digest for i in (0, 1, 1, 2, 2, 3, 4)]
    assert digests == order and be.max_in_flight == 1
    assert [r.source for r in out] == ["backend"] * 5 + ["fallback"]
    assert [r.deduped for r in out] == [False, False, False, True, False, False]
    c = q.counters["task_cue"]
    assert (c.calls, c.repairs, c.retries, c.fallbacks) == (7, 1, 1, 1)
    with make_queue(ScriptedBackend(), concurrency=4) as q:
        concurrent = q.answer(reqs[:5])
    assert [r.value for r in out[:5]] == [r.value for r in concurrent]


def test_backoff_is_exponential_capped_and_deterministic():
    q = make_queue(ScriptedBackend(), backoff_s=0.5, backoff_max_s=4.0, jitter=0.5, seed=3)
    d = [q.backoff_delay("k", a) for a in range(1, 7)]
    for a, x in enumerate(d, start=1):
        base = min(4.0, 0.5 * 2 ** (a - 1))
        assert base <= x < 1.5 * base
    assert d == [q.backoff_delay("k", a) for a in range(1, 7)]
    assert d != [q.backoff_delay("other", a) for a in range(1, 7)]
    q2 = make_queue(ScriptedBackend(), backoff_s=0.5, backoff_max_s=4.0, jitter=0.5, seed=4)
    assert d != [q2.backoff_delay("k", a) for a in range(1, 7)]
    assert q.backoff_delay("k", 1, retry_after_s=3.0) == 3.0
    assert q.backoff_delay("k", 1, retry_after_s=100.0) >= 4.0 - 1e-9


def test_counters_and_cost():
    be = ScriptedBackend({0: "not json"})
    with make_queue(be) as q:
        q.answer([cue(1), cue(1), K.HiddenSpaceRequest(solid(5))])
    be_rows = {r["kind"]: r for r in q.counter_table()}
    assert set(be_rows) == {"task_cue", "hidden_space", "total"}
    t = q.totals()
    assert t.requests == t.deduped + t.cache_hits + t.sent == 3
    assert t.calls == 3 and t.tokens_in == 21 and t.tokens_out == 9
    assert t.cost_usd == pytest.approx((21 * 5 + 9 * 15) / 1e6)
    q.reset_counters()
    assert q.totals().requests == 0


def test_price_model_prices_a_simulated_backend():
    be = ScriptedBackend()
    be.model = "sim-medium"
    with make_queue(be) as q:
        q.answer([cue(1)])
    assert q.totals().unpriced_calls == 1 and q.totals().cost_usd == 0
    with make_queue(ScriptedBackend(), price_model="Qwen3.5-397B") as q:
        q.answer([cue(1)])
    assert q.totals().cost_usd == pytest.approx((7 * 0.17 + 3 * 1.0) / 1e6)


def test_envelopes_can_be_passed_directly():
    be = ScriptedBackend()
    env = VLMRequest("task_cue", "raw prompt", (solid(1),))
    with make_queue(be) as q:
        [r] = q.answer([env])
    assert r.reliable and be.calls[0][0] is env


def test_answer_works_inside_a_running_event_loop():
    be = ScriptedBackend()
    q = make_queue(be)

    async def main():
        return q.answer([cue(1)])  # synchronous call from async code: runs on its own loop

    [r] = asyncio.run(main())
    q.close()
    assert r.reliable


def test_empty_step_and_bad_settings():
    with make_queue(ScriptedBackend()) as q:
        assert q.answer([]) == []
    with pytest.raises(PerceptionConfigError):
        VLMQueue(ScriptedBackend(), concurrency=0)
    with pytest.raises(PerceptionConfigError):
        VLMQueue(object())


def test_breaker_counts_failures_in_a_row_and_a_success_resets_them():
    from acejax.perception.errors import VLMUnavailableError
    err = lambda: BackendError("HTTP 502", retryable=True, category="server")
    be = ScriptedBackend({0: err(), 1: err(), 3: err(), 4: err(), 6: err(), 7: err(), 8: err()})
    with make_queue(be, concurrency=1, max_retries=5, max_failures=3) as q:
        assert q.answer([cue(1)])[0].reliable  # calls 0, 1 fail, 2 answers
        assert q.answer([cue(2)])[0].reliable  # 3, 4 fail, 5 answers: never 3 in a row
        with pytest.raises(VLMUnavailableError, match=r"3 calls in a row failed \(last: server"):
            q.answer([cue(3)])  # 6, 7, 8
    assert len(be.calls) == 9
    with pytest.raises(PerceptionConfigError, match="max_failures"):
        make_queue(ScriptedBackend(), max_failures=0)
    with pytest.raises(PerceptionConfigError, match="max_fallback_rate"):
        make_queue(ScriptedBackend(), max_fallback_rate=1.5)
