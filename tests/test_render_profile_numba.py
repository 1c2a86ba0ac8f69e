"""The profile ray caster's compiled (numba) kernels against its NumPy implementation and the
eq. 7 reference score (``base.stable_pixel_scores``)."""

import numpy as np
import pytest
from conftest import make_camera_task as make_task

from bctoolkit.core.config import build
from bctoolkit.core.observations import DepthObservation
from bctoolkit.sim.render.base import stable_pixel_scores
from bctoolkit.sim.render.profile_kernels import stable_pixel_score

GEOMETRIES = ["rectangle", "ellipse", "rectangle_teeth", "ellipse_teeth", "arch"]


def reference_sums(depth, obs, occ, A, inv_b, c):
    """Σ over pixels of the eq. 7 score of rendered depths (N, P) against obs (P,), the
    occluder composited (min depth, 0 = none), missing -> c: the NumPy reference."""
    r = np.where((occ > 0) & ((depth <= 0) | (occ < depth)), occ, depth).astype(np.float32)
    s = stable_pixel_scores(obs[None], r, A, inv_b, c)
    s = np.where((obs[None] > 0) & (r > 0), s, np.float32(c))
    return s.sum(axis=1, dtype=np.float64)


@pytest.mark.parametrize("kind", GEOMETRIES)
def test_numba_render_equals_numpy(kind):
    """Same depths as the vectorised implementation, with and without the table and in a
    region of interest whose size is not a multiple of the kernels' 64-pixel blocks."""
    task = make_task(kind, 40, 36)
    P = task.bounds.sample(24, np.random.default_rng(7))
    for table in ("analytic", "none"):
        cfg = {"kind": "profile", "table": table}
        a = build("renderer", {**cfg, "backend": "numba"}, task)
        b = build("renderer", {**cfg, "backend": "numpy"}, task)
        for roi in (None, (3, 2, 37, 33)):
            for r in (a, b):
                r.set_camera(task.intrinsics, task.observe_X_WC(), roi=roi)
            da, db = a.render(P), b.render(P)
            assert da.shape == db.shape and da.dtype == np.float32
            assert np.array_equal(da > 0, db > 0)
            np.testing.assert_allclose(da, db, rtol=0, atol=1e-6)
            assert np.mean(da > 0) > (0.9 if table == "analytic" else 0.1)  # block in view


@pytest.mark.parametrize("kind", ["rectangle_teeth", "arch"])
def test_numba_fused_scores_equal_reference(kind):
    """render_scores (fused kernel) = Σ of stable_pixel_scores on the rendered depths, with
    an occluder over part of the window and without one; serial = parallel."""
    task = make_task(kind, 48, 48)
    rng = np.random.default_rng(5)
    P = task.bounds.sample(40, rng)
    r = build("renderer", {"kind": "profile"}, task)
    r1 = build("renderer", {"kind": "profile", "parallel": False}, task)
    depth = r.render(P).reshape(len(P), -1)
    bg = r.background().ravel()
    obs = np.where(rng.random(bg.size) < 0.05, 0.0,
                   depth[0] + rng.laplace(0, 2e-3, bg.size)).astype(np.float32)
    A, inv_b, c = 4.7, 1.0 / 0.003, -2.3
    occ = np.zeros(bg.size, dtype=np.float32)
    occ[: bg.size // 3] = rng.uniform(0.05, 0.3, bg.size // 3)
    for o in (None, occ):
        o_arr = np.zeros_like(occ) if o is None else o
        bg_scores = np.where((obs > 0) & (bg > 0), stable_pixel_scores(
            obs, np.where((o_arr > 0) & ((bg <= 0) | (o_arr < bg)), o_arr, bg), A, inv_b, c),
            np.float32(c)).astype(np.float32)
        occluder = None if o is None else o.reshape(r.shape)
        got = r.render_scores(P, obs.reshape(r.shape), bg_scores.reshape(r.shape), A, inv_b,
                              c, occluder=occluder)
        ref = reference_sums(depth, obs, o_arr, A, inv_b, c)
        np.testing.assert_allclose(got, ref, rtol=1e-6, atol=1e-3)
        serial = r1.render_scores(P, obs.reshape(r.shape), bg_scores.reshape(r.shape), A,
                                  inv_b, c, occluder=occluder)
        np.testing.assert_allclose(serial, got, rtol=1e-12, atol=0)


def test_numba_likelihood_fused_equals_numpy_path():
    """The depth likelihood with the peg composited: fused numba kernel = render + NumPy
    scorer = the NumPy backend's fused sums."""
    task = make_task("rectangle_teeth", 48, 48)
    rng = np.random.default_rng(3)
    v = build("renderer", {"kind": "profile", "backend": "numpy"}, task)
    v.set_camera(task.intrinsics, task.observe_X_WC())
    d = v.render(np.array([0.553, -0.004, 0.35]))[0].astype(np.float64)
    d = d + rng.laplace(0.0, 1e-3, d.shape)
    d[rng.random(d.shape) < 0.03] = np.nan
    obs = DepthObservation.from_raw(d, task.intrinsics, task.observe_X_WC())
    P = task.bounds.sample(64, np.random.default_rng(9))
    out = {(b, f): build("likelihood", {"kind": "depth", "fused": f,
                                        "renderer": {"kind": "profile", "backend": b}},
                         task).log_likelihood(P, obs)
           for b in ("numba", "numpy") for f in (True, False)}
    np.testing.assert_allclose(out["numba", True], out["numba", False], rtol=0, atol=1e-6)
    np.testing.assert_allclose(out["numba", True], out["numpy", True], rtol=0, atol=1e-6)
    assert np.ptp(out["numba", True]) > 0.1  # the hypotheses are told apart


def test_scalar_pixel_score_equals_array_form():
    """The kernel's scalar eq. 7 score = stable_pixel_scores (missing depth -> c)."""
    rng = np.random.default_rng(0)
    o = rng.uniform(0.1, 0.4, 500).astype(np.float32)
    r = (o + rng.laplace(0, 0.01, 500)).astype(np.float32)
    o[:20] = 0.0
    r[20:40] = 0.0
    A, inv_b, c = np.float32(4.7), np.float32(1 / 0.003), np.float32(-2.3)
    ref = np.where((o > 0) & (r > 0), stable_pixel_scores(o, r, A, inv_b, c), c)
    got = np.array([stable_pixel_score(a, b, np.float32(A - c), np.float32(-inv_b), c)
                    for a, b in zip(o, r)])
    np.testing.assert_allclose(got, ref, rtol=2e-6, atol=2e-6)
    assert np.all(got[:40] == c)


def test_pocket_sdf_raster_is_computed_once_per_polygon_and_returns_equal_copies():
    """The raster is cached per (polygon, grid): a second call returns an equal, independent
    array without computing again; another resolution is computed anew."""
    from shapely.geometry import Polygon

    from bctoolkit.sim.render import profile

    poly = Polygon([(-0.011, -0.007), (0.013, -0.007), (0.013, 0.009), (-0.011, 0.009)])
    calls = []
    real = profile._sdf_raster

    def counted(*a):
        calls.append(a[1:])
        return real(*a)

    profile._SDF_CACHE.clear()
    try:
        profile._sdf_raster = counted
        a, oa, ha = profile.pocket_sdf_raster(poly, 5e-4, 2e-3)
        a[0, 0] = 99.0  # the caller's copy: the cached raster must not change
        b, ob, hb = profile.pocket_sdf_raster(poly, 5e-4, 2e-3)
        c, _, _ = profile.pocket_sdf_raster(poly, 1e-3, 2e-3)
    finally:
        profile._sdf_raster = real
        profile._SDF_CACHE.clear()
    assert calls == [(5e-4, 2e-3), (1e-3, 2e-3)]
    assert (oa, ha) == (ob, hb) and b[0, 0] != 99.0
    ref, _, _ = real(poly, 5e-4, 2e-3)
    assert np.array_equal(b, ref) and b.shape != c.shape
    # the signed distance: the corner node lies 2 mm outside both edges -> 2√2 mm
    assert b[0, 0] == pytest.approx(2e-3 * np.sqrt(2), rel=1e-9)
