import re
import string

import pytest

from acejax.perception import kinds as K
from acejax.perception.backend import Decoding
from acejax.perception.errors import PerceptionConfigError
from acejax.perception.prompting import PromptLibrary, parse_fragments

from .kind_examples import examples

LIB = PromptLibrary()
EX = examples()


@pytest.mark.parametrize("kind", sorted(K.KINDS))
def test_every_kind_renders_without_leftover_placeholders(kind):
    env = LIB.build(EX[kind].request)
    assert env.kind == kind and env.spec is EX[kind].request
    assert not re.search(r"\$[A-Za-z_{]", env.prompt), env.prompt
    assert "JSON" in env.prompt
    assert len(env.images) == len(EX[kind].request.images())
    assert env.decoding == K.KINDS[kind].decoding
    if kind == "llm_match":
        assert env.system is None  # OpenEQA's judge is a single user message
    else:
        assert "JSON" in env.system


def test_structured_task_travels_in_the_envelope_only():
    env = LIB.build(EX["region_screen"].request)
    assert env.task == {"answer": "blue", "category": "attribute recognition"}
    assert "blue" not in env.prompt and "attribute" not in env.prompt


def test_prompt_content_follows_the_request():
    env = LIB.build(EX["object_select"].request)
    assert 'Candidate 1: "armchair" in Snapshot 1' in env.prompt
    assert "0-2, or -1" in env.prompt
    env = LIB.build(EX["place_type"].request)
    for p in ("living room", "closet", "unknown"):
        assert f'"{p}"' in env.prompt
    env = LIB.build(EX["llm_match"].request)
    assert '"navy blue"' in env.prompt and '"dark blue"' in env.prompt


def test_decoding_overrides():
    lib = PromptLibrary(decoding={"task_cue": Decoding(temperature=0.7, max_tokens=9)})
    assert lib.build(EX["task_cue"].request).decoding.max_tokens == 9
    assert lib.build(EX["task_cue"].request, Decoding(max_tokens=5)).decoding.max_tokens == 5
    with pytest.raises(PerceptionConfigError, match="nope"):
        PromptLibrary(decoding={"nope": Decoding()})


def test_user_directory_overrides_one_file(tmp_path):
    (tmp_path / "hidden_space.txt").write_text("Open space? Reply JSON {\"score\": x}\n")
    lib = PromptLibrary(tmp_path)
    assert lib.build(EX["hidden_space"].request).prompt.startswith("Open space?")
    assert lib.build(EX["task_cue"].request).prompt == LIB.build(EX["task_cue"].request).prompt


def test_wrong_placeholders_are_a_config_error(tmp_path):
    (tmp_path / "task_cue.txt").write_text("$task $surprise JSON\n")
    with pytest.raises(PerceptionConfigError, match="task_cue.txt"):
        PromptLibrary(tmp_path)
    (tmp_path / "task_cue.txt").write_text("no task here, JSON\n")
    with pytest.raises(PerceptionConfigError, match="task_cue.txt"):
        PromptLibrary(tmp_path)


def test_missing_directory_is_a_config_error(tmp_path):
    with pytest.raises(PerceptionConfigError):
        PromptLibrary(tmp_path / "absent")


def test_fragments_parser():
    text = "# comment\n" + "".join(f"[{n}]\nvalue of {n}\n" for n in (
        "task.question", "task.object", "task.description", "task.image",
        "answer_rule.question", "answer_rule.goal", "none_nearby", "none", "proposal_shown",
        "proposal_absent", "views_note", "object_rule.holistic"))
    frags = parse_fragments(text)
    assert frags["none"] == "value of none"
    with pytest.raises(PerceptionConfigError, match="missing"):
        parse_fragments("[none]\nx\n")


def test_official_openeqa_judge_prompt_from_a_path(tmp_path):
    # A stand-in with OpenEQA's str.format fields (the real file is the user's to supply).
    p = tmp_path / "mmbench.txt"
    p.write_text("Q: {question}\nRef: {answer}\nPred: {prediction}\nExtra: {extra_answers}\n"
                 "Your mark:\n")
    lib = PromptLibrary(openeqa_judge_prompt=p)
    env = lib.build(EX["llm_match"].request)
    assert env.prompt.startswith("Q: What colour is the sofa?\nRef: blue\nPred: navy blue")
    assert "['dark blue']" in env.prompt
    assert env.system is None and env.images == ()
    assert env.decoding == Decoding(temperature=0.2, max_tokens=32, seed=1234)
    assert K.parse_reply("llm_match", "Your mark: 5") == {"score": 5}
    # Other kinds are unaffected.
    assert env.prompt != LIB.build(EX["llm_match"].request).prompt
    assert lib.build(EX["task_cue"].request).prompt == LIB.build(EX["task_cue"].request).prompt


def test_openeqa_prompt_errors_name_the_file(tmp_path):
    with pytest.raises(PerceptionConfigError, match="absent.txt"):
        PromptLibrary(openeqa_judge_prompt=tmp_path / "absent.txt")
    bad = tmp_path / "bad.txt"
    bad.write_text("{question} {unknown_field}")
    with pytest.raises(PerceptionConfigError, match="bad.txt"):
        PromptLibrary(openeqa_judge_prompt=bad)


def test_packaged_templates_are_valid_templates():
    for kind, t in LIB.templates.items():
        assert isinstance(t, string.Template) and t.is_valid()
