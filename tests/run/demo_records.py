"""Records of a small demo run, kept in ``tests/data/demo_records.jsonl`` so that a speed-up of
the loop can be checked to change no record (``test_driver.py``).

Regenerate only when a change is *meant* to change results (a new simulator version, new
houses), with ``python tests/run/demo_records.py`` from the project root, and say so in the
commit."""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from acejax.config import CameraConfig, SimConfig

SIM = SimConfig(camera=CameraConfig(width=64, height=64))
SETTINGS = dict(batch=3, budget_eqa=4, budget_goal=4, progress=False, checkpoint_every=0)
METHODS = ("ace", "baseline-2", "baseline-1")
PATH = Path(__file__).resolve().parents[1] / "data" / "demo_records.jsonl"


def demo_records(out: Path, suite=None, **settings) -> list[dict]:
    """Records of ACE, Baseline-2 and Baseline-1 on the demo suite (batch 3, 4-step budgets,
    64² agent views; the simulated VLM sees 360² prompts), sorted by job id."""
    from acejax.run.commands import build_queue, jobs_for
    from acejax.run.driver import Evaluator, RunSettings
    from acejax.tasks.suites import build_suite
    suite = suite or build_suite("demo", SIM)
    configs, jobs = jobs_for(suite, list(METHODS))
    queue = build_queue("sim", suite.bank, None, None, 0, out / "cache.sqlite")
    try:
        ev = Evaluator(jobs, configs, queue, suite.bank, SIM, out,
                       RunSettings(**{**SETTINGS, **settings}))
        return sorted(ev.run(), key=lambda r: r["job_id"])
    finally:
        queue.close()


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as tmp:
        recs = demo_records(Path(tmp))
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else PATH
    target.write_text("".join(json.dumps(r, sort_keys=True) + "\n" for r in recs))
    print(f"{len(recs)} records -> {target}")
