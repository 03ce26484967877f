"""Step programs kept on disk as exported StableHLO, so that a new process does not trace them.

JAX's persistent compilation cache (:mod:`acejax.compile_cache`) saves XLA's compile, but every
new process still traces and lowers a program before it can look the compile up: ~12 s of a
short run on two CPU cores, 90 % of it in the seven large step programs (the box renderer,
observe, remember, the pixel statistics, the target, goal and distance fields). The README's
run, every resumed run, sweep shard, Ray worker and the test suite's subprocesses pay it.

:func:`program` wraps such an entry point like ``jax.jit``. While a folder is set
(``compile_cache.enable`` sets ``<cache>/programs``), each (static arguments, input tree and
avals) variant is exported with ``jax.export`` and kept on disk under a key of everything its
trace depends on: the function, a digest of the package's sources, the static arguments, the
input tree and avals, the JAX version, the backend and ``XLA_FLAGS``. A later process
deserialises it and calls it through ``jax.jit(exported.call)``, whose compile the persistent
cache then serves. The folder is the user's own cache, trusted as JAX trusts its compile cache
(the output tree is pickled beside the module).

Inputs and outputs cross the exported function as flat lists of leaves, so custom pytrees need
no serialisation of their own. The plain ``jax.jit`` path is taken with no folder set, under
``jax.disable_jit``, inside another trace, for inputs on another device or on several, and for
non-array leaves; a function that cannot be exported (a host callback) is jitted in this
process. The results are those of ``jax.jit(fn)``: the same module is compiled (records of the
golden demo run are byte-identical), donation included.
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
    """Keep exported programs in ``path`` from now on (None: plain ``jax.jit``). Without
    ``flatbuffers`` (``Exported.serialize`` needs it) the programs stay on plain ``jax.jit``:
    every export would fail and cost a second trace."""
    if path is not None:
        try:
            import flatbuffers  # noqa: F401
        except ImportError:
            log.warning("flatbuffers is not installed: step programs are traced in every "
                        "process (pip install flatbuffers)")
            path = None
        else:
            path.mkdir(parents=True, exist_ok=True)
    _FOLDER[0] = path


def _aval(x) -> tuple | None:
    """(shape, dtype, weak type) of an input leaf as jit would see it; None where the leaf
    needs the plain jit path."""
    if isinstance(x, jax.core.Tracer):
        return None
    if isinstance(x, jax.Array):
        if x.sharding.device_set != {jax.devices()[0]}:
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
    """``jax.jit(fn, static_argnames, donate_argnums)`` whose traces outlive the process."""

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
        if where is None or jax.config.jax_disable_jit:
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
        out = call(*leaves)
        if not any(isinstance(x, jax.Array) and x.committed for x in leaves):
            out = [_uncommitted(x) for x in out]
        return jax.tree_util.tree_unflatten(out_tree, out)

    def _donated_leaves(self, dynamic) -> tuple[int, ...]:
        # flattened like ``dynamic`` itself (a dict flattens in sorted key order)
        flags = jax.tree_util.tree_leaves(
            {k: jax.tree_util.tree_map(lambda _, k=k: k in self.donated, v)
             for k, v in dynamic.items()})
        return tuple(i for i, f in enumerate(flags) if f)

    def _load_or_export(self, where, key, static, dynamic, tree, leaves):
        """(callable of the flat leaves, output tree) for one variant: read from ``where`` if
        an earlier process kept it, else exported here (and kept)."""
        from jax import export

        from acejax.tasks.suite_cache import code_digest
        d = jax.devices()[0]
        text = repr((self.name, code_digest(), jax.__version__, d.platform, d.device_kind,
                     os.environ.get("XLA_FLAGS", ""), key))
        keep = " at 0x" not in text
        digest = hashlib.sha256(text.encode()).hexdigest()[:32]
        path = where / f"{self.name.rsplit('.', 1)[-1].lstrip('_')}-{digest}.exported"
        donate = self._donated_leaves(dynamic)
        if keep and path.exists():
            try:
                blob, out_tree = pickle.loads(path.read_bytes())
                exp = export.deserialize(bytearray(blob))
                return _call(exp, donate), out_tree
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
            try:
                fd, tmp = tempfile.mkstemp(dir=where, prefix=".program-")
                with os.fdopen(fd, "wb") as f:
                    f.write(pickle.dumps((bytes(blob), trees[-1])))
                os.replace(tmp, path)  # atomic: processes sharing the folder see it whole
            except OSError as e:
                log.warning("exported program %s not kept (%s)", path.name, e)
        return _call(exp, donate), trees[-1]


def _uncommitted(x: jax.Array) -> jax.Array:
    """``x`` without its commitment to a device (no copy).

    jit leaves the outputs of uncommitted inputs uncommitted; a program holding call_exported
    commits them (JAX counts its outputs' memory spaces as transfers), and the plain jit
    programs downstream would then compile once per mix of committed and uncommitted inputs.
    There is no public API for it; without the private one the outputs stay committed, which
    costs compiles only."""
    try:
        from jax._src.array import ArrayImpl
        return ArrayImpl(x.aval, x.sharding, x._arrays, committed=False, _skip_checks=True)
    except Exception:
        return x


def _call(exp, donate):
    # One placement for every call: a mix of committed and uncommitted inputs would otherwise
    # lower (and compile) the exported module once per mix.
    return jax.jit(exp.call, in_shardings=jax.sharding.SingleDeviceSharding(jax.devices()[0]),
                   donate_argnums=donate)


def program(fn=None, *, static_argnames=(), donate_argnums=()):
    """Decorator: ``@program(static_argnames=(...), donate_argnums=(...))`` in place of
    ``@partial(jax.jit, ...)``."""
    if fn is None:
        return lambda f: Program(f, tuple(static_argnames), tuple(donate_argnums))
    return Program(fn, tuple(static_argnames), tuple(donate_argnums))
