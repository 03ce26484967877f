"""Which backend grades the LLM-Match requests of a run: a judge independent of the agent.

OpenEQA grades with a fixed judge model (GPT-4, ``openeqa/evaluation/llm_match.py``), never
with the model under test: a model grading its own answers is lenient towards them. A run
therefore names its judge apart from its agent (``acejax run --judge-model M
[--judge-base-url URL]``):

- no judge model: the agent's backend grades too. With the simulated VLM that is the
  deterministic rubric of :mod:`acejax.perception.simulated.judge`; with a real model it is
  the model grading itself, allowed but warned about.
- ``rubric``: the deterministic rubric judge (:class:`RubricJudge`), whatever the agent.
- any other name: that model on an OpenAI-compatible server (``--judge-base-url``, default
  the OpenAI API; key from ``$OPENAI_API_KEY``).

:class:`JudgeRouter` is the backend the queue sees: ``llm_match`` requests go to the judge,
every other kind to the agent. The agent's content keys are unchanged (its identity is the
router's), so a cache filled without a separate judge still answers the agent's requests;
judge replies are keyed by the judge's identity as well.
"""

from __future__ import annotations

import json
from typing import Any, Callable, Sequence

from acejax.perception.backend import Backend, Completion, Repair, VLMRequest
from acejax.perception.errors import BackendError, PerceptionConfigError

JUDGE_KIND = "llm_match"
RUBRIC = "rubric"


class RubricJudge(Backend):
    """The deterministic LLM-Match rubric (:func:`acejax.perception.simulated.judge.grade`) as
    a backend that answers ``llm_match`` requests only."""

    model = "rubric-judge"
    in_process = True

    def identity(self) -> dict:
        from acejax.perception.simulated import judge
        return {"backend": "rubric-judge", "module": judge.__name__}

    async def complete(self, request: VLMRequest, *, repair: Repair | None = None,
                       timeout_s: float | None = None) -> Completion:
        from acejax.perception.simulated.judge import grade
        spec = request.spec
        if request.kind != JUDGE_KIND or spec is None:
            raise BackendError(f"rubric judge: answers {JUDGE_KIND} requests only, got "
                               f"{request.kind!r}", retryable=False)
        return Completion(json.dumps({"score": grade(spec.prediction, spec.answer,
                                                     spec.extra_answers)}))


class JudgeRouter(Backend):
    """``llm_match`` requests to ``judge``, all others to ``agent`` (module docstring)."""

    def __init__(self, agent: Backend, judge: Backend):
        self.agent, self.judge = agent, judge
        self.model = agent.model
        self.in_process = agent.in_process and judge.in_process

    def __repr__(self) -> str:
        return f"JudgeRouter(agent={self.agent!r}, judge={self.judge!r})"

    def _for(self, request: VLMRequest) -> Backend:
        return self.judge if request.kind == JUDGE_KIND else self.agent

    def identity(self) -> dict:
        return self.agent.identity()

    def key_extra(self, request: VLMRequest) -> Any:
        if request.kind != JUDGE_KIND:
            return self.agent.key_extra(request)
        return {"judge": self.judge.identity(), "judge_extra": self.judge.key_extra(request)}

    async def prepare(self, requests: Sequence[VLMRequest]) -> None:
        mine = [r for r in requests if r.kind == JUDGE_KIND]
        rest = [r for r in requests if r.kind != JUDGE_KIND]
        if rest:
            await self.agent.prepare(rest)
        if mine:
            await self.judge.prepare(mine)

    async def complete(self, request: VLMRequest, *, repair: Repair | None = None,
                       timeout_s: float | None = None) -> Completion:
        return await self._for(request).complete(request, repair=repair, timeout_s=timeout_s)

    async def aclose(self) -> None:
        await self.agent.aclose()
        await self.judge.aclose()


def with_judge(agent: Backend, agent_kind: str, judge_model: str | None,
               judge_base_url: str | None = None,
               openai_judge: Callable[[str, str | None], Backend] | None = None
               ) -> tuple[Backend, str | None]:
    """(the backend for the queue, a warning or None). ``agent_kind`` is "sim" or "openai";
    ``openai_judge(model, base_url)`` builds a real judge (default:
    :class:`~acejax.perception.openai_backend.OpenAIBackend`, key from ``$OPENAI_API_KEY``)."""
    if judge_base_url is not None and judge_model is None:
        raise PerceptionConfigError("--judge-base-url needs --judge-model")
    if judge_model is None:
        if agent_kind == "sim":
            return agent, None
        return agent, (f"the agent model {agent.model!r} grades its own answers (LLM-Match); "
                       "pass --judge-model to grade with another model")
    if judge_model == RUBRIC:
        judge: Backend = RubricJudge()
    else:
        if openai_judge is None:
            from acejax.perception.openai_backend import OpenAIBackend, OpenAISettings
            openai_judge = lambda m, u: OpenAIBackend(OpenAISettings(model=m, base_url=u))
        judge = openai_judge(judge_model, judge_base_url)
    warning = None
    if agent_kind != "sim" and judge.identity() == agent.identity():
        warning = (f"--judge-model {judge_model!r} is the agent model: it grades its own "
                   "answers (LLM-Match)")
    return JudgeRouter(agent, judge), warning


def describe_judge(backend: Backend) -> dict:
    """The judge of a queue's backend, for a run's settings and summary: its model, its
    identity (what its answers depend on) and whether it is the agent itself."""
    judge = backend.judge if isinstance(backend, JudgeRouter) else backend
    agent = backend.agent if isinstance(backend, JudgeRouter) else backend
    about = {"model": judge.model, "identity": judge.identity(),
             "same_as_agent": judge is agent or judge.identity() == agent.identity()}
    url = getattr(judge, "base_url", None)
    if url:
        about["base_url"] = url
    return about
