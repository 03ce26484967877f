"""Durable per-episode results: one JSON object per line in ``episodes.jsonl``.

Each finished episode is appended with a single ``write`` of one full line followed by
``fsync``, so a run killed at any moment leaves whole lines plus at most one torn last line;
:func:`read_records` drops a torn tail (and the writer truncates it before appending again), so
a resumed run neither loses nor repeats an episode.
"""

from __future__ import annotations

import json
import os
from pathlib import Path


class RecordFileError(ValueError):
    """episodes.jsonl holds a malformed line that is not a torn tail."""


def _scan(path: Path) -> tuple[list[dict], int]:
    """Parsed records and the byte length of the valid prefix."""
    if not path.exists():
        return [], 0
    data = path.read_bytes()
    records, good = [], 0
    for lineno, line in enumerate(data.splitlines(keepends=True), 1):
        if not line.endswith(b"\n"):
            break  # torn tail of a killed writer
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError as e:
            raise RecordFileError(f"{path}: line {lineno} is not valid JSON ({e})") from None
        good += len(line)
    return records, good


def read_records(path) -> list[dict]:
    """Every complete record of ``path`` (none if the file does not exist)."""
    return _scan(Path(path))[0]


class RecordWriter:
    """Appends records durably; opening it truncates a torn tail left by a kill."""

    def __init__(self, path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        _, good = _scan(self.path)
        fd = os.open(self.path, os.O_WRONLY | os.O_CREAT, 0o644)
        os.ftruncate(fd, good)
        os.lseek(fd, good, os.SEEK_SET)
        self._fd = fd

    def append(self, record: dict) -> None:
        line = (json.dumps(record, sort_keys=True, allow_nan=False) + "\n").encode()
        os.write(self._fd, line)
        os.fsync(self._fd)

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
