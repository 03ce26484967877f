import json
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from acejax.perception.backend import Decoding, VLMRequest
from acejax.perception.cache import CacheEntry, ResponseCache, content_key
from acejax.perception.errors import PerceptionConfigError
from acejax.perception.images import ImageRef, Overlay

ROOT = Path(__file__).resolve().parents[2]
IDENT = {"backend": "test", "model": "m"}


def req(prompt="p", images=(), **kw) -> VLMRequest:
    return VLMRequest("task_cue", prompt, tuple(images), **kw)


def test_content_key_covers_every_part_of_the_request():
    px = np.zeros((8, 8, 3), np.uint8)
    base = content_key(req(images=[ImageRef(px)]), IDENT)
    assert base == content_key(req(images=[ImageRef(px.copy())]), IDENT)
    px2 = px.copy()
    px2[3, 3, 1] = 7
    variants = [
        content_key(req("q", images=[ImageRef(px)]), IDENT),
        content_key(VLMRequest("hidden_space", "p", (ImageRef(px),)), IDENT),
        content_key(req(images=[ImageRef(px2)]), IDENT),
        content_key(req(images=[ImageRef(px, caption="c")]), IDENT),
        content_key(req(images=[ImageRef(px, overlay=Overlay(grid=True))]), IDENT),
        content_key(req(images=[ImageRef(render_key="pose:1")]), IDENT),
        content_key(req(images=[ImageRef(px)], system="s"), IDENT),
        content_key(req(images=[ImageRef(px)], decoding=Decoding(temperature=0.5)), IDENT),
        content_key(req(images=[ImageRef(px)], decoding=Decoding(seed=3)), IDENT),
        content_key(req(images=[ImageRef(px)]), {"backend": "test", "model": "other"}),
        content_key(req(images=[ImageRef(px)]), IDENT, extra={"target": "sofa"}),
    ]
    assert len(set(variants + [base])) == len(variants) + 1


def test_content_key_ignores_what_the_backend_does_not_see():
    # The structured task and the typed spec enter a key only through the backend's extra.
    a = content_key(req(task={"answer": "red"}), IDENT)
    b = content_key(req(task={"answer": "blue"}, spec=object()), IDENT)
    assert a == b


def entry(key, value=None, **kw):
    return CacheEntry(key, "task_cue", "m", value or {"score": 0.5}, '{"score": 0.5}', **kw)


def test_round_trip_and_persistence(tmp_path):
    path = tmp_path / "sub" / "cache.sqlite"
    with ResponseCache(path) as c:
        c.put(entry("k1", tokens_in=3, tokens_out=4))
        c.put(entry("k2", {"score": 1.0}))
        assert len(c) == 2
    with ResponseCache(path) as c:
        got = c.get_many(["k1", "k2", "absent"])
        assert set(got) == {"k1", "k2"}
        assert got["k1"].value == {"score": 0.5} and got["k1"].tokens_in == 3
        assert c.get("k2").value == {"score": 1.0}
        assert c.kinds() == {"task_cue": 2}
        c.put(entry("k1", {"score": 0.25}))  # replace
        assert c.get("k1").value == {"score": 0.25}


def test_values_are_json_text_not_pickle(tmp_path):
    path = tmp_path / "c.sqlite"
    with ResponseCache(path) as c:
        c.put(entry("k", {"cells": [1, 2]}))
    db = sqlite3.connect(path)
    (value,) = db.execute("SELECT value FROM replies").fetchone()
    db.close()
    assert isinstance(value, str) and json.loads(value) == {"cells": [1, 2]}


def test_many_keys_in_one_lookup(tmp_path):
    with ResponseCache(tmp_path / "c.sqlite") as c:
        for i in range(1200):
            c.put(entry(f"k{i}"))
        assert len(c.get_many(f"k{i}" for i in range(0, 1300))) == 1200


def test_not_a_database_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.sqlite"
    bad.write_bytes(b"this is not sqlite" * 100)
    with pytest.raises(PerceptionConfigError, match="bad.sqlite"):
        ResponseCache(bad)


WRITER = textwrap.dedent("""
    import sys
    from acejax.perception.cache import CacheEntry, ResponseCache
    c = ResponseCache(sys.argv[1])
    tag, n = sys.argv[2], int(sys.argv[3])
    i = 0
    while n < 0 or i < n:
        c.put(CacheEntry(f"{tag}-{i}", "task_cue", "m", {"score": 0.5, "i": i}, "raw"))
        i += 1
""")


def _writer(path, tag, n):
    return subprocess.Popen([sys.executable, "-c", WRITER, str(path), tag, str(n)], cwd=ROOT,
                            stderr=subprocess.PIPE)


def test_concurrent_writer_processes(tmp_path):
    path = tmp_path / "c.sqlite"
    procs = [_writer(path, f"w{j}", 150) for j in range(2)]
    with ResponseCache(path) as c:  # a third writer in this process
        for i in range(150):
            c.put(entry(f"main-{i}"))
    for p in procs:
        _, err = p.communicate(timeout=60)
        assert p.returncode == 0, err.decode()
    with ResponseCache(path) as c:
        assert len(c) == 450


def test_survives_sigkill_mid_writes(tmp_path):
    path = tmp_path / "c.sqlite"
    p = _writer(path, "killed", -1)
    deadline = time.time() + 30
    n = 0
    while time.time() < deadline and n < 50:
        time.sleep(0.05)
        if path.exists():
            try:
                with ResponseCache(path) as c:
                    n = len(c)
            except (PerceptionConfigError, sqlite3.OperationalError):
                n = 0
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=10)
    assert p.returncode == -signal.SIGKILL and n >= 50
    with ResponseCache(path) as c:
        assert c._db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        rows = c.get_many(f"killed-{i}" for i in range(len(c) + 10))
        assert len(rows) == len(c) >= n
        # Every entry that is there is whole, and the entries are a prefix 0..k-1.
        assert sorted(r.value["i"] for r in rows.values()) == list(range(len(rows)))
        c.put(entry("after"))
        assert c.get("after") is not None


# ---------------------------------------------------------------------------- union


def test_union_adds_missing_entries_and_keeps_the_destinations(tmp_path):
    from acejax.perception.cache import UnionStats, union_caches
    a, b, c = tmp_path / "a.sqlite", tmp_path / "b.sqlite", tmp_path / "c.sqlite"
    with ResponseCache(a) as ca, ResponseCache(b) as cb, ResponseCache(c) as cc:
        ca.put(entry("k1", {"score": 0.1}))
        ca.put(entry("k2", {"score": 0.2}))
        cb.put(entry("k2", {"score": 0.2}))  # the same reply: identical
        cb.put(entry("k3", {"score": 0.3}, tokens_in=7, tokens_out=2))
        cc.put(entry("k1", {"score": 0.9}))  # another reply to k1: a conflict, a's is kept
        cc.put(entry("k4", {"score": 0.4}))
        rows_b = cb.rows()
    stats = union_caches(a, [b, c])
    assert stats == UnionStats(added=2, identical=1, conflicting=1)
    with ResponseCache(a) as ca:
        assert len(ca) == 4 and ca.get("k1").value == {"score": 0.1}
        k3 = ca.get("k3")
        assert (k3.value, k3.tokens_in, k3.tokens_out) == ({"score": 0.3}, 7, 2)
        assert [r for r in ca.rows() if r[0] == "k3"] == [r for r in rows_b if r[0] == "k3"]
    assert union_caches(a, [b, c]) == UnionStats(identical=3, conflicting=1)  # idempotent
    assert union_caches(a, [a]) == UnionStats()  # a file united with itself: nothing
    fresh = tmp_path / "new" / "d.sqlite"  # a destination that does not exist yet
    assert union_caches(fresh, [a]).added == 4
    with pytest.raises(PerceptionConfigError, match="missing.sqlite"):
        union_caches(a, [tmp_path / "missing.sqlite"])
    with ResponseCache(a) as ca, pytest.raises(PerceptionConfigError, match="3 fields"):
        ca.add_rows([("k9", "task_cue", "m")])


def test_union_of_per_shard_caches_equals_one_shared_cache(tmp_path):
    """Shards that each cached what they asked, united, hold what one shared cache would."""
    from acejax.perception.cache import union_caches
    asked = {0: [f"q{i}" for i in range(0, 30)], 1: [f"q{i}" for i in range(20, 50)]}
    with ResponseCache(tmp_path / "shared.sqlite") as shared:
        for k, keys in asked.items():
            with ResponseCache(tmp_path / f"s{k}.sqlite") as own:
                for key in keys:
                    e = entry(key, {"score": int(key[1:]) / 100})
                    own.put(e)
                    shared.put(e)
        want = {r[0]: r[1:7] for r in shared.rows()}
    union_caches(tmp_path / "out.sqlite", [tmp_path / "s0.sqlite", tmp_path / "s1.sqlite"])
    with ResponseCache(tmp_path / "out.sqlite") as out:
        assert {r[0]: r[1:7] for r in out.rows()} == want and len(want) == 50


SHARD_LIKE = textwrap.dedent("""
    import os, sys, time
    from acejax.perception.cache import CacheEntry, ResponseCache
    path, go, tag = sys.argv[1], sys.argv[2], sys.argv[3]
    while not os.path.exists(go):
        time.sleep(0.005)
    c = ResponseCache(path)  # every process opens the same new file at once
    for i in range(120):
        key = f"shared-{i % 40}"  # asked by every shard: same content, same reply
        if key not in c.get_many([key]):
            c.put(CacheEntry(key, "task_cue", "m", {"score": (i % 40) / 40}, "raw"))
        c.put(CacheEntry(f"{tag}-{i}", "task_cue", "m", {"score": 0.5}, "raw"))
        if i % 30 == 29:  # a union transaction in between
            c.add_rows([(f"{tag}-u{i}", "task_cue", "m", '{"score":0.5}', "raw", 0, 0, 0.0)])
    c.close()
""")


def test_shards_sharing_one_new_cache_file(tmp_path):
    """Processes that open one not-yet-existing WAL file at the same moment, look up and write
    overlapping keys and run union transactions all succeed, and nothing is lost."""
    path, go = tmp_path / "cache" / "vlm.sqlite", tmp_path / "go"
    procs = [subprocess.Popen([sys.executable, "-c", SHARD_LIKE, str(path), str(go), f"s{j}"],
                              cwd=ROOT, stderr=subprocess.PIPE) for j in range(3)]
    time.sleep(0.5)
    go.touch()
    for p in procs:
        _, err = p.communicate(timeout=120)
        assert p.returncode == 0, err.decode()
    with ResponseCache(path) as c:
        assert c._db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        assert c._db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        assert len(c) == 40 + 3 * 120 + 3 * 4
        assert c.get("shared-7").value == {"score": 7 / 40}


def test_opening_retries_while_another_opener_holds_the_new_file(tmp_path, monkeypatch):
    """SQLite answers a second process switching a brand-new file to WAL with "database is
    locked" at once, without its busy handler (seen in CI): the open retries until the
    first opener is done, and gives up with the one-line error only after the busy timeout."""
    calls = []
    real = ResponseCache._prepare

    def locked_twice(self):
        calls.append(time.monotonic())
        if len(calls) <= 2:
            raise sqlite3.OperationalError("database is locked")
        return real(self)

    monkeypatch.setattr(ResponseCache, "_prepare", locked_twice)
    with ResponseCache(tmp_path / "c.sqlite") as c:
        c.put(CacheEntry("k", "task_cue", "m", {"score": 0.5}, "raw"))
        assert c.get("k").value == {"score": 0.5}
    assert len(calls) == 3

    def always_locked(self):
        calls.append(time.monotonic())
        raise sqlite3.OperationalError("database is locked")

    calls.clear()
    monkeypatch.setattr(ResponseCache, "_prepare", always_locked)
    with pytest.raises(PerceptionConfigError, match="cannot open .database is locked"):
        ResponseCache(tmp_path / "d.sqlite", busy_timeout_s=0.3)
    assert len(calls) > 3 and calls[-1] - calls[0] <= 0.3  # retried, within the timeout

    def other_error(self):
        calls.append(time.monotonic())
        raise sqlite3.OperationalError("disk I/O error")

    calls.clear()

    monkeypatch.setattr(ResponseCache, "_prepare", other_error)
    with pytest.raises(PerceptionConfigError, match="disk I/O error"):
        ResponseCache(tmp_path / "e.sqlite", busy_timeout_s=30.0)
    assert len(calls) == 1  # not a lock: not retried


def test_a_damaged_cache_is_refused_when_opened(tmp_path):
    """A damaged page is found by the check at open, before any work, not minutes later."""
    path = tmp_path / "c.sqlite"
    with ResponseCache(path) as c:
        for i in range(300):
            c.put(CacheEntry(f"k{i:04d}", "task_cue", "m", {"score": 0.5}, "raw " * 50))
        c._db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    data = bytearray(path.read_bytes())
    page = 4096
    assert len(data) > 8 * page
    data[4 * page + 8:6 * page] = b"\xff" * (2 * page - 8)  # two interior pages overwritten
    path.write_bytes(bytes(data))
    with pytest.raises(PerceptionConfigError, match=r"c.sqlite: (the file is damaged|cannot open)"):
        ResponseCache(path)
    (tmp_path / "text.sqlite").write_text("hello\n" * 200)
    with pytest.raises(PerceptionConfigError, match="text.sqlite: cannot open"):
        ResponseCache(tmp_path / "text.sqlite")
