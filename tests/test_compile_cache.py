"""The persistent compilation cache of acejax commands (acejax.compile_cache)."""

import os
import subprocess
import sys

from acejax import compile_cache

SCRIPT = """
import logging
logging.basicConfig(level=logging.DEBUG)  # JAX logs persistent-cache hits and misses
import jax, jax.numpy as jnp
from acejax import compile_cache
print(compile_cache.enable())
jax.jit(lambda x: jnp.sin(x) * 2)(jnp.ones(3)).block_until_ready()
"""


def test_cache_folder_from_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv(compile_cache.ENV, "off")
    assert compile_cache.cache_dir() is None and compile_cache.enable() is None
    monkeypatch.setenv(compile_cache.ENV, str(tmp_path / "c"))
    assert compile_cache.cache_dir() == tmp_path / "c"
    monkeypatch.delenv(compile_cache.ENV)
    assert compile_cache.cache_dir().parts[-3:] == (".cache", "acejax", "xla")


def test_a_second_process_finds_the_compiled_program(tmp_path):
    env = {**os.environ, compile_cache.ENV: str(tmp_path / "xla"), "JAX_PLATFORMS": "cpu"}
    logs = []
    for _ in range(2):
        out = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True,
                             text=True, check=True)
        assert out.stdout.strip() == str(tmp_path / "xla")
        logs.append(out.stderr)
    assert "PERSISTENT COMPILATION CACHE MISS" in logs[0]
    assert "Persistent compilation cache hit" in logs[1]
    assert "PERSISTENT COMPILATION CACHE MISS" not in logs[1]
