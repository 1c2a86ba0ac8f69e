"""Trajectory likelihood (Eq. 13-14): observed vs simulated camera (or tool) poses of a probe.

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
           "trajectory_log_likelihood_blocks",
           "translation_distance_sq", "rotation_distance"]


class TrajectoryTermConfig(StrictModel):
    """Parameters of the trajectory term (Eq. 13-14), shared by the trajectory and joint
    likelihoods."""

    sigma_t: float = Field(1e-3, gt=0, description="σ_t [m] of Eq. 13")
    sigma_R: float = Field(0.02, gt=0, description="σ_R [rad] of Eq. 13")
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
    """Eq. 13-14 for Kq observed trajectories (Kq, K, 4, 4) × N simulated (N, K, 4, 4)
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


def _common_pose(*Xs: np.ndarray) -> np.ndarray:
    """(A,) whether every pose of block m of the arrays X (A, n, K, 4, 4) has the same rotation
    and the same x, y as the first array's first (a vertical dip under one action: only the
    heights differ)."""
    ref = Xs[0][:, :1, :1]
    ok = np.ones(len(ref), bool)
    for X in Xs:
        ok &= np.all(X[..., :3, :3] == ref[..., :3, :3], axis=(1, 2, 3, 4))
        ok &= np.all(X[..., :2, 3] == ref[..., :2, 3], axis=(1, 2, 3))
    return ok


def trajectory_log_likelihood_blocks(X_obs, X_sim, sigma_t: float, sigma_R: float) -> np.ndarray:
    """:func:`trajectory_log_likelihood` of A independent blocks: observed (A, Kq, K, 4, 4)
    against simulated (A, N, K', 4, 4) -> (A, Kq, N), the same values as A separate calls.

    A block whose trajectories all share one rotation and one x, y (the vertical dips of one
    action) differs only in height: d_t² = Δz² exactly (the x, y differences are exact zeros)
    and d_R is one value, the geodesic angle of that rotation with itself, so the (Kq, N, K)
    rotation term is computed once per block. Other blocks take the general path."""
    X_obs = np.asarray(X_obs, float)
    A, Kq, K = X_obs.shape[:3]
    X_sim = np.asarray(X_sim, float)
    N = X_sim.shape[1]
    X_sim = _match_k(X_sim.reshape((A * N,) + X_sim.shape[2:]), K).reshape(A, N, K, 4, 4)
    out = np.empty((A, Kq, N))
    fast = _common_pose(X_obs, X_sim)
    for m in np.flatnonzero(~fast):
        out[m] = trajectory_log_likelihood(X_obs[m], X_sim[m], sigma_t, sigma_R)
    idx = np.flatnonzero(fast)
    if len(idx):
        R = X_obs[idx, :1, :1, :3, :3]  # (a, 1, 1, 3, 3): each block's one rotation
        d_R = np.array([rotation_distance(r, r)[0, 0, 0] for r in R])
        out[idx] = _height_only_blocks(X_obs[idx, :, :, 2, 3], X_sim[idx, :, :, 2, 3],
                                       d_R ** 2 / (2 * sigma_R ** 2), sigma_t)
    return out


def _unique_rows(rows: np.ndarray):
    """Distinct rows of ``rows`` (n, d) and each row's index among them, grouped by a random
    projection and verified exactly (``(None, None)`` if two distinct rows share a key; an
    exact duplicate may stay unmerged, which costs time, not accuracy)."""
    key = rows @ np.random.default_rng(0).uniform(0.5, 1.5, rows.shape[1])
    _, first, inv = np.unique(key, return_index=True, return_inverse=True)
    uniq = rows[first]
    if not np.array_equal(uniq[inv], rows, equal_nan=True):
        return None, None
    return uniq, inv


def _height_only_blocks(zo: np.ndarray, zs: np.ndarray, rot: np.ndarray,
                        sigma_t: float) -> np.ndarray:
    """-Σ_k (Δz² / (2σ_t²) + rot[m]) for heights zo (a, Kq, K) against zs (a, N, K) -> (a, Kq, N).
    The dips of one action mostly share a few height profiles (one per landing level), so the
    sum is computed once per pair of distinct profiles (tagged by block) and gathered: the same
    arithmetic on the same numbers."""
    a, Kq, K = zo.shape
    N = zs.shape[1]
    tag = np.broadcast_to(np.arange(a, dtype=float)[:, None, None], (a, Kq + N, 1))
    rows = np.concatenate([tag, np.concatenate([zo, zs], axis=1)], axis=2).reshape(-1, K + 1)
    uniq, inv = _unique_rows(rows)
    if uniq is None or len(uniq) ** 2 > a * Kq * N:  # few repeats: compute directly
        out = np.empty((a, Kq, N))
        for i0 in range(0, a, 4):
            s = slice(i0, i0 + 4)
            d_t2 = (zo[s, :, None, :] - zs[s, None, :, :]) ** 2
            out[s] = -np.sum(d_t2 / (2 * sigma_t ** 2) + rot[s, None, None, None], axis=-1)
        return out
    zu, ru = uniq[:, 1:], rot[uniq[:, 0].astype(int)]
    d_t2 = (zu[:, None, :] - zu[None, :, :]) ** 2
    M = -np.sum(d_t2 / (2 * sigma_t ** 2) + ru[:, None, None], axis=-1)
    inv = inv.reshape(a, Kq + N)
    return M[inv[:, :Kq, None], inv[:, None, Kq:]]


@register("likelihood", "trajectory")
class TrajectoryLikelihood(Likelihood):
    """Translational + geodesic rotational mismatch of camera/tool poses along a probe
    (Eq. 13-14)."""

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
        """(N,) Eq. 13 of a prediction against one evidence; -inf where the simulation failed."""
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

    def cross_blocks(self, pred_obs: ContactPrediction, pred: ContactPrediction,
                     n_blocks: int) -> np.ndarray:
        """(A, K, K): :meth:`cross` of A = ``n_blocks`` action blocks at once (both predictions
        hold A·K hypotheses, action-major)."""
        A = n_blocks
        Xo, X = pred_obs.X_WT_traj, pred.X_WT_traj
        valid = pred.valid.reshape(A, 1, -1)
        if Xo is None or X is None:
            return np.where(valid, 0.0, -np.inf) * np.ones((A, len(pred_obs) // A, 1))
        if self.cfg.use_camera:
            same = Xo is X
            X = X @ self.task.X_TC
            Xo = X if same else Xo @ self.task.X_TC
        ll = trajectory_log_likelihood_blocks(Xo.reshape((A, -1) + Xo.shape[1:]),
                                              X.reshape((A, -1) + X.shape[1:]),
                                              self.cfg.sigma_t, self.cfg.sigma_R)
        return np.where(valid, ll, -np.inf)

    def log_likelihood(self, poses, obs, action: ProbeAction | None = None) -> np.ndarray:
        poses = as_poses(poses)
        ev = self.evidence.get(obs)
        return self.score(self.model.simulate(poses, probe_action(obs, action)), ev)
