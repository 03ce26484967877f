"""Step programs kept on disk as exported StableHLO (acejax.programs)."""

import logging
import sys
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from acejax import programs

TRACES = []  # one entry per trace of `_scaled`


class Pair(NamedTuple):
    a: jax.Array
    b: jax.Array


def _scaled(pair: Pair, k: jax.Array, power: int, label: str = "x"):
    TRACES.append(power)
    return {"sum": pair.a ** power + pair.b * k, "label_len": jnp.int32(len(label))}, pair.b.T


def _fresh():
    """A Program of `_scaled` as a new process would build it (nothing loaded in memory)."""
    return programs.program(_scaled, static_argnames=("power", "label"))


def _reference(pair, k, power, label="x"):
    return jax.jit(_scaled, static_argnames=("power", "label"))(pair, k, power, label)


@pytest.fixture
def folder(tmp_path):
    before = programs._FOLDER[0]
    programs.set_folder(tmp_path / "programs")
    yield tmp_path / "programs"
    programs.set_folder(before)


def _inputs(n=3):
    rng = np.random.default_rng(0)
    a = rng.normal(size=(n, 2)).astype(np.float32)
    b = rng.normal(size=(n, 2)).astype(np.float32)
    return Pair(jnp.asarray(a), jnp.asarray(b)), np.float32(0.5)


def _same(x, y):
    lx, tx = jax.tree_util.tree_flatten(x)
    ly, ty = jax.tree_util.tree_flatten(y)
    assert tx == ty
    for u, v in zip(lx, ly):
        assert u.dtype == v.dtype and u.shape == v.shape
        np.testing.assert_array_equal(np.asarray(u), np.asarray(v))


def test_exported_results_equal_jit_and_a_new_program_loads_without_tracing(folder):
    pair, k = _inputs()
    want = _reference(pair, k, 2)
    TRACES.clear()
    _same(_fresh()(pair, k, power=2), want)
    assert TRACES == [2] and len(list(folder.glob("scaled-*.exported"))) == 1
    TRACES.clear()
    again = _fresh()  # another process: the variant is read from the folder
    _same(again(pair, k, power=2), want)
    _same(again(pair, k, power=2), want)
    assert TRACES == []


def test_static_arguments_and_shapes_are_variants_of_their_own(folder):
    prog = _fresh()
    pair, k = _inputs()
    prog(pair, k, power=2)
    _same(prog(pair, k, power=3), _reference(pair, k, 3))
    _same(prog(pair, k, 2, "longer"), _reference(pair, k, 2, "longer"))
    big, _ = _inputs(5)
    _same(prog(big, k, power=2), _reference(big, k, 2))
    assert len(list(folder.glob("scaled-*.exported"))) == 4


def test_an_unreadable_file_is_exported_again(folder, caplog):
    pair, k = _inputs()
    _fresh()(pair, k, power=2)
    (path,) = folder.glob("scaled-*.exported")
    path.write_bytes(b"not a program")
    TRACES.clear()
    with caplog.at_level(logging.WARNING, logger="acejax.programs"):
        _same(_fresh()(pair, k, power=2), _reference(pair, k, 2))
    assert TRACES == [2] and "unreadable" in caplog.text
    TRACES.clear()
    _fresh()(pair, k, power=2)
    assert TRACES == []  # the file was replaced by a good one


def test_plain_jit_without_folder_inside_a_trace_and_under_disable_jit(folder):
    pair, k = _inputs()
    want = _reference(pair, k, 2)
    prog = _fresh()
    _same(jax.jit(lambda p, k: prog(p, k, power=2))(pair, k), want)
    programs.set_folder(None)
    _same(prog(pair, k, power=2), want)
    with jax.disable_jit():  # op by op, as jax.jit(fn) is then
        _same(prog(pair, k, power=2), _reference(pair, k, 2))
    assert not list(folder.glob("*.exported"))


def test_outputs_are_committed_as_jit_would_leave_them(folder):
    prog = _fresh()
    pair, k = _inputs()
    out, bt = prog(pair, k, power=2)
    assert not bt.committed and not out["sum"].committed
    placed = jax.device_put(pair, jax.devices()[0])
    ref = _reference(placed, k, 2)
    out, bt = prog(placed, k, power=2)
    assert bt.committed == ref[1].committed == True  # noqa: E712


def test_donated_arguments_are_deleted_and_the_others_kept(folder):
    def add(x, y):
        return x + y

    donating = programs.program(add, donate_argnums=(1,))
    x, y = jnp.arange(4.0), jnp.ones(4)
    np.testing.assert_array_equal(donating(x, y), np.arange(4.0) + 1)
    assert y.is_deleted() and not x.is_deleted()
    # the arguments flatten in sorted name order (w, y, z): the donated leaf must stay z's
    def add3(z, y, w):
        return z + y + w

    donating = programs.program(add3, donate_argnums=(0,))
    z, y, w = jnp.arange(4.0), jnp.ones(4), jnp.full(4, 2.0)
    np.testing.assert_array_equal(donating(z=z, y=y, w=w), np.arange(4.0) + 3)
    assert z.is_deleted() and not y.is_deleted() and not w.is_deleted()


def test_statics_without_a_stable_repr_are_not_kept(folder):
    class Opaque:  # repr holds an address: no later process could name it again
        pass

    def twice(x, how):
        return x * 2

    prog = programs.program(twice, static_argnames=("how",))
    np.testing.assert_array_equal(prog(jnp.ones(2), how=Opaque()), np.full(2, 2.0))
    assert not list(folder.glob("*.exported"))


def test_without_flatbuffers_the_programs_stay_on_jit(folder, monkeypatch, caplog):
    monkeypatch.setitem(sys.modules, "flatbuffers", None)  # import fails
    with caplog.at_level(logging.WARNING, logger="acejax.programs"):
        programs.set_folder(folder)
    assert programs._FOLDER[0] is None and "flatbuffers" in caplog.text
    pair, k = _inputs()
    _same(_fresh()(pair, k, power=2), _reference(pair, k, 2))
