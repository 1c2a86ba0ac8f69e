"""Vision-only geometric baselines: ``ransac_icp`` and ``kiss_icp``, plus the shared planar
registration used as the vision measurement of the UKF and GTSAM baselines.

Both estimators turn each depth frame into world points (``depth_to_points``), level them on
the observed table plane (``align_to_table``: removes camera roll/pitch/height errors that a
fixed-z planar registration cannot absorb), keep the points of the hole block (above the table, inside the prior support grown by the block's footprint),
and register them to the nominal model surface (``geometry.sample_hole_surface``, in O) to get
the planar pose x = (x, y, θ) of O in W. The block stands on the table, so only (x, y, θ) are
free: height, roll and pitch are known.

Registration methods (``RegistrationConfig.method``):

- ``planar_multistart``: a yaw sweep over the prior support (``yaw_starts`` starts, initial
  translation from the scene's top-face centroid), then 3-DoF point-to-plane ICP from every
  start at once (vectorised over starts) on a scene subset; the ``refine_top`` best distinct
  modes are refined on all points and the lowest truncated cost wins.
  Reliable on single views of flat-faced parts (FIELD-NOTES).
- ``fpfh_ransac``: open3d FPFH features + RANSAC global registration (6-DoF), then open3d
  point-to-plane ICP, projected to the planar pose and polished by the 3-DoF ICP. FPFH is
  unreliable on single views of flat-faced parts; kept as the textbook RANSAC+ICP baseline.

``kiss_icp`` uses KISS-ICP's ``Registration.align_points_to_map`` (6-DoF point-to-point on a
voxel hash map of the model) as the refinement step from a global initial guess (the planar
multi-start with few iterations, or the prior centre).

Both produce a point estimate: ``belief()`` is a ``GaussianBelief`` at the registered pose with
the configured covariance. Contact observations are ignored (``uses_contact = False``).
"""

from __future__ import annotations

import math
from abc import abstractmethod
from dataclasses import dataclass
from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from bctoolkit.core.actions import PoseBounds
from bctoolkit.core.belief import GaussianBelief
from bctoolkit.core.config import PluginConfig, StrictModel
from bctoolkit.core.errors import ObservationError
from bctoolkit.core.interfaces import Estimator
from bctoolkit.core.observations import ContactObservation, DepthObservation
from bctoolkit.core.pose import compose, from_se3, rotz, wrap_yaw
from bctoolkit.core.registry import register

__all__ = ["RegistrationConfig", "PlanarRegistration", "RegistrationResult", "ModelCloud",
           "planar_icp", "segment_block_points", "align_to_table", "raycast_depth", "RansacICPEstimator",
           "KissICPEstimator"]


# ----------------------------------------------------------------------------- configuration
class RegistrationConfig(StrictModel):
    """Depth-frame -> planar pose registration (shared by the ICP, UKF and GTSAM baselines)."""

    method: Literal["planar_multistart", "fpfh_ransac"] = "planar_multistart"
    model_points: int = Field(20000, ge=100, description="model surface samples (in O); their spacing must stay below min_correspondence")
    model_seed: int = Field(0, description="seed of the model surface sampling")
    max_scene_points: int = Field(1500, ge=20, description="scene points kept (random subset)")
    min_scene_points: int = Field(30, ge=3, description="fewer segmented points: no registration")
    table_margin: float = Field(0.002, ge=0, description="m: points below z = table + margin are table")
    crop_margin: float = Field(0.01, ge=0, description="m added to the footprint radius for the xy crop")
    yaw_starts: int = Field(24, ge=1, description="planar multi-start: yaw starts over the prior support")
    coarse_points: int = Field(300, ge=10, description="scene points of the coarse multi-start stage")
    coarse_iterations: int = Field(12, ge=1, description="ICP iterations of the coarse stage (all starts)")
    refine_top: int = Field(4, ge=1, description="best distinct coarse modes refined with all scene points")
    iterations: int = Field(30, ge=1, description="ICP Gauss-Newton iterations of the refinement")
    max_correspondence: float = Field(0.008, gt=0, description="m, initial correspondence gate")
    min_correspondence: float = Field(0.002, gt=0, description="m, final correspondence gate")
    huber: float = Field(0.001, gt=0, description="m, Huber threshold on point-to-plane residuals")
    table_align: bool = Field(True, description="level the cloud on the observed table plane (z = 0) before registering")
    table_window: float = Field(0.01, gt=0, description="m: points with |z| below this seed the table-plane fit")
    table_inlier: float = Field(0.0015, gt=0, description="m: table-plane inlier band of the robust refit")
    fpfh_voxel: float = Field(0.003, gt=0, description="m, voxel size for FPFH (fpfh_ransac)")
    ransac_iterations: int = Field(100000, ge=100, description="fpfh_ransac: RANSAC iterations")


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
        except AttributeError:
            radius = float(np.max(np.linalg.norm(pts[:, :2], axis=1)))
        return cls(pts, nrm, cKDTree(pts), top_c, radius)


def segment_block_points(p_W: np.ndarray, task, bounds: PoseBounds | None, radius: float,
                         cfg: RegistrationConfig) -> np.ndarray:
    """Keep world points of the hole block: above the table (z > table_margin), not above the
    block top, and within ``radius + crop_margin`` of the prior support in xy."""
    p_W = np.asarray(p_W, dtype=np.float64).reshape(-1, 3)
    z = p_W[:, 2]
    keep = (z > cfg.table_margin) & (z < task.hole_z + 0.005)
    if bounds is not None:
        r = radius + cfg.crop_margin
        lo, hi = bounds.lo[:2] - r, bounds.hi[:2] + r
        keep &= np.all((p_W[:, :2] >= lo) & (p_W[:, :2] <= hi), axis=1)
    return p_W[keep]


def align_to_table(p_W: np.ndarray, cfg: RegistrationConfig) -> tuple[np.ndarray, dict]:
    """Level world points on the observed table plane: fit n·p = d robustly to the points near
    z = 0, then rotate about the table points' centroid c so n → e_z and shift the plane to
    z = 0. This removes a camera roll/pitch and height (hand-eye / depth offset) error that a
    planar registration with fixed z, roll and pitch cannot absorb. The table (z = 0) is part
    of the nominal task model. Returns (points, {"tilt": rad, "offset": m, "n_table": int})."""
    near = p_W[np.abs(p_W[:, 2]) < cfg.table_window]
    if len(near) < 50:
        return p_W, {"tilt": 0.0, "offset": 0.0, "n_table": int(len(near)), "aligned": False}
    sel = near
    for _ in range(3):
        c = sel.mean(axis=0)
        n = np.linalg.svd(sel - c, full_matrices=False)[2][2]
        n = n if n[2] > 0 else -n
        keep = np.abs((near - c) @ n) < cfg.table_inlier
        if keep.sum() < 50:
            break
        sel = near[keep]
    c = sel.mean(axis=0)
    n = np.linalg.svd(sel - c, full_matrices=False)[2][2]
    n = n if n[2] > 0 else -n
    axis = np.cross(n, [0.0, 0.0, 1.0])
    s_, c_ = np.linalg.norm(axis), float(n[2])
    if s_ < 1e-12:
        R = np.eye(3)
    else:
        k = axis / s_
        K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        R = np.eye(3) + s_ * K + (1 - c_) * K @ K  # Rodrigues: R n = e_z
    out = (p_W - c) @ R.T + np.array([c[0], c[1], 0.0])
    return out, {"tilt": float(np.arctan2(s_, c_)), "offset": float(c[2]), "n_table": int(len(sel)),
                 "aligned": True}


def _distinct_best(poses: np.ndarray, cost: np.ndarray, k: int, d_xy: float = 0.002,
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


def _subsample(p: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    if len(p) <= n:
        return p
    return p[np.sort(rng.choice(len(p), size=n, replace=False))]


# ----------------------------------------------------------------------------- 3-DoF ICP
def _to_O(p_W: np.ndarray, poses: np.ndarray, hole_z: float) -> np.ndarray:
    """World points (M, 3) into O for each planar pose (S, 3) -> (S, M, 3)."""
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    dx = p_W[None, :, 0] - poses[:, None, 0]
    dy = p_W[None, :, 1] - poses[:, None, 1]
    qx = c[:, None] * dx + s[:, None] * dy
    qy = -s[:, None] * dx + c[:, None] * dy
    qz = np.broadcast_to(p_W[None, :, 2] - hole_z, qx.shape)
    return np.stack([qx, qy, qz], axis=-1)


def planar_icp(p_W: np.ndarray, model: ModelCloud, poses0: np.ndarray, hole_z: float,
               iterations: int = 30, max_corr: float = 0.008, min_corr: float = 0.002,
               huber: float = 0.001) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """3-DoF point-to-plane ICP of world points to the model, from S starts at once.

    The pose is perturbed on the right, X_WO ← X_WO ∘ δ with δ = (v_x, v_y, ω) in O, so a scene
    point in O moves as q ← δ⁻¹ q and the residual r = n·(q - m) has Jacobian
    -[n_x, n_y, n_y q_x - n_x q_y]. The correspondence gate shrinks geometrically from
    ``max_corr`` to ``min_corr``; residuals get Huber weights; each step is limited to one
    gate in translation and 0.2 rad in yaw (a trust region: a start far from the model
    cannot diverge on a handful of correspondences).

    Returns (poses (S, 3), cost (S,), inlier fraction (S,)); cost is the mean truncated squared
    residual min(r², τ²) with τ = min_corr (points without a correspondence count τ²).
    """
    poses = np.array(poses0, dtype=np.float64).reshape(-1, 3)
    S, M = poses.shape[0], p_W.shape[0]
    gates = np.geomspace(max_corr, min_corr, max(iterations, 1))
    for it in range(iterations):
        q = _to_O(p_W, poses, hole_z)  # (S, M, 3)
        d, idx = model.tree.query(q.reshape(-1, 3), k=1)
        d, idx = d.reshape(S, M), idx.reshape(S, M)
        m, n = model.points[idx], model.normals[idx]
        r = np.einsum("smk,smk->sm", n, q - m)
        ok = d < gates[it]
        a = np.abs(r)
        w = np.where(ok, np.where(a <= huber, 1.0, huber / np.maximum(a, 1e-15)), 0.0)
        J = -np.stack([n[..., 0], n[..., 1], n[..., 1] * q[..., 0] - n[..., 0] * q[..., 1]], axis=-1)
        A = np.einsum("sm,smi,smj->sij", w, J, J) + 1e-9 * np.eye(3)
        b = np.einsum("sm,smi,sm->si", w, J, r)
        delta = -np.linalg.solve(A, b[..., None])[..., 0]
        delta[np.sum(w, axis=1) < 3] = 0.0
        # trust region: at most one gate in translation and 0.2 rad in yaw per step
        n_xy = np.linalg.norm(delta[:, :2], axis=1, keepdims=True)
        delta[:, :2] *= np.minimum(1.0, gates[it] / np.maximum(n_xy, 1e-300))
        delta[:, 2] = np.clip(delta[:, 2], -0.2, 0.2)
        poses = compose(poses, delta)
        if np.all(np.abs(delta[:, :2]) < 1e-7) and np.all(np.abs(delta[:, 2]) < 1e-6):
            break
    q = _to_O(p_W, poses, hole_z)
    d, idx = model.tree.query(q.reshape(-1, 3), k=1)
    d, idx = d.reshape(S, M), idx.reshape(S, M)
    r = np.einsum("smk,smk->sm", model.normals[idx], q - model.points[idx])
    tau = min_corr
    inl = d < tau
    cost = np.mean(np.where(inl, np.minimum(r * r, tau * tau), tau * tau), axis=1)
    return poses, cost, np.mean(inl, axis=1)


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
        d = {"registered": self.ok, "pose": [float(v) for v in self.pose], "cost": float(self.cost),
             "inlier_fraction": float(self.inlier_fraction), "n_points": int(self.n_points),
             "method": self.method}
        if self.table is not None:
            d["table"] = self.table
        return d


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

    def scene_points(self, obs: DepthObservation, bounds: PoseBounds | None) -> np.ndarray:
        from bctoolkit.core.observations import depth_to_points

        if not isinstance(obs, DepthObservation):
            raise ObservationError(f"registration: expected a DepthObservation, got {type(obs).__name__}")
        p_W = depth_to_points(obs, "W")
        self.last_table = {"aligned": False}
        if self.cfg.table_align:
            p_W, self.last_table = align_to_table(p_W, self.cfg)
        return segment_block_points(p_W, self.task, bounds, self.model.radius, self.cfg)

    def starts(self, p_W: np.ndarray, bounds: PoseBounds | None) -> np.ndarray:
        """Planar multi-start: yaws over the prior's yaw range; translation putting the model's
        top-face centroid on the scene's top-face centroid."""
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

    def register_points(self, p_W: np.ndarray, bounds: PoseBounds | None,
                        init: np.ndarray | None = None, method: str | None = None,
                        iterations: int | None = None) -> RegistrationResult:
        """Register world points of the block; ``init`` (3,) adds a start (warm start)."""
        cfg = self.cfg
        method = method or cfg.method
        p_W = _subsample(np.asarray(p_W, dtype=np.float64).reshape(-1, 3), cfg.max_scene_points, self._rng)
        if len(p_W) < cfg.min_scene_points:
            return RegistrationResult(False, np.full(3, np.nan), float("inf"), 0.0, len(p_W), method)
        if method == "fpfh_ransac":
            poses0 = self._fpfh_ransac(p_W)[None, :]
        else:
            poses0 = self.starts(p_W, bounds)
        if init is not None:
            poses0 = np.vstack([poses0, np.asarray(init, dtype=np.float64).reshape(1, 3)])
        if len(poses0) > cfg.refine_top:
            # coarse stage: every start on a scene subset, keep the best few
            p_c = _subsample(p_W, cfg.coarse_points, self._rng)
            poses_c, cost_c, _ = planar_icp(p_c, self.model, poses0, self.task.hole_z,
                                            cfg.coarse_iterations, cfg.max_correspondence,
                                            max(cfg.min_correspondence, 0.5 * cfg.max_correspondence),
                                            cfg.huber)
            poses0 = _distinct_best(poses_c, cost_c, cfg.refine_top)
        poses, cost, inl = planar_icp(p_W, self.model, poses0, self.task.hole_z,
                                      iterations or cfg.iterations, cfg.max_correspondence,
                                      cfg.min_correspondence, cfg.huber)
        k = int(np.argmin(cost))
        return RegistrationResult(True, poses[k], float(cost[k]), float(inl[k]), len(p_W), method)

    def register(self, obs: DepthObservation, bounds: PoseBounds | None,
                 init: np.ndarray | None = None) -> RegistrationResult:
        res = self.register_points(self.scene_points(obs, bounds), bounds, init)
        return RegistrationResult(res.ok, res.pose, res.cost, res.inlier_fraction, res.n_points,
                                  res.method, dict(self.last_table))

    # --- FPFH + RANSAC (open3d), projected to the plane
    def _fpfh_ransac(self, p_W: np.ndarray) -> np.ndarray:
        import open3d as o3d

        v = self.cfg.fpfh_voxel
        reg = o3d.pipelines.registration

        def prep(p, normals=None):
            pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(p))
            pc = pc.voxel_down_sample(v)
            pc.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2.5 * v, max_nn=30))
            f = reg.compute_fpfh_feature(pc, o3d.geometry.KDTreeSearchParamHybrid(radius=5 * v, max_nn=100))
            return pc, f

        # Model placed at the block height above the table (W height, identity planar pose).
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
        T = np.asarray(icp.transformation)  # maps model-at-identity (W) -> scene: X_WO up to z
        return from_se3(T)


# ----------------------------------------------------------------------------- synthetic scans
def raycast_depth(task, pose, X_WC: np.ndarray | None = None, table: bool = True) -> DepthObservation:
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
        L = 1.0
        tv = np.array([[c[0] - L, c[1] - L, 0], [c[0] + L, c[1] - L, 0], [c[0] + L, c[1] + L, 0],
                       [c[0] - L, c[1] + L, 0]], dtype=np.float32)
        scene.add_triangles(tv, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32))
    u, v = np.meshgrid(np.arange(K.width), np.arange(K.height))
    d_C = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u, dtype=float)], axis=-1)
    d_W = d_C.reshape(-1, 3) @ X_WC[:3, :3].T
    o = np.broadcast_to(X_WC[:3, 3], d_W.shape)
    rays = o3d.core.Tensor(np.hstack([o, d_W]).astype(np.float32))
    t_hit = scene.cast_rays(rays)["t_hit"].numpy().reshape(K.height, K.width).astype(np.float64)
    depth = np.where(np.isfinite(t_hit), t_hit, 0.0)  # ray direction has unit camera-z
    return DepthObservation.from_raw(depth, K, X_WC)


# ----------------------------------------------------------------------------- estimators
class _PointEstimator(Estimator):
    """Shared machinery: accumulate segmented block points over frames, register, report a
    GaussianBelief with the configured covariance."""

    uses_contact = False
    joint_likelihood = None

    def __init__(self, cfg, task):
        self.cfg = cfg
        self.task = task
        self.reg = PlanarRegistration(cfg.registration, task)
        self._bounds = task.bounds
        self._points: list[np.ndarray] = []
        self._pose: np.ndarray | None = None

    def reset(self, bounds: PoseBounds, rng: np.random.Generator) -> None:
        self._bounds = bounds
        self._points = []
        self._pose = None
        self.reg.reseed(rng)

    def _cov(self) -> np.ndarray:
        s = self.cfg.sigma
        return np.diag([s[0] ** 2, s[1] ** 2, s[2] ** 2])

    def belief(self) -> GaussianBelief:
        if self._pose is None:  # no registration yet: the prior support as a broad Gaussian
            b = self._bounds
            var = (b.hi - b.lo) ** 2 / 12.0
            return GaussianBelief(b.center, np.diag(var))
        return GaussianBelief(self._pose, self._cov())

    def estimate(self) -> np.ndarray:
        return self.belief().mean()

    def update(self, obs, action=None) -> dict:
        if isinstance(obs, ContactObservation):
            return {"ignored": "contact", "reason": f"{self.plugin_name} is vision-only"}
        if not isinstance(obs, DepthObservation):
            raise ObservationError(
                f"{type(self).__name__}.update: obs must be a DepthObservation or ContactObservation, "
                f"got {type(obs).__name__}")
        p = self.reg.scene_points(obs, self._bounds)
        self._points.append(p)
        allp = np.vstack(self._points)
        res = self._register(allp)
        if res.ok:
            self._pose = res.pose.copy()
        return res.diagnostics()

    @abstractmethod
    def _register(self, p_W: np.ndarray) -> RegistrationResult:
        """Register world-frame depth points against the model (each subclass's method)."""


_SIGMA_DOC = "point-estimate std (x [m], y [m], θ [rad]) reported as the belief covariance"
#: list entries of std fields: finite and positive (σ) or non-negative (process noise)
_Pos = Annotated[float, Field(gt=0, allow_inf_nan=False)]
_NonNeg = Annotated[float, Field(ge=0, allow_inf_nan=False)]


@register("estimator", "ransac_icp")
class RansacICPEstimator(_PointEstimator):
    """RANSAC+ICP baseline (vision only): planar multi-start or FPFH/RANSAC, then point-to-plane ICP."""

    class Config(PluginConfig):
        kind: Literal["ransac_icp"] = "ransac_icp"
        registration: RegistrationConfig = Field(default_factory=RegistrationConfig)
        sigma: list[_Pos] = Field(default_factory=lambda: [0.002, 0.002, math.radians(2.0)],
                                   min_length=3, max_length=3, description=_SIGMA_DOC)

    def _register(self, p_W):
        return self.reg.register_points(p_W, self._bounds, init=self._pose)


@register("estimator", "kiss_icp")
class KissICPEstimator(_PointEstimator):
    """KISS-ICP refinement (voxel hash map of the model) from a global planar initial guess."""

    class Config(PluginConfig):
        kind: Literal["kiss_icp"] = "kiss_icp"
        registration: RegistrationConfig = Field(default_factory=RegistrationConfig)
        sigma: list[_Pos] = Field(default_factory=lambda: [0.002, 0.002, math.radians(2.0)],
                                   min_length=3, max_length=3, description=_SIGMA_DOC)
        initial_guess: Literal["multistart", "center"] = "multistart"
        coarse_iterations: int = Field(10, ge=1, description="ICP iterations of the global multi-start guess")
        voxel_size: float = Field(0.002, gt=0, description="m, KISS voxel hash map voxel size")
        max_points_per_voxel: int = Field(20, ge=1)
        max_iterations: int = Field(100, ge=1, description="KISS registration iterations")
        convergence: float = Field(1e-5, gt=0, description="KISS convergence criterion")
        max_correspondence: float = Field(0.006, gt=0, description="m, KISS correspondence gate")
        kernel: float = Field(0.001, gt=0, description="m, KISS robust kernel scale")

    def __init__(self, cfg, task):
        super().__init__(cfg, task)
        from kiss_icp.mapping import VoxelHashMap
        from kiss_icp.registration import Registration

        self._map = VoxelHashMap(cfg.voxel_size, 10.0, cfg.max_points_per_voxel)
        self._map.add_points(self.reg.model.points)  # the model, in O
        self._kiss = Registration(cfg.max_iterations, cfg.convergence, 1)

    def _register(self, p_W):
        cfg = self.cfg
        if cfg.initial_guess == "center" and self._pose is None:
            init = RegistrationResult(True, self._bounds.center, 0.0, 0.0, len(p_W), "center")
        else:
            init = self.reg.register_points(p_W, self._bounds, init=self._pose,
                                            iterations=cfg.coarse_iterations)
        if not init.ok:
            return init
        # KISS aligns source points onto the map: T maps scene (W) into O, i.e. T = X_OW.
        X_OW0 = np.linalg.inv(self.task.X_WO(init.pose[None, :])[0])
        pts = _subsample(p_W, cfg.registration.max_scene_points, self.reg._rng)
        T = np.asarray(self._kiss.align_points_to_map(pts, self._map, X_OW0, cfg.max_correspondence,
                                                      cfg.kernel))
        pose = from_se3(np.linalg.inv(T))
        _, cost, inl = planar_icp(pts, self.reg.model, pose[None, :], self.task.hole_z, 0,
                                  cfg.registration.min_correspondence, cfg.registration.min_correspondence)
        return RegistrationResult(True, pose, float(cost[0]), float(inl[0]), len(pts), "kiss_icp")


