"""Self-occlusion by the peg on the tool in the depth likelihood (``self_occlusion``).

The Drake world renders the peg into the wrist camera's image; the likelihood composites the
peg's depth (nominal X_CT = X_TC⁻¹, the same for every hypothesis) by a per-pixel min.
"""

import numpy as np
import pytest

from bctoolkit.core.config import ScenarioConfig, build, validate
from bctoolkit.core.observations import CameraIntrinsics, DepthObservation
from bctoolkit.core.pose import to_se3
from bctoolkit.core.task import TaskModel
from bctoolkit.likelihoods.depth import depth_log_likelihood
from bctoolkit.sim.render.base import mesh_depth

HOLE = [0.553, -0.004, 0.4]


def world_obs(render_peg: bool, low: float = 0.03):
    """Ideal (noise-free, exact hand-eye) images of the Drake world: from the vision pose,
    and with the tool tip ``low`` m above the block top (the block then reaches the peg's
    silhouette in the image)."""
    sc = validate(ScenarioConfig, {"hole_pose": HOLE, "world": {
        "kind": "drake_iiwa", "ideal": True, "hardware": {"render_peg": render_peg}}})
    task = TaskModel.from_config(sc)
    ad = build("adapter", sc.world, sc, task, np.random.default_rng(7))
    try:
        vision = ad.observe_depth()
        X = task.observe_X_WT()
        X[2, 3] = task.hole_z + low
        ad.world.teleport(X)
        return vision, ad._depth_now(0.0), task
    finally:
        ad.close()


@pytest.fixture(scope="module")
def scene():
    with_peg, low, task = world_obs(True)
    without, low_without, _ = world_obs(False)
    return task, with_peg, without, low, low_without


def lik(task, **cfg):
    return build("likelihood", {"kind": "depth", **cfg}, task)


def test_mesh_depth_known_answers():
    """A square facing the camera at 0.2 m; a tilted one (perspective-correct depth); a
    square crossing the near plane is clipped, not dropped."""
    K = CameraIntrinsics.from_fov(32, 24, 0.8)
    V = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float) * 0.05
    F = np.array([[0, 1, 2], [0, 2, 3]])
    d = mesh_depth(V, F, to_se3(np.zeros(3), 0.2) @ np.eye(4), K)
    hit = d > 0
    np.testing.assert_allclose(d[hit], 0.2, rtol=1e-6)
    # its image: |x| <= 0.05 fx / 0.2 px about the principal point
    u = np.arange(32) - K.cx
    v = np.arange(24) - K.cy
    ref = (np.abs(v)[:, None] <= 0.05 * K.fy / 0.2) & (np.abs(u)[None, :] <= 0.05 * K.fx / 0.2)
    np.testing.assert_array_equal(hit, ref)
    # tilted about the camera x axis: plane z = 0.2 + y tan(a); depth at pixel row v is
    # z = 0.2 / (1 - tan(a) (v - cy) / fy)
    a = 0.4
    X = np.eye(4)
    X[:3, :3] = [[1, 0, 0], [0, np.cos(a), 0], [0, np.sin(a), 1]]  # shear keeps it a plane
    X[:3, 2] = [0, -np.sin(a), np.cos(a)]
    X[2, 3] = 0.2
    d = mesh_depth(V, F, X, K)
    vv = np.broadcast_to((np.arange(24) - K.cy)[:, None], d.shape)
    hit = d > 0
    np.testing.assert_allclose(d[hit], (0.2 / (1 - np.tan(a) * vv / K.fy))[hit], rtol=1e-5)
    # a square from z = 0.005 to 0.095 (tilted 90°... about x) crosses near = 0.02
    X = np.eye(4)
    X[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]
    X[:3, 3] = [0, 0.02, 0.05]
    d = mesh_depth(V, F, X, K, near=0.02)
    assert np.any(d > 0) and d[d > 0].min() >= 0.02 - 1e-9 and d.max() <= 0.1
    assert not np.any(mesh_depth(V, F, X, K, near=0.2) > 0)
    assert not np.any(mesh_depth(V, F, X, K, far=0.01) > 0)


def test_mesh_depth_equals_the_batched_renderer(scene):
    """The hole block through mesh_depth == the GPU rasteriser (table off) off silhouettes."""
    task = scene[0]
    r = build("renderer", {"kind": "batched", "table": "none"}, task)
    r.set_camera(task.intrinsics, task.observe_X_WC())
    P = np.array([HOLE, [0.55, 0.004, -1.0]])
    gpu = r.render(P)
    verts, faces, _ = task.geometry.hole_arrays()
    for i in range(len(P)):
        cpu = mesh_depth(
            verts, faces, r.X_CO(P[i : i + 1])[0], task.intrinsics, r.cfg.near, r.cfg.far
        )
        same = (cpu > 0) == (gpu[i] > 0)
        assert same.mean() > 0.98
        both = (cpu > 0) & (gpu[i] > 0)
        assert np.median(np.abs(cpu[both] - gpu[i][both])) < 1e-6
        assert np.mean(np.abs(cpu[both] - gpu[i][both]) < 1e-4) > 0.97  # depth steps at edges


def test_peg_mask_matches_the_worlds_rendering_of_the_peg(scene):
    task, with_peg, without = scene[:3]
    world_peg = (with_peg.depth != without.depth) & with_peg.valid
    peg = lik(task).peg_depth(task.intrinsics)
    assert peg is not None
    mask = peg > 0
    H = task.intrinsics.height
    rows = np.flatnonzero(mask.any(axis=1))
    assert mask.sum() > 50 and rows.min() == 0 and rows.max() < H // 4  # the top rows only
    assert (mask ^ world_peg).sum() <= 2  # at most a tie on an edge or two
    np.testing.assert_allclose(peg[mask & world_peg], with_peg.depth[mask & world_peg], atol=1e-5)
    assert lik(task, self_occlusion=False).peg_depth(task.intrinsics) is None


def test_switch_improves_the_truth_on_the_worlds_image(scene):
    task, with_peg, without = scene[:3]
    on, off = lik(task), lik(task, self_occlusion=False)
    x = np.array([HOLE])
    assert on.log_likelihood(x, with_peg)[0] > off.log_likelihood(x, with_peg)[0] + 0.05
    # the model with the peg scores the world's peg image as the old model scored a world
    # without a peg (only the peg's depth-buffer rounding differs)
    np.testing.assert_allclose(
        on.log_likelihood(x, with_peg), off.log_likelihood(x, without), atol=1e-4
    )
    # from the vision pose no block in the prior reaches the peg's silhouette: the peg's
    # pixels shift every hypothesis alike (the ranking is unchanged)
    P = np.vstack([HOLE, task.bounds.sample(300, np.random.default_rng(11))])
    Lon, Loff = on.log_likelihood(P, with_peg), off.log_likelihood(P, with_peg)
    assert np.argmax(Lon) == 0 and np.argmax(Loff) == 0
    np.testing.assert_allclose(Lon - Loff, Lon[0] - Loff[0], atol=1e-6)
    # 3 cm above the block top the block reaches under the peg for some hypotheses: the
    # peg then hides part of it, so its effect depends on the hypothesis
    low, low_without = scene[3], scene[4]
    on, off = lik(task), lik(task, self_occlusion=False)
    assert on.log_likelihood(x, low)[0] > off.log_likelihood(x, low)[0] + 0.05
    np.testing.assert_allclose(
        on.log_likelihood(x, low), off.log_likelihood(x, low_without), atol=1e-4
    )
    Lon, Loff = on.log_likelihood(P, low), off.log_likelihood(P, low)
    assert np.argmax(Lon) == 0
    assert np.ptp(Lon - Loff) > 5e-5  # > 0.2 pixel's worth of the 64x64 mean


@pytest.mark.parametrize("which", [1, 3], ids=["vision", "low"])
def test_fused_numpy_and_vtk_paths_agree_with_the_peg(scene, which):
    task, with_peg = scene[0], scene[which]
    P = np.vstack([HOLE, task.bounds.sample(40, np.random.default_rng(3))])
    B = {"kind": "batched"}
    ref = lik(task, renderer=B, fused=False, roi="none").log_likelihood(P, with_peg)
    if which == 3:  # some of these blocks reach under the peg: the occluder test matters
        off = lik(task, renderer=B, fused=False, roi="none",
                  self_occlusion=False).log_likelihood(P, with_peg)
        assert np.ptp(ref - off) > 5e-5
    H, W = with_peg.depth.shape
    one_px = 10.0 / (H * W)
    ref_p = lik(task, fused=False, roi="none").log_likelihood(P, with_peg)  # profile
    for cfg in (
        {},  # the default renderer (profile), against its own NumPy path
        {"renderer": {"kind": "batched"}},
        {"renderer": {"kind": "batched"}, "roi": "none"},
        {"renderer": {"kind": "batched"}, "chunk_pixels": 4096},
        {"renderer": {"kind": "batched", "image_load": False}},
        {"renderer": {"kind": "batched", "table": "gpu"}},
    ):
        Lk = lik(task, **cfg)
        L = Lk.log_likelihood(P, with_peg)
        if cfg:  # batched: hypotheses drawn with the occluder shader
            n_occ = Lk.renderer.last_occluded
            if cfg["renderer"].get("table") == "gpu":
                assert n_occ == len(P), cfg  # the table is drawn under the peg in every tile
            elif which == 3:
                assert n_occ > 0, cfg  # the blocks reach under the peg: the shader ran
        r0 = ref if cfg else ref_p
        assert np.median(np.abs(L - r0)) < 1e-5, cfg
        assert np.max(np.abs(L - r0)) < 3 * one_px, cfg
    assert np.max(np.abs(ref_p - ref)) < 3 * one_px  # profile vs batched
    Lv = lik(task, renderer="vtk").log_likelihood(P[:8], with_peg)
    assert np.max(np.abs(Lv - ref[:8])) < 3 * one_px
    # the NumPy reference: the peg composited by hand into full-image renders (Eq. 6)
    L0 = lik(task, renderer=B, fused=False, roi="none")
    L0.log_likelihood(P[:1], with_peg)  # sets the observation's camera
    r = L0.renderer.render(P[:8])
    peg = L0.peg_depth(task.intrinsics)
    r = np.where((peg > 0) & ((r == 0) | (peg < r)), peg, r)
    o = np.where(with_peg.valid, with_peg.depth, 0.0)
    # (a different batch size puts the hypotheses in other tiles: float32 rounding of õ)
    np.testing.assert_allclose(ref[:8], depth_log_likelihood(o, r, 0.003, 0.1, 0.0), atol=1e-5)


def test_switch_off_and_peg_out_of_view_are_the_old_path(scene):
    """self_occlusion: false is the block + table model; with the peg's silhouette outside
    the image the switch changes nothing (bit for bit: the same code path)."""
    task, with_peg = scene[:2]
    P = np.vstack([HOLE, task.bounds.sample(20, np.random.default_rng(5))])
    off = lik(task, self_occlusion=False, fused=False, roi="none")
    o = np.where(with_peg.valid, with_peg.depth, 0.0)
    L = off.log_likelihood(P, with_peg)  # sets the observation's camera
    np.testing.assert_allclose(
        L, depth_log_likelihood(o, off.renderer.render(P), 0.003, 0.1, 0.0), atol=1e-6
    )
    # a narrow camera (fov 0.3 rad) does not see the peg: on == off exactly, fused and not
    K = CameraIntrinsics.from_fov(48, 48, 0.3)
    narrow = DepthObservation(np.full((48, 48), 0.15), K, with_peg.X_WC)
    for fused in (True, False):
        a, b = lik(task, fused=fused), lik(task, fused=fused, self_occlusion=False)
        assert a.peg_depth(K) is None
        np.testing.assert_array_equal(a.log_likelihood(P, narrow), b.log_likelihood(P, narrow))
