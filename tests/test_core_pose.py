import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bctoolkit.core import pose as P

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


def test_wrap_yaw_range_and_pi_convention():
    t = np.array([np.pi, -np.pi, 3 * np.pi, -3 * np.pi, 0.0, 2 * np.pi, 7.0])
    w = P.wrap_yaw(t)
    assert np.all(w > -np.pi) and np.all(w <= np.pi)
    np.testing.assert_allclose(w[:4], np.pi)  # -π maps to +π: the interval is (-π, π]
    np.testing.assert_allclose(w[4:6], 0.0, atol=1e-12)
    np.testing.assert_allclose(w[6], 7.0 - 2 * np.pi)


@given(finite)
def test_wrap_yaw_preserves_angle(t):
    w = P.wrap_yaw(t)
    assert -np.pi < w <= np.pi
    assert abs(np.sin(w) - np.sin(t)) < 1e-9 and abs(np.cos(w) - np.cos(t)) < 1e-9


def test_yaw_distance_across_pi():
    assert P.yaw_distance(np.deg2rad(179), np.deg2rad(-179)) == pytest.approx(np.deg2rad(2))


def test_circular_mean_across_pi():
    t = np.deg2rad([170.0, -170.0])
    assert abs(P.wrap_yaw(P.circular_mean(t) - np.pi)) < 1e-12
    w = np.array([3.0, 1.0])  # weights pull toward 170°
    m = P.circular_mean(t, w)
    assert np.rad2deg(m) == pytest.approx(175.0, abs=0.2)
    # arithmetic mean would be 0: the circular one is near ±π
    assert abs(P.wrap_yaw(P.circular_mean(np.deg2rad([179, -179, 178, -178])) - np.pi)) < 1e-9


def test_weighted_mean_pose_is_circular_in_yaw():
    poses = np.array([[0.0, 0.0, np.deg2rad(179)], [1.0, 2.0, np.deg2rad(-179)]])
    m = P.weighted_mean_pose(poses, [1, 1])
    np.testing.assert_allclose(m[:2], [0.5, 1.0])
    assert abs(abs(m[2]) - np.pi) < 1e-9


@settings(max_examples=50)
@given(st.lists(st.tuples(finite, finite, finite), min_size=1, max_size=8))
def test_compose_inverse_identity(rows):
    a = np.array(rows)
    ident = P.compose(a, P.inverse(a))
    np.testing.assert_allclose(ident[:, :2], 0.0, atol=1e-8)
    np.testing.assert_allclose(np.sin(ident[:, 2]), 0.0, atol=1e-9)


def test_compose_matches_se3_product():
    rng = np.random.default_rng(0)
    a = rng.uniform(-1, 1, (20, 3)) * [1, 1, 3]
    b = rng.uniform(-1, 1, (20, 3)) * [1, 1, 3]
    T = P.to_se3(a) @ P.to_se3(b)
    np.testing.assert_allclose(P.to_se3(P.compose(a, b)), T, atol=1e-12)
    np.testing.assert_allclose(
        P.relative(a, P.compose(a, b)), P.compose(np.zeros(3), b), atol=1e-12
    )


def test_se3_round_trip_and_height():
    rng = np.random.default_rng(1)
    p = rng.uniform(-1, 1, (50, 3)) * [0.5, 0.5, np.pi]
    T = P.to_se3(p, z=0.04)
    assert T.shape == (50, 4, 4)
    np.testing.assert_allclose(T[:, 2, 3], 0.04)
    np.testing.assert_allclose(T[:, 2, :3], [[0, 0, 1]] * 50)  # no roll/pitch
    np.testing.assert_allclose(
        P.from_se3(T), np.column_stack([p[:, :2], P.wrap_yaw(p[:, 2])]), atol=1e-12
    )


def test_rigid_transform_round_trip():
    p = np.array([0.55, -0.01, 2.5])
    X = P.to_rigid_transform(p, z=0.04)
    np.testing.assert_allclose(X.translation(), [0.55, -0.01, 0.04])
    np.testing.assert_allclose(P.from_rigid_transform(X), p, atol=1e-12)


def test_rotation_geodesic_clipped():
    R = P.rotz(np.array([0.3, np.pi]))
    np.testing.assert_allclose(
        P.rotation_geodesic(R, P.rotz(np.array([0.0, -np.pi]))), [0.3, 0.0], atol=1e-7
    )
    # a slightly non-orthonormal input must not produce NaN
    Rn = np.eye(3) * (1 + 1e-12)
    assert np.isfinite(P.rotation_geodesic(Rn, np.eye(3)))


def test_as_poses_errors():
    from bctoolkit.core.errors import ObservationError

    with pytest.raises(ObservationError, match=r"shape \(N, 3\)"):
        P.as_poses(np.zeros((4, 2)))
    with pytest.raises(ObservationError, match="NaN"):
        P.as_poses([[0, np.nan, 0]])


def test_rodrigues_known_answers():
    t = 0.7
    R = P.rodrigues(np.array([0.0, 0.0, 1.0]), np.sin(t), np.cos(t))
    np.testing.assert_allclose(R, P.rotz(t), atol=1e-15)
    k = np.array([1.0, 2.0, -2.0]) / 3.0
    R = P.rodrigues(k, np.sin(1.1), np.cos(1.1))
    np.testing.assert_allclose(R @ k, k, atol=1e-15)  # the axis is fixed
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-15)
    assert np.isclose(np.linalg.det(R), 1.0)
    assert np.isclose(np.trace(R), 1 + 2 * np.cos(1.1))  # the rotation angle


def test_distinct_rows_first_occurrences_in_order_and_the_inverse():
    from bctoolkit.core.pose import distinct_rows

    x = np.array([[1.0, 2, 3], [0, 0, 0], [1, 2, 3], [0, 0, -0.0], [0, 0, 0]])
    first, inv = distinct_rows(x)
    # bytewise: -0.0 differs from 0.0
    assert first.tolist() == [0, 1, 3] and inv.tolist() == [0, 1, 0, 2, 1]
    assert np.array_equal(x[first][inv], x)
