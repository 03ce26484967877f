"""Shards of a suite or sweep as Ray tasks: ``acejax run/sweep --ray ADDRESS [--shards N]``,
or as processes of this machine without Ray (``--ray processes``).

The job list is split by :func:`acejax.run.shards.split_jobs`; each shard is one Ray task
(:func:`run_shard`, ``num_gpus``/``num_cpus`` per task) that runs an ordinary resumable
:class:`~acejax.run.driver.Evaluator` in ``OUT/shards/<k>/`` with its own
``episodes.jsonl`` and orbax checkpoints. A shard always resumes its folder, so Ray re-running
it after its worker died (``retries``) continues where it stopped, and ``--resume`` on the whole
run re-submits only the shards whose records are incomplete. Each task runs in a fresh worker
process (``max_calls=1``): JAX binds to the devices Ray assigned (``CUDA_VISIBLE_DEVICES``) when
it is first imported, so a process must not serve two shards.

``--ray processes`` runs the same shards as fresh processes of this machine (spawned, one
shard a process, its outcome left in ``OUT/shards/<k>/result.pkl``), all at once: for a host
whose cores outnumber what one process's Python keeps busy, e.g. one GPU with sixteen cores,
where a run is bound by its host half. With a GPU each process gets ``1/shards`` of its
memory (less 10%); a shard whose process died is run again ``retries`` times, resuming its
folder.

When every shard has finished, :func:`run_sharded` merges the records into ``OUT/episodes.jsonl``
(every job exactly once, in the run's job order; duplicates or missing jobs are refused) and the
per-shard queue counters into ``OUT/vlm_counters.json``; the caller writes the summary exactly
as a single-process run does.

VLM reply cache (content-keyed, so sharing and uniting are both safe):

- ``shared``: every shard opens one SQLite WAL file (``--cache`` or ``OUT/vlm-cache.sqlite``);
  SQLite serialises the writers of one host. WAL needs shared memory, so this is for shards on
  one host only (a network filesystem does not qualify).
- ``per-shard``: shard k keeps ``OUT/shards/<k>/vlm-cache.sqlite`` on its worker, seeded with
  the entries OUT's cache already holds; its entries come back with its results and are
  united into OUT's cache (:func:`acejax.perception.cache.union_caches` semantics).
- ``auto`` (default): ``shared`` when the cluster is one node on the driver's host, else
  ``per-shard``.

Records and counters also come back through Ray, so hosts need no shared filesystem; the
driver stores them under its own ``OUT/shards/<k>/``. Every node needs acejax (same version)
and, for ``--vlm openai``, its own ``OPENAI_API_KEY``; credentials never travel with the work.
This module imports neither Ray nor JAX at import time.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import socket
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from acejax.config import ConfigError
from acejax.run.jobs import Job
from acejax.run.shards import (ShardError, check_plan, make_plan, merge_records, plan_path,
                               shard_complete, shard_dir, split_jobs, stored_shard_count,
                               write_json_atomic, write_records_atomic)

CACHE_MODES = ("auto", "shared", "per-shard")
PROCESSES = "processes"  # --ray value: shards as local processes, no Ray
INSTALL_HINT = "pip install 'acejax[ray]'"
COUNTERS_SCOPE = ("requests answered by the completed invocations of every shard, summed over "
                  "shards (an invocation killed before its end is missing; per-episode "
                  "vlm_sources always cover the whole run)")


class RayUnavailableError(ConfigError):
    """``--ray`` was asked for but Ray is not installed."""


class ShardFailedError(ShardError):
    """One or more shards ended with an error; the finished ones are kept for ``--resume``."""


def require_ray():
    """The ``ray`` module, or a :class:`RayUnavailableError` saying how to install it."""
    try:
        import ray
    except ImportError:
        raise RayUnavailableError(f"--ray needs Ray, which is not installed: {INSTALL_HINT} "
                                  "(or pip install ray)") from None
    return ray


# ---------------------------------------------------------------------------- options


@dataclass(frozen=True)
class RayOptions:
    """How to run shards on Ray.

    address: passed to ``ray.init``: "auto" (a cluster started with ``ray start``), "local"
        (start one on this machine), "HOST:PORT" or "ray://HOST:10001" (Ray client); or
        "processes" (:data:`PROCESSES`: no Ray, a process of this machine per shard).
    shards: number of shards; None: the stored plan's on resume, else as many as the cluster
        fits (GPUs / gpus, or CPUs / cpus; processes: this machine's CPUs / cpus).
    gpus, cpus: Ray resources of one shard task; gpus None: 1 if the cluster has GPUs, else 0.
        A fraction of a GPU limits JAX's preallocation to that fraction (less 10%).
    cache: "auto", "shared" or "per-shard" (module docstring).
    retries: times Ray re-runs a shard whose worker process died (each run resumes its folder).
    """

    address: str = "auto"
    shards: int | None = None
    gpus: float | None = None
    cpus: float = 1.0
    cache: str = "auto"
    retries: int = 2

    def __post_init__(self):
        if not self.address:
            raise ConfigError("--ray: needs an address (auto, local, HOST:PORT or ray://HOST:PORT)")
        if self.shards is not None and (not isinstance(self.shards, int) or self.shards < 1):
            raise ConfigError(f"--shards={self.shards!r}: must be an integer >= 1")
        if self.gpus is not None and not (math.isfinite(self.gpus) and self.gpus >= 0):
            raise ConfigError(f"--shard-gpus={self.gpus!r}: must be >= 0")
        if not (math.isfinite(self.cpus) and self.cpus > 0):
            raise ConfigError(f"--shard-cpus={self.cpus!r}: must be > 0")
        if self.cache not in CACHE_MODES:
            raise ConfigError(f"--shard-cache={self.cache!r}: one of {', '.join(CACHE_MODES)}")
        if not isinstance(self.retries, int) or self.retries < 0:
            raise ConfigError(f"--shard-retries={self.retries!r}: must be an integer >= 0")


RAY_DEFAULTS = {"ray": None, "shards": None, "shard_gpus": None, "shard_cpus": None,
                "shard_cache": None, "shard_retries": None}


def add_ray_arguments(p) -> None:
    """``--ray`` and the shard options (defaults None, so experiment files can set them)."""
    p.add_argument("--ray", default=None, metavar="ADDRESS",
                   help="run shards of the job list as Ray tasks: auto (a running cluster), "
                        "local (start one here), HOST:PORT or ray://HOST:PORT (needs "
                        "acejax[ray]); or processes: one process of this machine per shard, "
                        "all at once, without Ray")
    p.add_argument("--shards", type=int, default=None,
                   help="number of shards for --ray (default: what the cluster fits)")
    p.add_argument("--shard-gpus", type=float, default=None,
                   help="GPUs per shard task (default 1 if the cluster has GPUs, else 0)")
    p.add_argument("--shard-cpus", type=float, default=None, help="CPUs per shard task (1)")
    p.add_argument("--shard-cache", default=None, choices=CACHE_MODES,
                   help="VLM cache of the shards: one shared SQLite file (one host) or one per "
                        "shard united into OUT's afterwards (default auto)")
    p.add_argument("--shard-retries", type=int, default=None,
                   help="Ray re-runs of a shard whose worker died, each resuming it (2)")


def ray_options(settings) -> RayOptions | None:
    """RayOptions from a settings dict or argparse namespace (None without ``ray``)."""
    get = settings.get if isinstance(settings, dict) else (lambda k: getattr(settings, k, None))
    if not get("ray"):
        return None
    d = RayOptions()
    pick = lambda k, default: default if get(k) is None else get(k)
    return RayOptions(address=str(get("ray")), shards=get("shards"), gpus=get("shard_gpus"),
                      cpus=float(pick("shard_cpus", d.cpus)), cache=pick("shard_cache", d.cache),
                      retries=pick("shard_retries", d.retries))


@dataclass(frozen=True)
class VLMSpec:
    """What ``acejax.run.commands.build_queue`` needs to build a shard's queue."""

    vlm: str = "sim"
    model: str | None = None
    base_url: str | None = None
    seed: int = 0
    judge_model: str | None = None  # LLM-Match judge (acejax.perception.judging)
    judge_base_url: str | None = None


# ---------------------------------------------------------------------------- one shard


@dataclass(frozen=True)
class ShardWork:
    """What every shard shares (one object in Ray's store)."""

    bank: Any  # SceneBank
    sim: Any  # SimConfig
    configs: tuple  # ACEConfig per config_index
    settings: Any  # RunSettings
    vlm: VLMSpec
    cache: str = "shared"  # "shared" or "per-shard"
    shared_cache: str | None = None  # the file every shard opens when cache == "shared"
    seed_rows: tuple = ()  # entries a per-shard cache starts with (ResponseCache.rows())
    env: tuple = ()  # (name, value) set in the worker before JAX is imported


@dataclass(frozen=True)
class ShardTask:
    index: int
    folder: str  # absolute; created on the worker
    jobs: tuple[Job, ...]


@dataclass
class ShardResult:
    index: int
    records: list
    counters: list  # VLMQueue.counter_table rows, summed over this shard's invocations
    cache_rows: list | None  # per-shard cache entries (None with a shared cache)
    host: str
    pid: int
    attempt: int
    wall_s: float
    max_rss_mb: float  # peak resident memory of the worker process


def run_shard(work: ShardWork, task: ShardTask) -> ShardResult:
    """Run (or resume) one shard in ``task.folder``; the body of a Ray task, callable directly."""
    t0 = time.time()
    for name, value in work.env:
        os.environ[name] = value
    from acejax import compile_cache
    compile_cache.enable()  # a fresh worker per shard: load what earlier shards compiled
    folder = Path(task.folder)
    folder.mkdir(parents=True, exist_ok=True)
    attempt = _note_attempt(folder)
    from acejax.perception.cache import ResponseCache
    from acejax.run.commands import build_queue
    from acejax.run.driver import Evaluator
    if work.cache == "shared":
        cache_path = Path(work.shared_cache)
    else:
        cache_path = folder / "vlm-cache.sqlite"
        if work.seed_rows:
            with ResponseCache(cache_path) as c:
                c.add_rows(work.seed_rows)
    queue = build_queue(work.vlm.vlm, work.bank, work.vlm.model, work.vlm.base_url,
                        work.vlm.seed, cache_path, judge_model=work.vlm.judge_model,
                        judge_base_url=work.vlm.judge_base_url)
    try:
        ev = Evaluator(list(task.jobs), list(work.configs), queue, work.bank, work.sim, folder,
                 dataclasses.replace(work.settings, progress=False))
        records = ev.run(resume=True)  # a fresh folder resumes nothing
        counters = _accumulate_counters(folder / "vlm_counters.json", queue.counter_table())
    finally:
        queue.close()
    rows = None
    if work.cache == "per-shard":
        with ResponseCache(cache_path) as c:
            rows = c.rows()
    import resource
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux: KiB
    return ShardResult(task.index, records, counters, rows, socket.gethostname(), os.getpid(),
                       attempt, time.time() - t0, rss_mb)


def _note_attempt(folder: Path) -> int:
    """Count this run of the shard in ``worker.json`` (host, pid: where it runs now)."""
    path = folder / "worker.json"
    attempt = 1
    if path.exists():
        try:
            attempt = int(json.loads(path.read_text()).get("attempt", 0)) + 1
        except (ValueError, AttributeError):
            attempt = 1
    write_json_atomic(path, {"attempt": attempt, "host": socket.gethostname(),
                             "pid": os.getpid(), "started": time.time()})
    return attempt


def _accumulate_counters(path: Path, rows: list[dict]) -> list[dict]:
    from acejax.run.sweep import merge_counters
    if path.exists():
        rows = merge_counters(json.loads(path.read_text()).get("kinds", []), rows)
    write_json_atomic(path, {"scope": "requests answered by the completed invocations of this "
                                      "shard", "kinds": rows})
    return rows


# ---------------------------------------------------------------------------- the driver


@dataclass
class ShardedRun:
    """Merged results of a sharded run and what each shard did in this invocation."""

    records: list[dict]
    counters: list[dict]  # per-kind rows plus "total" (VLMQueue.counter_table form)
    shards: list[dict]  # {index, jobs, status: "ran" | "done", host, attempt, wall_s}
    cache_mode: str
    cache_union: Any = None  # UnionStats of the per-shard caches united into OUT's

    def totals(self) -> dict:
        return next((r for r in self.counters if r["kind"] == "total"), {})


def connect(address: str) -> bool:
    """``ray.init(address)`` unless Ray is already initialised; True if this call connected
    (the caller then shuts Ray down)."""
    ray = require_ray()
    if ray.is_initialized():
        return False
    try:
        ray.init(address=address)
    except (ConnectionError, RuntimeError, ValueError) as e:
        raise ShardError(f"--ray {address}: cannot connect to a Ray cluster ({e})") from None
    return True


def _single_host(ray, address: str) -> bool:
    if address.startswith("ray://"):
        return False  # Ray client: the driver's filesystem is not the cluster's
    nodes = [n for n in ray.nodes() if n.get("Alive")]
    here = ray.util.get_node_ip_address()
    return len(nodes) == 1 and nodes[0].get("NodeManagerAddress") == here


def run_sharded(jobs: list[Job], configs, bank, sim, settings, out, vlm: VLMSpec,
                options: RayOptions, *, resume: bool = False, cache_path=None,
                plan_settings: dict | None = None, log=sys.stderr) -> ShardedRun:
    """Run ``jobs`` in shards on Ray and merge them into ``OUT/episodes.jsonl``.

    ``plan_settings`` (JSON values) are what the results depend on; a resumed run must pass
    the same ones and split the same way (``OUT/shards/plan.json``). ``cache_path``: OUT's
    reply cache (default ``OUT/vlm-cache.sqlite``). Raises :class:`ShardFailedError` when a
    shard fails (after Ray's retries); finished shards stay on disk for ``resume``."""
    from acejax.perception.cache import ResponseCache, UnionStats, union_caches
    from acejax.run.records import read_records
    from acejax.run.sweep import merge_counters
    processes = options.address == PROCESSES
    ray = None if processes else require_ray()
    if not jobs:
        raise ShardError("a sharded run needs at least one job")
    if bank.boxes is None:
        # Warp meshes live in one process's memory: a worker would have to load the scans
        # itself, which a shard does not do yet.
        raise ShardError("--ray runs procedural scenes only: mesh scenes (--suite files) hold "
                         "Warp meshes of this process; run them without --ray")
    out = Path(out).absolute()
    out.mkdir(parents=True, exist_ok=True)
    if not resume and (out / "episodes.jsonl").exists():
        raise ShardError(f"{out}/episodes.jsonl exists: pass --resume or another output folder")
    if resume and (out / "episodes.jsonl").exists() and not plan_path(out).exists():
        raise ShardError(f"{out} holds a run that was not sharded (no {plan_path(out).name} in "
                         f"{plan_path(out).parent}); resume it without --ray")
    owner = False if processes else connect(options.address)
    try:
        n = options.shards or (stored_shard_count(out) if resume else None)
        if processes:
            if n is None:
                n = max(1, int((os.cpu_count() or 1) / options.cpus + 1e-9))
            gpus = options.gpus
            if gpus is None:  # the processes share this machine's accelerator, if any
                import jax
                gpus = 1.0 / n if jax.default_backend() != "cpu" else 0.0
        else:
            resources = ray.cluster_resources()
            gpus = options.gpus
            if gpus is None:
                gpus = 1.0 if resources.get("GPU", 0) > 0 else 0.0
            for res, need in (("GPU", gpus), ("CPU", options.cpus)):
                if need > resources.get(res, 0):
                    log.write(f"acejax: warning: a shard asks for {need:g} {res} but the Ray "
                              f"cluster has {resources.get(res, 0):g}; shards wait until nodes "
                              "with enough join\n")
            if n is None:
                fit = resources.get("GPU", 0) / gpus if gpus > 0 else \
                    resources.get("CPU", 1) / options.cpus
                n = max(1, int(fit + 1e-9))
        parts = split_jobs(jobs, n, settings.budget_eqa, settings.budget_goal)
        plan = make_plan(jobs, parts, dict(plan_settings or {}))
        check_plan(out, plan, resume)
        mode = options.cache
        if mode == "auto":
            mode = "shared" if processes or _single_host(ray, options.address) else "per-shard"
        dest = Path(cache_path).absolute() if cache_path else out / "vlm-cache.sqlite"
        ResponseCache(dest).close()  # created once here, not by shards racing each other

        local = {k: shard_dir(out, k) for k in range(len(parts))}
        done = {k for k in local
                if shard_complete(plan, k, read_records(local[k] / "episodes.jsonl"))}
        pending = [k for k in local if k not in done]
        info = {k: {"index": k, "jobs": len(parts[k]), "status": "done" if k in done else "ran"}
                for k in local}
        union = UnionStats()
        if pending:
            seed = ()
            if mode == "per-shard":
                with ResponseCache(dest) as c:
                    seed = tuple(c.rows())
            env = ()
            if 0 < gpus < 1:
                env = (("XLA_PYTHON_CLIENT_MEM_FRACTION", f"{0.9 * gpus:.3f}"),)
            work = ShardWork(bank, sim, tuple(configs), settings, vlm, mode, str(dest), seed, env)
            venue = "processes of this machine (" if processes else f"Ray ({options.address}; "
            log.write(f"acejax: {len(parts)} shards on {venue}{gpus:g} GPU, "
                      f"{options.cpus:g} CPU each; {mode} VLM cache): running "
                      f"{', '.join(str(k) for k in pending)}"
                      + (f"; {len(done)} finished before" if done else "") + "\n")
            if processes:
                union = _run_processes(work, parts, local, pending, options, dest, info, log)
            else:
                union = _submit_and_wait(ray, work, parts, local, pending, gpus, options, dest,
                                         info, log)
        earlier = [local[k] / "vlm-cache.sqlite" for k in sorted(done)
                   if (local[k] / "vlm-cache.sqlite").exists()]
        if mode == "per-shard" and earlier:
            # Shards an earlier invocation finished (it may have died before uniting them;
            # a union is idempotent).
            union = union + union_caches(dest, earlier)
        where = lambda k: str(local[k] / "episodes.jsonl")
        records = merge_records(plan, {k: read_records(local[k] / "episodes.jsonl") for k in local},
                                where)
        counters: list[dict] = []
        for k in sorted(local):
            p = local[k] / "vlm_counters.json"
            if p.exists():
                counters = merge_counters(counters, json.loads(p.read_text()).get("kinds", []))
        write_records_atomic(out / "episodes.jsonl", records)
        write_json_atomic(out / "vlm_counters.json", {"scope": COUNTERS_SCOPE, "kinds": counters})
        return ShardedRun(records, counters, [info[k] for k in sorted(info)], mode,
                          union if mode == "per-shard" else None)
    finally:
        if owner:
            ray.shutdown()


def _submit_and_wait(ray, work, parts, local, pending, gpus, options, dest, info, log):
    """Submit the pending shards, store each result as it comes; raise if any failed."""
    from acejax.perception.cache import UnionStats
    remote = ray.remote(max_calls=1)(run_shard)
    work_ref = ray.put(work)
    refs = {}
    for k in pending:
        task = ShardTask(k, str(local[k]), tuple(parts[k]))
        refs[remote.options(num_cpus=options.cpus, num_gpus=gpus, max_retries=options.retries,
                            retry_exceptions=False, name=f"acejax-shard-{k}").remote(
            work_ref, task)] = k
    union, failed = UnionStats(), {}
    waiting = list(refs)
    try:
        while waiting:
            ready, waiting = ray.wait(waiting, num_returns=1)
            k = refs[ready[0]]
            try:
                res: ShardResult = ray.get(ready[0])
            except Exception as e:  # a task error or a worker that died past its retries
                failed[k] = _reason(e)
                log.write(f"acejax: shard {k} failed: {failed[k]}\n")
                continue
            union = union + _store_result(res, local[k], dest, info[k], log)
    except BaseException:
        for ref in waiting:
            ray.cancel(ref, force=True)
        raise
    _raise_failed(failed, parts)
    return union


def _store_result(res: ShardResult, folder: Path, dest: Path, info: dict, log):
    """Keep one finished shard's records, counters and (per-shard) cache entries; returns the
    UnionStats of uniting its cache into ``dest``."""
    from acejax.perception.cache import ResponseCache, UnionStats
    from acejax.run.records import read_records
    union = UnionStats()
    if res.cache_rows is not None:
        with ResponseCache(dest) as c:
            union = c.add_rows(res.cache_rows)
    write_json_atomic(folder / "vlm_counters.json",
                      {"scope": "requests answered by the completed invocations of this shard",
                       "kinds": res.counters})
    if read_records(folder / "episodes.jsonl") != res.records:
        write_records_atomic(folder / "episodes.jsonl", res.records)  # no shared FS
    info.update(host=res.host, attempt=res.attempt, wall_s=round(res.wall_s, 1),
                max_rss_mb=round(res.max_rss_mb))
    log.write(f"acejax: shard {res.index}: {len(res.records)} episodes on {res.host} in "
              f"{res.wall_s:.0f} s (run {res.attempt}, peak {res.max_rss_mb:.0f} MB)\n")
    return union


def _raise_failed(failed: dict, parts) -> None:
    if failed:
        lines = "; ".join(f"shard {k} ({len(parts[k])} jobs): {r}" for k, r in sorted(failed.items()))
        raise ShardFailedError(f"{len(failed)} of {len(parts)} shards failed ({lines}); the "
                               "finished shards are kept: rerun with --resume to re-submit the "
                               "others, each resuming its folder")


def _shard_process(env: tuple, work_blob: bytes, task: ShardTask, body) -> None:
    """Entry of a shard's process (``--ray processes``): set the shard's environment, then
    unpickle its work (which starts JAX), run ``body`` (:func:`run_shard`) and leave the
    outcome in ``FOLDER/result.pkl``: ("ok", ShardResult) or ("error", reason)."""
    import pickle
    for name, value in env:
        os.environ[name] = value
    try:
        outcome = ("ok", body(pickle.loads(work_blob), task))
    except Exception as e:
        outcome = ("error", _reason(e))
    path = Path(task.folder) / "result.pkl"
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(pickle.dumps(outcome))
    os.replace(tmp, path)


def _run_processes(work, parts, local, pending, options, dest, info, log):
    """Run the pending shards as processes of this machine, all at once (spawned: a forked
    JAX is unsafe), storing each result as its process ends. A shard whose process died
    (no result) runs again, resuming its folder, up to ``options.retries`` times; one that
    raised is not retried (as on Ray). Interrupted, the parent ends every shard process."""
    import multiprocessing
    import pickle
    from multiprocessing.connection import wait

    from acejax.perception.cache import UnionStats
    ctx = multiprocessing.get_context("spawn")
    blob = pickle.dumps(work)
    body = run_shard  # looked up now, so a test can stand in for it
    union, failed, runs, procs = UnionStats(), {}, {k: 0 for k in pending}, {}

    def start(k: int) -> None:
        (local[k] / "result.pkl").unlink(missing_ok=True)
        p = ctx.Process(target=_shard_process, name=f"acejax-shard-{k}",
                        args=(work.env, blob, ShardTask(k, str(local[k]), tuple(parts[k])), body))
        p.start()
        procs[k] = p
        runs[k] += 1

    try:
        for k in pending:
            start(k)
        while procs:
            wait([p.sentinel for p in procs.values()])
            for k in [k for k, p in procs.items() if p.exitcode is not None]:
                p = procs.pop(k)
                path = local[k] / "result.pkl"
                if not path.exists():
                    if runs[k] <= options.retries:
                        log.write(f"acejax: shard {k}: its process died (exit code "
                                  f"{p.exitcode}); running it again ({runs[k]} of "
                                  f"{options.retries}), resuming its folder\n")
                        start(k)
                    else:
                        failed[k] = f"its process died (exit code {p.exitcode})"
                        log.write(f"acejax: shard {k} failed: {failed[k]}\n")
                    continue
                status, value = pickle.loads(path.read_bytes())
                path.unlink()
                if status == "ok":
                    union = union + _store_result(value, local[k], dest, info[k], log)
                else:
                    failed[k] = value
                    log.write(f"acejax: shard {k} failed: {value}\n")
    finally:
        for p in procs.values():  # only on an interrupt or error of this process
            p.terminate()
        for p in procs.values():
            p.join()
    _raise_failed(failed, parts)
    return union


def _reason(e: BaseException) -> str:
    cause = getattr(e, "cause", None)
    if isinstance(cause, BaseException):
        e = cause
    text = str(e).strip().splitlines()
    return f"{type(e).__name__}: {text[0] if text else ''}"
