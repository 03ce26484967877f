"""Persistent cache of validated VLM replies, keyed by request content.

Content key (:func:`content_key`): sha256 over canonical JSON of the request kind, system and
user prompt text, images (sha256 of pixel bytes and shape, or the render key, plus caption
and overlay), decoding settings, the backend identity (model, image size, ...) and any
backend-specific extra (the simulated VLM's task form). Identical requests from different
slots, configurations or runs share one entry: a sweep pays for each distinct question once.

Storage is one SQLite file in WAL mode: values are JSON text (never pickle); every put is its
own transaction, so a killed process loses at most the write in flight and never leaves a
half-written entry; concurrent processes may read and write the same file (writers wait on a
busy timeout). Only validated replies are stored; fallbacks are not, so a later run retries
them. Credentials are never part of an entry.

Because entries are keyed by content, caches written apart (shards of a run on hosts without
a shared filesystem) can be united afterwards (:func:`union_caches`): an entry present on both
sides answers the same request, so keeping either is correct; the destination's is kept.
"""

from __future__ import annotations

import hashlib
import json
import sqlite3
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping

from acejax.perception.backend import VLMRequest
from acejax.perception.errors import PerceptionConfigError

KEY_VERSION = 1
_SCHEMA = """
CREATE TABLE IF NOT EXISTS replies (
    key TEXT PRIMARY KEY,
    kind TEXT NOT NULL,
    model TEXT NOT NULL,
    value TEXT NOT NULL,
    raw TEXT NOT NULL,
    tokens_in INTEGER NOT NULL,
    tokens_out INTEGER NOT NULL,
    created REAL NOT NULL
)"""


def canonical_json(obj: Any) -> str:
    """Deterministic JSON text (sorted keys, no whitespace, no NaN)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=False,
                      allow_nan=False)


def content_key(request: VLMRequest, identity: Mapping[str, Any], extra: Any = None) -> str:
    """sha256 hex of the request content, the backend ``identity`` and its ``extra``."""
    material = {"v": KEY_VERSION, "request": request.key_material(), "backend": dict(identity),
                "extra": extra}
    return hashlib.sha256(canonical_json(material).encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class CacheEntry:
    """One cached reply: the validated ``value`` and the raw reply text it came from."""

    key: str
    kind: str
    model: str
    value: dict
    raw: str
    tokens_in: int = 0
    tokens_out: int = 0


def _retry_while_locked(fn, timeout_s: float):
    """``fn()``, retried with backoff while SQLite says the file is locked.

    Switching a brand-new file to WAL takes an exclusive lock, and SQLite answers a
    competing opener with SQLITE_BUSY at once, without its busy handler; shards that open
    one new cache together would otherwise fail at random."""
    deadline, wait = time.monotonic() + timeout_s, 0.005
    while True:
        try:
            return fn()
        except sqlite3.OperationalError as e:
            if "locked" not in str(e) and "busy" not in str(e):
                raise
            if time.monotonic() + wait > deadline:
                raise
            time.sleep(wait)
            wait = min(wait * 2, 0.25)


class ResponseCache:
    """SQLite-backed reply cache at ``path`` (created with its parent directory).

    Safe to share between threads of one process and between processes."""

    def __init__(self, path: str | Path, *, busy_timeout_s: float = 30.0):
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._db = sqlite3.connect(str(self.path), timeout=busy_timeout_s,
                                       isolation_level=None, check_same_thread=False)
            self._db.execute(f"PRAGMA busy_timeout={int(busy_timeout_s * 1000)}")
            bad = _retry_while_locked(self._prepare, busy_timeout_s)
        except (sqlite3.DatabaseError, OSError) as e:
            raise PerceptionConfigError(f"reply cache {self.path}: cannot open ({e}); pass "
                                        "another --cache or delete this one") from None
        if bad != ["ok"]:
            self._db.close()
            raise PerceptionConfigError(f"reply cache {self.path}: the file is damaged "
                                        f"({'; '.join(bad)}); pass another --cache or delete it")
        self._lock = threading.Lock()

    def _prepare(self) -> list[str]:
        """WAL mode, the schema and an integrity check; the quick_check's messages."""
        self._db.execute("PRAGMA journal_mode=WAL")
        # NORMAL in WAL mode: a killed process never corrupts the file or loses a
        # committed entry; only an OS crash may drop the last commits.
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._db.execute(_SCHEMA)
        # A damaged file is refused now rather than after minutes of work (quick_check
        # reads every page once; it skips only the index-versus-table comparison).
        return [r[0] for r in self._db.execute("PRAGMA quick_check(3)").fetchall()]

    def get_many(self, keys: Iterable[str]) -> dict[str, CacheEntry]:
        """Entries present for ``keys`` (missing keys are absent from the result)."""
        keys = list(dict.fromkeys(keys))
        out: dict[str, CacheEntry] = {}
        with self._lock:
            for i in range(0, len(keys), 500):  # stay under SQLite's variable limit
                chunk = keys[i:i + 500]
                try:
                    rows = self._db.execute(
                        "SELECT key, kind, model, value, raw, tokens_in, tokens_out FROM replies "
                        f"WHERE key IN ({','.join('?' * len(chunk))})", chunk).fetchall()
                except sqlite3.DatabaseError as e:  # damaged after it was opened
                    raise PerceptionConfigError(f"reply cache {self.path}: cannot read ({e}); "
                                                "pass another --cache or delete it") from None
                for k, kind, model, value, raw, tin, tout in rows:
                    try:
                        v = json.loads(value)
                    except ValueError:
                        continue  # unreadable entry: treated as a miss and overwritten
                    out[k] = CacheEntry(k, kind, model, v, raw, tin, tout)
        return out

    def get(self, key: str) -> CacheEntry | None:
        return self.get_many([key]).get(key)

    def put(self, entry: CacheEntry) -> None:
        """Store ``entry`` (replacing any entry with its key) in one transaction."""
        row = (entry.key, entry.kind, entry.model, canonical_json(entry.value), entry.raw,
               int(entry.tokens_in), int(entry.tokens_out), time.time())
        with self._lock:
            self._db.execute("INSERT OR REPLACE INTO replies VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                             row)

    def rows(self) -> list[tuple]:
        """Every entry as a plain tuple (key, kind, model, value JSON, raw, tokens_in,
        tokens_out, created), in key order: what :meth:`add_rows` takes (e.g. from another host)."""
        with self._lock:
            return self._db.execute("SELECT key, kind, model, value, raw, tokens_in, tokens_out, "
                                    "created FROM replies ORDER BY key").fetchall()

    def add_rows(self, rows: Iterable[tuple]) -> "UnionStats":
        """Insert the entries of ``rows`` (as :meth:`rows` gives them) whose keys are absent, in
        one transaction; an entry already present is kept (and counted as ``conflicting`` if
        its value differs, which a deterministic backend never produces)."""
        rows = [tuple(r) for r in rows]
        for r in rows:
            if len(r) != 8:
                raise PerceptionConfigError(f"reply cache {self.path}: a row to add has {len(r)} "
                                            "fields, expected 8 (key ... created)")
        added = identical = conflicting = 0
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                for i in range(0, len(rows), 500):
                    chunk = rows[i:i + 500]
                    have = dict(self._db.execute(
                        f"SELECT key, value FROM replies WHERE key IN ({','.join('?' * len(chunk))})",
                        [r[0] for r in chunk]).fetchall())
                    for r in chunk:
                        if r[0] in have:
                            same = have[r[0]] == r[3]
                            identical += same
                            conflicting += not same
                            continue
                        self._db.execute("INSERT INTO replies VALUES (?, ?, ?, ?, ?, ?, ?, ?)", r)
                        have[r[0]] = r[3]
                        added += 1
                self._db.execute("COMMIT")
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
        return UnionStats(added, identical, conflicting)

    def __len__(self) -> int:
        with self._lock:
            return self._db.execute("SELECT COUNT(*) FROM replies").fetchone()[0]

    def kinds(self) -> dict[str, int]:
        """Entry count per request kind."""
        with self._lock:
            return dict(self._db.execute(
                "SELECT kind, COUNT(*) FROM replies GROUP BY kind").fetchall())

    def close(self) -> None:
        with self._lock:
            self._db.close()

    def __enter__(self) -> "ResponseCache":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"ResponseCache({str(self.path)!r})"


@dataclass(frozen=True)
class UnionStats:
    """What a union did: entries added, already present with the same value, and already
    present with another value (the destination's kept)."""

    added: int = 0
    identical: int = 0
    conflicting: int = 0

    def __add__(self, other: "UnionStats") -> "UnionStats":
        return UnionStats(self.added + other.added, self.identical + other.identical,
                          self.conflicting + other.conflicting)


def union_caches(dest: str | Path, sources: Iterable[str | Path]) -> UnionStats:
    """Add every entry of the ``sources`` cache files (in the order given) that ``dest`` lacks;
    ``dest`` is created if needed. Content keys make the union order-independent up to which
    of two differing replies to one request is kept (the first: ``dest``'s, then earlier
    sources')."""
    total = UnionStats()
    with ResponseCache(dest) as d:
        for src in sources:
            src = Path(src)
            if not src.exists():
                raise PerceptionConfigError(f"reply cache {src}: no such file to unite")
            if src.resolve() == d.path.resolve():
                continue
            with ResponseCache(src) as s:
                total = total + d.add_rows(s.rows())
    return total
