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
