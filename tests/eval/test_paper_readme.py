"""experiments/paper_readme.py: publishing an ablation folder into results/paper and the README
that sets every Δ beside the paper's."""

import gzip
import importlib.util
import json
from pathlib import Path

from acejax.eval import ablation as ab

SCRIPT = Path(__file__).resolve().parents[2] / "experiments" / "paper_readme.py"


def _module():
    spec = importlib.util.spec_from_file_location("paper_readme", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _eqa(config, eid, m):
    return {"config": config, "task": "eqa", "episode_id": eid, "llm_match": m,
            "llm_match_spl": m / 2}


def _fake_run(run: Path):
    """An `acejax ablate --vlm-seeds 0,1` folder: ACE beats w/o HLP on every question."""
    by_seed = {}
    for sd in (0, 1):
        recs = [_eqa("ace", f"q{i}", 1.0) for i in range(4)] + \
               [_eqa("no-hlp", f"q{i}", 0.25 * (i % 2)) for i in range(4)]
        by_seed[sd] = recs
        d = run / f"seed-{sd}"
        d.mkdir(parents=True)
        (d / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs))
        (d / "run.json").write_text(json.dumps({"provenance": {"argv": [
            "ablate", "--suite", "aeqa-41", "--table", "4", "--vlm-seeds", "0,1"]}}))
    t = ab.build_table(ab.pool_seeds(by_seed), 4, "eqa")
    t["paper_comparison"] = ab.paper_comparison(t)
    (run / "tables.json").write_text(json.dumps({"tables": [t], "seeds": [0, 1],
                                                 "suite": "aeqa-41", "wall_s": 600.0,
                                                 "device": "cpu: test (2 cores)"}))
    (run / "table4_eqa.md").write_text(ab.table_markdown(t))
    (run / "big.ckpt").write_bytes(b"x")  # not a small output: stays behind
    return t


def test_publish_and_readme(tmp_path):
    mod = _module()
    run = tmp_path / "runs" / "table4-aeqa41"
    t = _fake_run(run)
    root = tmp_path / "paper"
    dest = mod.publish(run, root)
    assert dest == root / "table4-aeqa41"
    assert (dest / "table4_eqa.md").is_file() and not (dest / "big.ckpt").exists()
    raw = (run / "seed-1" / "episodes.jsonl").read_bytes()
    assert gzip.decompress((dest / "seed-1" / "episodes.jsonl.gz").read_bytes()) == raw
    assert json.loads((dest / "seed-0" / "run.json").read_text())["provenance"]["argv"][0] == \
        "ablate"
    text = mod.readme(root)
    assert "`acejax ablate --suite aeqa-41 --table 4 --vlm-seeds 0,1`" in text
    assert "simulator seeds [0, 1]; 10 min wall on cpu: test (2 cores)" in text
    (c_lm, c_spl) = t["paper_comparison"]  # w/o HLP: ours -87.5 and -43.8, the paper's -2.3/-2.4
    assert c_lm["delta"] == -87.5 and c_lm["signs_agree"] and c_lm["ci_excludes_0"]
    assert "2 Δs: the signs agree in 2, disagree in 0 (0 of them" in text
    assert "our CI excludes 0 in 2" in text
    assert "| 4 (eqa) | w/o HLP | llm_match | -2.3 | -87.5 [" in text
    # published under another name: replaces what that folder held
    (root / "renamed").mkdir()
    (root / "renamed" / "stale.md").write_text("old")
    assert mod.publish(run, root, "renamed") == root / "renamed"
    assert not (root / "renamed" / "stale.md").exists()
    assert (root / "renamed" / "table4_eqa.md").is_file()
    # tables rebuilt by a later invocation (tables.json names it): that command is listed
    doc = json.loads((dest / "tables.json").read_text())
    doc["argv"] = ["ablate", "--suite", "aeqa-41", "--table", "1", "--vlm-seeds", "0,1"]
    (dest / "tables.json").write_text(json.dumps(doc))
    assert "`acejax ablate --suite aeqa-41 --table 1 --vlm-seeds 0,1`" in mod.readme(root)
    # a folder seeded with earlier runs' records (seed_ablate_folder.py) says which rows
    prov = {"argv": ["ablate"], "first": {"command": "seed_ablate_folder", "seeded_from": [
        {"folder": "/x/runs/table3-goat278", "configs": ["ace"]},
        {"folder": "/x/runs/unused", "configs": []}]}}
    (dest / "seed-0" / "run.json").write_text(json.dumps({"provenance": prov}))
    assert ("10 min wall on cpu: test (2 cores) (this folder's own invocations; rows taken from "
            "earlier runs of the same jobs: ace from `table3-goat278`).") in mod.readme(root)


def test_readme_keeps_the_notes_below_its_marker(tmp_path, monkeypatch):
    mod = _module()
    run = tmp_path / "table4-aeqa41"
    _fake_run(run)
    root = tmp_path / "paper"
    mod.publish(run, root)
    (root / "README.md").write_text("old generated part\n" + mod.MARKER + "\nWhy signs differ.\n")
    monkeypatch.setattr("sys.argv", ["paper_readme.py", "--root", str(root)])
    assert mod.main() == 0
    text = (root / "README.md").read_text()
    assert "old generated part" not in text and text.endswith(mod.MARKER + "\nWhy signs differ.\n")


def test_publish_a_vlm_replacement_table(tmp_path):
    """A `--vlm-set` folder (Table 7): its table, the paper's beside it and each backend's run
    are published, and the README lists it without adding Δs."""
    mod = _module()
    run = tmp_path / "runs" / "table7-aeqa184"
    rows = []
    for slug, priced, m in (("sim-strong", "gpt-4o", 0.5), ("sim-weak", "qwen3-vl-32b", 0.25)):
        d = run / "vlm" / slug
        d.mkdir(parents=True)
        recs = [_eqa("ace", f"q{i}", m) for i in range(4)]
        (d / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs))
        (d / "run.json").write_text(json.dumps({"provenance": {"argv": ["ablate", "x"]}}))
        backend = ab.parse_vlm_set(f"sim:{slug.split('-')[1]}@{priced}")[0]
        from acejax.perception.pricing import PriceTable
        rows.append(ab.vlm_row(backend, f"simulated-{slug}", recs, "eqa", PriceTable(),
                               config="ace"))
    argv = ["ablate", "--suite", "aeqa-184", "--vlm-set", "sim:strong@gpt-4o,sim:weak@qwen3-vl-32b"]
    (run / "table7.json").write_text(json.dumps({"rows": rows, "suite": "aeqa-184",
                                                 "wall_s": 1200.0, "device": "cpu: test",
                                                 "argv": argv}))
    (run / "table7.md").write_text(ab.vlm_markdown(rows))
    (run / "table7_paper.md").write_text(ab.vlm_paper_markdown(rows))
    root = tmp_path / "paper"
    dest = mod.publish(run, root)
    assert (dest / "table7.json").is_file() and (dest / "table7_paper.md").is_file()
    assert (dest / "vlm" / "sim-weak" / "run.json").is_file()
    assert (dest / "vlm" / "sim-weak" / "episodes.jsonl.gz").is_file()
    text = mod.readme(root)
    assert f"`acejax {' '.join(argv)}`" in text and "20 min wall on cpu: test" in text
    assert "| eqa | sim:weak | qwen3-vl-32b | 50.5 | 25.0 [" in text
    assert "0 Δs" in text
