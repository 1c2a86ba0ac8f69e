"""Manifold UKF baseline (``manifold_ukf``, the paper's Man-UKF) on the planar pose
x = (x, y, θ).

filterpy's ``UnscentedKalmanFilter`` with manifold hooks: ``residual_x`` and ``state_add`` wrap
the yaw, ``x_mean_fn`` takes the circular mean of the sigma yaws, and pose measurements use a
wrapped ``residual_z`` and circular ``z_mean_fn``. The process model is static (the hole does
not move) with a small process noise Q added at every update; that predict step also
regenerates the sigma points from the current (x, P), which filterpy's ``update`` otherwise
reuses (see docs/decisions.md, 'Man-UKF: fresh sigma points before every update').

Measurements (same observation stream as the SMC):

- depth frame, ``vision = "pose"`` (default): the planar registration of the frame
  (``PlanarRegistration``) as a direct pose measurement z = x + v, v ~ N(0, R_v). The
  registration is the ``planar_icp`` baseline's by default (``registration.method:
  planar_multistart``, table levelling on); ``registration: {method: fpfh_ransac,
  table_align: false}`` feeds it the ``ransac_icp`` baseline's (the paper's RANSAC+ICP).
  Registration gives a global answer, so the first frame can collapse the broad prior.
- depth frame, ``vision = "sdf"``: K segmented depth points p_k (world) must lie on the hole
  surface: z_k = sd(X_OW(x) p_k) = 0 with σ = ``sigma_sdf``. Cheap and registration-free, but
  only locally informative (it needs a prior already near the truth).
- contact probe: the F/T-localised contact points o^f_j of the shared contact evidence
  (``extract_evidence``) must lie on the hole surface: sd(X_OW(x) o^f_j) = 0 with
  σ_j = ``sigma_contact`` / √s_j (s_j the evidence score). The evidence points are
  alternative candidates of one contact (Eq. 10), not simultaneous contacts, so by default only
  the best-scoring one is used (``max_contact_points = 1``). A no-contact probe carries no point
  and is skipped (reported in the diagnostics).

Optionally (``gate_probability``) a measurement whose normalised innovation squared exceeds
the χ²(dim z) quantile is rejected (the predicted state, prior plus Q, is kept; ``gated`` in
the diagnostics).

The covariance P is of the additive residual (δx, δy, δθ) in world axes; ``belief()`` returns it
as a ``GaussianBelief``.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field

from bctoolkit.core.actions import PoseBounds, check_reset_args
from bctoolkit.core.belief import GaussianBelief
from bctoolkit.core.config import NonNegativeFloat, PluginConfig, PositiveFloat
from bctoolkit.core.errors import ObservationError
from bctoolkit.core.interfaces import Estimator
from bctoolkit.core.observations import ContactEvidence, ContactObservation, DepthObservation
from bctoolkit.core.pose import wrap_yaw
from bctoolkit.core.registry import register
from bctoolkit.estimators.registration import PlanarRegistration, RegistrationConfig, points_in_O

__all__ = ["ManifoldUKF", "contact_evidence_of", "best_contact_points", "residual_pose",
           "pose_mean", "state_add"]


# ----------------------------------------------------------------------------- manifold hooks
def residual_pose(a, b) -> np.ndarray:
    """a ⊖ b for planar poses (additive in x, y; wrapped in θ)."""
    d = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
    d[..., 2] = wrap_yaw(d[..., 2])
    return d


def state_add(x, dx) -> np.ndarray:
    """x ⊕ δ with the yaw wrapped."""
    y = np.asarray(x, dtype=np.float64) + np.asarray(dx, dtype=np.float64)
    y[..., 2] = wrap_yaw(y[..., 2])
    return y


def pose_mean(sigmas, Wm) -> np.ndarray:
    """Weighted mean of sigma poses: arithmetic in (x, y); in θ the mean of the wrapped
    residuals about the first (centre) sigma point, θ_0 + Σ W_i wrap(θ_i - θ_0).

    With Merwe weights the centre weight is negative; atan2(Σ W sin θ, Σ W cos θ) then flips to
    the antipode once the yaw spread is large (a broad full-circle prior), while the tangent-
    space mean stays exact for the symmetric sigma set."""
    s = np.asarray(sigmas, dtype=np.float64)
    xy = Wm @ s[:, :2]
    th0 = s[0, 2]
    th = th0 + Wm @ wrap_yaw(s[:, 2] - th0)
    return np.array([xy[0], xy[1], wrap_yaw(th)])


def _euclid_mean(sigmas, Wm) -> np.ndarray:
    return np.asarray(Wm) @ np.asarray(sigmas)


def _euclid_residual(a, b) -> np.ndarray:
    return np.asarray(a) - np.asarray(b)


# ----------------------------------------------------------------------------- shared helpers
def contact_evidence_of(obs, task) -> ContactEvidence:
    """The shared F/T contact evidence (Eq. 9-10) of a probe: ``extract_evidence`` for a raw
    ``ContactObservation``; a ``ContactEvidence`` passes through."""
    if isinstance(obs, ContactEvidence):
        return obs
    if isinstance(obs, ContactObservation):
        from bctoolkit.likelihoods.contact_evidence import extract_evidence

        return extract_evidence(obs, task)
    raise ObservationError(
        "contact update: expected a ContactObservation or ContactEvidence, "
        f"got {type(obs).__name__}")


def best_contact_points(ev: ContactEvidence, max_points: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``max_points`` highest-scoring evidence points (k, 3) [m, W] and their scores (k,):
    they are alternative candidates of one contact (Eq. 10), so the baselines use the best."""
    k = min(max_points, ev.points_W.shape[0])
    idx = np.argsort(-ev.scores, kind="stable")[:k]
    return ev.points_W[idx], ev.scores[idx]


def _symmetric_psd(P: np.ndarray) -> np.ndarray:
    """P symmetrised, its eigenvalues floored at 1e-14 (filterpy's update can lose both)."""
    P = 0.5 * (P + P.T)
    w, V = np.linalg.eigh(P)
    return (V * np.maximum(w, 1e-14)) @ V.T


# ----------------------------------------------------------------------------- estimator
@register("estimator", "manifold_ukf")
class ManifoldUKF(Estimator):
    """Manifold UKF (Man-UKF) on (x, y, θ): registration pose + contact signed-distance
    updates."""

    class Config(PluginConfig):
        kind: Literal["manifold_ukf"] = "manifold_ukf"
        vision: Literal["pose", "sdf"] = "pose"
        registration: RegistrationConfig = Field(default_factory=RegistrationConfig)
        sigma_vision: list[PositiveFloat] = Field(
            default_factory=lambda: [0.002, 0.002, math.radians(2.0)], min_length=3,
            max_length=3, description="pose-measurement std (m, m, rad)")
        sigma_sdf: float = Field(
            0.002, gt=0, description="m, depth-point signed-distance std (vision=sdf)")
        sdf_points: int = Field(50, ge=1, description="depth points per frame (vision=sdf)")
        sigma_contact: float = Field(0.001, gt=0,
                                     description="m, contact-point signed-distance std")
        max_contact_points: int = Field(
            1, ge=1, description="evidence points used per probe, highest scores first (they "
                                 "are alternative candidates of one contact: 1 = the best)")
        process_noise: list[NonNegativeFloat] = Field(
            default_factory=lambda: [1e-5, 1e-5, 1e-4], min_length=3, max_length=3,
            description="per-update process std (m, m, rad) of the static model")
        gate_probability: float | None = Field(
            None, gt=0, lt=1, description="reject a measurement whose NIS exceeds the "
                                          "χ²(dim z) quantile; null = no gate")
        alpha: float = Field(
            0.7, gt=0, le=1.0, description="sigma-point spread (see docs/decisions.md, "
                                           "'Man-UKF: sigma-point spread alpha = 0.7')")
        beta: float = Field(2.0, ge=0)
        kappa: float = Field(0.0)

    uses_contact = True
    #: no particle likelihood to share with an information-gain policy (it builds its own)
    joint_likelihood = None

    def __init__(self, cfg: Config, task):
        from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

        self.cfg = cfg
        self.task = task
        self.reg = PlanarRegistration(cfg.registration, task)
        pts = MerweScaledSigmaPoints(3, alpha=cfg.alpha, beta=cfg.beta, kappa=cfg.kappa,
                                     subtract=residual_pose)
        self.ukf = UnscentedKalmanFilter(
            dim_x=3, dim_z=3, dt=1.0, hx=lambda x: np.asarray(x, dtype=np.float64),
            fx=lambda x, dt: x, points=pts, x_mean_fn=pose_mean, z_mean_fn=pose_mean,
            residual_x=residual_pose, residual_z=residual_pose)
        self.ukf.state_add = state_add
        self.ukf.Q = np.diag(np.square(cfg.process_noise))
        self._bounds = task.bounds
        self._rng = np.random.default_rng(0)
        self.reset(task.bounds, np.random.default_rng(0))

    # --- state
    def reset(self, bounds: PoseBounds, rng: np.random.Generator) -> None:
        """Moment-matched uniform prior: mean = support centre, var = width² / 12 per axis."""
        check_reset_args("ManifoldUKF", bounds, rng)
        self._bounds = bounds
        self._rng = rng
        self.reg.reseed(rng)
        self.set_state(*bounds.moment_matched())

    def set_state(self, x, P) -> None:
        self.ukf.x = state_add(np.asarray(x, dtype=np.float64).reshape(3), np.zeros(3))
        self.ukf.P = np.array(P, dtype=np.float64).reshape(3, 3)
        self.ukf.sigmas_f = self.ukf.points_fn.sigma_points(self.ukf.x, self.ukf.P)

    def belief(self) -> GaussianBelief:
        return GaussianBelief(self.ukf.x, self.ukf.P)

    def estimate(self) -> np.ndarray:
        return state_add(self.ukf.x, np.zeros(3))

    # --- generic UKF step
    def update_measurement(self, z, hx, R, pose_like: bool = False) -> dict:
        """Predict (static model + Q; regenerates the sigma points), then update with
        measurement z ~ hx(x) + N(0, R). ``pose_like``: z is a planar pose (wrapped residual,
        circular mean); otherwise Euclidean. A gated measurement leaves the predicted state."""
        x_pred, P_pred = self._predict()
        z = np.asarray(z, dtype=np.float64).reshape(-1)
        nis = self._update(z, hx, np.asarray(R, dtype=np.float64), pose_like)
        d = {"nis": nis, "dim_z": int(z.shape[0])}
        if self._outlier(nis, z.shape[0]):  # keep the predicted state (prior + Q)
            self.set_state(x_pred, P_pred)
            d["gated"] = True
        d["trace_P"] = float(np.trace(self.ukf.P))
        return d

    def _predict(self) -> tuple[np.ndarray, np.ndarray]:
        """UKF predict with the static process model (x unchanged, P + Q); returns the
        predicted (x, P)."""
        self.ukf.predict()
        return self.ukf.x.copy(), self.ukf.P.copy()

    def _update(self, z: np.ndarray, hx, R: np.ndarray, pose_like: bool) -> float:
        """UKF update with z ~ hx(x) + N(0, R); P kept symmetric PSD, the yaw wrapped and the
        sigma points regenerated for any later update. Returns the NIS yᵀ S⁻¹ y."""
        u = self.ukf
        u.z_mean = pose_mean if pose_like else _euclid_mean
        u.residual_z = residual_pose if pose_like else _euclid_residual
        u._dim_z = z.shape[0]  # filterpy has no public setter for the measurement size
        u.update(z, R=R, hx=hx)
        u.P = _symmetric_psd(u.P)
        u.x = state_add(u.x, np.zeros(3))
        u.sigmas_f = u.points_fn.sigma_points(u.x, u.P)
        return float(u.y @ u.SI @ u.y)

    def _outlier(self, nis: float, dim_z: int) -> bool:
        """NIS above the χ²(dim z) quantile ``gate_probability`` (never without a gate)."""
        if self.cfg.gate_probability is None:
            return False
        from scipy.stats import chi2

        return nis > float(chi2.ppf(self.cfg.gate_probability, df=dim_z))

    # --- observations
    def update(self, obs, action=None) -> dict:
        if isinstance(obs, DepthObservation):
            if self.cfg.vision == "pose":
                return self._update_pose(obs)
            return self._update_sdf(obs)
        if isinstance(obs, (ContactObservation, ContactEvidence)):
            return self._update_contact(contact_evidence_of(obs, self.task))
        raise ObservationError(
            "ManifoldUKF.update: obs must be a DepthObservation or ContactObservation, "
            f"got {type(obs).__name__}")

    def _sd_hx(self, p_W):
        """Measurement function x -> sd(X_OW(x) p_k) (K,) for world points p_W (K, 3)."""
        g, hz = self.task.geometry, self.task.hole_z

        def hx(x):
            return g.signed_distance(points_in_O(p_W, x, hz))

        return hx

    def _update_pose(self, obs: DepthObservation) -> dict:
        """The frame's planar registration as a pose measurement z = x + v, v ~ N(0, R_v)."""
        res = self.reg.register(obs, self._bounds, init=self.estimate())
        d = {"measurement": "pose", **res.diagnostics()}
        if not res.ok:
            return d
        R = np.diag(np.square(self.cfg.sigma_vision))
        d.update(self.update_measurement(res.pose, lambda x: state_add(x, np.zeros(3)), R,
                                         pose_like=True))
        return d

    def _update_sdf(self, obs: DepthObservation) -> dict:
        """``sdf_points`` segmented depth points on the hole surface: sd = 0, σ = sigma_sdf."""
        cfg = self.cfg
        p = self.reg.scene_points(obs, self._bounds)
        if len(p) < cfg.registration.min_scene_points:
            return {"measurement": "sdf", "n_points": int(len(p)), "updated": False}
        p = p[np.sort(self._rng.choice(len(p), size=min(cfg.sdf_points, len(p)), replace=False))]
        R = np.eye(len(p)) * cfg.sigma_sdf**2
        d = {"measurement": "sdf", "n_points": int(len(p))}
        d.update(self.update_measurement(np.zeros(len(p)), self._sd_hx(p), R))
        return d

    def _update_contact(self, ev: ContactEvidence) -> dict:
        """The best evidence points on the hole surface: sd = 0, σ_j = sigma_contact / √s_j."""
        if not ev.in_contact or ev.points_W.shape[0] == 0:
            return {"measurement": "contact", "in_contact": False, "updated": False}
        p, scores = best_contact_points(ev, self.cfg.max_contact_points)
        k = len(p)
        R = np.diag(self.cfg.sigma_contact**2 / np.clip(scores, 1e-3, 1.0))
        d = {"measurement": "contact", "in_contact": True, "n_points": int(k)}
        d.update(self.update_measurement(np.zeros(k), self._sd_hx(p), R))
        return d
