"""Geometry-conditioned contact likelihood (Eq. 5).

    L_contact(o^f | x, a) = - Σ_{p ∈ õ^f(x, a)} min( min_{q ∈ o^f} ||p - q||², d_max² ) / (2 σ_c²)

õ^f = S(x, a) are the contact points predicted by the contact model (``contact_model`` plugin)
and o^f the F/T-localised evidence (:func:`~bctoolkit.likelihoods.contact_evidence.extract_evidence`).

- **Scale.** Eq. 5 in m² is rescaled by the temperature 1 / (2 σ_c²) (σ_c [m], default 2 mm: the
  F/T localisation error plus the model's centre-of-pressure error).
- **Robustness.** Each squared distance is truncated at d_max² (default 10 mm), so one wild
  point cannot dominate.
- **Empty sets (finite).** Predicted contact but none observed, or observed contact but none
  predicted: the mismatch costs d_max² / (2 σ_c²) per predicted point (the former) or once (the
  latter), i.e. exactly as much as a maximally wrong contact. Neither predicted nor observed: 0.
- A hypothesis whose simulation failed (``valid`` False) gets -inf.

Two modes (``mode``):

- ``centroid``: Eq. 5 literally, õ^f = the predicted centre(s) of pressure.
- ``patch`` (default): õ^f is the predicted contact *patch* (the model's points: centre of
  pressure + patch outline) and the score is -min_q d(q, conv(õ^f))² / (2σ_c²) over the
  observed points q (planar distance to the patch's convex hull, plus the height difference).
  Reason, measured against the Drake iiwa world (bench/contact.py): where the peg lands on a
  patch (a rim strip), the F/T-localised centre of pressure follows the world's unmodelled
  pressure distribution (compliance, wrist rotation, point-contact vertices) and sits
  anywhere in the patch, 1.5-20 mm from its centroid; a centre of pressure always lies in the
  contact patch's convex hull. The patch rule keeps what the contact tells (where the peg met
  the block) without an overconfident centroid; a wide centre-of-pressure term (``sigma_cop``,
  Eq. 5 on point 0) keeps the preference for hypotheses whose patch is centred on the
  observation (a patch covering most of the peg explains any centre of pressure).

Point 0 of a prediction is its centre of pressure (the contact models' convention); the
synthetic observation of hypothesis i in :meth:`ContactLikelihood.pairwise` is that point.
"""

from __future__ import annotations

import weakref
from typing import Literal

import numpy as np
from pydantic import Field

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.config import Plugin, PluginConfig, build
from bctoolkit.core.errors import ObservationError
from bctoolkit.core.interfaces import Likelihood
from bctoolkit.core.observations import ContactEvidence, ContactObservation, ContactPrediction
from bctoolkit.core.pose import as_poses
from bctoolkit.core.registry import register
from bctoolkit.likelihoods.contact_evidence import EvidenceConfig, extract_evidence

__all__ = ["ContactLikelihood", "EvidenceCache", "chamfer_log_likelihood", "patch_log_likelihood"]


class EvidenceCache:
    """Evidence per observation object (identity, weakly referenced, a few entries)."""

    def __init__(self, task, cfg: EvidenceConfig, size: int = 16):
        self.task, self.cfg, self.size = task, cfg, size
        self._d: dict[int, tuple] = {}

    def get(self, obs) -> ContactEvidence:
        if isinstance(obs, ContactEvidence):
            return obs
        if not isinstance(obs, ContactObservation):
            raise ObservationError(
                f"contact likelihood obs: expected a ContactObservation or ContactEvidence, got {type(obs).__name__}")
        hit = self._d.get(id(obs))
        if hit is not None and hit[0]() is obs:
            return hit[1]
        ev = extract_evidence(obs, self.task, self.cfg)
        if len(self._d) >= self.size:
            self._d.pop(next(iter(self._d)))
        self._d[id(obs)] = (weakref.ref(obs), ev)
        return ev


def chamfer_log_likelihood(P, P_mask, sim_contact, Q, Q_mask, obs_contact, sigma: float,
                           d_max: float, chunk: int = 64) -> np.ndarray:
    """Eq. 5 for Kq observations × N hypotheses -> (Kq, N).

    P (N, M, 3), P_mask (N, M), sim_contact (N,): predicted points; Q (Kq, Mq, 3), Q_mask
    (Kq, Mq), obs_contact (Kq,): observed evidence points. Rules in the module docstring.
    """
    P, Q = np.asarray(P, float), np.asarray(Q, float)
    Pm = np.asarray(P_mask, bool) & np.asarray(sim_contact, bool)[:, None]
    Qm = np.asarray(Q_mask, bool) & np.asarray(obs_contact, bool)[:, None]
    sim_c = Pm.any(axis=1)
    obs_c = Qm.any(axis=1)
    cap = d_max ** 2
    n_sim = Pm.sum(axis=1)
    Kq, N = Q.shape[0], P.shape[0]
    out = np.empty((Kq, N))
    for i0 in range(0, Kq, chunk):
        q, qm = Q[i0:i0 + chunk], Qm[i0:i0 + chunk]
        d2 = np.sum((P[None, :, :, None, :] - q[:, None, None, :, :]) ** 2, axis=-1)  # (k, N, M, Mq)
        d2 = np.where(qm[:, None, None, :], d2, np.inf).min(axis=-1)  # (k, N, M)
        d2 = np.minimum(d2, cap)
        s = np.where(Pm[None], d2, 0.0).sum(axis=-1)  # (k, N)
        oc = obs_c[i0:i0 + chunk, None]
        s = np.where(~oc & sim_c[None], n_sim[None] * cap, s)  # predicted, not observed
        s = np.where(oc & ~sim_c[None], cap, s)  # observed, not predicted
        s = np.where(~oc & ~sim_c[None], 0.0, s)
        out[i0:i0 + chunk] = -s / (2.0 * sigma ** 2)
    return out


def patch_log_likelihood(P, P_mask, sim_contact, Q, Q_mask, obs_contact, sigma: float,
                         d_max: float, n_dirs: int = 32, chunk: int = 16) -> np.ndarray:
    """Patch variant of Eq. 5 for Kq observations × N hypotheses -> (Kq, N): the squared
    distance of the best-explained observed point q to the convex hull of hypothesis j's
    predicted contact points (centre of pressure + patch outline), planar distance by support
    functions along ``n_dirs`` directions (exact to cos(π/n_dirs)), plus the height difference
    to the patch's mean height. Same truncation and empty-set rules as
    :func:`chamfer_log_likelihood`."""
    P, Q = np.asarray(P, float), np.asarray(Q, float)
    Pm = np.asarray(P_mask, bool) & np.asarray(sim_contact, bool)[:, None]
    Qm = np.asarray(Q_mask, bool) & np.asarray(obs_contact, bool)[:, None]
    sim_c, obs_c = Pm.any(axis=1), Qm.any(axis=1)
    ang = np.arange(n_dirs) * (2 * np.pi / n_dirs)
    u = np.stack([np.cos(ang), np.sin(ang)], 1)
    h = np.where(Pm[..., None], P[..., :2] @ u.T, -np.inf).max(axis=1)  # (N, U) support function
    h = np.where(sim_c[:, None], h, 0.0)
    z = np.where(sim_c, np.sum(np.where(Pm, P[..., 2], 0.0), 1) / np.maximum(Pm.sum(1), 1), 0.0)
    cap = d_max ** 2
    Kq, N = Q.shape[0], P.shape[0]
    out = np.empty((Kq, N))
    for i0 in range(0, Kq, chunk):
        q, qm = Q[i0:i0 + chunk], Qm[i0:i0 + chunk]
        g = (q[..., :2] @ u.T)[:, :, None, :] - h[None, None]  # (k, Mq, N, U)
        d_xy = np.maximum(g.max(axis=-1), 0.0)
        d2 = d_xy ** 2 + (q[:, :, None, 2] - z[None, None]) ** 2
        d2 = np.where(qm[:, :, None], d2, np.inf).min(axis=1)  # best observed point (k, N)
        d2 = np.minimum(d2, cap)
        oc, sc = obs_c[i0:i0 + chunk, None], sim_c[None, :]
        out[i0:i0 + chunk] = -np.where(oc & sc, d2, np.where(oc ^ sc, cap, 0.0)) / (2.0 * sigma ** 2)
    return out


def evidence_arrays(evs: list[ContactEvidence]):
    """Stack evidence point sets (padded) -> Q (Kq, Mq, 3), mask, in_contact."""
    Mq = max(1, max(len(e.points_W) for e in evs))
    Q = np.zeros((len(evs), Mq, 3))
    m = np.zeros((len(evs), Mq), bool)
    for i, e in enumerate(evs):
        Q[i, :len(e.points_W)] = e.points_W
        m[i, :len(e.points_W)] = True
    return Q, m, np.array([e.in_contact for e in evs], bool)


@register("likelihood", "contact")
class ContactLikelihood(Likelihood):
    """Chamfer contact likelihood (Eq. 5) between simulated and F/T-localised contact points."""

    class Config(PluginConfig):
        kind: Literal["contact"] = "contact"
        contact_model: Plugin("contact_model") = Field(default_factory=lambda: {"kind": "quasistatic"})
        evidence: EvidenceConfig = Field(default_factory=EvidenceConfig)
        sigma_c: float = Field(2e-3, gt=0, description="σ_c [m]: temperature 1/(2σ_c²) of Eq. 5")
        d_max: float = Field(0.01, gt=0, description="m; squared distances truncated at d_max², empty-set cost")
        mode: Literal["patch", "centroid"] = Field(
            "patch", description="centroid: Eq. 5 on the predicted centres of pressure; patch: "
            "distance of the observed contact to the predicted contact region (robust to the "
            "world's unmodelled pressure distribution, see the module docstring)")
        sigma_cop: float | None = Field(0.005, gt=0, description="patch mode: σ [m] of an added, "
                                        "wide centre-of-pressure term (Eq. 5 on point 0); None: off")

    def __init__(self, cfg: Config, task, model=None):
        self.cfg = cfg
        self.task = task
        self.model = model if model is not None else build("contact_model", cfg.contact_model, task)
        self.evidence = EvidenceCache(task, cfg.evidence)

    def _ll(self, pred: ContactPrediction, Q, Qm, oc) -> np.ndarray:
        cfg = self.cfg
        if cfg.mode == "patch":
            ll = patch_log_likelihood(pred.points_W, pred.mask, pred.in_contact, Q, Qm, oc,
                                      cfg.sigma_c, cfg.d_max)
            if cfg.sigma_cop is not None:
                ll = ll + chamfer_log_likelihood(pred.points_W[:, :1], pred.mask[:, :1], pred.in_contact,
                                                 Q, Qm, oc, cfg.sigma_cop, cfg.d_max)
            return ll
        # centroid: point 0 of each hypothesis is its predicted centre of pressure
        return chamfer_log_likelihood(pred.points_W[:, :1], pred.mask[:, :1], pred.in_contact, Q, Qm,
                                      oc, cfg.sigma_c, cfg.d_max)

    def score(self, pred: ContactPrediction, ev: ContactEvidence, poses=None) -> np.ndarray:
        """(N,) log-likelihood of a prediction against one evidence (``poses`` unused; kept
        for plugins whose score depends on them)."""
        Q, Qm, oc = evidence_arrays([ev])
        return np.where(pred.valid, self._ll(pred, Q, Qm, oc)[0], -np.inf)

    def pairwise(self, pred: ContactPrediction, poses=None) -> np.ndarray:
        """(K, K): [i, j] scores hypothesis j against the noise-free evidence of hypothesis i
        (its predicted centre of pressure, :func:`evidence_from_prediction`)."""
        ll = self._ll(pred, pred.points_W[:, :1], pred.mask[:, :1], pred.in_contact)
        return np.where(pred.valid[None, :], ll, -np.inf)

    def cross(self, pred_obs: ContactPrediction, pred: ContactPrediction) -> np.ndarray:
        """(K, K): [i, j] scores ``pred`` of hypothesis j against the noise-free evidence of
        ``pred_obs`` of hypothesis i (``pairwise`` is ``cross(pred, pred)``)."""
        ll = self._ll(pred, pred_obs.points_W[:, :1], pred_obs.mask[:, :1], pred_obs.in_contact)
        return np.where(pred.valid[None, :], ll, -np.inf)

    def log_likelihood(self, poses, obs, action: ProbeAction | None = None) -> np.ndarray:
        poses = as_poses(poses)
        ev = self.evidence.get(obs)
        action = _action(obs, action)
        return self.score(self.model.simulate(poses, action), ev, poses)


def _action(obs, action):
    if action is None:
        action = getattr(obs, "action", None)
    if not isinstance(action, ProbeAction):
        raise ObservationError("contact likelihood action: pass the ProbeAction of the probe "
                               "(a ContactEvidence does not carry it)")
    return action
