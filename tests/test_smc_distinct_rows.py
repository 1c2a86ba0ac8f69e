"""The tempered sampler's factors score each distinct pose once (resampled copies share it)."""

import numpy as np

from bctoolkit.estimators.smc import on_distinct_rows


def test_each_distinct_row_once_in_first_occurrence_order():
    rng = np.random.default_rng(3)
    base = rng.normal(size=(6, 3))
    idx = np.array([4, 4, 0, 5, 0, 0, 2, 4, 1, 3, 3])
    x = base[idx]
    seen = []

    def fn(p):
        seen.append(p.copy())
        return np.sin(p[:, 0]) * 3.0 + p[:, 1] * p[:, 2]

    out = on_distinct_rows(fn, x)
    assert len(seen) == 1
    np.testing.assert_array_equal(seen[0], base[[4, 0, 5, 2, 1, 3]])  # first occurrences
    np.testing.assert_array_equal(out, fn(x))  # bit-for-bit the all-rows values


def test_all_distinct_and_tiny_inputs_pass_through():
    calls = []

    def fn(p):
        calls.append(len(p))
        return p.sum(axis=1)

    x = np.arange(12.0).reshape(4, 3)
    np.testing.assert_array_equal(on_distinct_rows(fn, x), x.sum(axis=1))
    np.testing.assert_array_equal(on_distinct_rows(fn, x[:1]), x[:1].sum(axis=1))
    assert on_distinct_rows(fn, np.zeros((0, 3))).shape == (0,)
    assert calls == [4, 1, 0]


def test_rows_are_compared_bytewise():
    # -0.0 and 0.0 (equal as floats) are different inputs: each is scored
    x = np.array([[0.0, 1.0, 2.0], [-0.0, 1.0, 2.0], [0.0, 1.0, 2.0]])
    n = []

    def fn(p):
        n.append(len(p))
        return np.copysign(1.0, p[:, 0])

    np.testing.assert_array_equal(on_distinct_rows(fn, x), [1.0, -1.0, 1.0])
    assert n == [2]
