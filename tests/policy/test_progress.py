import math

import jax.numpy as jnp
import numpy as np
import pytest

from acejax.policy.progress import (PROGRESS_EPS, low_progress_score, progress_penalty,
                                    proximity, window_progress)


def window(segments, w=4):
    """segments newest first as ((sx, sy), (ex, ey)); padded to w rows."""
    s = np.zeros((w, 2), np.float32)
    e = np.zeros((w, 2), np.float32)
    for k, (a, b) in enumerate(segments):
        s[k], e[k] = a, b
    mask = np.arange(w) < len(segments)
    return jnp.asarray(s), jnp.asarray(e), jnp.asarray(mask)


def test_eq27_proximity():
    a = jnp.array([[0.0, 0.0], [8.0, 0.0], [3.0, 4.0]])
    np.testing.assert_allclose(proximity(a, jnp.zeros(2), jnp.float32(8.0)),
                               [1.0, math.exp(-1.0), math.exp(-25.0 / 64.0)], rtol=1e-6)


def test_eq28_length_and_displacement():
    # Chronological: (0,0)→(3,0)→(3,4): L = 7, Δ = ‖(3,4) - (0,0)‖ = 5.
    s, e, m = window([((3, 0), (3, 4)), ((0, 0), (3, 0))])
    length, disp = window_progress(s, e, m)
    assert float(length) == pytest.approx(7.0) and float(disp) == pytest.approx(5.0)
    # Rows beyond the mask are ignored even if they hold data.
    s2 = s.at[3].set(jnp.array([100.0, 100.0]))
    assert float(window_progress(s2, e, m)[0]) == pytest.approx(7.0)
    # Empty window.
    s, e, m = window([])
    assert tuple(map(float, window_progress(s, e, m))) == (0.0, 0.0)


@pytest.mark.parametrize("length, disp, n, chi", [
    (7.0, 5.0, 2, 0.0),  # ratio 0.714 ≥ β: clipped at 0
    (4.0, 0.0, 2, 1.0),  # back and forth: no net progress
    (10.0, 2.0, 4, 1.0 - 0.2 / 0.35),  # 0.428571...
    (0.0, 0.0, 3, 1.0),  # stuck in place: L = Δ = 0
    (0.0, 0.0, 0, 0.0),  # empty window: χ = 0 by convention
    (5.0, 0.0, 0, 0.0),
])
def test_eq29_low_progress_score(length, disp, n, chi):
    got = low_progress_score(jnp.float32(length), jnp.float32(disp), jnp.int32(n),
                             jnp.float32(0.35))
    assert float(got) == pytest.approx(chi, abs=1e-6)


def test_eq29_uses_epsilon():
    got = float(low_progress_score(jnp.float32(1.0), jnp.float32(0.35), jnp.int32(1),
                                   jnp.float32(0.35)))
    assert got == pytest.approx(1.0 - 1.0 / (1.0 + PROGRESS_EPS), abs=1e-6)


def test_eq30_penalty_hand_values():
    s, e, m = window([((0, 0), (8, 0)), ((0, 0), (0, 20))])  # ends (8,0) and (0,20)
    q = jnp.array([[0.0, 0.0], [16.0, 0.0], [100.0, 100.0], [0.0, 24.0]])
    agent = jnp.array([0.0, 0.0])
    got = progress_penalty(jnp.float32(0.5), q, e, m, agent, jnp.float32(8.0))
    expect = 0.5 * np.array([
        1.0,  # q at the agent: φ(q, p_t) = 1
        max(math.exp(-1.0), math.exp(-4.0), math.exp(-(16 ** 2 + 20 ** 2) / 64)),
        0.0,  # far from everything (underflows to 0)
        max(math.exp(-16.0 / 64.0), math.exp(-(64 + 576) / 64)),  # 4 m from the end (0, 20)
    ])
    np.testing.assert_allclose(got, expect, rtol=1e-5, atol=1e-30)


def test_eq30_empty_window_keeps_only_current_position_term():
    s, e, m = window([])
    e = e.at[0].set(jnp.array([1.0, 0.0]))  # masked out: must not count
    q = jnp.array([[1.0, 0.0]])
    got = progress_penalty(jnp.float32(1.0), q, e, m, jnp.array([9.0, 0.0]), jnp.float32(8.0))
    np.testing.assert_allclose(got, [math.exp(-1.0)], rtol=1e-6)
    zero = progress_penalty(jnp.float32(0.0), q, e, m, jnp.zeros(2), jnp.float32(8.0))
    assert float(zero[0]) == 0.0
