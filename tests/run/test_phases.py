"""The phase clock: nesting, compile seconds counted apart, the union of compile spans."""

import time

import jax
import jax.numpy as jnp

from acejax.run import phases
from acejax.run.driver import batch_bucket
from acejax.run.phases import NO_CLOCK, PhaseClock


def test_compile_spans_are_a_union_clipped_to_the_window(monkeypatch):
    monkeypatch.setattr(phases, "_spans", [(0.0, 2.0), (1.0, 3.0), (5.0, 6.0), (9.0, 12.0)])
    # [0, 3] (nested spans once) + [5, 6] + [9, 10] inside [0, 10]
    assert phases.compile_seconds(0.0, 10.0) == 3.0 + 1.0 + 1.0
    assert phases.compile_seconds(2.5, 5.5) == 0.5 + 0.5
    assert phases.compile_seconds(6.0, 9.0) == 0.0


def test_inner_phases_are_not_counted_in_outer_ones():
    clock = PhaseClock(sync=False)
    with clock.phase("host"):
        time.sleep(0.05)
        with clock.phase("think"):
            time.sleep(0.1)
        time.sleep(0.05)
    assert 0.09 <= clock.seconds["think"] < 0.3
    assert 0.09 <= clock.seconds["host"] < 0.3
    assert abs(clock.total() - 0.2) < 0.1


def test_compilation_inside_a_phase_goes_to_compile():
    clock = PhaseClock(sync=True)

    @jax.jit
    def f(x):
        for _ in range(30):
            x = jnp.sin(x) @ x.T
        return x

    x = jnp.ones((64, 64)) * 0.01
    with clock.phase("observe"):
        clock.ready(f(x))
    assert clock.seconds["compile"] > 0
    first = clock.seconds["compile"]
    with clock.phase("observe"):
        clock.ready(f(x))  # cached: no compile
    assert clock.seconds["compile"] == first


def test_no_clock_times_nothing():
    with NO_CLOCK.phase("observe"):
        assert NO_CLOCK.ready(1, 2) == 1
    assert NO_CLOCK.seconds == {}


def test_batch_buckets():
    assert [batch_bucket(b) for b in (1, 2, 3, 5, 8, 9, 20, 64, 65)] == \
        [1, 2, 4, 8, 8, 16, 32, 64, 128]
    assert batch_bucket(6, devices=3) == 6  # 8 does not split over 3 devices
    assert batch_bucket(6, devices=2) == 8
    assert batch_bucket(7, devices=3) == 9
