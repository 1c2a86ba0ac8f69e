"""GTSAM factor-graph smoother baseline (``gtsam``) for the static hole pose.

One ``Pose2`` variable X_WO (planar). Factors:

- an optional weak prior from the prior support (moment-matched uniform: centre, σ² = w²/12);
- per depth frame, a ``PriorFactorPose2`` on the frame's planar registration
  (``PlanarRegistration``) with a robust (Huber) diagonal noise model. The registration is the
  ``planar_icp`` baseline's by default (``registration.method: planar_multistart``, table
  levelling on); ``registration: {method: fpfh_ransac, table_align: false}`` feeds it the
  ``ransac_icp`` baseline's (the paper's RANSAC+ICP) instead;
- per F/T-localised contact point o^f_j of the shared contact evidence, a ``CustomFactor`` with
  the signed-distance residual e_j(x) = sd(X_OW(x) o^f_j) (the point must lie on the hole
  surface), σ_j = ``sigma_contact`` / √s_j, optionally robust. The evidence points are
  alternative candidates of one contact (Eq. 10), so by default only the best one is used
  (``max_contact_points = 1``).

GTSAM's Pose2 retraction perturbs on the right, x ⊕ ξ = x · Exp(ξ) with ξ = (v_x, v_y, ω) in
the body frame O, so a point in O moves as q ← Exp(ξ)⁻¹ q and
∂e/∂ξ = ∇sd(q)ᵀ ∂q/∂ξ = [-g_x, -g_y, g_x q_y - g_y q_x] (g = ∇sd by central differences of the
geometry's ``signed_distance``). The tests check it against numerical differentiation.

Solvers (``solver``): batch Levenberg-Marquardt over the whole graph at every update, or
iSAM2 (incremental). The belief is the marginal covariance of X_WO (``gtsam.Marginals``),
rotated from GTSAM's body tangent to world axes. An under-constrained graph (information
matrix rank-deficient: e.g. one contact point without a prior; ``Marginals`` raises there,
LM returns silently) is reported in the diagnostics (``under_constrained``) and the belief
falls back to the prior variance in the unconstrained directions.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field

from bctoolkit.core.actions import PoseBounds, check_reset_args
from bctoolkit.core.belief import GaussianBelief
from bctoolkit.core.config import PluginConfig, PositiveFloat
from bctoolkit.core.errors import ObservationError
from bctoolkit.core.interfaces import Estimator
from bctoolkit.core.observations import ContactEvidence, ContactObservation, DepthObservation
from bctoolkit.core.pose import rotz, wrap_yaw
from bctoolkit.core.registry import register
from bctoolkit.estimators.registration import PlanarRegistration, RegistrationConfig, points_in_O
from bctoolkit.estimators.ukf import best_contact_points, contact_evidence_of

__all__ = ["FactorGraphEstimator", "signed_distance_and_jacobian", "contact_factor"]


def signed_distance_and_jacobian(geometry, p_W: np.ndarray, pose: np.ndarray, hole_z: float,
                                 h: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """e_j = sd(X_OW(x) p_j) [m] for world points (M, 3) and ∂e_j/∂ξ (M, 3) for GTSAM's right
    perturbation x · Exp(ξ); the SDF gradient by central differences (step h [m])."""
    q = points_in_O(np.asarray(p_W, dtype=np.float64).reshape(-1, 3),
                    np.asarray(pose, dtype=np.float64), hole_z)
    M = q.shape[0]
    steps = np.concatenate([np.eye(3) * h, -np.eye(3) * h])  # (6, 3)
    sd = geometry.signed_distance(np.concatenate([q, (q[None] + steps[:, None]).reshape(-1, 3)]))
    e, sd_pm = sd[:M], sd[M:].reshape(6, M)
    g = ((sd_pm[:3] - sd_pm[3:]) / (2 * h)).T  # (M, 3)
    J = np.stack([-g[:, 0], -g[:, 1], g[:, 0] * q[:, 1] - g[:, 1] * q[:, 0]], axis=1)
    return e, J


def contact_factor(key, geometry, p_W: np.ndarray, hole_z: float, noise):
    """A GTSAM ``CustomFactor`` for one contact point p_W (3,): error sd(X_OW(x) p_W), 1-D (1,);
    Jacobian H[0] of shape (1, 3): a 1-D H crashes GTSAM (see docs/decisions.md, 'GTSAM:
    CustomFactor Jacobians are (1, 3)')."""
    import gtsam

    p = np.asarray(p_W, dtype=np.float64).reshape(1, 3).copy()

    def error(this, values, H):
        X = values.atPose2(this.keys()[0])
        x = np.array([X.x(), X.y(), X.theta()])
        e, J = signed_distance_and_jacobian(geometry, p, x, hole_z)
        if H is not None:
            H[0] = J.reshape(1, 3)
        return e.reshape(1)

    return gtsam.CustomFactor(noise, gtsam.KeyVector([key]), error)


def _body_to_world(theta: float) -> np.ndarray:
    """(3, 3) map of a Pose2 body-tangent vector (v_x, v_y, ω) to world axes (δx, δy, δθ)."""
    J = np.eye(3)
    J[:2, :2] = rotz(theta)[:2, :2]
    return J


@register("estimator", "gtsam")
class FactorGraphEstimator(Estimator):
    """GTSAM factor-graph smoother: Pose2 with registration priors and signed-distance contact
    factors."""

    class Config(PluginConfig):
        kind: Literal["gtsam"] = "gtsam"
        solver: Literal["lm", "isam2"] = "lm"
        registration: RegistrationConfig = Field(default_factory=RegistrationConfig)
        sigma_vision: list[PositiveFloat] = Field(
            default_factory=lambda: [0.002, 0.002, math.radians(2.0)], min_length=3,
            max_length=3, description="registration-factor std (m, m, rad), body frame")
        huber_vision: float = Field(1.345, gt=0,
                                    description="Huber threshold (whitened) of vision factors")
        sigma_contact: float = Field(0.001, gt=0, description="m, contact signed-distance std")
        huber_contact: float | None = Field(
            None, gt=0, description="Huber threshold (whitened) of contact factors; "
                                    "null = Gaussian")
        max_contact_points: int = Field(
            1, ge=1, description="evidence points used per probe, highest scores first (they "
                                 "are alternative candidates of one contact: 1 = the best)")
        bounds_prior: bool = Field(
            True, description="add the moment-matched prior support as a weak prior factor")
        max_iterations: int = Field(50, ge=1, description="LM iterations")
        rank_tol: float = Field(
            1e-9, gt=0, description="relative eigenvalue below which a direction is "
                                    "unconstrained")

    uses_contact = True
    #: no particle likelihood to share with an information-gain policy (it builds its own)
    joint_likelihood = None

    def __init__(self, cfg: Config, task):
        import gtsam

        self.cfg = cfg
        self.task = task
        self.reg = PlanarRegistration(cfg.registration, task)
        self.key = gtsam.symbol("x", 0)
        self.reset(task.bounds, np.random.default_rng(0))

    # --- state
    def reset(self, bounds: PoseBounds, rng: np.random.Generator) -> None:
        """An empty graph (plus the moment-matched prior factor if ``bounds_prior``)."""
        check_reset_args("FactorGraphEstimator", bounds, rng)
        import gtsam

        self._bounds = bounds
        self.reg.reseed(rng)
        x0, P0 = bounds.moment_matched()
        self._prior_var = np.diag(P0).copy()
        self._x = x0.copy()
        self._cov = P0
        self.graph = gtsam.NonlinearFactorGraph()
        self._pending = gtsam.NonlinearFactorGraph()  # iSAM2: factors not yet pushed
        self._isam = None
        self.under_constrained = False
        self._has_data = False
        if self.cfg.bounds_prior:
            noise = gtsam.noiseModel.Diagonal.Sigmas(np.sqrt(self._prior_var))
            self._add(gtsam.PriorFactorPose2(self.key, gtsam.Pose2(*x0), noise))

    def belief(self) -> GaussianBelief:
        return GaussianBelief(self._x, self._cov)

    def estimate(self) -> np.ndarray:
        return self._x.copy()

    # --- factors
    def _add(self, factor) -> None:
        self.graph.add(factor)
        self._pending.add(factor)

    def add_vision_factor(self, pose) -> None:
        """A robust (Huber) PriorFactorPose2 on a registered pose; the first one is also the
        initial value of the optimisation."""
        import gtsam

        pose = np.asarray(pose, dtype=np.float64)
        base = gtsam.noiseModel.Diagonal.Sigmas(
            np.asarray(self.cfg.sigma_vision, dtype=np.float64))
        huber = gtsam.noiseModel.mEstimator.Huber.Create(self.cfg.huber_vision)
        noise = gtsam.noiseModel.Robust.Create(huber, base)
        self._add(gtsam.PriorFactorPose2(self.key, gtsam.Pose2(*pose), noise))
        if not self._has_data:
            self._x = pose.copy()  # initial value: first registration
        self._has_data = True

    def add_contact_factors(self, p_W: np.ndarray, scores: np.ndarray | None = None) -> int:
        """One signed-distance factor per contact point (M, 3) [m, W], σ_j = sigma_contact / √s_j
        (scores clipped to [1e-3, 1]); returns M."""
        import gtsam

        p_W = np.asarray(p_W, dtype=np.float64).reshape(-1, 3)
        s = (np.ones(len(p_W)) if scores is None
             else np.clip(np.asarray(scores, dtype=np.float64), 1e-3, 1.0))
        for p, sj in zip(p_W, s, strict=True):
            noise = gtsam.noiseModel.Isotropic.Sigma(1, self.cfg.sigma_contact / math.sqrt(sj))
            if self.cfg.huber_contact is not None:
                huber = gtsam.noiseModel.mEstimator.Huber.Create(self.cfg.huber_contact)
                noise = gtsam.noiseModel.Robust.Create(huber, noise)
            self._add(contact_factor(self.key, self.task.geometry, p, self.task.hole_z, noise))
        self._has_data = self._has_data or len(p_W) > 0
        return len(p_W)

    # --- smoother
    def solve(self) -> dict:
        """Optimise the graph; update the estimate and its marginal covariance (world axes)."""
        import gtsam

        init = gtsam.Values()
        init.insert(self.key, gtsam.Pose2(*self._x))
        d: dict = {"solver": self.cfg.solver, "factors": int(self.graph.size())}
        if self.cfg.solver == "lm":
            result = self._optimise_lm(init)
        else:
            result = self._optimise_isam2(init, d)
        X = result.atPose2(self.key)
        x = np.array([X.x(), X.y(), wrap_yaw(X.theta())])
        d["error"] = float(self.graph.error(result))
        P_B = self._body_covariance(result, x, d)
        J = _body_to_world(x[2])
        self._x = x
        self._cov = J @ np.asarray(P_B) @ J.T
        d["trace_P"] = float(np.trace(self._cov))
        return d

    def _optimise_lm(self, init):
        """Batch Levenberg-Marquardt over the whole graph."""
        import gtsam

        params = gtsam.LevenbergMarquardtParams()
        params.setMaxIterations(self.cfg.max_iterations)
        return gtsam.LevenbergMarquardtOptimizer(self.graph, init, params).optimize()

    def _optimise_isam2(self, init, d: dict):
        """iSAM2: the whole graph on the first call, then only the pending factors. An
        indeterminant system resets iSAM2 (rebuilt from the full graph next time) and keeps
        the initial value."""
        import gtsam

        try:
            if self._isam is None:
                self._isam = gtsam.ISAM2()
                self._isam.update(self.graph, init)
            else:
                self._isam.update(self._pending, gtsam.Values())
            self._pending = gtsam.NonlinearFactorGraph()
            return self._isam.calculateEstimate()
        except RuntimeError as e:
            self._isam = None
            self._pending = gtsam.NonlinearFactorGraph()
            d["isam2_error"] = (type(e).__name__ + ": " + str(e).strip())[:200]
            return init

    def _body_covariance(self, result, x: np.ndarray, d: dict) -> np.ndarray:
        """Covariance of X_WO in GTSAM's body tangent at the solution: ``Marginals`` when the
        information matrix has full rank, else its inverse with the prior variance filling the
        unconstrained directions (``under_constrained``)."""
        import gtsam

        Hinfo, _ = self.graph.linearize(result).hessian()
        Hinfo = 0.5 * (Hinfo + Hinfo.T)
        w = np.linalg.eigvalsh(Hinfo)
        rank = int(np.sum(w > self.cfg.rank_tol * max(w.max(), 1e-300)))
        self.under_constrained = rank < 3
        d.update(under_constrained=self.under_constrained, rank=rank)
        if self.under_constrained:
            Jw = _body_to_world(x[2])
            return np.linalg.inv(Hinfo + Jw.T @ np.diag(1.0 / self._prior_var) @ Jw)
        try:
            P_B = gtsam.Marginals(self.graph, result).marginalCovariance(self.key)
            d["marginals"] = True
        except RuntimeError:
            P_B = np.linalg.inv(Hinfo)
            d["marginals"] = False
        return P_B

    # --- observations
    def update(self, obs, action=None) -> dict:
        """Add the observation's factors, then re-solve (nothing to add: no solve)."""
        if isinstance(obs, DepthObservation):
            d, added = self._add_registration(obs)
        elif isinstance(obs, (ContactObservation, ContactEvidence)):
            d, added = self._add_contact(contact_evidence_of(obs, self.task))
        else:
            raise ObservationError(
                "FactorGraphEstimator.update: obs must be a DepthObservation or "
                f"ContactObservation, got {type(obs).__name__}")
        if added:
            d.update(self.solve())
        return d

    def _add_registration(self, obs: DepthObservation) -> tuple[dict, bool]:
        res = self.reg.register(obs, self._bounds, init=self._x if self._has_data else None)
        d = {"measurement": "pose", **res.diagnostics()}
        if res.ok:
            self.add_vision_factor(res.pose)
        return d, res.ok

    def _add_contact(self, ev: ContactEvidence) -> tuple[dict, bool]:
        d = {"measurement": "contact", "in_contact": bool(ev.in_contact)}
        if not ev.in_contact or ev.points_W.shape[0] == 0:
            d["updated"] = False
            return d, False
        d["n_points"] = self.add_contact_factors(
            *best_contact_points(ev, self.cfg.max_contact_points))
        return d, True
