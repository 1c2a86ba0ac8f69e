import numpy as np
import pytest

from bctoolkit.core.config import build
from bctoolkit.core.errors import ObservationError
from bctoolkit.core.pose import to_se3
from bctoolkit.metrics.pose_errors import (
    add,
    add_s,
    pose_errors,
    rotation_error,
    symmetric_rotation_error,
    translation_error,
)


def _brute_add_s(X, Xs, P, order="paper"):
    A = P @ X[:3, :3].T + X[:3, 3]
    B = P @ Xs[:3, :3].T + Xs[:3, 3]
    if order == "bop":
        A, B = B, A
    D = np.linalg.norm(A[:, None, :] - B[None, :, :], axis=2)
    return D.min(axis=1).mean()


@pytest.fixture(scope="module")
def geom():
    return build("geometry", {"kind": "rectangle_teeth"})


def _random_poses(rng, n):
    return np.c_[rng.uniform(-0.01, 0.01, (n, 2)), rng.uniform(-np.pi, np.pi, n)]


def test_add_s_kdtree_equals_brute_force(geom):
    rng = np.random.default_rng(1)
    P = geom.model_points(300, rng)
    est, gt = _random_poses(rng, 8), _random_poses(rng, 8)
    for order in ("paper", "bop"):
        got = add_s(est, gt, P, order=order)
        ref = [_brute_add_s(to_se3(e), to_se3(g), P, order) for e, g in zip(est, gt, strict=True)]
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-15)
    # the two argument orders are different quantities in general
    assert not np.allclose(add_s(est, gt, P), add_s(est, gt, P, order="bop"))


def test_add_s_zero_under_symmetry_and_add_not():
    g = build("geometry", {"kind": "rectangle"})
    assert np.allclose(g.symmetry, [0.0, np.pi])
    # model points closed under the symmetry (a symmetric sample of the symmetric part)
    P0 = g.model_points(400, np.random.default_rng(2))
    P = np.concatenate([P0, P0 * [-1, -1, 1]])
    gt = np.array([0.01, -0.02, 0.3])
    est = gt + [0.0, 0.0, np.pi]
    assert add_s(est, gt, P) == pytest.approx(0.0, abs=1e-12)
    assert add(est, gt, P) > 0.01  # 180° flip moves points by centimetres
    assert symmetric_rotation_error(est, gt, g.symmetry) == pytest.approx(0.0, abs=1e-7)
    assert rotation_error(est, gt) == pytest.approx(np.pi)


def test_add_s_small_for_symmetric_flip_with_sampled_model():
    # plain surface samples (not symmetrised): ADD-S is at the sampling density, ADD is not
    g = build("geometry", {"kind": "ellipse"})
    P = g.model_points(4000, np.random.default_rng(21))
    gt = np.array([0.0, 0.0, 0.2])
    flip = gt + [0.0, 0.0, np.pi]
    assert add_s(flip, gt, P) < 1.5e-3 < 0.01 < add(flip, gt, P)
    # the C1 teeth part is not invariant: its flip costs more than the sampling density
    gt_teeth = build("geometry", {"kind": "ellipse_teeth"})
    Pt = gt_teeth.model_points(4000, np.random.default_rng(21))
    assert add_s(flip, gt, Pt) > add_s(flip, gt, P)


def test_insertion_result_metric_type():
    from bctoolkit.metrics.insertion import InsertionResult

    r = InsertionResult(success=True, final_depth=0.02, max_lateral_force=3.5)
    assert r.to_dict()["final_depth"] == 0.02 and r.to_dict()["success"] is True


def test_add_geq_add_s_always(geom):
    rng = np.random.default_rng(3)
    P = geom.model_points(200, rng)
    est = _random_poses(rng, 50)
    gt = _random_poses(rng, 50)
    a, s = add(est, gt, P), add_s(est, gt, P)
    assert np.all(a >= s - 1e-15) and np.all(s >= 0)
    np.testing.assert_allclose(add_s(gt, gt, P), 0.0, atol=1e-12)
    assert np.all(add(gt, gt, P) == 0.0)


def test_rotation_error_wraps():
    e = rotation_error([0, 0, np.deg2rad(179.0)], [0, 0, np.deg2rad(-179.0)])
    assert np.rad2deg(e) == pytest.approx(2.0, abs=1e-6)
    e = symmetric_rotation_error([0, 0, np.deg2rad(179.0)], [0, 0, np.deg2rad(-179.0)], [0.0])
    assert np.rad2deg(e) == pytest.approx(2.0, abs=1e-6)
    # clipped arccos: identical rotations (trace slightly > 3 by rounding) give 0, not NaN
    R = to_se3([0.0, 0.0, 0.1234567])
    assert rotation_error(R, R.copy()) == 0.0


def test_symmetric_rotation_error_known_values():
    sym = np.array([0.0, np.pi / 2, np.pi, 3 * np.pi / 2])
    est = np.array([[0, 0, np.deg2rad(a)] for a in (0, 44, 46, 90, 100, -170)])
    want = np.deg2rad([0, 44, 44, 0, 10, 10])
    np.testing.assert_allclose(symmetric_rotation_error(est, [0, 0, 0], sym), want, atol=1e-7)


def test_translation_error_planar_and_se3_agree():
    rng = np.random.default_rng(4)
    est, gt = _random_poses(rng, 10), _random_poses(rng, 10)
    np.testing.assert_allclose(translation_error(est, gt),
                               np.linalg.norm(est[:, :2] - gt[:, :2], axis=1))
    np.testing.assert_allclose(translation_error(to_se3(est, 0.3), to_se3(gt, 0.3)),
                               translation_error(est, gt))
    np.testing.assert_allclose(rotation_error(to_se3(est), to_se3(gt)), rotation_error(est, gt))


def test_batched_equals_looped(geom):
    rng = np.random.default_rng(5)
    P = geom.model_points(150, rng)
    est, gt = _random_poses(rng, 12), _random_poses(rng, 12)
    for f in (lambda e, g: add(e, g, P), lambda e, g: add_s(e, g, P), translation_error,
              rotation_error, lambda e, g: symmetric_rotation_error(e, g, [0.0, np.pi])):
        batched = f(est, gt)
        looped = np.array([f(e, g) for e, g in zip(est, gt, strict=True)])
        assert isinstance(f(est[0], gt[0]), float)
        np.testing.assert_allclose(batched, looped, rtol=1e-12, atol=1e-15)
        # a single ground truth broadcasts against a batch
        np.testing.assert_allclose(f(est, gt[0]), [f(e, gt[0]) for e in est], rtol=1e-12,
                                   atol=1e-15)
    # chunking in add_s does not change the result
    np.testing.assert_allclose(add_s(est, gt, P, chunk=5), add_s(est, gt, P), rtol=0, atol=0)


def test_se3_with_tilt():
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(6)
    R = Rotation.random(2, random_state=np.random.RandomState(0)).as_matrix()
    X = np.tile(np.eye(4), (2, 1, 1))
    X[:, :3, :3] = R
    X[:, :3, 3] = rng.normal(size=(2, 3))
    want = np.arccos(np.clip((np.trace(R[0] @ R[1].T) - 1) / 2, -1, 1))
    assert rotation_error(X[0], X[1]) == pytest.approx(want)
    assert translation_error(X[0], X[1]) == pytest.approx(np.linalg.norm(X[0, :3, 3] - X[1, :3, 3]))


def test_pose_errors_dict_and_bad_input(geom):
    out = pose_errors([[0, 0, np.pi]], [[0, 0, 0]], geometry=geom)
    assert set(out) == {"add", "add_s", "d_t", "d_R", "d_R_sym"}
    assert out["d_R_sym"][0] == pytest.approx(np.pi)  # rectangle_teeth is C1
    with pytest.raises(ObservationError, match="est"):
        add([[0, 0]], [[0, 0, 0]], np.zeros((3, 3)))
    with pytest.raises(ObservationError, match="batch sizes"):
        translation_error(np.zeros((3, 3)), np.zeros((2, 3)))
    with pytest.raises(ObservationError, match="model_points"):
        add_s([0, 0, 0], [0, 0, 0], np.zeros((0, 3)))
    with pytest.raises(ObservationError, match="NaN"):
        rotation_error([0, 0, np.nan], [0, 0, 0])


def test_repeated_poses_scored_once_with_the_same_values(geom):
    # a resampled belief's copies: ADD and ADD-S score each distinct pose once; the values
    # are bit-for-bit those of the distinct poses alone and of one pose at a time
    rng = np.random.default_rng(11)
    P = geom.model_points(300, rng)
    distinct = _random_poses(rng, 9)
    idx = rng.integers(0, 9, 40)
    est, gt = distinct[idx], _random_poses(rng, 1)[0]
    for f in (add, add_s, lambda e, g, p: add_s(e, g, p, order="bop")):
        dup, once = f(est, gt, P), f(distinct, gt, P)
        np.testing.assert_array_equal(dup, once[idx])
        np.testing.assert_array_equal(dup[:3], [f(e, gt, P) for e in est[:3]])
    # pairs are distinct when the ground truths differ: the same estimate against two truths
    gts = _random_poses(rng, 2)
    two = add(np.stack([distinct[0], distinct[0]]), gts, P)
    assert two[0] != two[1]
    np.testing.assert_array_equal(two, [add(distinct[0], g, P) for g in gts])
