"""Start an ``acejax ablate`` run folder from the records of earlier runs of the same jobs.

    python experiments/seed_ablate_folder.py --table 5 --out runs/paper/table5-goat278/seed-0 \\
        runs/paper/table3-goat278-v4 runs/paper/goat278-no-dp
    acejax ablate --suite goat-278 --table 5 --vlm-seeds 0 --batch 64 \\
        --out runs/paper/table5-goat278 --resume

A paper table shares rows with others (blind, the baselines, ACE and the oracle appear in
Tables 3, 5 and 6 alike), and on this CPU a goat-278 row is an hour. This copies the records of
the table's configurations from finished runs (``acejax run`` or ``acejax ablate`` folders,
sharded or not) into OUT with the ``run.json`` that ``acejax ablate --table N`` writes, so
that ``--resume`` runs only the rows no source holds and then builds the table. The records
are the ones a fresh ``acejax ablate`` would write: a record depends on its job and the run's
settings, not on the other jobs of its batch (tests/run: sharded runs equal one process,
``ablate`` equals ``run``), except for its VLM cache-hit counts, which depend on what the
other jobs had asked before. A source run by older code keeps that code's token counts where
prompt wording changed since (NOTES.md, #17: ACE on ovon kept every decision and outcome).

Refused: sources whose settings differ from each other (suite, batch, budgets, resolution,
VLM, seed, episodes: give ``acejax ablate`` the same ones) or whose simulated VLM is another
version than this code's, unless ``--accept-version V`` names it (for rows that version change
did not touch; say which in the table's notes), and a job found in two sources.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from acejax.eval.ablation import methods_for
from acejax.perception.simulated.backend import SIM_VERSION
from acejax.run.experiment import JUDGE_KEYS, MANIFEST_KEYS
from acejax.run.manifest import PROVENANCE, RUN_JSON
from acejax.run.records import RecordFileError, read_run_records

# what `acejax ablate` compares on --resume (manifest_of, plus the budgets it adds), but methods
SETTINGS = MANIFEST_KEYS + ("budget_eqa", "budget_goal") + JUDGE_KEYS


def _versions(prov: dict) -> set:
    """Simulated-VLM versions named by a run's provenance (its latest invocation and first)."""
    out = set()
    for p in (prov, prov.get("first") or {}):
        v = (p.get("vlm_backend") or {}).get("version")
        if v is not None:
            out.add(v)
    return out


def _records(src: Path) -> list[dict]:
    path = src / "episodes.jsonl"
    if not path.is_file():
        raise SystemExit(f"{src}: no episodes.jsonl (a sharded run's merged records are written "
                         "when it finishes)")
    try:
        return read_run_records(path)
    except RecordFileError as e:
        raise SystemExit(str(e)) from None


def seed(out: Path, table: int, sources: list[Path], accept: set[int],
         rows: list[str] | None = None) -> dict[str, int]:
    """Write OUT/run.json and OUT/episodes.jsonl for Table ``table`` (``rows``: only these, as
    ablate's ``--rows``); returns records per configuration."""
    methods = methods_for([table], rows)
    settings, provs, records, origin = None, [], [], {}
    for src in sources:
        run = json.loads((src / RUN_JSON).read_text())
        prov = run.get(PROVENANCE) or {}
        mine = {k: run[k] for k in SETTINGS if k in run}
        if settings is None:
            settings = mine
        elif mine != settings:
            diff = sorted(k for k in set(mine) | set(settings) if mine.get(k) != settings.get(k))
            raise SystemExit(f"{src}: other settings than {sources[0]} ({', '.join(diff)})")
        other = _versions(prov) - {SIM_VERSION} - accept
        if other:
            raise SystemExit(f"{src}: simulated VLM version {sorted(other)}, this code's is "
                             f"{SIM_VERSION} (--accept-version for rows it did not change)")
        taken = []
        for r in _records(src):
            if r["config"] not in methods:
                continue
            if r["job_id"] in origin:
                raise SystemExit(f"{r['job_id']}: in {origin[r['job_id']]} and in {src}")
            origin[r["job_id"]] = src
            records.append({**r, "config_index": methods.index(r["config"])})
            taken.append(r["config"])
        provs.append({"folder": str(src), "configs": sorted(set(taken), key=methods.index),
                      "provenance": prov})
    out.mkdir(parents=True, exist_ok=True)
    if any((out / n).exists() for n in (RUN_JSON, "episodes.jsonl", "checkpoints", "shards")):
        raise SystemExit(f"{out} already holds a run")
    run_json = {**settings, "command": "ablate", "methods": methods, "price_model": None,
                PROVENANCE: {"command": "seed_ablate_folder", "argv": sys.argv[1:],
                             "seeded_from": provs}}
    records.sort(key=lambda r: (r["config_index"], r["job_id"]))
    (out / "episodes.jsonl").write_text("".join(json.dumps(r, sort_keys=True) + "\n"
                                                for r in records))
    (out / RUN_JSON).write_text(json.dumps(run_json, indent=1, sort_keys=True))
    counts = {m: 0 for m in methods}
    for r in records:
        counts[r["config"]] += 1
    return counts


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("sources", nargs="+", type=Path, help="finished run folders")
    p.add_argument("--table", type=int, required=True, help="the paper table OUT is for")
    p.add_argument("--rows", help="only these rows of the table (as ablate's --rows)")
    p.add_argument("--out", type=Path, required=True, help="new ablate folder (a seed's)")
    p.add_argument("--accept-version", type=int, action="append", default=[],
                   help="also take sources whose simulated VLM had this version")
    a = p.parse_args(argv)
    rows = [r.strip() for r in a.rows.split(",") if r.strip()] if a.rows else None
    counts = seed(a.out, a.table, a.sources, set(a.accept_version), rows)
    for m, n in counts.items():
        print(f"{m:>14}: {n} records{'' if n else ' (to run)'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
