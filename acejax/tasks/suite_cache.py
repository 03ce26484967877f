"""A persistent cache of built suites for acejax commands.

:func:`~acejax.tasks.suites.build_suite` is deterministic in the suite's name, the
:class:`~acejax.config.SimConfig` and the code, and it is slow on the host: houses, navigable
grids, goal view points, questions filtered by their text-only predictability (the reference
houses of :mod:`acejax.tasks.eqa`). On two CPU cores the ``demo`` suite takes ~10 s to build and
aeqa-184 several times that, paid again by every run, resumed run, ablation and sweep. A built
suite is pickled here and loaded by the next command instead.

The key is the suite name, the SimConfig, the NumPy and SciPy versions and a digest of every
source file of the ``acejax`` package: any change of the code, not only of the generator, starts
a new entry, so a stale suite is never loaded. The bank's device arrays are stored as NumPy
arrays and put on the default device when loaded, so an entry serves CPU and GPU processes and
any JAX version alike. A file that cannot be read back is rebuilt and replaced. Entries are
gzipped pickles, trusted as the compile cache next to them is: a folder of the user's own.

``ACEJAX_SUITE_CACHE``: the folder (default ``~/.cache/acejax/suites``); ``off`` disables it.
"""

from __future__ import annotations

import copy
import functools
import gzip
import hashlib
import json
import logging
import os
import pickle
import re
from pathlib import Path

from acejax.config import SimConfig

log = logging.getLogger(__name__)

ENV = "ACEJAX_SUITE_CACHE"
KEEP = 64  # newest entries kept; older ones are removed when one is written


def cache_dir() -> Path | None:
    """The folder the cache uses, or None when disabled."""
    value = os.environ.get(ENV, "")
    if value.lower() == "off":
        return None
    return Path(value).expanduser() if value else Path.home() / ".cache" / "acejax" / "suites"


@functools.lru_cache(maxsize=1)
def code_digest() -> str:
    """sha256 of every ``.py`` file of the acejax package (relative path and bytes)."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        h.update(p.relative_to(root).as_posix().encode() + b"\0")
        h.update(p.read_bytes())
    return h.hexdigest()


def entry_key(name: str, sim: SimConfig) -> str:
    """The cache key of suite ``name`` built under ``sim`` by this code."""
    import numpy as np
    import scipy
    doc = {"suite": name, "sim": repr(sim), "code": code_digest(),
           "numpy": np.__version__, "scipy": scipy.__version__}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:24]


_DEVICE_FIELDS = ("geometry", "boxes", "reachable")  # SceneBank's device arrays


def _moved(suite, put):
    """A shallow copy of ``suite`` whose bank's device arrays went through ``put`` (leaf-wise);
    the houses, grids and episodes are shared, not copied."""
    import jax
    bank = copy.copy(suite.bank)
    moved = {}
    for f in _DEVICE_FIELDS:
        v = getattr(bank, f)
        if v is not None:
            if id(v) not in moved:  # boxes is geometry: moved once, still one object
                moved[id(v)] = jax.tree.map(put, v)
            setattr(bank, f, moved[id(v)])
    out = copy.copy(suite)
    out.bank = bank
    return out


def entry_path(folder: Path, name: str, sim: SimConfig) -> Path:
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", name)[:80]
    return folder / f"{stem}-{entry_key(name, sim)}.pkl.gz"


def load_suite(name: str, sim: SimConfig = SimConfig()):
    """:func:`~acejax.tasks.suites.build_suite` through the cache: the stored suite when there
    is one for this name, SimConfig and code, else a fresh build (then stored)."""
    from acejax.tasks.suites import build_suite
    folder = cache_dir()
    if folder is None:
        return build_suite(name, sim)
    path = entry_path(folder, name, sim)
    if path.is_file():
        try:
            with gzip.open(path, "rb") as f:
                stored = pickle.load(f)
            os.utime(path)  # recently used: kept by the pruning below
            import jax
            return _moved(stored, jax.device_put)
        except Exception as e:  # a torn or foreign file: rebuild it
            log.warning("suite cache: %s unreadable (%s); building the suite again", path, e)
    suite = build_suite(name, sim)
    _store(folder, path, suite)
    return suite


def _store(folder: Path, path: Path, suite) -> None:
    """Write ``suite`` to ``path`` atomically and prune the folder to its newest KEEP entries;
    a cache that cannot be written is skipped (the run goes on)."""
    import numpy as np
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with gzip.open(tmp, "wb", compresslevel=1) as f:  # ~9x smaller, 0.1 s a 25 MB suite
            pickle.dump(_moved(suite, np.asarray), f, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
    except Exception as e:  # a full disk, an unpicklable scene: the run goes on uncached
        log.warning("suite cache: cannot write %s (%s); not cached", path, e)
        tmp.unlink(missing_ok=True)
        return
    try:
        entries = sorted(folder.glob("*.pkl.gz"), key=lambda p: p.stat().st_mtime, reverse=True)
        for old in entries[KEEP:]:
            old.unlink(missing_ok=True)
    except OSError:  # another process pruned at the same time
        pass
