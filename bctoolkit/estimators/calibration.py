"""The hand-eye calibration error as a nuisance of the vision likelihood.

A camera mounted at X_TC ∘ δ instead of the nominal X_TC, δ = (r, t) (rotation vector [rad],
translation [m], camera frame), sees the world moved by E ≈ X_WC δ⁻¹ X_WC⁻¹: a point p_C in
the nominal camera frame appears displaced by R_WC ([p_C]× r − t) and rotated by −R_WC r. To
first order the depth image of a hole at the planar pose x is then the nominal image of a hole
at x + Δ, Δ = J (r, t) (x, y, yaw). The tempered sampler carries Δ per particle with the prior
N(0, J Σ_δ Jᵀ): vision factors see x + Δ, contact factors (measured in the robot frame) see x
(docs/decisions.md, 'Calibration: the hand-eye offset as a nuisance').
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bctoolkit.core.pose import wrap_yaw

__all__ = ["offset_jacobian", "OffsetPrior", "apparent_poses"]


def _skew(v) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def offset_jacobian(X_WC, p_WO) -> np.ndarray:
    """J (3, 6): the planar apparent-pose offset Δ = (dx, dy, dθ) [m, m, rad] of a hole at
    p_WO [m] seen from the nominal camera X_WC, per hand-eye error (r [rad], t [m]) in C."""
    X_WC = np.asarray(X_WC, dtype=np.float64)
    R_WC, p_WCo = X_WC[:3, :3], X_WC[:3, 3]
    p_C = R_WC.T @ (np.asarray(p_WO, dtype=np.float64) - p_WCo)
    J = np.zeros((3, 6))
    J[:2, :3] = (R_WC @ _skew(p_C))[:2]
    J[:2, 3:] = -R_WC[:2]
    J[2, :3] = -R_WC[2]
    return J


@dataclass(frozen=True)
class OffsetPrior:
    """N(0, Σ_Δ) over the planar offset Δ (3,), Σ_Δ = J diag(σ_r², σ_t²) Jᵀ."""

    cov: np.ndarray  # (3, 3)

    @classmethod
    def from_hand_eye(cls, X_WC, p_WO, sigma_rotation: float, sigma_translation: float):
        J = offset_jacobian(X_WC, p_WO)
        S = np.diag([sigma_rotation**2] * 3 + [sigma_translation**2] * 3)
        cov = J @ S @ J.T + np.eye(3) * 1e-14
        return cls(cov)

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(np.diag(self.cov))

    def log_density(self, d) -> np.ndarray:
        d = np.atleast_2d(np.asarray(d, dtype=np.float64))
        L = np.linalg.cholesky(self.cov)
        z = np.linalg.solve(L, d.T).T
        return -0.5 * np.sum(z * z, axis=1) - 1.5 * np.log(2 * np.pi) - np.sum(np.log(np.diag(L)))

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        L = np.linalg.cholesky(self.cov)
        return rng.standard_normal((int(n), 3)) @ L.T


def apparent_poses(P) -> np.ndarray:
    """x + Δ (n, 3), yaw wrapped, of augmented particles P = (x, Δ) (n, 6)."""
    P = np.asarray(P, dtype=np.float64)
    out = P[:, :3] + P[:, 3:6]
    out[:, 2] = wrap_yaw(out[:, 2])
    return out
