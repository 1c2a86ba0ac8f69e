"""Depth likelihood (Eq. 6-7) on batched / VTK renders."""

import math

import numpy as np
import pytest
from conftest import make_camera_task as make_task

from bctoolkit.core.config import build
from bctoolkit.core.errors import ObservationError
from bctoolkit.core.observations import CameraIntrinsics, DepthObservation
from bctoolkit.core.pose import compose
from bctoolkit.likelihoods.depth import depth_log_likelihood, pixel_log_likelihood

TRUE = np.array([0.553, -0.004, 0.35])


def observe(task, pose, renderer="vtk", K=None):
    """A noiseless observation of ``pose`` rendered by the reference renderer."""
    K = K or task.intrinsics
    r = build("renderer", {"kind": renderer}, task)
    r.set_camera(K, task.observe_X_WC())
    return DepthObservation(r.render(pose)[0].astype(np.float64), K, task.observe_X_WC())


@pytest.fixture(scope="module")
def task():
    return make_task()


@pytest.fixture(scope="module")
def obs(task):
    return observe(task, TRUE)


@pytest.fixture(scope="module")
def lik(task):
    return build("likelihood", {"kind": "depth"}, task)


def test_pixel_score_known_answers():
    b, p, c = 0.003, 0.1, -1.0
    o = np.array([[0.2, 0.2, 0.2, 0.0, 0.2]])
    r = np.array([[[0.2, 0.203, 0.5, 0.2, 0.0]]])
    s = pixel_log_likelihood(o, r, b, p, c)[0, 0].astype(np.float64)
    lap = lambda d: math.exp(-abs(d) / b) / (2 * b)  # noqa: E731
    ref = [math.log((1 - p) * lap(d) + p * math.exp(c)) for d in (0.0, 0.003, 0.3)]
    np.testing.assert_allclose(s[:3], ref, rtol=1e-5)
    # missing observation / no rendered return: the outlier-only score log(p_out) + c_out
    np.testing.assert_allclose(s[3:], math.log(p) + c, rtol=1e-6)
    # non-finite observed values too, never NaN
    s2 = pixel_log_likelihood(
        np.array([[np.nan, np.inf, -np.inf]]), np.full((1, 1, 3), 0.2), b, p, c
    )
    np.testing.assert_allclose(s2, math.log(p) + c, rtol=1e-6)
    # reduce: mean = sum / HW
    m = depth_log_likelihood(o, r, b, p, c, "mean")
    su = depth_log_likelihood(o, r, b, p, c, "sum")
    np.testing.assert_allclose(m * 5, su)


def test_maximal_at_true_pose_and_decreasing_with_offset(task, obs, lik):
    """rectangle_teeth is asymmetric: the score peaks at the truth and falls with |offset|."""
    steps = np.array([0.0, 0.001, 0.002, 0.004, 0.008])
    for axis in (0, 1):
        P = np.tile(TRUE, (len(steps), 1))
        P[:, axis] += steps
        L = lik.log_likelihood(P, obs)
        assert np.all(np.isfinite(L))
        assert np.all(np.diff(L) < 0), (axis, L)
    yaws = np.radians([0.0, 1.0, 3.0, 8.0, 20.0, 90.0, 180.0])
    P = np.tile(TRUE, (len(yaws), 1))
    P[:, 2] += yaws
    L = lik.log_likelihood(P, obs)
    assert np.all(np.diff(L[:5]) < 0), L
    # not symmetric: a quarter turn costs a lot, a half turn (only the teeth differ) a little
    assert np.argmax(L) == 0 and L[0] - L[-2] > 0.1 and L[0] - L[-1] > 0.005
    # the true pose beats 200 random hypotheses from the prior
    R = task.bounds.sample(200, np.random.default_rng(0))
    assert lik.log_likelihood(R, obs).max() < L[0]


def test_localises_on_a_noisy_observation(task, obs, lik):
    """1 mm Laplace noise and 5% dropouts: the best of 2000 hypotheses within ±6 mm, ±10°
    of the truth lies within 1.5 mm and 3° of it."""
    rng = np.random.default_rng(9)
    d = obs.depth + rng.laplace(0.0, 1e-3, obs.depth.shape)
    d[rng.random(d.shape) < 0.05] = np.nan
    noisy = DepthObservation.from_raw(d, obs.intrinsics, obs.X_WC)
    P = TRUE + rng.uniform([-0.006, -0.006, -0.17], [0.006, 0.006, 0.17], (2000, 3))
    best = P[np.argmax(lik.log_likelihood(P, noisy))]
    assert np.hypot(*(best[:2] - TRUE[:2])) < 1.5e-3 and abs(best[2] - TRUE[2]) < np.radians(3), (
        best - TRUE
    )


def test_symmetric_under_the_symmetry_group():
    """rectangle: symmetry {0, π}: the rotated hypothesis renders the same solid."""
    t = make_task("rectangle")
    assert np.allclose(t.geometry.symmetry, [0.0, np.pi])
    o = observe(t, TRUE)
    L = build("likelihood", {"kind": "depth"}, t)
    P = t.bounds.sample(16, np.random.default_rng(1))
    P[0] = TRUE
    for s in t.geometry.symmetry:
        Ps = compose(P, np.array([0.0, 0.0, s]))
        # equal up to rasterisation ties on a few silhouette pixels (each < 10 / HW)
        np.testing.assert_allclose(
            L.log_likelihood(Ps, o), L.log_likelihood(P, o), atol=3 * 10 / 48**2
        )
    Lq = L.log_likelihood(compose(TRUE, np.array([0.0, 0.0, np.pi / 2])), o)
    assert L.log_likelihood(TRUE, o) - Lq > 0.1  # a quarter turn is not a symmetry


def test_invalid_pixels_give_finite_scores(task, obs, lik):
    rng = np.random.default_rng(2)
    raw = obs.depth.copy()
    H, W = raw.shape
    idx = rng.choice(H * W, size=600, replace=False)
    raw.reshape(-1)[idx[:200]] = np.nan
    raw.reshape(-1)[idx[200:400]] = np.inf
    raw.reshape(-1)[idx[400:]] = 0.0
    holey = DepthObservation.from_raw(raw, obs.intrinsics, obs.X_WC)
    assert holey.valid.sum() == H * W - 600
    P = np.vstack([TRUE, task.bounds.sample(31, rng)])
    L = lik.log_likelihood(P, holey)
    assert np.all(np.isfinite(L)) and np.argmax(L) == 0
    # an observation with no valid pixel scores the outlier term for everyone
    empty = DepthObservation.from_raw(np.full((H, W), np.nan), obs.intrinsics, obs.X_WC)
    c = math.log(lik.cfg.p_out) + lik.cfg.c_out
    np.testing.assert_allclose(lik.log_likelihood(P, empty), c, rtol=1e-6)


def test_mean_reduction_is_resolution_invariant():
    """The same scene at 40x40 and 80x80: mean-reduced scores agree within tolerance."""
    P = np.tile(TRUE, (6, 1))
    P[:, 0] += [0.0, 0.001, 0.003, 0.0, 0.0, -0.006]
    P[:, 2] += [0.0, 0.0, 0.0, 0.05, 0.3, 0.0]
    out = []
    for n in (40, 80):
        t = make_task(w=n, h=n)
        o = observe(t, TRUE)
        out.append(build("likelihood", {"kind": "depth"}, t).log_likelihood(P, o))
    lo, hi = out
    spread = hi.max() - hi.min()
    assert spread > 0.3
    np.testing.assert_allclose(lo, hi, atol=0.05 * spread)
    # sum does scale with the pixel count
    t = make_task(w=40, h=40)
    Ls = build("likelihood", {"kind": "depth", "reduce": "sum"}, t).log_likelihood(
        P, observe(t, TRUE)
    )
    np.testing.assert_allclose(Ls / 1600, lo, rtol=1e-6, atol=1e-6)


def test_paths_agree_fused_numpy_roi_vtk(task, obs):
    P = np.vstack([TRUE, task.bounds.sample(40, np.random.default_rng(3))])
    ref = build(
        "likelihood", {"kind": "depth", "fused": False, "roi": "none"}, task
    ).log_likelihood(P, obs)
    one_px = 10.0 / (48 * 48)  # a pixel flipping on a silhouette changes the mean by < 10 / HW
    for cfg in (
        {},
        {"fused": False},
        {"roi": "none"},
        {"chunk_pixels": 4096},
        {"renderer": {"kind": "batched", "image_load": False}},
    ):
        L = build("likelihood", {"kind": "depth", **cfg}, task).log_likelihood(P, obs)
        assert np.median(np.abs(L - ref)) < 1e-4, cfg
        assert np.max(np.abs(L - ref)) < 3 * one_px, cfg
    a = build("likelihood", {"kind": "depth", "renderer": "batched"}, task)
    b = build(
        "likelihood", {"kind": "depth", "renderer": {"kind": "batched", "image_load": False}}, task
    )
    assert a.renderer._image_load and not b.renderer._image_load  # llvmpipe is GL 4.5
    np.testing.assert_allclose(a.log_likelihood(P, obs), b.log_likelihood(P, obs), atol=1e-6)
    Lv = build("likelihood", {"kind": "depth", "renderer": "vtk"}, task).log_likelihood(P[:10], obs)
    assert np.max(np.abs(Lv - ref[:10])) < 3 * one_px


def test_auto_roi_equals_full_image_on_a_tight_prior():
    """A tight prior (±2 mm, ±0.1 rad) and a wide camera: the auto ROI renders a fraction of
    the image; the outside pixels' (table) scores are added once, so Eq. 6 is unchanged."""
    t = make_task(w=64, h=64, half_xy=0.002, half_theta=0.1)
    K = CameraIntrinsics.from_fov(64, 64, 1.2)
    o = observe(t, TRUE * [1, 1, 0] + [0, 0, 0.05], K=K)
    P = t.bounds.sample(24, np.random.default_rng(6))
    La = build("likelihood", {"kind": "depth", "roi_margin": 0.0}, t)
    Lf = build("likelihood", {"kind": "depth", "roi": "none"}, t)
    a, f = La.log_likelihood(P, o), Lf.log_likelihood(P, o)
    u0, v0, u1, v1 = La.renderer.roi
    assert (u1 - u0) * (v1 - v0) < 0.6 * 64 * 64
    assert np.max(np.abs(a - f)) < 2 * 10 / 64**2 and np.median(np.abs(a - f)) < 1e-5


def test_pixel_stride_scores_the_exact_subgrid():
    """stride 2 on a 96x96 image == stride 1 on the pixel subgrid u = 2u', v = 2v' (exact
    per-pixel scores), and approximates the full-resolution mean."""
    t = make_task(w=96, h=96)
    o = observe(t, TRUE)
    P = np.vstack([TRUE, t.bounds.sample(15, np.random.default_rng(7))])
    L2 = build("likelihood", {"kind": "depth", "pixel_stride": 2, "roi": "none"}, t)
    s2 = L2.log_likelihood(P, o)
    K = o.intrinsics
    Ks = CameraIntrinsics(48, 48, K.fx / 2, K.fy / 2, K.cx / 2, K.cy / 2)
    sub = DepthObservation(o.depth[0::2, 0::2], Ks, o.X_WC)
    s1 = build("likelihood", {"kind": "depth", "roi": "none"}, t).log_likelihood(P, sub)
    np.testing.assert_allclose(s2, s1, atol=1e-6)
    full = build("likelihood", {"kind": "depth"}, t).log_likelihood(P, o)
    assert np.argmax(s2) == 0
    np.testing.assert_allclose(s2, full, atol=0.05 * (full.max() - full.min()))
    Ls = build("likelihood", {"kind": "depth", "pixel_stride": 2, "reduce": "sum"}, t)
    np.testing.assert_allclose(Ls.log_likelihood(P, o), s2 * 96 * 96, rtol=1e-5, atol=1e-3)


def test_camera_and_observation_caching(task, obs, lik):
    P = task.bounds.sample(8, np.random.default_rng(4))
    a = lik.log_likelihood(P, obs)
    other = observe(task, TRUE + [0.004, 0.0, 0.0])
    b = lik.log_likelihood(P, other)
    assert not np.allclose(a, b)
    np.testing.assert_allclose(lik.log_likelihood(P, obs), a)  # switching back re-reads obs
    # a different camera pose triggers a new camera (and ROI) on the same renderer
    X = obs.X_WC.copy()
    X[0, 3] += 0.01
    moved = DepthObservation(obs.depth, obs.intrinsics, X)
    c = lik.log_likelihood(P, moved)
    assert not np.allclose(a, c)
    np.testing.assert_allclose(lik.renderer.X_WC, X)


def test_config_and_input_errors(task, obs, lik):
    # build() surfaces pydantic's ValidationError (a ValueError) naming the field
    with pytest.raises(ValueError, match="p_out"):
        build("likelihood", {"kind": "depth", "p_out": 1.5}, task)
    with pytest.raises(ValueError, match="b"):
        build("likelihood", {"kind": "depth", "b": 0.0}, task)
    with pytest.raises(ValueError, match="reduce"):
        build("likelihood", {"kind": "depth", "reduce": "median"}, task)
    with pytest.raises(ObservationError, match="DepthObservation"):
        lik.log_likelihood(TRUE, np.zeros((48, 48)))
    with pytest.raises(ObservationError, match="poses"):
        lik.log_likelihood(np.array([[np.nan, 0.0, 0.0]]), obs)


def test_alternating_cameras_keep_their_set_up_and_scores(task, obs):
    # the tempered sampler scores every frame in turn: each camera keeps its own set-up
    # renderer, and the scores are bit-for-bit those of a likelihood that saw one frame only
    P = task.bounds.sample(16, np.random.default_rng(8))
    X = obs.X_WC.copy()
    X[1, 3] += 0.008
    moved = DepthObservation(obs.depth, obs.intrinsics, X)
    fresh = {id(o): build("likelihood", {"kind": "depth"}, task).log_likelihood(P, o)
             for o in (obs, moved)}
    lik = build("likelihood", {"kind": "depth"}, task)
    seen = {}
    for o in (obs, moved, obs, moved, obs):
        np.testing.assert_array_equal(lik.log_likelihood(P, o), fresh[id(o)])
        seen.setdefault(id(o), set()).add(id(lik.renderer))
    assert all(len(s) == 1 for s in seen.values())  # one renderer per camera, reused
    assert seen[id(obs)] != seen[id(moved)]
    # a renderer re-pointed from outside is set back to the observation's camera
    lik.renderer.set_camera(obs.intrinsics, X)
    np.testing.assert_array_equal(lik.log_likelihood(P, obs), fresh[id(obs)])
    # another image from the same camera is prepared anew (not a stale cache hit)
    other = observe(task, TRUE + [0.004, 0.0, 0.0])
    np.testing.assert_array_equal(
        lik.log_likelihood(P, other),
        build("likelihood", {"kind": "depth"}, task).log_likelihood(P, other))
    assert not np.array_equal(lik.log_likelihood(P, other), fresh[id(obs)])
