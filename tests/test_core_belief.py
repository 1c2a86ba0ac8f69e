import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bctoolkit.core.belief import GaussianBelief, ParticleBelief, normalise_log_weights
from bctoolkit.core.errors import ObservationError


def _poses(n, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-1, 1, (n, 3)) * [0.01, 0.01, np.pi]


def test_ess_uniform_is_n_and_one_hot_is_one():
    b = ParticleBelief(_poses(100), np.zeros(100))
    assert b.ess == pytest.approx(100.0)
    lw = np.full(100, -np.inf)
    lw[7] = 0.0
    b1 = ParticleBelief(_poses(100), lw)
    assert b1.ess == pytest.approx(1.0)
    np.testing.assert_allclose(b1.mean(), b1.poses[7])
    np.testing.assert_allclose(b1.map(), b1.poses[7])


@given(st.floats(-1e6, 1e6, allow_nan=False))
def test_ess_invariant_to_log_weight_shift(c):
    rng = np.random.default_rng(3)
    lw = rng.normal(size=50) * 3
    a = ParticleBelief(_poses(50), lw)
    b = ParticleBelief(_poses(50), lw + c)
    assert a.ess == pytest.approx(b.ess, rel=1e-9)
    np.testing.assert_allclose(a.weights, b.weights, atol=1e-12)


def test_huge_log_weights_do_not_overflow():
    lw = np.array([1e308, 1e308 - 1e292, -1e308])
    W = normalise_log_weights(np.array([1000.0, 999.0, -np.inf]))
    np.testing.assert_allclose(W, [1 / (1 + np.exp(-1)), np.exp(-1) / (1 + np.exp(-1)), 0.0])
    assert np.all(np.isfinite(normalise_log_weights(lw)))


def test_degenerate_weights_raise_typed():
    with pytest.raises(ObservationError, match="log_w"):
        ParticleBelief(_poses(3), [-np.inf] * 3)
    with pytest.raises(ObservationError, match="log_w"):
        ParticleBelief(_poses(3), [0.0, np.nan, 0.0])
    with pytest.raises(ObservationError, match=r"shape \(3,\)"):
        ParticleBelief(_poses(3), [0.0, 0.0])


def test_mean_circular_yaw_and_covariance_wrap():
    poses = np.array([[0, 0, np.pi - 0.1], [0, 0, -np.pi + 0.1]])
    b = ParticleBelief(poses, np.zeros(2))
    assert abs(abs(b.mean()[2]) - np.pi) < 1e-12
    assert b.covariance()[2, 2] == pytest.approx(0.01)


def test_top_k_and_entropy():
    lw = np.log(np.array([0.5, 0.3, 0.1, 0.1]))
    b = ParticleBelief(_poses(4), lw)
    t = b.top_k(2)
    np.testing.assert_allclose(t.weights, [0.625, 0.375])
    assert b.entropy() == pytest.approx(-np.sum(np.exp(lw) * lw))
    assert ParticleBelief(_poses(8), np.zeros(8)).entropy() == pytest.approx(np.log(8))


def test_sample_uses_generator_deterministically():
    b = ParticleBelief(_poses(10), np.arange(10.0))
    s1 = b.sample(20, np.random.default_rng(5))
    s2 = b.sample(20, np.random.default_rng(5))
    np.testing.assert_array_equal(s1, s2)


def test_yaw_spread_modulo_symmetry():
    poses = np.array([[0, 0, 0.0], [0, 0, np.pi]] * 5)
    b = ParticleBelief(poses, np.zeros(10))
    assert b.yaw_spread(1) > 1.0
    assert b.yaw_spread(2) == pytest.approx(0.0, abs=1e-6)


def test_gaussian_belief_sample_entropy():
    g = GaussianBelief([0.0, 0.0, np.pi - 0.01], np.diag([1e-6, 1e-6, 1e-2]))
    s = g.sample(2000, np.random.default_rng(0))
    assert np.all(s[:, 2] <= np.pi) and np.all(s[:, 2] > -np.pi)
    assert g.entropy() == pytest.approx(0.5 * np.log(np.linalg.det(2 * np.pi * np.e * g.cov)))
    with pytest.raises(ObservationError, match="cov"):
        GaussianBelief([0, 0, 0], np.eye(2))


def test_map_uses_the_log_posterior_when_weights_are_equal():
    """After resampling all weights are equal; ``log_posterior`` (NaN -> -inf) still picks the
    mode, travels with ``top_k``, and without a finite entry the weights decide."""
    P = _poses(6)
    lp = np.array([0.0, 3.0, np.nan, 1.0, -np.inf, 2.0])
    b = ParticleBelief(P, np.zeros(6), lp)
    np.testing.assert_array_equal(b.map(), b.poses[1])
    assert b.log_posterior[2] == -np.inf and not b.log_posterior.flags.writeable
    np.testing.assert_array_equal(b.top_k(3).log_posterior, [0.0, 3.0, -np.inf])
    assert ParticleBelief(P, np.zeros(6)).top_k(2).log_posterior is None
    lw = np.log([0.1, 0.1, 0.5, 0.1, 0.1, 0.1])
    np.testing.assert_array_equal(ParticleBelief(P, lw, np.full(6, -np.inf)).map(), b.poses[2])
    with pytest.raises(ObservationError, match=r"log_posterior: expected shape \(6,\)"):
        ParticleBelief(P, np.zeros(6), np.zeros(5))
