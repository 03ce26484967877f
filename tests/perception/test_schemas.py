import pytest

from acejax.perception.errors import ReplyError
from acejax.perception.schemas import Field, Schema, extract_json, fail

S = Schema("demo", {
    "flag": Field("bool"),
    "n": Field("int", lo=0, hi=3),
    "x": Field("number", lo=0.0, hi=1.0),
    "name": Field("string", required=False, default=""),
    "pick": Field("enum", choices=("living room", "kitchen")),
    "ids": Field("list", required=False, default=[], item=Field("int", lo=0), max_len=3,
                 unique=True),
})
GOOD = {"flag": True, "n": 2, "x": 0.5, "pick": "kitchen"}


def test_valid_object_is_normalised():
    assert S.validate(dict(GOOD, extra="ignored")) == {
        "flag": True, "n": 2, "x": 0.5, "name": "", "pick": "kitchen", "ids": []}


def test_integral_float_is_an_int_and_enum_is_case_folded():
    v = S.validate(dict(GOOD, n=3.0, pick="  Living   Room "))
    assert v["n"] == 3 and isinstance(v["n"], int)
    assert v["pick"] == "living room"


@pytest.mark.parametrize("bad, path", [
    ({"n": 2, "x": 0.5, "pick": "kitchen"}, "$.flag"),  # missing required key
    (dict(GOOD, flag=1), "$.flag"),  # 1 is not a boolean
    (dict(GOOD, flag="true"), "$.flag"),
    (dict(GOOD, n=True), "$.n"),  # a boolean is not a number
    (dict(GOOD, n=1.5), "$.n"),
    (dict(GOOD, n=4), "$.n"),  # out of range is an error, never clipped
    (dict(GOOD, x=1.0001), "$.x"),
    (dict(GOOD, x=-0.1), "$.x"),
    (dict(GOOD, x="0.5"), "$.x"),
    (dict(GOOD, pick="garage"), "$.pick"),
    (dict(GOOD, name=3), "$.name"),
    (dict(GOOD, ids=[1, 1]), "$.ids"),
    (dict(GOOD, ids=[0, 1, 2, 3]), "$.ids"),
    (dict(GOOD, ids=[0, -1]), "$.ids[1]"),
    (dict(GOOD, n=None), "$.n"),
])
def test_invalid_values_name_the_field(bad, path):
    with pytest.raises(ReplyError) as e:
        S.validate(bad)
    assert e.value.path == path and e.value.kind == "demo"


def test_top_level_must_be_an_object():
    with pytest.raises(ReplyError):
        S.validate([GOOD])


def test_cross_field_check_sees_context():
    def check(v, ctx):
        if v["n"] >= ctx.get("limit", 99):
            fail("$.n", "too big for this request")
    s = Schema("demo", {"n": Field("int")}, check)
    assert s.validate({"n": 2}, {"limit": 3}) == {"n": 2}
    with pytest.raises(ReplyError, match="too big"):
        s.validate({"n": 3}, {"limit": 3})


def test_json_schema_export():
    js = S.json_schema()
    assert js["required"] == ["flag", "n", "x", "pick"]
    assert js["properties"]["x"] == {"type": "number", "minimum": 0.0, "maximum": 1.0}
    assert js["properties"]["pick"]["enum"] == ["living room", "kitchen"]


@pytest.mark.parametrize("text", [
    '{"a": 1}',
    '  {"a": 1}\n',
    '```json\n{"a": 1}\n```',
    '```\n{"a": 1}\n```',
    'Here you go:\n```JSON\n{"a": 1}\n```\nHope this helps.',
    'The answer is {"a": 1} as requested.',
    '```python\nprint(1)\n```\n```json\n{"a": 1}\n```',
])
def test_extract_json_finds_the_object(text):
    assert extract_json("k", text) == {"a": 1}


@pytest.mark.parametrize("text", ["", "   ", "no json here", "[1, 2]", '{"a": NaN}',
                                  '{"a": Infinity}', '```json\n{"a": \n```', "{'a': 1}"])
def test_extract_json_rejects(text):
    with pytest.raises(ReplyError):
        extract_json("k", text)
