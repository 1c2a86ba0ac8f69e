"""F/T contact localisation: the observed contact evidence o^f of a guarded probe (Eq. 9-10).

Pipeline of :func:`extract_evidence` (frames: S sensor, T tool = peg, W world):

1. **Contact sample rule.** The F/T bias (sensor offset + the peg's weight) is the mean of the
   first ``n_bias`` samples, taken in free space at the start of the dip; with ``bias:
   pre_contact`` (default) it is then re-estimated from the ``n_bias_pre`` free-space samples
   just before the contact onset (first sample with ||f|| >= max(``min_force``,
   ``onset_fraction`` · peak)), which cancels the sensor's bias drift over the descent. The
   bias-corrected wrench on the tool is w(t) = w_S(t) - w_bias. The contact samples are those with
   ||f(t)|| >= ``contact_fraction`` · max_t ||f(t)||; their wrenches are averaged (less noise)
   and the tool pose at the peak-force sample is the contact-time pose X_WT*.
2. **Contact wrench in T.** The force of the block *on the peg* balances the sensor's force on
   the tool (quasi-static): f_c = -f, τ_c = -τ. In T, with the known sensor pose X_TS,
   f_T = R_TS f_c and τ_T = R_TS τ_c + p_TS × f_T (moment about the peg tip centre).
3. **Candidates** p_j, n_j (outward normals) from ``geometry.sample_peg_surface`` with a fixed
   seed (cached per geometry), plus (``refine``) the exact intersections of the wrench's line
   of action with the extruded peg (bottom face, top face, side walls).
4. **Residual (Eq. 9)** ρ_j = ||τ_T - p_j × f_T|| (moment arm r_j = p_j - p_origin with
   p_origin = T's origin). Note ρ_j = ||f|| · dist(p_j, line of action).
5. **Physics checks.** A contact force on the peg must push into its surface (f·n_j <= 0,
   else "tensile") and lie in the friction cone ||f_t|| <= μ |f·n_j|. Violating candidates get
   their score multiplied by ``violation_factor`` (down-weighted, not removed).
6. **Score (Eq. 10)** s_j = exp(-ρ_j / σ_ρ) with σ_ρ = ``sigma_rho_length`` · ||f|| [N·m]
   (so the score is exp(-distance to the line of action / ℓ_ρ), independent of the force
   magnitude), or the absolute ``sigma_rho`` [N·m] if given.
7. **Evidence.** The ``top_k`` best candidates with s_j >= ``score_ratio`` · max s, mapped to W
   with X_WT*.

A probe that stopped at the max displacement (or whose bias-corrected force never reached
``min_force``) yields ``in_contact=False`` evidence with no points: the trajectory term scores it.

The observed trajectories are resampled on a *descent grid*: K poses at descents
d_i = i · max_displacement / (K - 1) below the first sample, each the first pose that reached
d_i, or the final (stop) pose if the probe stopped earlier
(:func:`bctoolkit.core.actions.resample_descent`). The contact models produce their simulated
trajectories on the same grid.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from bctoolkit.core.actions import resample_descent
from bctoolkit.core.config import StrictModel
from bctoolkit.core.errors import ConfigError, ObservationError
from bctoolkit.core.observations import ContactEvidence, ContactObservation, ContactPrediction

__all__ = ["EvidenceConfig", "extract_evidence", "contact_wrench_T", "wrench_residual",
           "score_candidates", "peg_candidates", "line_of_action_candidates",
           "evidence_from_prediction", "synthetic_observation"]


class EvidenceConfig(StrictModel):
    """Parameters of the F/T contact localisation (Eq. 9-10)."""

    n_candidates: int = Field(4096, ge=16,
                              description="candidate points sampled on the peg surface")
    seed: int = Field(0, ge=0, description="seed of the candidate sampling (fixed, cached)")
    refine: bool = Field(True, description="add exact line-of-action / peg-surface intersections")
    sigma_rho_length: float = Field(1e-3, gt=0, description="ℓ_ρ [m]: σ_ρ = ℓ_ρ·||f||")
    sigma_rho: float | None = Field(None, gt=0, description="absolute σ_ρ [N·m]; overrides ℓ_ρ")
    mu: float = Field(0.6, ge=0, description="friction coefficient of the cone check")
    violation_factor: float = Field(1e-3, ge=0, le=1, description="score factor for tensile / "
                                    "outside-cone candidates")
    top_k: int = Field(5, ge=1, description="at most this many evidence points")
    score_ratio: float = Field(0.5, gt=0, le=1,
                               description="keep candidates with s >= ratio · max s")
    n_bias: int = Field(5, ge=1,
                        description="leading free-space samples that estimate the F/T bias")
    bias: Literal["pre_contact", "start"] = Field(
        "pre_contact", description="pre_contact: re-estimate the bias from the n_bias_pre "
        "free-space samples that end bias_gap samples before the contact onset (cancels the "
        "bias drift of the descent); start: the first n_bias samples only")
    n_bias_pre: int = Field(20, ge=1, description="samples of the pre-contact bias window")
    bias_gap: int = Field(3, ge=0,
                          description="samples between the pre-contact window and the onset")
    onset_fraction: float = Field(0.1, gt=0, lt=1, description="contact onset: the first sample "
                                  "with ||f|| >= max(min_force, onset_fraction · peak) (start "
                                  "bias)")
    contact_fraction: float = Field(0.5, gt=0, le=1,
                                    description="contact samples: ||f|| >= fraction · peak")
    min_force: float = Field(0.5, ge=0, description="N; below this bias-corrected peak the probe "
                             "counts as no contact")
    traj_samples: int = Field(16, ge=2, description="K: poses on the descent grid")


_CANDIDATES: dict = {}


def _config(cfg) -> EvidenceConfig:
    if cfg is None:
        return EvidenceConfig()
    if isinstance(cfg, EvidenceConfig):
        return cfg
    if isinstance(cfg, dict):
        return EvidenceConfig(**cfg)
    raise ConfigError("extract_evidence cfg: expected an EvidenceConfig, a dict or None, "
                      f"got {type(cfg).__name__}")


def peg_candidates(geometry, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Candidate points p_j and unit outward normals n_j (n, 3) in T, cached per geometry."""
    key = (id(geometry), int(n), int(seed))
    hit = _CANDIDATES.get(key)
    if hit is not None and hit[0] is geometry:
        return hit[1], hit[2]
    p, nrm = geometry.sample_peg_surface(int(n), np.random.default_rng(seed))
    p = np.asarray(p, dtype=np.float64).reshape(-1, 3)
    nrm = np.asarray(nrm, dtype=np.float64).reshape(-1, 3)
    nrm = nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
    p.setflags(write=False)
    nrm.setflags(write=False)
    if len(_CANDIDATES) > 32:
        _CANDIDATES.clear()
    _CANDIDATES[key] = (geometry, p, nrm)
    return p, nrm


def _peg_rings(geometry):
    """Counter-clockwise exterior vertices (V, 2) of the peg profile and its outward edge
    normals."""
    key = ("rings", id(geometry))
    hit = _CANDIDATES.get(key)
    if hit is not None and hit[0] is geometry:
        return hit[1], hit[2]
    import shapely

    poly = shapely.geometry.polygon.orient(geometry.peg_profile, sign=1.0)
    V = np.asarray(poly.exterior.coords, dtype=np.float64)[:-1, :2]
    E = np.roll(V, -1, axis=0) - V
    N = np.stack([E[:, 1], -E[:, 0]], axis=1)
    N /= np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-15)
    _CANDIDATES[key] = (geometry, V, N)
    return V, N


def line_of_action_candidates(geometry, f_T, tau_T) -> tuple[np.ndarray, np.ndarray]:
    """Exact intersections (m, 3) of the wrench's line of action {r : r × f = τ} with the
    extruded peg (profile × [0, peg_length] in T), with the outward normals there."""
    import shapely

    f = np.asarray(f_T, float)
    fn = np.linalg.norm(f)
    if fn < 1e-12:
        return np.zeros((0, 3)), np.zeros((0, 3))
    u = f / fn
    r0 = np.cross(f, tau_T) / fn**2  # point of the line closest to the origin
    L = float(geometry.peg_length)
    pts, nrm = [], []
    if abs(u[2]) > 1e-9:  # bottom (z = 0, normal -z) and top (z = L, normal +z) faces
        for z, nz in ((0.0, -1.0), (L, 1.0)):
            p = r0 + (z - r0[2]) / u[2] * u
            if shapely.contains_xy(geometry.peg_profile, p[0], p[1]):
                pts.append(p)
                nrm.append([0.0, 0.0, nz])
    uxy = u[:2]
    if np.linalg.norm(uxy) > 1e-9:  # side walls: solve r0 + t u = a + s e in xy
        V, N = _peg_rings(geometry)
        E = np.roll(V, -1, axis=0) - V
        det = uxy[0] * (-E[:, 1]) - uxy[1] * (-E[:, 0])
        ok = np.abs(det) > 1e-15
        d = V - r0[:2]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (d[:, 0] * (-E[:, 1]) - d[:, 1] * (-E[:, 0])) / det
            s = (uxy[0] * d[:, 1] - uxy[1] * d[:, 0]) / det
        z = r0[2] + t * u[2]
        hit = ok & (s >= 0) & (s <= 1) & (z >= 0) & (z <= L)
        for k in np.flatnonzero(hit):
            pts.append(r0 + t[k] * u)
            nrm.append([N[k, 0], N[k, 1], 0.0])
    if not pts:
        return np.zeros((0, 3)), np.zeros((0, 3))
    return np.asarray(pts), np.asarray(nrm)


def contact_wrench_T(obs: ContactObservation, cfg: EvidenceConfig):
    """Bias-corrected contact wrench on the peg in T (f_T, τ_T), the peak index and ||f||."""
    w = obs.wrench_S
    nb = min(cfg.n_bias, max(1, w.shape[0] - 1))
    bias = w[:nb].mean(axis=0)
    dw = w - bias
    fmag = np.linalg.norm(dw[:, :3], axis=1)
    if cfg.bias == "pre_contact":
        on = np.flatnonzero(fmag >= max(cfg.min_force, cfg.onset_fraction * float(fmag.max())))
        end = (int(on[0]) - cfg.bias_gap) if len(on) else 0
        if end - nb >= 1:  # a free-space window after the start window: the fresher bias
            bias = w[max(nb, end - cfg.n_bias_pre):end].mean(axis=0)
            dw = w - bias
            fmag = np.linalg.norm(dw[:, :3], axis=1)
    k_peak = int(np.argmax(fmag))
    peak = float(fmag[k_peak])
    sel = fmag >= cfg.contact_fraction * peak
    if not np.any(sel):
        sel[k_peak] = True
    wc = -dw[sel].mean(axis=0)  # wrench of the block on the peg, in S about S's origin
    R_TS, p_TS = obs.X_TS[:3, :3], obs.X_TS[:3, 3]
    f_T = R_TS @ wc[:3]
    tau_T = R_TS @ wc[3:] + np.cross(p_TS, f_T)
    return f_T, tau_T, k_peak, peak


def wrench_residual(p: np.ndarray, f_T: np.ndarray, tau_T: np.ndarray) -> np.ndarray:
    """Eq. 9: ρ_j = ||τ_T - p_j × f_T|| [N·m] of candidates p (m, 3) in T (moment arm about
    T's origin)."""
    return np.linalg.norm(tau_T[None, :] - np.cross(p, f_T[None, :]), axis=1)


def score_candidates(p, n, f_T, tau_T, cfg: EvidenceConfig) -> np.ndarray:
    """Scores s_j (Eq. 10) of candidates p, n (m, 3) in T for the contact wrench (f_T, τ_T):
    exp(-ρ_j / σ_ρ), times ``violation_factor`` for tensile or outside-cone candidates."""
    rho = wrench_residual(p, f_T, tau_T)
    fn = float(np.linalg.norm(f_T))
    sigma = cfg.sigma_rho if cfg.sigma_rho is not None else cfg.sigma_rho_length * max(fn, 1e-9)
    s = np.exp(-rho / sigma)
    fdn = n @ f_T
    f_tan = np.linalg.norm(f_T[None, :] - fdn[:, None] * n, axis=1)
    tensile = fdn > 0.0
    outside_cone = f_tan > cfg.mu * np.abs(fdn) + 1e-12
    return np.where(tensile | outside_cone, cfg.violation_factor * s, s)


def _candidates(geometry, f_T, tau_T, cfg: EvidenceConfig) -> tuple[np.ndarray, np.ndarray]:
    """Candidate points p_j and outward normals n_j (m, 3) in T: the sampled peg surface, plus
    (``refine``) the line of action's exact intersections with the peg."""
    p, n = peg_candidates(geometry, cfg.n_candidates, cfg.seed)
    if cfg.refine:
        pr, nr = line_of_action_candidates(geometry, f_T, tau_T)
        if len(pr):
            p, n = np.concatenate([p, pr]), np.concatenate([n, nr])
    return p, n


def _best(s: np.ndarray, cfg: EvidenceConfig) -> np.ndarray:
    """Indices of the ``top_k`` best candidates with s_j >= ``score_ratio`` · max s."""
    order = np.argsort(-s, kind="stable")[: cfg.top_k]
    return order[s[order] >= cfg.score_ratio * s[order[0]]]


def extract_evidence(obs: ContactObservation, task, cfg=None) -> ContactEvidence:
    """F/T-localised contact evidence o^f of one probe (Eq. 9-10); see the module docstring."""
    if not isinstance(obs, ContactObservation):
        raise ObservationError("extract_evidence obs: expected a ContactObservation, "
                               f"got {type(obs).__name__}")
    cfg = _config(cfg)
    K = cfg.traj_samples
    X_WT_traj = resample_descent(obs.X_WT, task.max_displacement, K)
    X_WC_traj = None if obs.X_WC is None else resample_descent(obs.X_WC, task.max_displacement, K)
    stop_z = float(obs.X_WT[-1, 2, 3])
    f_T, tau_T, k_peak, peak = contact_wrench_T(obs, cfg)
    if not obs.in_contact or peak < cfg.min_force:
        return ContactEvidence(np.zeros((0, 3)), np.zeros(0), False, stop_z, X_WT_traj, X_WC_traj,
                               np.zeros((0, 3)))
    p, n = _candidates(task.geometry, f_T, tau_T, cfg)
    s = score_candidates(p, n, f_T, tau_T, cfg)
    best = _best(s, cfg)
    X_WTc = obs.X_WT[k_peak]  # the contact-time pose X_WT*
    pts_W = p[best] @ X_WTc[:3, :3].T + X_WTc[:3, 3]
    nrm_W = n[best] @ X_WTc[:3, :3].T
    return ContactEvidence(pts_W, s[best], True, stop_z, X_WT_traj, X_WC_traj, nrm_W)


def evidence_from_prediction(pred: ContactPrediction, i: int,
                             X_TC: np.ndarray | None = None) -> ContactEvidence:
    """The noise-free evidence hypothesis i of a prediction would produce (its predicted centre
    of pressure, point 0, its stop height and trajectory): the synthetic observation of Alg. 1."""
    if pred.X_WT_traj is None:
        raise ObservationError("evidence_from_prediction: the prediction has no X_WT_traj")
    in_c = bool(pred.in_contact[i] and pred.mask[i, 0])
    pts = pred.points_W[i, :1] if in_c else np.zeros((0, 3))  # point 0: the centre of pressure
    X = pred.X_WT_traj[i]
    X_WC = None if X_TC is None else X @ X_TC
    return ContactEvidence(pts, np.ones(len(pts)), in_c, float(pred.stop_z[i]), X, X_WC)


def synthetic_observation(task, pred: ContactPrediction, i: int, action, *, force: float = 8.0,
                          mu_t: float = 0.0, X_TS: np.ndarray | None = None,
                          rng: np.random.Generator | None = None, f_noise: float = 0.0,
                          t_noise: float = 0.0, n_samples: int = 24,
                          bias=(0.2, -0.1, -2.5, 0.01, -0.005, 0.0),
                          depth=None) -> ContactObservation:
    """A raw probe observation (wrench series + tool poses) consistent with hypothesis i of a
    prediction: the tool descends from the probe start to the predicted stop; in contact, the
    last quarter of the samples carry the sensor reading of a point force of ``force`` N (plus
    a tangential fraction ``mu_t``) at the predicted contact point, on top of a constant
    ``bias``; optional Gaussian F/T noise. For tests, benchmarks and fake worlds, not estimators.
    """
    from bctoolkit.core.observations import StopReason
    from bctoolkit.core.pose import to_se3

    X_TS = np.eye(4) if X_TS is None else np.asarray(X_TS, float)
    p_WT = task.probe_tool_pose(action)
    z0 = task.hole_z + task.approach_height
    z1 = float(pred.stop_z[i])
    n = int(n_samples)
    X_WT = to_se3(np.tile(p_WT, (n, 1)), 0.0)
    X_WT[:, 2, 3] = np.linspace(z0, z1, n)
    w = np.tile(np.asarray(bias, float), (n, 1))
    in_c = bool(pred.in_contact[i] and pred.mask[i].any())
    if in_c:
        X_WTs = X_WT[-1]
        p_T = X_WTs[:3, :3].T @ (pred.points_W[i][pred.mask[i]][0] - X_WTs[:3, 3])
        f_c = np.array([mu_t * force, 0.0, force])  # on the peg, in T (upward push + friction)
        R_TS, p_TS = X_TS[:3, :3], X_TS[:3, 3]
        w_c = np.concatenate([R_TS.T @ -f_c, R_TS.T @ -np.cross(p_T - p_TS, f_c)])
        k0 = n - max(2, n // 4)
        ramp = np.zeros(n)
        ramp[k0:] = np.linspace(0.5, 1.0, n - k0)
        w = w + ramp[:, None] * w_c[None, :]
    if rng is not None:
        w[:, :3] += rng.normal(0.0, f_noise, (n, 3))
        w[:, 3:] += rng.normal(0.0, t_noise, (n, 3))
    reason = StopReason.FORCE_THRESHOLD if in_c else StopReason.MAX_DISPLACEMENT
    return ContactObservation(np.linspace(0.0, (z0 - z1) / task.speed + 1e-3, n), w, X_WT, reason,
                              action, X_WT @ task.X_TC, X_TS, depth)
