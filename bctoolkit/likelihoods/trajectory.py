"""Trajectory likelihood (Eq. 10-11): observed vs simulated camera (or tool) poses of a probe.

    L_traj = - Σ_i [ d_t(t_i^obs, t_i^sim)² / (2 σ_t²) + d_R(R_i^obs, R_i^sim)² / (2 σ_R²) ]

with d_t the Euclidean distance [m] and d_R the geodesic angle arccos((tr(R Rᵀ_sim) - 1)/2)
[rad]. Both trajectories live on the same descent grid (K poses, see
:func:`~bctoolkit.core.actions.resample_descent`), so a wrong stop height costs the grid steps
below the earlier stop. Camera poses X_WC are used when the observation has them (simulated
camera = simulated tool pose X_WT ∘ the task's nominal hand-eye X_TC), else tool poses X_WT.
A "no contact" probe is scored here: the simulated dip must also run to the max displacement.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.config import StrictModel, build
from bctoolkit.core.interfaces import Likelihood
from bctoolkit.core.observations import ContactEvidence, ContactPrediction
from bctoolkit.core.pose import as_poses
from bctoolkit.core.registry import register
from bctoolkit.likelihoods.contact import EvidenceCache, ProbeLikelihoodConfig, probe_action

__all__ = ["TrajectoryLikelihood", "TrajectoryTermConfig", "trajectory_log_likelihood",
           "translation_distance_sq", "rotation_distance"]


class TrajectoryTermConfig(StrictModel):
    """Parameters of the trajectory term (Eq. 10-11), shared by the trajectory and joint
    likelihoods."""

    sigma_t: float = Field(1e-3, gt=0, description="σ_t [m] of Eq. 10")
    sigma_R: float = Field(0.02, gt=0, description="σ_R [rad] of Eq. 10")
    use_camera: bool = Field(True, description="camera poses when observed, else tool poses")


def _match_k(X: np.ndarray, K: int) -> np.ndarray:
    """Resample (N, Ks, 4, 4) to K grid entries by nearest index (grids of different size)."""
    Ks = X.shape[1]
    if Ks == K:
        return X
    idx = np.rint(np.linspace(0, Ks - 1, K)).astype(int)
    return X[:, idx]


def translation_distance_sq(t_obs: np.ndarray, t_sim: np.ndarray) -> np.ndarray:
    """d_t² [m²] between observed (k, K, 3) and simulated (N, K, 3) translations -> (k, N, K)."""
    return np.sum((t_obs[:, None] - t_sim[None]) ** 2, axis=-1)


def rotation_distance(R_obs: np.ndarray, R_sim: np.ndarray) -> np.ndarray:
    """d_R [rad], the geodesic angle between observed (k, K, 3, 3) and simulated (N, K, 3, 3)
    rotations -> (k, N, K)."""
    tr = np.einsum("akij,nkij->ank", R_obs, R_sim)  # tr(R_obs R_simᵀ)
    return np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0))


def trajectory_log_likelihood(X_obs, X_sim, sigma_t: float, sigma_R: float,
                              chunk: int = 64) -> np.ndarray:
    """Eq. 10-11 for Kq observed trajectories (Kq, K, 4, 4) × N simulated (N, K, 4, 4)
    -> (Kq, N)."""
    X_obs = np.asarray(X_obs, float)
    X_sim = _match_k(np.asarray(X_sim, float), X_obs.shape[1])
    t_sim, R_sim = X_sim[:, :, :3, 3], X_sim[:, :, :3, :3]
    Kq, N = X_obs.shape[0], X_sim.shape[0]
    out = np.empty((Kq, N))
    for i0 in range(0, Kq, chunk):
        t_obs, R_obs = X_obs[i0:i0 + chunk, :, :3, 3], X_obs[i0:i0 + chunk, :, :3, :3]
        d_t2 = translation_distance_sq(t_obs, t_sim)
        d_R = rotation_distance(R_obs, R_sim)
        out[i0:i0 + chunk] = -np.sum(d_t2 / (2 * sigma_t ** 2) + d_R ** 2 / (2 * sigma_R ** 2),
                                     axis=-1)
    return out


@register("likelihood", "trajectory")
class TrajectoryLikelihood(Likelihood):
    """Translational + geodesic rotational mismatch of camera/tool poses along a probe
    (Eq. 10-11)."""

    class Config(TrajectoryTermConfig, ProbeLikelihoodConfig):
        kind: Literal["trajectory"] = "trajectory"

    def __init__(self, cfg: Config, task, model=None):
        self.cfg = cfg
        self.task = task
        self.model = model if model is not None else build("contact_model", cfg.contact_model,
                                                           task)
        self.evidence = EvidenceCache(task, cfg.evidence)

    def _frames(self, X_WT_sim: np.ndarray, ev: ContactEvidence):
        """(observed, simulated) trajectories in the frame the term compares: camera or tool."""
        if self.cfg.use_camera and ev.X_WC_traj is not None:
            return ev.X_WC_traj, X_WT_sim @ self.task.X_TC
        return ev.X_WT_traj, X_WT_sim

    def score(self, pred: ContactPrediction, ev: ContactEvidence) -> np.ndarray:
        """(N,) Eq. 10 of a prediction against one evidence; -inf where the simulation failed."""
        if pred.X_WT_traj is None:
            return np.where(pred.valid, 0.0, -np.inf)
        X_obs, X_sim = self._frames(pred.X_WT_traj, ev)
        ll = trajectory_log_likelihood(X_obs[None], X_sim, self.cfg.sigma_t, self.cfg.sigma_R)[0]
        return np.where(pred.valid, ll, -np.inf)

    def pairwise(self, pred: ContactPrediction) -> np.ndarray:
        """(K, K): [i, j] scores hypothesis j's trajectory against hypothesis i's (frames as in
        :meth:`score` for an observation with camera poses when ``use_camera``)."""
        X = pred.X_WT_traj
        if X is None:
            return np.where(pred.valid[None, :], 0.0, -np.inf) * np.ones((len(pred), 1))
        if self.cfg.use_camera:
            X = X @ self.task.X_TC
        ll = trajectory_log_likelihood(X, X, self.cfg.sigma_t, self.cfg.sigma_R)
        return np.where(pred.valid[None, :], ll, -np.inf)

    def cross(self, pred_obs: ContactPrediction, pred: ContactPrediction) -> np.ndarray:
        """(K, K): [i, j] scores ``pred``'s trajectory j against ``pred_obs``'s trajectory i."""
        Xo, X = pred_obs.X_WT_traj, pred.X_WT_traj
        if Xo is None or X is None:
            return np.where(pred.valid[None, :], 0.0, -np.inf) * np.ones((len(pred_obs), 1))
        if self.cfg.use_camera:
            Xo, X = Xo @ self.task.X_TC, X @ self.task.X_TC
        ll = trajectory_log_likelihood(Xo, X, self.cfg.sigma_t, self.cfg.sigma_R)
        return np.where(pred.valid[None, :], ll, -np.inf)

    def log_likelihood(self, poses, obs, action: ProbeAction | None = None) -> np.ndarray:
        poses = as_poses(poses)
        ev = self.evidence.get(obs)
        return self.score(self.model.simulate(poses, probe_action(obs, action)), ev)
