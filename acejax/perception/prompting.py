"""Prompt files and the rendering of typed requests into :class:`VLMRequest` envelopes.

Prompts live in ``acejax/perception/prompts/``: ``system.txt`` (the system message of every
perception kind), ``fragments.txt`` (short named pieces: task lines, answer rules) and one
``<kind>.txt`` per request kind. Templates use ``$name`` placeholders (``string.Template``;
``$$`` is a literal dollar) so JSON examples need no escaping; each file must use exactly the
placeholders its kind fills, checked when the library loads. A user may point the library at
a directory of their own prompt files (same names) to override any of them.

The LLM-Match judge can instead use the official OpenEQA prompt file from a user-given path
(``openeqa_judge_prompt``): it is formatted with ``str.format`` fields ``{question}``,
``{answer}``, ``{prediction}`` and ``{extra_answers}`` as OpenEQA does, sent as a single user
message, and its "Your mark: N" replies are accepted by ``kinds.parse_reply``.
"""

from __future__ import annotations

import string
from importlib import resources
from pathlib import Path
from typing import Mapping

from acejax.perception.backend import Decoding, VLMRequest
from acejax.perception.errors import PerceptionConfigError, RequestError
from acejax.perception.kinds import KINDS, KindRequest, kind_spec

_FRAGMENT_NAMES = (
    "task.question", "task.object", "task.description", "task.image", "answer_rule.question",
    "answer_rule.goal", "none_nearby", "none", "proposal_shown", "proposal_absent",
    "views_note", "object_rule.holistic",
)
_OPENEQA_FIELDS = ("question", "answer", "prediction", "extra_answers")


def _read(path: Path | resources.abc.Traversable, what: str) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise PerceptionConfigError(f"{what} {path}: cannot read ({e})") from None


def parse_fragments(text: str, source: str = "fragments.txt") -> dict[str, str]:
    """``[name]`` sections of a fragments file -> {name: stripped text}."""
    out: dict[str, str] = {}
    name, lines = None, []
    for raw in text.splitlines():
        if raw.startswith("#"):
            continue
        s = raw.strip()
        if s.startswith("[") and s.endswith("]") and len(s) > 2:
            if name is not None:
                out[name] = "\n".join(lines).strip()
            name, lines = s[1:-1], []
        elif name is not None:
            lines.append(raw)
        elif s:
            raise PerceptionConfigError(f"{source}: text before the first [name] line: {s!r}")
    if name is not None:
        out[name] = "\n".join(lines).strip()
    missing = [n for n in _FRAGMENT_NAMES if n not in out]
    if missing:
        raise PerceptionConfigError(f"{source}: missing fragments {missing}")
    return out


class PromptLibrary:
    """Loaded, checked prompt templates; :meth:`build` renders typed requests.

    Args:
        directory: a directory with prompt files overriding the packaged ones (any subset).
        openeqa_judge_prompt: path of the official OpenEQA LLM-Match prompt file.
        decoding: per-kind overrides of the default decoding settings.
    """

    def __init__(self, directory: str | Path | None = None, *,
                 openeqa_judge_prompt: str | Path | None = None,
                 decoding: Mapping[str, Decoding] | None = None):
        self.directory = Path(directory) if directory is not None else None
        if self.directory is not None and not self.directory.is_dir():
            raise PerceptionConfigError(f"prompt directory {self.directory}: not a directory")
        self.system = self._file("system.txt").strip()
        self.fragments = parse_fragments(self._file("fragments.txt"))
        self.templates: dict[str, string.Template] = {}
        for kind, spec in KINDS.items():
            text = self._file(f"{kind}.txt")
            t = string.Template(text.strip())
            if not t.is_valid():
                raise PerceptionConfigError(f"prompt {kind}.txt: invalid $-placeholder")
            used = set(t.get_identifiers())
            if used != set(spec.placeholders):
                raise PerceptionConfigError(
                    f"prompt {kind}.txt: placeholders {sorted(used)} but the kind fills "
                    f"{sorted(spec.placeholders)}")
            self.templates[kind] = t
        self.openeqa_judge_path = None
        self._openeqa = None
        if openeqa_judge_prompt is not None:
            self.openeqa_judge_path = Path(openeqa_judge_prompt)
            self._openeqa = _read(self.openeqa_judge_path, "OpenEQA judge prompt").strip()
            try:
                self._openeqa.format(**{f: "x" for f in _OPENEQA_FIELDS})
            except (KeyError, IndexError, ValueError) as e:
                raise PerceptionConfigError(
                    f"OpenEQA judge prompt {self.openeqa_judge_path}: cannot be formatted "
                    f"with fields {_OPENEQA_FIELDS} ({e!r})") from None
        self.decoding = dict(decoding or {})
        for kind, dec in self.decoding.items():
            if kind not in KINDS:
                raise PerceptionConfigError(f"decoding[{kind!r}]: unknown request kind")
            if not isinstance(dec, Decoding):
                raise PerceptionConfigError(f"decoding[{kind!r}]: needs a Decoding")

    def _file(self, name: str) -> str:
        if self.directory is not None and (self.directory / name).is_file():
            return _read(self.directory / name, "prompt file")
        return _read(resources.files("acejax.perception") / "prompts" / name, "prompt file")

    def build(self, request: KindRequest, decoding: Decoding | None = None) -> VLMRequest:
        """Render ``request`` into the envelope every backend receives."""
        if not isinstance(request, KindRequest):
            raise RequestError(f"build: expected a typed request, got {type(request).__name__}")
        kind = request.kind
        spec = kind_spec(kind)
        dec = decoding or self.decoding.get(kind) or spec.decoding
        if kind == "llm_match" and self._openeqa is not None:
            # OpenEQA formats the extra answers as a Python list and sends one user message.
            prompt = self._openeqa.format(
                question=request.question, answer=request.answer,
                prediction=request.prediction,
                extra_answers=list(request.extra_answers) or None)
            return VLMRequest(kind, prompt, (), dec, None, None, request)
        prompt = self.templates[kind].substitute(request.placeholders(self.fragments))
        system = None if kind == "llm_match" else self.system
        task = getattr(request, "task", None)
        structured = dict(task.structured) if task is not None and task.structured else None
        return VLMRequest(kind, prompt, request.images(), dec, system, structured, request)
