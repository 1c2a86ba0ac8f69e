import numpy as np
import pytest

from bctoolkit.core.errors import ConfigError, ObservationError
from bctoolkit.estimators import resampling
from bctoolkit.estimators.resampling import SCHEMES, offspring_counts, resample

ALL = sorted(SCHEMES)


def test_registry_has_the_four_schemes():
    assert set(ALL) >= {"systematic", "multinomial", "stratified", "residual"}
    with pytest.raises(ConfigError, match="valid schemes"):
        resample("sytematic", np.ones(3) / 3, 3, np.random.default_rng(0))


@pytest.mark.parametrize("name", ALL)
def test_offspring_counts_unbiased(name):
    rng = np.random.default_rng(1)
    W = rng.dirichlet(np.full(20, 0.5))
    M, R = 50, 4000
    counts = np.zeros(20)
    for _ in range(R):
        A = resample(name, W, M, rng)
        assert A.shape == (M,) and A.dtype == np.int64
        assert np.all(np.diff(A) >= 0)
        counts += offspring_counts(A, 20)
    mean = counts / R
    # std of the mean count is at most sqrt(M W (1 - W) / R) (multinomial is the worst)
    tol = 5 * np.sqrt(M * W * (1 - W) / R) + 1e-9
    assert np.all(np.abs(mean - M * W) <= tol), (mean - M * W, tol)


@pytest.mark.parametrize("seed", range(20))
def test_systematic_gives_floor_or_ceil(seed):
    rng = np.random.default_rng(seed)
    W = rng.dirichlet(np.full(30, 0.3))
    M = int(rng.integers(5, 100))
    n = offspring_counts(resample("systematic", W, M, rng), 30)
    assert n.sum() == M
    assert np.all(n >= np.floor(M * W) - 1e-9) and np.all(n <= np.ceil(M * W) + 1e-9)


def test_residual_keeps_the_deterministic_part():
    rng = np.random.default_rng(3)
    W = rng.dirichlet(np.ones(10))
    n = offspring_counts(resample("residual", W, 37, rng), 10)
    assert n.sum() == 37 and np.all(n >= np.floor(37 * W))


@pytest.mark.parametrize("name", ALL)
def test_indices_in_range_when_weights_sum_under_one(name):
    rng = np.random.default_rng(4)
    W = np.zeros(8)
    W[-1] = 1.0 - 1e-12  # last particle carries all the mass, sum just under 1
    for _ in range(200):
        A = resample(name, W, 8, rng)
        assert np.all(A == 7)
    W = np.full(5, 0.2) * (1 - 1e-15)
    for _ in range(200):
        A = resample(name, W, 1000, rng)
        assert A.min() >= 0 and A.max() <= 4


@pytest.mark.parametrize("name", ALL)
def test_zero_weight_never_selected(name):
    rng = np.random.default_rng(5)
    W = np.array([0.0, 0.5, 0.0, 0.5, 0.0])
    A = np.concatenate([resample(name, W, 7, rng) for _ in range(300)])
    assert set(np.unique(A)) <= {1, 3}


def test_bad_weights_raise_typed_error():
    rng = np.random.default_rng(0)
    for W in (np.array([np.nan, 1.0]), np.array([-1.0, 2.0]), np.zeros(3), np.array([])):
        with pytest.raises(ObservationError, match="resampling W"):
            resample("systematic", W, 3, rng)
    with pytest.raises(ObservationError, match="resampling M"):
        resample("systematic", np.ones(2) / 2, 0, rng)


def test_decorator_registers_a_new_scheme():
    @resampling.scheme("_test_first")
    def first(W, M, rng):
        return np.zeros(M, dtype=np.int64)

    try:
        assert np.all(resample("_test_first", np.ones(3) / 3, 4, np.random.default_rng(0)) == 0)
        with pytest.raises(ConfigError, match="already registered"):
            resampling.scheme("_test_first")(lambda W, M, rng: None)
    finally:
        SCHEMES.pop("_test_first", None)
