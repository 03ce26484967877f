"""Where the seconds of a run go: wall time per phase of the decision step, with compilation
counted apart.

The driver wraps each phase of :meth:`acejax.run.driver.Evaluator.step` in
``clock.phase(name)``. A :class:`PhaseClock` made with ``sync=True`` (``acejax bench run``)
waits for the device at the end of every phase, so asynchronous dispatch does not move one
phase's device work into the next phase that reads it; a normal run uses :data:`NO_CLOCK`,
which costs nothing. Seconds that JAX spends tracing, lowering and compiling (or loading from the
persistent cache) inside a phase are moved from that phase to ``compile``, so the phase
figures are the steady state.

Phases (the module docstring of :mod:`acejax.run.driver`): ``observe``, ``remember``,
``think`` (the VLM rounds, the simulated VLM's renders included), ``decide``, ``navigate`` and
``host`` (records, refills, finishing answers and the judge, checkpoints).
"""

from __future__ import annotations

import threading
import time
from contextlib import contextmanager

import jax

PHASES = ("observe", "remember", "think", "decide", "navigate", "host")

# JAX's duration events of a compilation (jax._src.dispatch): tracing to a jaxpr, lowering to
# MLIR, and the backend compile (or the persistent cache's load standing in for it).
COMPILE_EVENTS = ("/jax/core/compile/jaxpr_trace_duration",
                  "/jax/core/compile/jaxpr_to_mlir_module_duration",
                  "/jax/core/compile/backend_compile_duration")

_lock = threading.Lock()
_spans: list[tuple[float, float]] = []  # (start, end) in time.time() seconds
_listening = False


def _on_span(event: str, start: float, end: float, **_) -> None:
    if event in COMPILE_EVENTS:
        with _lock:
            _spans.append((start, end))


def compile_seconds(since: float, until: float) -> float:
    """Seconds of [since, until] (time.time()) that this process spent compiling: the union of
    the compile events' spans (a jit traced inside another's trace is counted once)."""
    with _lock:
        spans = sorted((max(a, since), min(b, until)) for a, b in _spans
                       if b > since and a < until)
    total, end = 0.0, -float("inf")
    for a, b in spans:
        if b <= end:
            continue
        total += b - max(a, end)
        end = b
    return total


def _listen() -> None:
    global _listening
    with _lock:
        if _listening:
            return
        _listening = True
    jax.monitoring.register_event_time_span_listener(_on_span)


class PhaseClock:
    """Accumulates wall seconds per phase (``seconds``) and compilation (``seconds["compile"]``).

    Phases nest: an inner phase's seconds are its own, not its outer phase's (the VLM rounds
    of the finishing answers are ``think`` inside ``host``). sync: block on the device arrays
    a phase marks with :meth:`ready` before its clock stops; without it the figures follow
    Python's view of the step."""

    def __init__(self, sync: bool = True):
        _listen()
        self.sync = sync
        self.seconds = {p: 0.0 for p in PHASES} | {"compile": 0.0}
        self._pending = []
        self._stack: list[str] = []
        self._since = 0.0

    def ready(self, *trees):
        """Mark device results of the running phase (waited on when it ends); returns the
        first argument, so ``x = clock.ready(f(...))`` reads naturally."""
        if self.sync:
            self._pending.extend(trees)
        return trees[0] if trees else None

    def _charge(self) -> None:
        """Give the seconds since the last switch to the phase on top of the stack."""
        now = time.time()
        if self._stack:
            dc = compile_seconds(self._since, now)
            self.seconds[self._stack[-1]] += max(now - self._since - dc, 0.0)
            self.seconds["compile"] += dc
        self._since = now

    @contextmanager
    def phase(self, name: str):
        self._charge()
        self._stack.append(name)
        try:
            yield self
        finally:
            if self._pending:
                jax.block_until_ready(self._pending)
                self._pending = []
            self._charge()
            self._stack.pop()

    def total(self) -> float:
        return sum(self.seconds.values())


class NoClock:
    """The clock of a normal run: phases are not timed, nothing is waited on."""

    sync = False
    seconds: dict = {}

    def ready(self, *trees):
        return trees[0] if trees else None

    @contextmanager
    def phase(self, name: str):
        yield self


NO_CLOCK = NoClock()
