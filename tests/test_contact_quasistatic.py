"""Quasi-static guarded dip: known stop heights and rim contacts, batch == brute force."""

import numpy as np
import pytest
import shapely
from conftest import make_contact_task as make_task

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.config import build
from bctoolkit.core.pose import compose, inverse
from bctoolkit.sim.contact.quasistatic import apply_planar


@pytest.fixture(scope="module")
def task():
    return make_task()


def model_for(task, **kw):
    return build("contact_model", {"kind": "quasistatic", **kw}, task)


def hole_under_peg(task, action, offset=(0.0, 0.0, 0.0)):
    """Hypothesis whose pocket frame is the peg's planar pose ∘ offset."""
    return compose(task.probe_tool_pose(action), np.asarray(offset, float))[None, :]


def test_aligned_pocket_lets_the_peg_descend_below_the_top_face(task):
    a = ProbeAction(0.002, -0.001, 0.3)
    pred = model_for(task).simulate(hole_under_peg(task, a), a)
    z_low = task.hole_z + task.approach_height - task.max_displacement
    assert pred.valid[0] and not pred.in_contact[0]
    assert pred.stop_z[0] == pytest.approx(z_low)
    assert pred.stop_z[0] < task.hole_z
    assert not pred.mask[0].any()


def test_3mm_off_stops_on_the_rim_with_contact_on_the_rim():
    task = make_task("rectangle")  # plain rectangle: the rim patch is one strip
    g = task.geometry
    a = ProbeAction(0.0, 0.0, 0.0)
    # the hole 3 mm to -x of the peg: the peg's +x side lands on the top face beyond the pocket
    pose = hole_under_peg(task, a, (-0.003, 0.0, 0.0))
    pred = model_for(task).simulate(pose, a)
    assert pred.in_contact[0]
    assert pred.stop_z[0] == pytest.approx(task.hole_z)
    p_W = pred.points_W[0][pred.mask[0]]
    assert p_W.shape[0] >= 3  # centre of pressure + patch outline
    # contact points in O: on the block's top face, in the rim strip between pocket and peg edge
    X_OW = inverse(pose[0])
    c, s = np.cos(X_OW[2]), np.sin(X_OW[2])
    p_O = np.c_[c * p_W[:, 0] - s * p_W[:, 1] + X_OW[0], s * p_W[:, 0] + c * p_W[:, 1] + X_OW[1],
                p_W[:, 2] - task.hole_z]
    assert np.all(np.abs(g.signed_distance(p_O)) < 1e-6)
    x_pocket = g.pocket_profile.bounds[2]
    x_peg = g.peg_profile.bounds[2] + 0.003
    assert np.all((p_O[:, 0] > x_pocket - 1e-9) & (p_O[:, 0] < x_peg + 1e-9))
    assert p_O[0, 0] == pytest.approx(0.5 * (x_pocket + x_peg), abs=2e-4)  # centroid of the strip
    # the outline spans the strip: both its x edges and the peg's y extent
    assert p_O[1:, 0].min() == pytest.approx(x_pocket) and p_O[1:, 0].max() == pytest.approx(x_peg)
    y_half = g.peg_profile.bounds[3]
    assert p_O[1:, 1].min() == pytest.approx(-y_half) and p_O[1:, 1].max() == pytest.approx(y_half)


def test_shallow_pocket_stops_on_the_floor():
    task = make_task(pocket_depth=0.005)
    a = ProbeAction(0.0, 0.0, 0.0)
    pred = model_for(task).simulate(hole_under_peg(task, a), a)
    assert pred.in_contact[0]
    assert pred.stop_z[0] == pytest.approx(task.hole_z - 0.005)
    centroid_T = np.asarray(task.geometry.peg_profile.centroid.coords[0])
    np.testing.assert_allclose(pred.points_W[0, 0, :2], task.probe_tool_pose(a)[:2] + centroid_T,
                               atol=1e-9)


def test_missing_the_block_is_no_contact(task):
    a = ProbeAction(0.0, 0.0, 0.0)
    pred = model_for(task).simulate(hole_under_peg(task, a, (0.2, 0.0, 0.0)), a)
    assert not pred.in_contact[0]


def test_chamfer_lowers_the_stop_by_the_chamfer_height():
    task = make_task(chamfer=0.001)
    a = ProbeAction(0.0, 0.0, 0.0)
    # peg edge 0.2 mm past the pocket wall (clearance 0.5 mm, 0.7 mm offset) onto the 45° chamfer
    pred = model_for(task).simulate(hole_under_peg(task, a, (-0.0007, 0.0, 0.0)), a)
    assert pred.in_contact[0]
    assert pred.stop_z[0] == pytest.approx(task.hole_z - 0.0008, abs=2e-5)


def brute_force_stop(task, pose, action, spacing=2.5e-4):
    """Max of the block's height field over a dense grid of the peg footprint (no chamfer)."""
    g = task.geometry
    x0, y0, x1, y1 = g.peg_profile.bounds
    gx, gy = np.meshgrid(np.arange(x0, x1 + spacing, spacing), np.arange(y0, y1 + spacing, spacing))
    pts_T = np.stack([gx.ravel(), gy.ravel()], 1)
    bnd = shapely.get_coordinates(shapely.segmentize(g.peg_profile.exterior, spacing / 2))
    inside = shapely.contains_xy(g.peg_profile, pts_T[:, 0], pts_T[:, 1])
    pts_T = np.concatenate([pts_T[inside], bnd])
    X_OT = compose(inverse(pose), task.probe_tool_pose(action))
    c, s = np.cos(X_OT[2]), np.sin(X_OT[2])
    xy = np.stack([c * pts_T[:, 0] - s * pts_T[:, 1] + X_OT[0],
                   s * pts_T[:, 0] + c * pts_T[:, 1] + X_OT[1]], 1)
    inF = shapely.contains_xy(g.block_footprint, xy[:, 0], xy[:, 1])
    inQ = shapely.contains_xy(g.pocket_profile, xy[:, 0], xy[:, 1])
    h = np.where(inF & ~inQ, 0.0, np.where(inQ, -g.pocket_depth, -g.block_height))
    z = task.hole_z + h.max()
    z_low = task.hole_z + task.approach_height - task.max_displacement
    return max(z, z_low)


@pytest.mark.parametrize("method", ["clip", "shapely"])
def test_batched_prediction_matches_brute_force_and_single_calls(task, method):
    rng = np.random.default_rng(0)
    a = ProbeAction(0.001, -0.002, 0.5)
    p_WT = task.probe_tool_pose(a)
    poses = np.concatenate([
        compose(p_WT, np.c_[rng.uniform(-0.004, 0.004, (40, 2)), rng.uniform(-0.2, 0.2, 40)]),
        compose(p_WT, np.c_[rng.uniform(-0.05, 0.05, (20, 2)), rng.uniform(-np.pi, np.pi, 20)]),
        compose(p_WT, np.c_[rng.uniform(-2e-4, 2e-4, (10, 2)), rng.uniform(-0.005, 0.005, 10)]),
        compose(p_WT, np.array([[0.07, 0.0, 0.0], [0.0, -0.08, 1.0]])),
    ])
    m = model_for(task, method=method)
    pred = m.simulate(poses, a)
    for i in range(len(poses)):
        assert pred.stop_z[i] == pytest.approx(brute_force_stop(task, poses[i], a), abs=1e-9)
        one = m.simulate(poses[i:i + 1], a)
        assert one.stop_z[0] == pred.stop_z[i]
        np.testing.assert_array_equal(one.points_W[0], pred.points_W[i])
    assert pred.in_contact.any() and (~pred.in_contact).any()
    assert pred.X_WT_traj.shape == (len(poses), 16, 4, 4)
    np.testing.assert_allclose(pred.X_WT_traj[:, -1, 2, 3], pred.stop_z)


def test_patch_points_lie_on_the_top_face(task):
    a = ProbeAction(0.0, 0.0, 0.0)
    pose = hole_under_peg(task, a, (-0.003, 0.001, 0.05))
    pred = model_for(task).simulate(pose, a)
    pts = pred.points_W[0][pred.mask[0]]
    assert len(pts) > 3
    np.testing.assert_allclose(pts[:, 2], task.hole_z)


def test_overlap_integrals_known_answer():
    from bctoolkit.sim.contact.quasistatic import ConvexPieces, overlap_integrals

    sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    P = ConvexPieces([sq[:3], sq[[0, 2, 3]]])  # the unit square as two triangles
    C = ConvexPieces([sq])
    # P's frame at (-0.5, -0.25) in C's: C = [0.5, 1.5] x [0.25, 1.25] there, overlap
    # [0.5, 1] x [0.25, 1]: area 0.375, centroid (0.75, 0.625); the second frame misses
    integrals = overlap_integrals(P.fixed(),
                                  C.to_frame(np.array([[-0.5, -0.25, 0.0], [3.0, 0.0, 0.0]])))
    np.testing.assert_allclose(integrals[0], [0.375, 0.375 * 0.75, 0.375 * 0.625], atol=1e-15)
    np.testing.assert_allclose(integrals[1], 0.0, atol=1e-15)
    # P's frame rotated by 90°: at the origin C lies in x >= 0, y <= 0 (touching only);
    # at (1, 0) it maps onto P exactly
    integrals = overlap_integrals(
        P.fixed(), C.to_frame(np.array([[0.0, 0.0, np.pi / 2], [1.0, 0.0, np.pi / 2]])))
    np.testing.assert_allclose(integrals[:, 0], [0.0, 1.0], atol=1e-12)


@pytest.mark.parametrize("kind,extra", [("rectangle_teeth", {}), ("ellipse_teeth", {}),
                                        ("arch", {}), ("rectangle_teeth", {"chamfer": 0.001})])
def test_clip_method_equals_shapely_reference(kind, extra):
    task = make_task(kind, **extra)
    rng = np.random.default_rng(9)
    a = ProbeAction(-0.001, 0.002, -0.7)
    p_WT = task.probe_tool_pose(a)
    H = np.concatenate([
        compose(p_WT, np.c_[rng.uniform(-0.006, 0.006, (150, 2)), rng.uniform(-np.pi, np.pi, 150)]),
        compose(p_WT, np.c_[rng.uniform(-1e-3, 1e-3, (50, 2)), rng.uniform(-0.02, 0.02, 50)]),
    ])
    pc = model_for(task, method="clip").simulate(H, a)
    ps = model_for(task, method="shapely").simulate(H, a)
    np.testing.assert_array_equal(pc.in_contact, ps.in_contact)
    np.testing.assert_allclose(pc.stop_z, ps.stop_z, atol=1e-12)
    # centres of pressure
    np.testing.assert_allclose(pc.points_W[:, 0], ps.points_W[:, 0], atol=1e-9)
    np.testing.assert_array_equal(pc.mask, ps.mask)
    # the patch outlines: the same extreme values along the model's directions (in O)
    from bctoolkit.sim.contact.quasistatic import support_directions

    u = support_directions(16)

    def h(pred):
        pO = apply_planar(inverse(H), pred.points_W[..., :2])
        return np.where(pred.mask[..., None], pO @ u.T, -1.0).max(1)

    np.testing.assert_allclose(h(pc), h(ps), atol=1e-9)
    assert pc.in_contact.any() and (~pc.in_contact).any()


def test_zero_clearance_aligned_peg_is_not_double_counted():
    task = make_task("rectangle_teeth", clearance=0.0)
    a = ProbeAction(0.0, 0.0, 0.0)
    for method in ("clip", "shapely"):
        pred = model_for(task, method=method).simulate(hole_under_peg(task, a), a)
        assert not pred.in_contact[0], method  # exactly fits: slides in


@pytest.mark.parametrize("kind", ["rectangle_teeth", "ellipse", "arch"])
def test_compiled_kernels_equal_numpy_reference(kind, monkeypatch):
    """The compiled clipping / inside / extreme-point loops give the NumPy reference's
    predictions (every field, float tolerance) on hypotheses of every outcome."""
    import bctoolkit.sim.contact.quasistatic as qs

    task = make_task(kind)
    rng = np.random.default_rng(4)
    acts = [ProbeAction(0.002, -0.001, 0.3), ProbeAction(-0.004, 0.003, -1.1)]
    p = task.probe_tool_pose(acts[0])
    off = np.c_[rng.uniform(-0.006, 0.006, (300, 2)), rng.uniform(-np.pi, np.pi, 300)]
    off[:60] = np.c_[rng.uniform(-3e-4, 3e-4, (60, 2)), rng.uniform(-0.01, 0.01, 60)]
    H = compose(p, off)
    m = model_for(task, method="clip")
    new = [m.simulate(H, a) for a in acts] + [m.simulate_actions(H[:50], acts)]
    monkeypatch.setattr(qs, "_clipped_integrals", qs.clipped_integrals_numpy)
    monkeypatch.setattr(qs, "_inside_any", qs.inside_any_numpy)
    monkeypatch.setattr(qs, "extreme_points", qs.extreme_points_numpy)
    old = [m.simulate(H, a) for a in acts] + [m.simulate_actions(H[:50], acts)]
    for a, b in zip(new, old, strict=True):
        assert np.array_equal(a.in_contact, b.in_contact) and np.array_equal(a.mask, b.mask)
        np.testing.assert_allclose(a.stop_z, b.stop_z, rtol=0, atol=1e-12)
        np.testing.assert_allclose(a.points_W, b.points_W, rtol=0, atol=1e-10)
        np.testing.assert_allclose(a.X_WT_traj, b.X_WT_traj, rtol=0, atol=1e-12)
    on_top = new[0].in_contact & (new[0].stop_z > task.hole_z - 1e-9)
    assert 0 < on_top.sum() < len(H) and (~new[0].in_contact).any()  # all outcomes occur
