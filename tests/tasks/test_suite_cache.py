"""The persistent cache of built suites (acejax.tasks.suite_cache)."""

import gzip
import logging
import pickle

import jax
import numpy as np
import pytest

from acejax.config import CameraConfig, SimConfig
from acejax.tasks import suite_cache, suites

NAME = "demo-goat"  # one house, no EQA reference houses: quick to build


def _canonical(suite) -> bytes:
    """Pickle bytes after one round trip (unpickling interns attribute names, so a fresh build
    and a loaded one differ only in object sharing before it)."""
    return pickle.dumps(pickle.loads(pickle.dumps(suite)))


@pytest.fixture
def folder(monkeypatch, tmp_path):
    monkeypatch.setenv(suite_cache.ENV, str(tmp_path / "suites"))
    return tmp_path / "suites"


def test_folder_from_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv(suite_cache.ENV, "off")
    assert suite_cache.cache_dir() is None
    monkeypatch.setenv(suite_cache.ENV, str(tmp_path / "s"))
    assert suite_cache.cache_dir() == tmp_path / "s"
    monkeypatch.delenv(suite_cache.ENV)
    assert suite_cache.cache_dir().parts[-3:] == (".cache", "acejax", "suites")


def test_second_load_is_the_stored_suite_and_equals_a_build(folder, monkeypatch):
    built = suites.build_suite(NAME)
    first = suite_cache.load_suite(NAME)
    assert len(list(folder.glob("*.pkl.gz"))) == 1

    def no_build(*a, **k):
        raise AssertionError("a cached suite was built again")

    monkeypatch.setattr(suites, "build_suite", no_build)
    second = suite_cache.load_suite(NAME)
    assert _canonical(second) == _canonical(first) == _canonical(built)
    assert [e.episode_id for e in second.goat] == [e.episode_id for e in built.goat]


def test_key_follows_settings_and_code(folder, monkeypatch):
    base = suite_cache.entry_key(NAME, SimConfig())
    assert suite_cache.entry_key(NAME, SimConfig()) == base
    assert suite_cache.entry_key("demo-ovon", SimConfig()) != base
    assert suite_cache.entry_key(NAME, SimConfig(camera=CameraConfig(width=64, height=64))) != base
    monkeypatch.setattr(suite_cache, "code_digest", lambda: "0" * 64)  # the code changed
    assert suite_cache.entry_key(NAME, SimConfig()) != base


def test_unreadable_entry_is_rebuilt_and_replaced(folder, caplog):
    path = suite_cache.entry_path(folder, NAME, SimConfig())
    folder.mkdir(parents=True)
    path.write_bytes(b"torn")
    with caplog.at_level(logging.WARNING, logger=suite_cache.__name__):
        suite = suite_cache.load_suite(NAME)
    assert "unreadable" in caplog.text
    assert _canonical(suite_cache.load_suite(NAME)) == _canonical(suite)  # replaced


def test_entries_hold_host_arrays_and_load_onto_the_device(folder):
    """An entry is portable between CPU and GPU processes: NumPy arrays on disk, device
    arrays (the BoxScene shared by geometry and boxes) once loaded."""
    suite_cache.load_suite(NAME)
    (path,) = folder.glob("*.pkl.gz")
    stored = pickle.loads(gzip.decompress(path.read_bytes()))
    assert isinstance(stored.bank.reachable, np.ndarray)
    assert isinstance(stored.bank.geometry.lo, np.ndarray)
    loaded = suite_cache.load_suite(NAME)
    assert isinstance(loaded.bank.reachable, jax.Array)
    assert isinstance(loaded.bank.geometry.lo, jax.Array)
    assert loaded.bank.boxes is loaded.bank.geometry
    np.testing.assert_array_equal(np.asarray(loaded.bank.reachable), stored.bank.reachable)


def test_off_builds_and_writes_nothing(monkeypatch, tmp_path):
    monkeypatch.setenv(suite_cache.ENV, "off")
    monkeypatch.chdir(tmp_path)
    assert suite_cache.load_suite(NAME).goat
    assert not list(tmp_path.rglob("*.pkl.gz"))


def test_folder_is_pruned_to_the_newest_entries(folder, monkeypatch):
    folder.mkdir(parents=True)
    for i in range(5):
        (folder / f"old-{i}.pkl.gz").write_bytes(b"x")
    monkeypatch.setattr(suite_cache, "KEEP", 3)
    suite_cache.load_suite(NAME)
    left = sorted(p.name for p in folder.glob("*.pkl.gz"))
    assert len(left) == 3 and suite_cache.entry_path(folder, NAME, SimConfig()).name in left
