"""Declarative experiment files (``experiments/*.toml`` or ``.json``) and the run settings that
``acejax sweep`` and ``acejax ablate`` share.

A file holds the same settings as the command line, by their option names with dashes or
underscores (``suite``, ``episodes``, ``budget``, ``batch``, ``resolution``, ``vlm``, ...), plus
``command`` (which command it is for) and command-specific tables (``[grid]`` for sweeps).
Options given on the command line override the file; the file overrides the defaults.
"""

from __future__ import annotations

import argparse
import json
import math
import tomllib
from pathlib import Path

from acejax.config import CameraConfig, ConfigError, SimConfig


class ExperimentError(ConfigError):
    """An experiment file that cannot be read, or a setting with a bad value."""


# dest -> default; options whose CLI default is None so that a file can fill them in.
RUN_DEFAULTS = {
    "suite": None, "vlm": "sim", "model": None, "base_url": None, "judge_model": None,
    "judge_base_url": None, "batch": 8,
    "episodes": None, "vlm_seed": 0, "budget": None, "resolution": 128, "out": None,
    "cache": None, "checkpoint_every": 10, "devices": None,
    # VLM failure policy (acejax.perception.queue): per-call limit, retries, calls in flight,
    # and the circuit breaker (consecutive failed calls; fallback share of the paid requests
    # once ``vlm_breaker_after`` were paid).
    "vlm_timeout": 60.0, "vlm_retries": 4, "vlm_concurrency": 8, "vlm_max_failures": 5,
    "vlm_max_fallback_rate": 0.05, "vlm_breaker_after": 100,
}
# Checks of the numeric settings: (kind, lowest allowed, what the bound means).
_NUMERIC = {
    "batch": (int, 1), "resolution": (int, 8), "episodes": (int, 1), "vlm_seed": (int, None),
    "budget": (int, 1), "checkpoint_every": (int, 0), "devices": (int, 1),
    "vlm_timeout": (float, 0.001), "vlm_retries": (int, 0), "vlm_concurrency": (int, 1),
    "vlm_max_failures": (int, 1), "vlm_max_fallback_rate": (float, 0.0),
    "vlm_breaker_after": (int, 1),
}
# Settings that do not change results: stored in run.json, not compared on --resume.
NOT_COMPARED = ("out", "cache", "checkpoint_every", "devices", "vlm_timeout", "vlm_retries",
                "vlm_concurrency", "vlm_max_failures", "vlm_max_fallback_rate",
                "vlm_breaker_after", "progress", "resume", "experiment")


def add_run_arguments(p: argparse.ArgumentParser, defaults: dict = RUN_DEFAULTS) -> None:
    """Options of one batched run (defaults resolved by :func:`resolve`; shown in --help)."""
    d = lambda k: f" (default {defaults[k]})" if defaults.get(k) is not None else ""
    p.add_argument("--experiment", default=None, help="TOML/JSON experiment file (experiments/)")
    p.add_argument("--suite", default=None,
                   help="suite name (`acejax list suites`) or procedural:eqa=N,ovon=N,goat=N,"
                        "houses=H,seed=S")
    p.add_argument("--vlm", default=None, help="sim[:strong|medium|weak] or openai" + d("vlm"))
    p.add_argument("--model", default=None, help="model for --vlm openai (default gpt-4o)")
    p.add_argument("--base-url", default=None, help="OpenAI-compatible base URL (vLLM, ...)")
    from acejax.run.commands import add_judge_arguments
    add_judge_arguments(p)
    p.add_argument("--batch", type=int, default=None, help="slots B" + d("batch"))
    p.add_argument("--devices", type=int, default=None,
                   help="shard the slots over the first N local devices (default: one)")
    p.add_argument("--episodes", type=int, default=None,
                   help="first N episodes of the suite (default: all)")
    p.add_argument("--vlm-seed", type=int, default=None, help="simulated VLM seed" + d("vlm_seed"))
    p.add_argument("--budget", type=int, default=None,
                   help="decision steps per (sub)task (default: the suite's)")
    p.add_argument("--resolution", type=int, default=None,
                   help="mapping render size in pixels" + d("resolution"))
    p.add_argument("--out", default=None, help="output folder" + d("out"))
    p.add_argument("--cache", default=None, help="VLM reply cache (default OUT/vlm-cache.sqlite)")
    p.add_argument("--resume", action="store_true",
                   help="continue the run in OUT with the settings it was started with")
    p.add_argument("--checkpoint-every", type=int, default=None,
                   help="steps between checkpoints, 0 for none" + d("checkpoint_every"))
    p.add_argument("--vlm-timeout", type=float, default=None,
                   help="seconds one VLM call may take" + d("vlm_timeout"))
    p.add_argument("--vlm-retries", type=int, default=None,
                   help="retries of a failed VLM call (timeouts, 429, 5xx)" + d("vlm_retries"))
    p.add_argument("--vlm-concurrency", type=int, default=None,
                   help="VLM calls in flight at once" + d("vlm_concurrency"))
    p.add_argument("--vlm-max-failures", type=int, default=None,
                   help="abort after this many consecutive failed VLM calls"
                        + d("vlm_max_failures"))
    p.add_argument("--vlm-max-fallback-rate", type=float, default=None,
                   help="abort when this share of the paid requests fell back"
                        + d("vlm_max_fallback_rate"))
    p.add_argument("--vlm-breaker-after", type=int, default=None,
                   help="paid requests before the fallback rate is checked"
                        + d("vlm_breaker_after"))
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


def load_experiment(path, command: str) -> dict:
    """The settings of an experiment file (keys normalised to option dests)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise ExperimentError(f"{path}: cannot read ({e.strerror})") from None
    try:
        data = tomllib.loads(text) if path.suffix == ".toml" else json.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as e:
        raise ExperimentError(f"{path}: not valid {path.suffix[1:].upper()} ({e})") from None
    if not isinstance(data, dict):
        raise ExperimentError(f"{path}: expected a table of settings")
    data = {k.replace("-", "_"): v for k, v in data.items()}
    found = data.pop("command", command)
    if found != command:
        raise ExperimentError(f"{path}: command = {found!r}, but this is `acejax {command}`")
    data.pop("description", None)
    return data


def resolve(args: argparse.Namespace, command: str, defaults: dict) -> dict:
    """Settings from CLI > experiment file > ``defaults``; unknown file keys are errors."""
    file = load_experiment(args.experiment, command) if args.experiment else {}
    unknown = sorted(set(file) - set(defaults))
    if unknown:
        raise ExperimentError(f"{args.experiment}: unknown setting {unknown[0]!r}; known: "
                              f"{', '.join(sorted(defaults))}")
    out = {}
    for k, d in defaults.items():
        cli = getattr(args, k, None)
        out[k] = cli if cli is not None else file.get(k, d)
    out["resume"] = bool(getattr(args, "resume", False))
    out["progress"] = not getattr(args, "no_progress", False)
    if out["suite"] is None:
        raise ExperimentError("--suite (or suite in --experiment) is required")
    check_numbers(out)
    if out["judge_base_url"] and not out["judge_model"]:
        raise ExperimentError("judge_base_url needs judge_model (--judge-model)")
    if out["devices"] is not None and out["batch"] % out["devices"]:
        raise ExperimentError(f"batch={out['batch']}: must be a multiple of "
                              f"devices={out['devices']} (the slots split evenly)")
    return out


def check_numbers(settings: dict) -> None:
    """Every numeric setting present in ``settings`` has its type and lies in range (None means
    "not given"), before any work starts."""
    for k, (kind, low) in _NUMERIC.items():
        v = settings.get(k)
        if v is None:
            continue
        ok_type = (isinstance(v, int) and not isinstance(v, bool)) if kind is int else \
            (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v))
        if not ok_type:
            raise ExperimentError(f"--{k.replace('_', '-')} must be "
                                  f"{'an integer' if kind is int else 'a number'} ({v!r})")
        if low is not None and v < low:
            raise ExperimentError(f"--{k.replace('_', '-')} must be >= {low} ({v!r})")
    rate = settings.get("vlm_max_fallback_rate")
    if rate is not None and rate > 1:
        raise ExperimentError(f"--vlm-max-fallback-rate is a share, must be <= 1 ({rate!r})")


def sim_config(settings: dict) -> SimConfig:
    r = settings["resolution"]
    return SimConfig(camera=CameraConfig(width=r, height=r))


def run_settings(settings: dict, suite=None):
    """RunSettings: the suite's step budgets (``SuiteSpec.budget_eqa/goal``) unless ``budget``
    overrides both."""
    from acejax.run.driver import RunSettings
    rs = RunSettings(batch=settings["batch"], checkpoint_every=settings["checkpoint_every"],
                     progress=settings["progress"], devices=settings.get("devices"))
    spec = getattr(suite, "spec", None)
    if spec is not None:
        rs.budget_eqa, rs.budget_goal = spec.budget_eqa, spec.budget_goal
    if settings["budget"] is not None:
        rs.budget_eqa = rs.budget_goal = int(settings["budget"])
    return rs


# The settings a run's results depend on (OUT/run.json; a resume must match them), and the
# judge's, which enter only where one was named, so manifests written before them still match.
MANIFEST_KEYS = ("suite", "vlm", "model", "base_url", "batch", "episodes", "vlm_seed", "budget",
                 "resolution")
JUDGE_KEYS = ("judge_model", "judge_base_url")


def manifest_of(settings: dict, **extra) -> dict:
    """What a run's results depend on (stored in OUT/run.json; a resume must match it)."""
    judge = {k: settings[k] for k in JUDGE_KEYS if settings.get(k)}
    return {**{k: settings[k] for k in MANIFEST_KEYS}, **judge, **extra}


def policy_of(settings: dict) -> dict:
    """The VLM failure policy of ``settings`` (run.json records it; a resume may change it)."""
    return {k: settings[k] for k in NOT_COMPARED if k.startswith("vlm_") and k in settings}
