import json

from acejax.results import merge_rows, write_json


def test_merge_replaces_remeasured_rows_and_keeps_the_rest(tmp_path):
    path = str(tmp_path / "bench.json")
    write_json(path, {"rows": [{"impl": "a", "batch": 1, "fps": 1.0},
                               {"impl": "a", "batch": 8, "fps": 2.0}]})
    rows = merge_rows(path, [{"impl": "a", "batch": 8, "fps": 3.0}], ("impl", "batch"))
    assert rows == [{"impl": "a", "batch": 1, "fps": 1.0}, {"impl": "a", "batch": 8, "fps": 3.0}]
    assert merge_rows(path, [{"impl": "b", "batch": 1}], ("impl", "batch"), fresh=True) == [
        {"impl": "b", "batch": 1}]
    assert json.loads(open(path).read())["rows"][1]["fps"] == 2.0
    assert [p.name for p in tmp_path.iterdir()] == ["bench.json"]  # no temp file left
