"""Shards of a run: a job list split into N parts, each run in its own folder, merged back.

A suite (``acejax run``) or a sweep grid (``acejax sweep``) is a list of jobs; sharding splits
it so that independent workers (Ray tasks, ``acejax.run.distributed``) can run the parts, each
as an ordinary resumable run in ``OUT/shards/<k>/``, and the merge gives ``OUT/episodes.jsonl``
holding every job exactly once.

Split (:func:`split_jobs`): deterministic, every job in exactly one shard. The unit is an
*episode* (all configurations of one episode together: their first observations are identical,
so the requests they share are deduplicated or cached inside one shard instead of paid once per
shard); with fewer episodes than shards the unit is a job. Units go longest first (expected
cost = decision-step budget × (sub)tasks) to the least loaded shard, ties to the lowest index.
Inside a shard the jobs keep the order of the full list (longest first for continuous batching).

Plan (:class:`ShardPlan`, ``OUT/shards/plan.json``): which jobs each shard runs and the settings
the results depend on; a resumed run must recompute the same plan, so shards of different runs
never mix. Merge (:func:`merge_records`): refuses a record in the wrong shard, a job recorded
twice and a job missing, each error naming the shard's file and the job ids.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping

from acejax.config import ConfigError
from acejax.run.jobs import Job

PLAN_VERSION = 1


class ShardError(ConfigError):
    """A plan that does not match the stored one, or shard results that cannot be merged."""


class ShardMergeError(ShardError):
    """Shard results with a job recorded twice, a job missing, or a job in the wrong shard."""


def job_cost(job: Job, budget_eqa: int, budget_goal: int) -> int:
    """Expected cost of ``job`` in decision steps: its step budget times its (sub)tasks (a
    GOAT episode chains ``len(goals)`` subtasks, each with the goal budget)."""
    if job.answer_oriented:
        return int(budget_eqa)
    return int(budget_goal) * max(len(job.goals), 1)


def split_jobs(jobs: list[Job], n: int, budget_eqa: int, budget_goal: int) -> list[list[Job]]:
    """``jobs`` in at most ``n`` non-empty shards balanced by :func:`job_cost` (module docstring);
    fewer than ``n`` when there are fewer jobs. Deterministic in the job list."""
    if n < 1:
        raise ShardError(f"shards={n}: must be >= 1")
    ids = [j.job_id for j in jobs]
    if len(set(ids)) != len(ids):
        raise ShardError("jobs: job ids must be unique")
    pos = {j.job_id: i for i, j in enumerate(jobs)}
    by_episode: dict[str, list[Job]] = {}
    for j in jobs:
        by_episode.setdefault(j.episode_id, []).append(j)
    units = list(by_episode.values()) if len(by_episode) >= n else [[j] for j in jobs]
    n = min(n, len(units))
    cost = [sum(job_cost(j, budget_eqa, budget_goal) for j in u) for u in units]
    order = sorted(range(len(units)), key=lambda u: (-cost[u], pos[units[u][0].job_id]))
    load = [0] * n
    parts: list[list[Job]] = [[] for _ in range(n)]
    for u in order:
        k = min(range(n), key=lambda s: (load[s], s))
        load[k] += cost[u]
        parts[k].extend(units[u])
    return [sorted(p, key=lambda j: pos[j.job_id]) for p in parts]


@dataclass(frozen=True)
class ShardPlan:
    """Every job id in run order, the job ids of each shard (in run order) and the settings
    the results depend on."""

    order: tuple[str, ...]
    shards: tuple[tuple[str, ...], ...]
    settings: dict

    def __post_init__(self):
        flat = [j for s in self.shards for j in s]
        if sorted(flat) != sorted(self.order) or len(set(flat)) != len(flat):
            raise ShardError("shard plan: every job must be in exactly one shard")

    def owner(self) -> dict[str, int]:
        """job id -> shard index."""
        return {j: k for k, s in enumerate(self.shards) for j in s}

    def to_json(self) -> dict:
        return {"version": PLAN_VERSION, "settings": self.settings, "order": list(self.order),
                "shards": [list(s) for s in self.shards]}

    @classmethod
    def from_json(cls, d: dict, where: str = "plan") -> "ShardPlan":
        if not isinstance(d, dict) or d.get("version") != PLAN_VERSION:
            raise ShardError(f"{where}: not a shard plan of version {PLAN_VERSION}")
        try:
            order = tuple(str(j) for j in d["order"])
            shards = tuple(tuple(str(j) for j in s) for s in d["shards"])
            settings = dict(d["settings"])
        except (KeyError, TypeError) as e:
            raise ShardError(f"{where}: field {e} missing or malformed") from None
        try:
            return cls(order, shards, settings)
        except ShardError as e:
            raise ShardError(f"{where}: {e}") from None


def make_plan(jobs: list[Job], parts: list[list[Job]], settings: Mapping) -> ShardPlan:
    """The plan of ``jobs`` split into ``parts`` (:func:`split_jobs`) under ``settings`` (JSON
    values)."""
    return ShardPlan(tuple(j.job_id for j in jobs), tuple(tuple(j.job_id for j in p) for p in parts),
                     json.loads(json.dumps(dict(settings), sort_keys=True)))


def shard_dir(out, k: int) -> Path:
    return Path(out) / "shards" / str(k)


def plan_path(out) -> Path:
    return Path(out) / "shards" / "plan.json"


def check_plan(out, plan: ShardPlan, resume: bool) -> None:
    """Store ``plan`` in ``OUT/shards/plan.json``; with ``resume``, refuse a plan that differs
    from the stored one (other jobs, another shard count or other settings). Without
    ``resume``, refuse an existing plan (shards of an earlier run are there)."""
    path = plan_path(out)
    if path.exists():
        if not resume:
            raise ShardError(f"{path} exists (shards of an earlier run): pass --resume to "
                             "continue it, or choose another output folder")
        try:
            old = ShardPlan.from_json(json.loads(path.read_text()), str(path))
        except json.JSONDecodeError as e:
            raise ShardError(f"{path}: not valid JSON ({e})") from None
        if old.settings != plan.settings:
            diff = sorted(k for k in set(old.settings) | set(plan.settings)
                          if old.settings.get(k) != plan.settings.get(k))
            raise ShardError(f"{path}: --resume with different settings ({', '.join(diff)}); "
                             "use the original arguments or another output folder")
        if (old.order, old.shards) != (plan.order, plan.shards):
            raise ShardError(f"{path}: --resume would split the jobs differently (stored: "
                             f"{len(old.shards)} shards of {len(old.order)} jobs; now: "
                             f"{len(plan.shards)} shards of {len(plan.order)} jobs); use the "
                             "original --shards, suite, episodes and configurations")
        return
    write_json_atomic(path, plan.to_json())


def stored_shard_count(out) -> int | None:
    """The shard count of the plan in OUT (None without one)."""
    path = plan_path(out)
    if not path.exists():
        return None
    try:
        return len(ShardPlan.from_json(json.loads(path.read_text()), str(path)).shards)
    except json.JSONDecodeError as e:
        raise ShardError(f"{path}: not valid JSON ({e})") from None


def shard_complete(plan: ShardPlan, k: int, records: Iterable[dict]) -> bool:
    """Whether ``records`` hold every job of shard ``k``."""
    return set(plan.shards[k]) <= {r.get("job_id") for r in records}


def merge_records(plan: ShardPlan, shard_records: Mapping[int, list[dict]],
                  where=None) -> list[dict]:
    """Every shard's records in one list, in the run's job order (``plan.order``).

    ``where(k)`` names shard k's file in errors. Raises :class:`ShardMergeError` if a shard is
    absent, a record names a job of another shard or of no shard, a job is recorded twice
    (within or across shards) or a job has no record."""
    where = where or (lambda k: f"shard {k}")
    owner = plan.owner()
    missing_shards = [k for k in range(len(plan.shards)) if k not in shard_records]
    if missing_shards:
        raise ShardMergeError(f"no results for shard(s) {missing_shards} of {len(plan.shards)}")
    seen: dict[str, int] = {}
    by_id: dict[str, dict] = {}
    for k in sorted(shard_records):
        for r in shard_records[k]:
            jid = r.get("job_id")
            if jid not in owner:
                raise ShardMergeError(f"{where(k)}: record {jid!r} is no job of this run's plan")
            if owner[jid] != k:
                raise ShardMergeError(f"{where(k)}: record {jid!r} belongs to shard {owner[jid]}")
            if jid in seen:
                first = where(seen[jid])
                raise ShardMergeError(f"{where(k)}: job {jid!r} recorded twice (first in "
                                      f"{first}); a job must have exactly one record")
            seen[jid] = k
            by_id[jid] = r
    lost = [j for j in plan.order if j not in by_id]
    if lost:
        ks = sorted({owner[j] for j in lost})
        raise ShardMergeError(f"{len(lost)} job(s) without a record ({', '.join(lost[:5])}"
                              f"{', ...' if len(lost) > 5 else ''}) in {', '.join(where(k) for k in ks)}")
    return [by_id[j] for j in plan.order]


def write_records_atomic(path, records: list[dict]) -> None:
    """``records`` as episodes.jsonl lines (the format of ``RecordWriter``), written to a temp
    file and renamed, so a reader never sees half of it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as f:
        for r in records:
            f.write(json.dumps(r, sort_keys=True, allow_nan=False) + "\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_json_atomic(path, obj) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(obj, indent=1, sort_keys=True))
    os.replace(tmp, path)
