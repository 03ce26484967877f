"""Benchmark result files: ``{"rows": [...]}`` JSON that accumulates rows across runs.

A new run replaces the rows it measured again (same key fields) and keeps the rest, so CPU
and GPU runs of one benchmark collect in one file; writes are atomic (temp file + replace).
"""

from __future__ import annotations

import json
import os
import tempfile


def merge_rows(path: str, rows: list[dict], key_fields: tuple[str, ...],
               fresh: bool = False) -> list[dict]:
    """Rows of ``path`` whose key (``key_fields``; missing fields read as None) is not
    measured again in ``rows``, followed by ``rows``; only ``rows`` when ``fresh``."""
    key = lambda r: tuple(r.get(k) for k in key_fields)
    old = []
    if not fresh and os.path.exists(path):
        with open(path) as f:
            old = json.load(f).get("rows", [])
    new = {key(r) for r in rows}
    return [r for r in old if key(r) not in new] + rows


def write_json(path: str, payload: dict) -> None:
    """Write ``payload`` to ``path`` atomically (a reader never sees half a file)."""
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".results.", suffix=".json")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(payload, f, indent=1)
            f.write("\n")
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise
