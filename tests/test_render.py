"""Batched (moderngl/EGL) and reference (Drake RenderEngineVtk) depth renderers."""

import numpy as np
import pytest
import shapely
from conftest import make_camera_task as make_task

from bctoolkit.core.actions import PoseBounds
from bctoolkit.core.config import build
from bctoolkit.core.errors import ConfigError, NotAvailableError, ObservationError
from bctoolkit.core.observations import CameraIntrinsics, DepthObservation, depth_to_points
from bctoolkit.core.pose import to_se3
from bctoolkit.core.task import look_at
from bctoolkit.sim.render.base import roi_for_bounds, table_depth


def random_poses(task, n, seed):
    return task.bounds.sample(n, np.random.default_rng(seed))


def down_camera(task, p_xy, height):
    """Camera straight down (z_C = -z_W) at height [m] above the block top over p_xy."""
    X_WC = np.eye(4)
    X_WC[:3, :3] = look_at([0, 0, 1.0], [0, 0, 0])
    X_WC[:3, 3] = [p_xy[0], p_xy[1], task.hole_z + height]
    return X_WC


@pytest.fixture(scope="module")
def task():
    return make_task()


@pytest.fixture(scope="module")
def batched(task):
    return build("renderer", {"kind": "batched"}, task)


@pytest.fixture(scope="module")
def vtk(task):
    return build("renderer", {"kind": "vtk"}, task)


def edge_pixels(ref: np.ndarray, jump: float = 2e-3) -> np.ndarray:
    """Pixels whose 3x3 neighbourhood in ``ref`` holds a depth jump > jump or a no-return."""
    N, H, W = ref.shape
    p = np.pad(ref, ((0, 0), (1, 1), (1, 1)), mode="edge")
    nb = np.stack(
        [p[:, 1 + dv : 1 + dv + H, 1 + du : 1 + du + W] for dv in (-1, 0, 1) for du in (-1, 0, 1)]
    )
    hit = nb > 0
    span = np.where(hit, nb, -np.inf).max(0) - np.where(hit, nb, np.inf).min(0)
    return (span > jump) | (hit.any(0) & ~hit.all(0))


@pytest.mark.parametrize("table", ["analytic", "none"])
def test_batched_agrees_with_vtk(task, table):
    rb = build("renderer", {"kind": "batched", "table": table}, task)
    rv = build("renderer", {"kind": "vtk", "table": table}, task)
    P = random_poses(task, 24, seed=1)
    a, v = rb.render(P), rv.render(P)
    assert a.shape == v.shape == (24, 48, 48) and a.dtype == np.float32
    both = (a > 0) & (v > 0)
    assert both.sum() > 0.2 * both.size
    frac = np.mean(np.abs(a - v)[both] < 1e-3)
    assert frac >= 0.99, frac
    # hit masks differ only on silhouette edges (a depth jump or a miss next to the pixel)
    diff = (a > 0) != (v > 0)
    assert not np.any(diff & ~edge_pixels(v)), np.argwhere(diff & ~edge_pixels(v))[:5]
    if table == "analytic":
        assert np.all(a > 0)  # the table is everywhere in view
    else:
        assert 0.05 < np.mean(a > 0) < 0.95


def test_agreement_non_square_off_centre_camera(task):
    """fx != fy, off-centre principal point, W != H: catches axis or half-pixel mix-ups."""
    K = CameraIntrinsics(40, 30, 45.0, 47.0, 18.3, 16.1)
    rb = build("renderer", {"kind": "batched"}, task)
    rv = build("renderer", {"kind": "vtk"}, task)
    for r in (rb, rv):
        r.set_camera(K, task.observe_X_WC())
    P = random_poses(task, 12, seed=8)
    a, v = rb.render(P), rv.render(P)
    assert a.shape == (12, 30, 40)
    assert np.mean(np.abs(a - v) < 1e-3) >= 0.99
    np.testing.assert_allclose(
        rb.render(P + [1.0, 0, 0])[0], table_depth(K, task.observe_X_WC()), atol=1e-5
    )


def test_known_depths_looking_down(task, batched, vtk):
    """Straight-down camera 0.15 m over the pocket axis: the centre pixel sees the pocket floor
    (0.15 + pocket_depth); a corner sees the block top (0.15) or the table (0.15 + height)."""
    g = task.geometry
    K = CameraIntrinsics.from_fov(33, 33, 0.5)
    pose = np.array([[0.5, 0.1, 0.3]])
    X_WC = down_camera(task, pose[0, :2], 0.15)
    for r in (batched, vtk):
        r.set_camera(K, X_WC)
        d = r.render(pose)[0]
        assert d[16, 16] == pytest.approx(0.15 + g.pocket_depth, abs=1e-5)
        far_pose = pose + [1.0, 0.0, 0.0]  # block out of view: table at 0.15 + block height
        assert r.render(far_pose)[0][16, 16] == pytest.approx(0.15 + g.block_height, abs=1e-5)
    # the whole view of the far pose is the analytic table
    np.testing.assert_allclose(
        batched.render(pose + [1.0, 0, 0])[0], table_depth(K, X_WC), atol=1e-5
    )
    batched.set_camera(task.intrinsics, task.observe_X_WC())
    vtk.set_camera(task.intrinsics, task.observe_X_WC())


def test_tiles_do_not_bleed_and_chunks_match(task):
    """A batch equals each hypothesis rendered alone, for any chunking of the framebuffer."""
    P = random_poses(task, 37, seed=2)
    big = build("renderer", {"kind": "batched"}, task).render(P)
    small = build(
        "renderer", {"kind": "batched", "max_framebuffer": 128}, task
    )  # 2x2 tiles a chunk
    # the tile layout changes only float rounding (and, rarely, a tie on an exact edge)
    assert np.mean(np.abs(small.render(P) - big) < 1e-4) > 0.999
    alone = np.concatenate([small.render(P[i : i + 1]) for i in (0, 17, 36)])
    assert np.mean(np.abs(alone - big[[0, 17, 36]]) < 1e-4) > 0.999
    # no bleeding: a tile's far neighbour (a pose 1 m away) leaves it identical to the table
    far = P[:8] + [1.0, 0.0, 0.0]
    mixed = small.render(np.stack([P[:8], far], axis=1).reshape(-1, 3))  # block, empty, block, ...
    T = table_depth(task.intrinsics, task.observe_X_WC())
    np.testing.assert_allclose(mixed[1::2], np.broadcast_to(T, (8,) + T.shape), atol=1e-5)
    assert np.mean(np.abs(mixed[0::2] - big[:8]) < 1e-4) > 0.999
    # blocks cut by the image border (they would spill into the right / lower neighbour tile)
    edge = np.array([[0.60, 0.0, 0.0], [0.55, -0.06, 0.0], [0.50, 0.0, 0.0], [0.55, 0.05, 0.0]])
    P2 = np.full((16, 3), [1.55, 0.0, 0.0])
    P2[0::4] = edge  # 2x2 tiles a chunk: each edge block has empty right, lower and diagonal tiles
    d2 = small.render(P2)
    assert all(np.abs(d2[i] - T).max() > 0.02 for i in range(0, 16, 4))
    empty = [i for i in range(16) if i % 4]
    np.testing.assert_allclose(d2[empty], np.broadcast_to(T, (12,) + T.shape), atol=1e-5)


def test_table_gpu_equals_analytic_and_culling_is_harmless(task):
    P = random_poses(task, 16, seed=3)
    a = build("renderer", {"kind": "batched"}, task).render(P)
    g = build("renderer", {"kind": "batched", "table": "gpu"}, task).render(P)
    nc = build("renderer", {"kind": "batched", "cull": False}, task).render(P)
    assert np.mean(np.abs(a - g) < 1e-5) > 0.999
    assert np.mean(np.abs(a - nc) < 1e-4) > 0.995


def test_roi_crop_equals_full_window(task, batched):
    P = random_poses(task, 8, seed=4)
    batched.set_camera(task.intrinsics, task.observe_X_WC())
    full = batched.render(P)
    batched.set_camera(task.intrinsics, task.observe_X_WC(), roi=(3, 5, 40, 44))
    crop = batched.render(P)
    assert crop.shape == (8, 39, 37)
    assert np.mean(np.abs(crop - full[:, 5:44, 3:40]) < 1e-4) > 0.999
    batched.set_camera(task.intrinsics, task.observe_X_WC())
    with pytest.raises(ConfigError, match="roi"):
        batched.set_camera(task.intrinsics, task.observe_X_WC(), roi=(0, 0, 49, 10))


def test_roi_for_bounds_contains_every_block_image(task, batched):
    """Outside the auto ROI, every hypothesis in the support shows only the table."""
    K, X_WC = task.intrinsics, task.observe_X_WC()
    small = PoseBounds.around([0.55, 0.0, 0.0], 0.003, 0.2)
    u0, v0, u1, v1 = roi_for_bounds(task, K, X_WC, margin_px=1, bounds=small)
    batched.set_camera(K, X_WC)
    d = batched.render(small.sample(32, np.random.default_rng(5)))
    T = table_depth(K, X_WC)
    outside = np.ones(d.shape[1:], bool)
    outside[v0:v1, u0:u1] = False
    np.testing.assert_allclose(
        d[:, outside], np.broadcast_to(T[outside], (32, outside.sum())), atol=1e-5
    )


def test_depth_to_points_of_a_render(task, batched):
    """Unprojected table pixels lie on z = 0 in W, block-top pixels on z = block_height."""
    K, X_WC = task.intrinsics, task.observe_X_WC()
    batched.set_camera(K, X_WC)
    pose = np.array([0.55, 0.0, 0.2])
    d = batched.render(pose)[0].astype(np.float64)
    obs = DepthObservation(d, K, X_WC)
    p_W = depth_to_points(obs, "W")
    p_C = depth_to_points(obs, "C")
    assert p_W.shape == p_C.shape == (48 * 48, 3)
    np.testing.assert_allclose(p_C[:, 2], d.reshape(-1))
    z = p_W[:, 2]
    on_table = np.abs(z) < 1e-5
    on_top = np.abs(z - task.hole_z) < 1e-5
    assert on_table.sum() > 100 and on_top.sum() > 100
    # the top-face points lie inside the block's footprint around the pose
    p_O = (p_W[on_top] - [pose[0], pose[1], task.hole_z]) @ to_se3(pose)[:3, :3]
    assert np.all(task.geometry.block_footprint.buffer(1e-4).contains(shapely.points(p_O[:, :2])))


def test_errors(task, batched):
    with pytest.raises(NotAvailableError, match="vtk"):
        build("renderer", {"kind": "batched", "backend": "no_such_backend"}, task)
    with pytest.raises(ObservationError, match="poses"):
        batched.render(np.zeros((3, 2)))
    with pytest.raises(ObservationError, match="X_WC"):
        batched.set_camera(task.intrinsics, np.eye(3))
    X = down_camera(task, (0.5, 0.0), -0.5)  # below the table
    with pytest.raises(ObservationError, match="table"):
        batched.set_camera(task.intrinsics, X)
    batched.set_camera(task.intrinsics, task.observe_X_WC())


_LOSS_SCRIPT = r"""
import gc, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
from test_render import make_task, random_poses
from bctoolkit.core.config import build
from pydrake.geometry import (Box, ClippingRange, DepthRange, DepthRenderCamera, GeometryId,
                              MakeRenderEngineVtk, PerceptionProperties, RenderCameraCore,
                              RenderEngineVtkParams, RenderLabel)
from pydrake.math import RigidTransform
from pydrake.systems.sensors import CameraInfo, ImageDepth32F

task = make_task()
r = build("renderer", {"kind": "batched"}, task)
P = random_poses(task, 6, seed=7)
ref = r.render(P)
engine = MakeRenderEngineVtk(RenderEngineVtkParams(backend="EGL"))
props = PerceptionProperties()
props.AddProperty("label", "id", RenderLabel(1))
engine.RegisterVisual(GeometryId.get_new_id(), Box(1, 1, 1), props, RigidTransform(), False)
cam = DepthRenderCamera(RenderCameraCore("x", CameraInfo(8, 8, 0.5), ClippingRange(0.01, 5),
                                         RigidTransform()), DepthRange(0.02, 4.0))
engine.UpdateViewpoint(RigidTransform([0, 0, -2.0]))
engine.RenderDepthImage(cam, ImageDepth32F(8, 8))
del engine
gc.collect()
again = r.render(P)
print("REBUILDS", r.context_rebuilds, "EQUAL", bool(np.array_equal(again, ref)))
"""


def test_batched_survives_a_destroyed_vtk_engine():
    """Destroying the process's only Drake RenderEngineVtk terminates the shared EGL display
    (measured: the old moderngl context then silently renders garbage); the batched renderer
    notices and rebuilds its context. Run in a fresh process (no cached engine alive)."""
    import os
    import subprocess
    import sys

    here = os.path.dirname(os.path.abspath(__file__))
    out = subprocess.run(
        [sys.executable, "-c", _LOSS_SCRIPT, here],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert "EQUAL True" in out.stdout, out.stdout


# ---------------------------------------------------------------- profile renderer


@pytest.mark.parametrize("kind", ["rectangle", "ellipse", "rectangle_teeth", "ellipse_teeth",
                                  "arch"])
def test_profile_agrees_with_vtk(kind):
    """Ray casting against the extruded profile vs Drake VTK: pixels within 1 mm where both
    hit, hit masks equal except on silhouette edges (table off, so the block's mask shows)."""
    task = make_task(kind, 48, 48)
    P = random_poses(task, 16, seed=11)
    for table in ("none", "analytic"):
        a = build("renderer", {"kind": "profile", "table": table}, task).render(P)
        v = build("renderer", {"kind": "vtk", "table": table}, task).render(P)
        assert a.shape == v.shape == (16, 48, 48) and a.dtype == np.float32
        both = (a > 0) & (v > 0)
        assert np.mean(np.abs(a - v)[both] < 1e-3) >= 0.999
        diff = (a > 0) != (v > 0)
        assert np.mean(diff) < 1e-3
        assert not np.any(diff & ~edge_pixels(v))


def test_profile_known_depths_and_roi(task, vtk):
    """Straight down over the pocket: floor, top and table depths; an ROI crop and a strided
    camera equal the full render's pixels."""
    g = task.geometry
    r = build("renderer", {"kind": "profile"}, task)
    K = CameraIntrinsics.from_fov(33, 33, 0.5)
    pose = np.array([[0.5, 0.1, 0.3]])
    r.set_camera(K, down_camera(task, pose[0, :2], 0.15))
    assert r.render(pose)[0][16, 16] == pytest.approx(0.15 + g.pocket_depth, abs=1e-5)
    assert r.render(pose + [1.0, 0, 0])[0][16, 16] == pytest.approx(0.15 + g.block_height,
                                                                    abs=1e-5)
    P = random_poses(task, 8, seed=4)
    r.set_camera(task.intrinsics, task.observe_X_WC())
    full = r.render(P)
    r.set_camera(task.intrinsics, task.observe_X_WC(), roi=(3, 5, 40, 44))
    assert np.array_equal(r.render(P), full[:, 5:44, 3:40])


def test_profile_depth_likelihood_matches_batched():
    """The depth likelihood on the profile renderer (fused hook and NumPy path, with the peg
    occluder) against the batched renderer on a noisy VTK observation."""
    task = make_task("rectangle_teeth", 48, 48)
    vtk = build("renderer", {"kind": "vtk"}, task)
    vtk.set_camera(task.intrinsics, task.observe_X_WC())
    rng = np.random.default_rng(3)
    d = vtk.render(np.array([0.553, -0.004, 0.35]))[0].astype(np.float64)
    d = d + rng.laplace(0.0, 1e-3, d.shape)
    d[rng.random(d.shape) < 0.03] = np.nan
    obs = DepthObservation.from_raw(d, task.intrinsics, task.observe_X_WC())
    P = random_poses(task, 64, seed=5)
    out = {(r, f): build("likelihood", {"kind": "depth", "renderer": r, "fused": f},
                         task).log_likelihood(P, obs)
           for r in ("profile", "batched") for f in (True, False)}
    np.testing.assert_allclose(out["profile", True], out["profile", False], atol=1e-5)
    np.testing.assert_allclose(out["profile", True], out["batched", True], atol=5e-3)


def test_profile_refuses_what_it_does_not_model(task):
    from bctoolkit.core.task import TaskModel

    g = build("geometry", {"kind": "rectangle", "chamfer": 0.0005})
    t2 = TaskModel(g, task.bounds, task.intrinsics, task.X_TC, np.array([0.55, 0.0, 0.0]),
                   0.01, 0.02, 5.0, 0.02, 0.12)
    with pytest.raises(ConfigError, match="chamfer"):
        build("renderer", {"kind": "profile"}, t2)
    r = build("renderer", {"kind": "profile"}, task)
    with pytest.raises(ObservationError, match="above the block top"):
        r.set_camera(task.intrinsics, down_camera(task, (0.5, 0.0), -0.01))
