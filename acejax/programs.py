"""Step programs kept on disk as exported StableHLO, so that a new process does not trace them.

WORK IN PROGRESS (branch wip/export-programs), measured on the golden demo command only
(``acejax run --suite demo --methods ace,baseline-2,baseline-1 --batch 3 --budget 4
--resolution 64``, AMD EPYC dev machine, 2026-12-18): records byte-identical to main's; warm
44-50 s against main's 57.5-58.8 s; fresh caches 154 s against main's ~115 s (not yet
understood: each program is exported and then compiled through ``exp.call``, whose HLO is not
the jit path's). Donation is off on the exported path: ``jax.jit(exp.call, donate_argnums=...)``
deleted an int32[4] buffer that the caller still held. Not yet: tests of this module, the
test suite, the fresh-cache cost.

JAX's persistent compilation cache (:mod:`acejax.compile_cache`) saves XLA's compile, but each
new process still traces and lowers a program before it can look the compile up: ~12 s of a
short run on two CPU cores, 90 % of it in seven programs. :func:`program` wraps such an entry
point like ``jax.jit`` and, while a folder is set (``compile_cache.enable``), exports each
(static arguments, abstract inputs) variant with ``jax.export`` and keeps it on disk under a key
of everything its trace depends on: the function, a digest of the package's sources, the static
arguments, the input tree and avals, the JAX version and backend. A later process deserialises
it and calls it through ``jax.jit(exported.call)``, whose compile the persistent cache serves.

Inputs and outputs cross the exported function as flat lists of leaves (custom pytrees need no
registration); the output tree is pickled beside it. Calls inside another trace, with inputs
on several devices or with non-array leaves take the plain ``jax.jit`` path.
"""

from __future__ import annotations

import hashlib
import inspect
import logging
import os
import pickle
import tempfile
from pathlib import Path

import jax
import numpy as np

log = logging.getLogger(__name__)

_FOLDER: list[Path | None] = [None]


def set_folder(path: Path | None) -> None:
    if path is not None:
        path.mkdir(parents=True, exist_ok=True)
    _FOLDER[0] = path


def _aval(x):
    if isinstance(x, jax.core.Tracer):
        return None
    if isinstance(x, jax.Array):
        if len(x.sharding.device_set) != 1:
            return None
        a = x.aval
        return (a.shape, str(a.dtype), bool(a.weak_type))
    if isinstance(x, (np.ndarray, np.generic)):
        return (x.shape, str(x.dtype), False)
    if isinstance(x, (bool, int, float)):
        a = jax.core.get_aval(x)
        return ((), str(a.dtype), True)
    return None


class Program:
    def __init__(self, fn, static_argnames=(), donate_argnums=()):
        self.fn = fn
        self.jitted = jax.jit(fn, static_argnames=static_argnames, donate_argnums=donate_argnums)
        self.name = f"{fn.__module__}.{fn.__qualname__}"
        self.signature = inspect.signature(fn)
        params = list(self.signature.parameters)
        self.static = frozenset(static_argnames)
        self.donated = frozenset(params[i] for i in donate_argnums)
        self._loaded: dict[tuple, tuple] = {}
        self.__doc__, self.__wrapped__ = fn.__doc__, fn

    def __getattr__(self, name):
        return getattr(self.jitted, name)

    def __call__(self, *args, **kwargs):
        where = _FOLDER[0]
        if where is None:
            return self.jitted(*args, **kwargs)
        bound = self.signature.bind(*args, **kwargs)
        bound.apply_defaults()
        static = {k: v for k, v in bound.arguments.items() if k in self.static}
        dynamic = {k: v for k, v in bound.arguments.items() if k not in self.static}
        leaves, tree = jax.tree_util.tree_flatten(dynamic)
        avals = tuple(_aval(x) for x in leaves)
        if None in avals:
            return self.jitted(*args, **kwargs)
        key = (tuple(sorted((k, repr(v)) for k, v in static.items())), str(tree), avals)
        entry = self._loaded.get(key)
        if entry is None:
            entry = self._load_or_export(where, key, static, dynamic, tree, leaves)
            self._loaded[key] = entry
        call, out_tree = entry
        return jax.tree_util.tree_unflatten(out_tree, call(*leaves))

    def _donated_leaves(self, dynamic) -> tuple[int, ...]:
        out, i = [], 0
        for k, v in dynamic.items():
            n = len(jax.tree_util.tree_leaves(v))
            if k in self.donated:
                out.extend(range(i, i + n))
            i += n
        return tuple(out)

    def _load_or_export(self, where, key, static, dynamic, tree, leaves):
        from jax import export

        from acejax.tasks.suite_cache import code_digest
        d = jax.devices()[0]
        text = repr((self.name, code_digest(), jax.__version__, d.platform, d.device_kind,
                     os.environ.get("XLA_FLAGS", ""), key))
        keep = " at 0x" not in text
        digest = hashlib.sha256(text.encode()).hexdigest()[:32]
        path = where / f"{self.name.rsplit('.', 1)[-1].lstrip('_')}-{digest}.exported"
        donate = ()  # WIP: donating through exp.call deleted buffers the caller still held
        if keep and path.exists():
            try:
                blob, out_tree = pickle.loads(path.read_bytes())
                exp = export.deserialize(bytearray(blob))
                return jax.jit(exp.call, donate_argnums=donate), out_tree
            except Exception as e:
                log.warning("exported program %s unreadable (%s): exporting it again", path.name, e)
        trees = []

        def flat(*xs):
            out = self.fn(**jax.tree_util.tree_unflatten(tree, list(xs)), **static)
            out_leaves, out_tree = jax.tree_util.tree_flatten(out)
            trees.append(out_tree)
            return out_leaves

        try:
            exp = export.export(jax.jit(flat))(*leaves)
            blob = exp.serialize()
        except Exception as e:  # e.g. a host callback: plain jit in this process
            log.debug("program %s not exported: %s", self.name, e)
            jitted = jax.jit(flat, donate_argnums=donate)
            jitted.lower(*leaves)  # fills ``trees``
            return jitted, trees[-1]
        if keep:
            fd, tmp = tempfile.mkstemp(dir=where, prefix=".program-")
            with os.fdopen(fd, "wb") as f:
                f.write(pickle.dumps((bytes(blob), trees[-1])))
            os.replace(tmp, path)
        return jax.jit(exp.call, donate_argnums=donate), trees[-1]


def program(fn=None, *, static_argnames=(), donate_argnums=()):
    if fn is None:
        return lambda f: Program(f, tuple(static_argnames), tuple(donate_argnums))
    return Program(fn, tuple(static_argnames), tuple(donate_argnums))
