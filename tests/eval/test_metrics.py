import numpy as np
import pytest

from acejax.eval.metrics import (bootstrap_ci, llm_match, llm_match_spl, path_efficiency, spl,
                                 success)


def test_success_threshold_is_inclusive():
    np.testing.assert_array_equal(success([0.0, 0.99, 1.0, 1.01]), [1, 1, 1, 0])


def test_spl_hand_computed():
    # succeeded on a 5 m shortest path after walking 8 m: 5/8; failed: 0; walked less than
    # the shortest path (impossible in practice, clamped): 1.
    np.testing.assert_allclose(spl([1, 0, 1], [8.0, 3.0, 4.0], [5.0, 3.0, 5.0]), [0.625, 0.0, 1.0])
    assert path_efficiency(0.0, 0.0) == 1.0


def test_llm_match_maps_scores():
    np.testing.assert_allclose(llm_match([1, 2, 3, 4, 5]), [0, 0.25, 0.5, 0.75, 1.0])
    # score 4 (0.75) over a path twice the shortest: 0.375
    np.testing.assert_allclose(llm_match_spl([4], [10.0], [5.0]), [0.375])
    with pytest.raises(ValueError):
        llm_match([0])
    with pytest.raises(ValueError):
        llm_match([6])


def test_bootstrap_ci_brackets_the_mean():
    v = np.r_[np.zeros(50), np.ones(50)]
    m, lo, hi = bootstrap_ci(v)
    assert m == 0.5 and lo < 0.5 < hi and 0.35 < lo and hi < 0.65
    assert bootstrap_ci([1.0, 1.0]) == (1.0, 1.0, 1.0)
