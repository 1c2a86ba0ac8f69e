"""Planar registration of a depth frame to the nominal hole model: the vision measurement of
the ICP, UKF and GTSAM baselines.

A frame's world points (``depth_to_points``) are levelled on the observed table plane
(``align_to_table``), cut down to the hole block (``segment_block_points``) and registered to
the nominal model surface (``ModelCloud``, in O) for the planar pose x = (x, y, θ) of O in W.
The block stands on the table, so height, roll and pitch are known; only (x, y, θ) are free.

``PlanarRegistration.register_points`` with method ``planar_multistart``:

1. multi-start yaw sweep: ``yaw_starts`` yaws over the prior support, each with the
   translation that puts the model's top-face centroid on the scene's (``starts``);
2. coarse stage: 3-DoF point-to-plane ICP (``planar_icp``) from every start at once on a
   scene subset; the ``refine_top`` best distinct modes survive (``distinct_best``);
3. refinement: ``planar_icp`` from those modes on all scene points;
4. pick the best: the lowest truncated cost wins.

Method ``fpfh_ransac`` replaces step 1 by open3d FPFH features + RANSAC global registration
(6-DoF) and open3d point-to-plane ICP, projected to the plane, then step 3 from that pose (and
the previous estimate): the paper's RANSAC+ICP baseline (``ransac_icp``, whose defaults are
``RansacRegistrationConfig``). The planar multi-start is the ``planar_icp`` baseline's and, by
default, the vision measurement of the UKF and GTSAM baselines (``registration.method``
switches any of them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import Field

from bctoolkit.core.actions import PoseBounds
from bctoolkit.core.config import StrictModel
from bctoolkit.core.errors import ObservationError
from bctoolkit.core.observations import DepthObservation
from bctoolkit.core.pose import compose, from_se3, rodrigues, rotz, wrap_yaw

__all__ = ["RegistrationConfig", "RansacRegistrationConfig", "PlanarRegistration",
           "RegistrationResult", "ModelCloud",
           "points_in_O", "segment_block_points", "fit_table_plane", "rotation_onto_z",
           "align_to_table", "distinct_best", "planar_icp", "truncated_cost", "raycast_depth"]


# ----------------------------------------------------------------------------- configuration
class RegistrationConfig(StrictModel):
    """Depth-frame -> planar pose registration (shared by the ICP, UKF and GTSAM baselines)."""

    method: Literal["planar_multistart", "fpfh_ransac"] = "planar_multistart"
    model_points: int = Field(
        20000, ge=100,
        description="model surface samples (in O); their spacing must stay below "
                    "min_correspondence")
    model_seed: int = Field(0, description="seed of the model surface sampling")
    max_scene_points: int = Field(1500, ge=20, description="scene points kept (random subset)")
    min_scene_points: int = Field(30, ge=3,
                                  description="fewer segmented points: no registration")
    table_margin: float = Field(0.002, ge=0,
                                description="m: points below z = table + margin are table")
    crop_margin: float = Field(0.01, ge=0,
                               description="m added to the footprint radius for the xy crop")
    yaw_starts: int = Field(24, ge=1,
                            description="planar multi-start: yaw starts over the prior support")
    coarse_points: int = Field(300, ge=10,
                               description="scene points of the coarse multi-start stage")
    coarse_iterations: int = Field(12, ge=1,
                                   description="ICP iterations of the coarse stage (all starts)")
    refine_top: int = Field(4, ge=1,
                            description="best distinct coarse modes refined with all scene points")
    iterations: int = Field(30, ge=1, description="ICP Gauss-Newton iterations of the refinement")
    max_correspondence: float = Field(0.008, gt=0, description="m, initial correspondence gate")
    min_correspondence: float = Field(0.002, gt=0, description="m, final correspondence gate")
    huber: float = Field(0.001, gt=0, description="m, Huber threshold on point-to-plane residuals")
    table_align: bool = Field(
        True, description="level the cloud on the observed table plane (z = 0) before registering")
    table_window: float = Field(
        0.01, gt=0, description="m: points with |z| below this seed the table-plane fit")
    table_inlier: float = Field(
        0.0015, gt=0, description="m: table-plane inlier band of the robust refit")
    fpfh_voxel: float = Field(0.003, gt=0, description="m, voxel size for FPFH (fpfh_ransac)")
    ransac_iterations: int = Field(100000, ge=100, description="fpfh_ransac: RANSAC iterations")


class RansacRegistrationConfig(RegistrationConfig):
    """The paper's RANSAC+ICP registration: FPFH + RANSAC global registration, then ICP, with
    no table-plane levelling (a step the paper's baseline does not have)."""

    method: Literal["planar_multistart", "fpfh_ransac"] = "fpfh_ransac"
    table_align: bool = Field(
        False, description="level the cloud on the observed table plane (z = 0) before registering")


# ----------------------------------------------------------------------------- model and scene
@dataclass(frozen=True)
class ModelCloud:
    """Model surface samples in O (points, normals, KD-tree), without the hidden bottom face."""

    points: np.ndarray  # (K, 3) m, in O
    normals: np.ndarray  # (K, 3), unit, outward
    tree: object  # scipy cKDTree on points
    top_centroid: np.ndarray  # (2,) xy centroid of the top face samples, in O
    radius: float  # m, max xy distance of the footprint from O's origin

    @classmethod
    def from_geometry(cls, geometry, n: int, rng: np.random.Generator) -> ModelCloud:
        from scipy.spatial import cKDTree

        pts, nrm = geometry.sample_hole_surface(int(n), rng)
        pts = np.asarray(pts, dtype=np.float64)
        nrm = np.asarray(nrm, dtype=np.float64)
        nrm = nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
        hb = float(geometry.block_height)
        keep = ~((nrm[:, 2] < -0.9) & (pts[:, 2] < -hb + 1e-4))  # bottom face: never seen
        pts, nrm = pts[keep], nrm[keep]
        top = (nrm[:, 2] > 0.9) & (np.abs(pts[:, 2]) < 1e-4)
        top_c = pts[top, :2].mean(axis=0) if np.any(top) else pts[:, :2].mean(axis=0)
        try:
            xy = np.asarray(geometry.block_footprint.exterior.coords)
            radius = float(np.max(np.linalg.norm(xy, axis=1)))
        except AttributeError:  # a geometry without a footprint polygon: the samples' extent
            radius = float(np.max(np.linalg.norm(pts[:, :2], axis=1)))
        return cls(pts, nrm, cKDTree(pts), top_c, radius)


def points_in_O(p_W: np.ndarray, poses: np.ndarray, hole_z: float) -> np.ndarray:
    """World points (M, 3) in the hole frame O of each planar pose (..., 3) -> (..., M, 3)."""
    poses = np.asarray(poses, dtype=np.float64)
    c, s = np.cos(poses[..., 2])[..., None], np.sin(poses[..., 2])[..., None]
    dx = p_W[:, 0] - poses[..., 0][..., None]
    dy = p_W[:, 1] - poses[..., 1][..., None]
    qz = np.broadcast_to(p_W[:, 2] - hole_z, dx.shape)
    return np.stack([c * dx + s * dy, -s * dx + c * dy, qz], axis=-1)


def segment_block_points(p_W: np.ndarray, task, bounds: PoseBounds | None, radius: float,
                         cfg: RegistrationConfig) -> np.ndarray:
    """Keep world points of the hole block: above the table (z > table_margin), not above the
    block top, and within ``radius + crop_margin`` [m] of the prior support in xy."""
    p_W = np.asarray(p_W, dtype=np.float64).reshape(-1, 3)
    z = p_W[:, 2]
    keep = (z > cfg.table_margin) & (z < task.hole_z + 0.005)
    if bounds is not None:
        r = radius + cfg.crop_margin
        lo, hi = bounds.lo[:2] - r, bounds.hi[:2] + r
        keep &= np.all((p_W[:, :2] >= lo) & (p_W[:, :2] <= hi), axis=1)
    return p_W[keep]


# ----------------------------------------------------------------------------- level the table
#: fewest points near z = 0 for a table-plane fit (and for each robust refit)
_MIN_TABLE_POINTS = 50
_E_Z = np.array([0.0, 0.0, 1.0])


def _plane_fit(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares plane through points (M, 3): (centroid c, unit normal n with n_z > 0)."""
    c = p.mean(axis=0)
    n = np.linalg.svd(p - c, full_matrices=False)[2][2]
    return c, (n if n[2] > 0 else -n)


def fit_table_plane(near: np.ndarray, inlier_band: float,
                    refits: int = 3) -> tuple[np.ndarray, np.ndarray, int]:
    """Robust plane n·(p - c) = 0 through the world points near z = 0: fit, keep the points
    within ``inlier_band`` [m] of the plane, refit (``refits`` times, while at least
    ``_MIN_TABLE_POINTS`` survive). Returns (c (3,), n (3,), number of points of the fit)."""
    sel = near
    for _ in range(refits):
        c, n = _plane_fit(sel)
        keep = np.abs((near - c) @ n) < inlier_band
        if keep.sum() < _MIN_TABLE_POINTS:
            break
        sel = near[keep]
    c, n = _plane_fit(sel)
    return c, n, int(len(sel))


def rotation_onto_z(n: np.ndarray) -> np.ndarray:
    """The rotation R (3, 3) with R n = e_z about the axis n × e_z, for a unit normal n (3,)."""
    axis = np.cross(n, _E_Z)
    sin_t, cos_t = np.linalg.norm(axis), float(n[2])
    if sin_t < 1e-12:
        return np.eye(3)
    return rodrigues(axis / sin_t, sin_t, cos_t)


def align_to_table(p_W: np.ndarray, cfg: RegistrationConfig) -> tuple[np.ndarray, dict]:
    """Level world points on the observed table plane: fit n·p = d robustly to the points near
    z = 0, then rotate about the table points' centroid c so n → e_z and shift the plane to
    z = 0. This removes a camera roll/pitch and height (hand-eye / depth offset) error that a
    planar registration with fixed z, roll and pitch cannot absorb; the table (z = 0) is part
    of the nominal task model. Returns (points, {"tilt": rad, "offset": m, "n_table": int,
    "aligned": bool})."""
    near = p_W[np.abs(p_W[:, 2]) < cfg.table_window]
    if len(near) < _MIN_TABLE_POINTS:
        return p_W, {"tilt": 0.0, "offset": 0.0, "n_table": int(len(near)), "aligned": False}
    c, n, n_table = fit_table_plane(near, cfg.table_inlier)
    R = rotation_onto_z(n)
    out = (p_W - c) @ R.T + np.array([c[0], c[1], 0.0])
    tilt = float(np.arctan2(np.linalg.norm(np.cross(n, _E_Z)), float(n[2])))
    return out, {"tilt": tilt, "offset": float(c[2]), "n_table": n_table, "aligned": True}


# ----------------------------------------------------------------------------- 3-DoF ICP
def _correspondences(p_W: np.ndarray, model: ModelCloud, poses: np.ndarray, hole_z: float):
    """Nearest model sample of every scene point under every pose: (q (S, M, 3) scene points in
    O, d (S, M) distance [m], n (S, M, 3) model normal, r (S, M) point-to-plane residual)."""
    S, M = poses.shape[0], p_W.shape[0]
    q = points_in_O(p_W, poses, hole_z)
    d, idx = model.tree.query(q.reshape(-1, 3), k=1)
    d, idx = d.reshape(S, M), idx.reshape(S, M)
    n = model.normals[idx]
    r = np.einsum("smk,smk->sm", n, q - model.points[idx])
    return q, d, n, r


def _huber_weights(r: np.ndarray, ok: np.ndarray, huber: float) -> np.ndarray:
    """IRLS weights: 1 inside the Huber threshold, huber/|r| outside, 0 without correspondence."""
    a = np.abs(r)
    return np.where(ok, np.where(a <= huber, 1.0, huber / np.maximum(a, 1e-15)), 0.0)


def _gauss_newton_step(q: np.ndarray, n: np.ndarray, r: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Weighted Gauss-Newton step δ (S, 3) in O for r = n·(q - m), Jacobian
    -[n_x, n_y, n_y q_x - n_x q_y]; zero where fewer than 3 (weighted) correspondences."""
    J = -np.stack([n[..., 0], n[..., 1], n[..., 1] * q[..., 0] - n[..., 0] * q[..., 1]], axis=-1)
    A = np.einsum("sm,smi,smj->sij", w, J, J) + 1e-9 * np.eye(3)
    b = np.einsum("sm,smi,sm->si", w, J, r)
    delta = -np.linalg.solve(A, b[..., None])[..., 0]
    delta[np.sum(w, axis=1) < 3] = 0.0
    return delta


def _trust_region(delta: np.ndarray, gate: float) -> np.ndarray:
    """Limit each step to one gate [m] in translation and 0.2 rad in yaw (in place)."""
    n_xy = np.linalg.norm(delta[:, :2], axis=1, keepdims=True)
    delta[:, :2] *= np.minimum(1.0, gate / np.maximum(n_xy, 1e-300))
    delta[:, 2] = np.clip(delta[:, 2], -0.2, 0.2)
    return delta


def truncated_cost(r: np.ndarray, d: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """(cost (S,), inlier fraction (S,)): the mean truncated squared residual min(r², τ²) [m²]
    over the scene points, a point without a correspondence within τ [m] counting τ²."""
    inl = d < tau
    cost = np.mean(np.where(inl, np.minimum(r * r, tau * tau), tau * tau), axis=1)
    return cost, np.mean(inl, axis=1)


def planar_icp(p_W: np.ndarray, model: ModelCloud, poses0: np.ndarray, hole_z: float,
               iterations: int = 30, max_corr: float = 0.008, min_corr: float = 0.002,
               huber: float = 0.001) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """3-DoF point-to-plane ICP of world points to the model, from S starts at once.

    The pose is perturbed on the right, X_WO ← X_WO ∘ δ with δ = (v_x, v_y, ω) in O, so a scene
    point in O moves as q ← δ⁻¹ q and the residual r = n·(q - m) has Jacobian
    -[n_x, n_y, n_y q_x - n_x q_y]. The correspondence gate shrinks geometrically from
    ``max_corr`` to ``min_corr`` [m]; residuals get Huber weights; each step is limited to one
    gate in translation and 0.2 rad in yaw (a trust region: a start far from the model
    cannot diverge on a handful of correspondences).

    Returns (poses (S, 3), cost (S,), inlier fraction (S,)) with the ``truncated_cost`` at
    τ = min_corr.
    """
    poses = np.array(poses0, dtype=np.float64).reshape(-1, 3)
    gates = np.geomspace(max_corr, min_corr, max(iterations, 1))[:iterations]
    for gate in gates:
        q, d, n, r = _correspondences(p_W, model, poses, hole_z)
        w = _huber_weights(r, d < gate, huber)
        delta = _trust_region(_gauss_newton_step(q, n, r, w), gate)
        poses = compose(poses, delta)
        if np.all(np.abs(delta[:, :2]) < 1e-7) and np.all(np.abs(delta[:, 2]) < 1e-6):
            break
    _, d, _, r = _correspondences(p_W, model, poses, hole_z)
    cost, inlier_fraction = truncated_cost(r, d, min_corr)
    return poses, cost, inlier_fraction


# ----------------------------------------------------------------------------- pick the best
def distinct_best(poses: np.ndarray, cost: np.ndarray, k: int, d_xy: float = 0.002,
                  d_yaw: float = math.radians(5.0)) -> np.ndarray:
    """The k lowest-cost poses that are pairwise distinct (> d_xy [m] or > d_yaw [rad] apart):
    starts that converged to the same mode count once, so near-symmetric modes all survive."""
    keep: list[int] = []
    for i in np.argsort(cost, kind="stable"):
        if all(np.linalg.norm(poses[i, :2] - poses[j, :2]) > d_xy
               or abs(wrap_yaw(poses[i, 2] - poses[j, 2])) > d_yaw for j in keep):
            keep.append(int(i))
            if len(keep) == k:
                break
    return poses[keep]


@dataclass(frozen=True)
class RegistrationResult:
    """Outcome of registering one point set: the planar pose of O in W and its quality."""

    ok: bool
    pose: np.ndarray  # (3,)
    cost: float  # mean truncated squared residual [m²]
    inlier_fraction: float
    n_points: int
    method: str
    table: dict | None = None  # the table-plane levelling applied to the frame, if any

    def diagnostics(self) -> dict:
        d = {"registered": self.ok, "pose": [float(v) for v in self.pose],
             "cost": float(self.cost), "inlier_fraction": float(self.inlier_fraction),
             "n_points": int(self.n_points), "method": self.method}
        if self.table is not None:
            d["table"] = self.table
        return d


# ----------------------------------------------------------------------------- registration
class PlanarRegistration:
    """Registers depth frames (or world point sets) to the task's nominal hole model."""

    def __init__(self, cfg: RegistrationConfig, task):
        self.cfg = cfg
        self.task = task
        self.model = ModelCloud.from_geometry(task.geometry, cfg.model_points,
                                              np.random.default_rng(cfg.model_seed))
        self._rng = np.random.default_rng(cfg.model_seed + 1)
        self.last_table: dict = {"aligned": False}

    def reseed(self, rng: np.random.Generator) -> None:
        """Draw the scene-point subsampling stream from the episode's generator (call on reset),
        so a registration does not depend on what the process ran before."""
        self._rng = np.random.default_rng(rng.integers(2**63))

    def subsample(self, p: np.ndarray, n: int) -> np.ndarray:
        """At most n of the points (M, 3), a random subset in their original order, drawn from
        the registration's subsampling stream."""
        if len(p) <= n:
            return p
        return p[np.sort(self._rng.choice(len(p), size=n, replace=False))]

    def scene_points(self, obs: DepthObservation, bounds: PoseBounds | None) -> np.ndarray:
        """World points (M, 3) of the hole block in a depth frame, levelled on the table."""
        from bctoolkit.core.observations import depth_to_points

        if not isinstance(obs, DepthObservation):
            raise ObservationError(
                f"registration: expected a DepthObservation, got {type(obs).__name__}")
        p_W = depth_to_points(obs, "W")
        self.last_table = {"aligned": False}
        if self.cfg.table_align:
            p_W, self.last_table = align_to_table(p_W, self.cfg)
        return segment_block_points(p_W, self.task, bounds, self.model.radius, self.cfg)

    def starts(self, p_W: np.ndarray, bounds: PoseBounds | None) -> np.ndarray:
        """Multi-start yaw sweep: yaws over the prior's yaw range; translation putting the
        model's top-face centroid on the scene's top-face centroid. (S, 3) poses."""
        S = self.cfg.yaw_starts
        if bounds is None or bounds.full_yaw:
            yaws = -np.pi + 2 * np.pi * (np.arange(S) + 0.5) / S
        else:
            yaws = bounds.lo[2] + (bounds.hi[2] - bounds.lo[2]) * (np.arange(S) + 0.5) / S
        top = p_W[p_W[:, 2] > self.task.hole_z - 0.002]
        c_scene = (top if len(top) >= 3 else p_W)[:, :2].mean(axis=0)
        R = rotz(yaws)[:, :2, :2]
        t = c_scene[None, :] - R @ self.model.top_centroid
        return np.column_stack([t, wrap_yaw(yaws)])

    def coarse_modes(self, p_W: np.ndarray, poses0: np.ndarray) -> np.ndarray:
        """Coarse stage: ICP from every start on a scene subset, with a looser final gate;
        the ``refine_top`` best distinct modes."""
        cfg = self.cfg
        p_coarse = self.subsample(p_W, cfg.coarse_points)
        poses, cost, _ = planar_icp(p_coarse, self.model, poses0, self.task.hole_z,
                                    cfg.coarse_iterations, cfg.max_correspondence,
                                    max(cfg.min_correspondence, 0.5 * cfg.max_correspondence),
                                    cfg.huber)
        return distinct_best(poses, cost, cfg.refine_top)

    def register_points(self, p_W: np.ndarray, bounds: PoseBounds | None,
                        init: np.ndarray | None = None, method: str | None = None,
                        iterations: int | None = None) -> RegistrationResult:
        """Register world points of the block; ``init`` (3,) adds a start (warm start)."""
        cfg = self.cfg
        method = method or cfg.method
        p_W = self.subsample(np.asarray(p_W, dtype=np.float64).reshape(-1, 3),
                             cfg.max_scene_points)
        if len(p_W) < cfg.min_scene_points:
            return RegistrationResult(False, np.full(3, np.nan), float("inf"), 0.0, len(p_W),
                                      method)
        if method == "fpfh_ransac":
            poses0 = self._fpfh_ransac(p_W)[None, :]
        else:
            poses0 = self.starts(p_W, bounds)
        if init is not None:
            poses0 = np.vstack([poses0, np.asarray(init, dtype=np.float64).reshape(1, 3)])
        if len(poses0) > cfg.refine_top:
            poses0 = self.coarse_modes(p_W, poses0)
        poses, cost, inl = planar_icp(p_W, self.model, poses0, self.task.hole_z,
                                      iterations or cfg.iterations, cfg.max_correspondence,
                                      cfg.min_correspondence, cfg.huber)
        best = int(np.argmin(cost))
        return RegistrationResult(True, poses[best], float(cost[best]), float(inl[best]),
                                  len(p_W), method)

    def register(self, obs: DepthObservation, bounds: PoseBounds | None,
                 init: np.ndarray | None = None) -> RegistrationResult:
        """Register a depth frame: scene points, then ``register_points``; the result carries
        the frame's table levelling."""
        res = self.register_points(self.scene_points(obs, bounds), bounds, init)
        return RegistrationResult(res.ok, res.pose, res.cost, res.inlier_fraction, res.n_points,
                                  res.method, dict(self.last_table))

    # --- FPFH + RANSAC (open3d), projected to the plane
    def _fpfh_ransac(self, p_W: np.ndarray) -> np.ndarray:
        """Global 6-DoF registration of the model (at the block height, identity planar pose)
        onto the scene points, projected to the planar pose (3,)."""
        import open3d as o3d

        v = self.cfg.fpfh_voxel
        reg = o3d.pipelines.registration

        def prep(p):
            pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(p))
            pc = pc.voxel_down_sample(v)
            pc.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2.5 * v, max_nn=30))
            f = reg.compute_fpfh_feature(
                pc, o3d.geometry.KDTreeSearchParamHybrid(radius=5 * v, max_nn=100))
            return pc, f

        src, f_src = prep(self.model.points + np.array([0.0, 0.0, self.task.hole_z]))
        dst, f_dst = prep(p_W)
        o3d.utility.random.seed(int(self.cfg.model_seed))
        res = reg.registration_ransac_based_on_feature_matching(
            src, dst, f_src, f_dst, True, 1.5 * v,
            reg.TransformationEstimationPointToPoint(False), 3,
            [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9),
             reg.CorrespondenceCheckerBasedOnDistance(1.5 * v)],
            reg.RANSACConvergenceCriteria(self.cfg.ransac_iterations, 0.999))
        icp = reg.registration_icp(src, dst, 1.5 * v, res.transformation,
                                   reg.TransformationEstimationPointToPlane())
        X_WO = np.asarray(icp.transformation)  # model at identity (W) -> scene, up to z
        return from_se3(X_WO)


# ----------------------------------------------------------------------------- synthetic scans
def raycast_depth(task, pose, X_WC: np.ndarray | None = None,
                  table: bool = True) -> DepthObservation:
    """Ray-cast the task's nominal hole mesh at planar ``pose`` (and the table plane z = 0) with
    open3d, from ``X_WC`` (default: the nominal vision-phase camera). For tests and benchmarks:
    a noiseless reference scan independent of the rasterising renderer."""
    import open3d as o3d

    X_WC = task.observe_X_WC() if X_WC is None else np.asarray(X_WC, dtype=np.float64)
    K = task.intrinsics
    mesh = task.geometry.hole_mesh()
    X_WO = task.X_WO(np.asarray(pose, dtype=np.float64).reshape(1, 3))[0]
    V = np.asarray(mesh.vertices) @ X_WO[:3, :3].T + X_WO[:3, 3]
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(V.astype(np.float32), np.asarray(mesh.faces, dtype=np.uint32))
    if table:
        c = X_WO[:3, 3]
        L = 1.0  # m, half-size of the table square around the block
        tv = np.array([[c[0] - L, c[1] - L, 0], [c[0] + L, c[1] - L, 0],
                       [c[0] + L, c[1] + L, 0], [c[0] - L, c[1] + L, 0]], dtype=np.float32)
        scene.add_triangles(tv, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32))
    u, v = np.meshgrid(np.arange(K.width), np.arange(K.height))
    d_C = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u, dtype=float)], axis=-1)
    d_W = d_C.reshape(-1, 3) @ X_WC[:3, :3].T
    o = np.broadcast_to(X_WC[:3, 3], d_W.shape)
    rays = o3d.core.Tensor(np.hstack([o, d_W]).astype(np.float32))
    t_hit = scene.cast_rays(rays)["t_hit"].numpy().reshape(K.height, K.width).astype(np.float64)
    depth = np.where(np.isfinite(t_hit), t_hit, 0.0)  # ray direction has unit camera-z
    return DepthObservation.from_raw(depth, K, X_WC)
