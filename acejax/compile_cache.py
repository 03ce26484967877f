"""JAX's persistent compilation cache for acejax commands.

A run compiles some eighty small programs (observe, remember, decide, navigate, the renderers of
the simulated VLM at each batch size...); on two CPU cores that is about half a minute of a
short run, paid again by every run, resumed run, sweep shard and Ray worker. With the cache on
disk, later processes load the executables instead. Keyed by JAX on the program, backend and
versions, so one folder serves any mix of machines and runs.

``ACEJAX_COMPILE_CACHE``: the folder (default ``~/.cache/acejax/xla``); ``off`` disables it.
"""

from __future__ import annotations

import os
from pathlib import Path

ENV = "ACEJAX_COMPILE_CACHE"


def cache_dir() -> Path | None:
    """The folder the cache uses, or None when disabled."""
    value = os.environ.get(ENV, "")
    if value.lower() == "off":
        return None
    return Path(value).expanduser() if value else Path.home() / ".cache" / "acejax" / "xla"


def enable() -> Path | None:
    """Turn the persistent cache on for this process (before its first compile); returns the
    folder, or None when disabled or the folder cannot be created (then runs compile as usual)."""
    path = cache_dir()
    if path is None:
        return None
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    import jax
    jax.config.update("jax_compilation_cache_dir", str(path))
    # Our programs are many and each compiles in well under JAX's default 1 s threshold.
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    from acejax import programs  # exported step programs: a new process need not trace them
    try:
        programs.set_folder(path / "programs")
    except OSError:
        pass
    return path
