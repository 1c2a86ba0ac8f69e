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
"""

from __future__ import annotations

import weakref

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

__all__ = ["ContactLikelihood", "EvidenceCache", "chamfer_log_likelihood"]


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
        kind: str = "contact"
        contact_model: Plugin("contact_model") = Field(default_factory=lambda: {"kind": "quasistatic"})
        evidence: EvidenceConfig = Field(default_factory=EvidenceConfig)
        sigma_c: float = Field(2e-3, gt=0, description="σ_c [m]: temperature 1/(2σ_c²) of Eq. 5")
        d_max: float = Field(0.01, gt=0, description="m; squared distances truncated at d_max², empty-set cost")

    def __init__(self, cfg: Config, task, model=None):
        self.cfg = cfg
        self.task = task
        self.model = model if model is not None else build("contact_model", cfg.contact_model, task)
        self.evidence = EvidenceCache(task, cfg.evidence)

    def score(self, pred: ContactPrediction, ev: ContactEvidence) -> np.ndarray:
        """(N,) log-likelihood of a prediction against one evidence."""
        Q, Qm, oc = evidence_arrays([ev])
        ll = chamfer_log_likelihood(pred.points_W, pred.mask, pred.in_contact, Q, Qm, oc,
                                    self.cfg.sigma_c, self.cfg.d_max)[0]
        return np.where(pred.valid, ll, -np.inf)

    def pairwise(self, pred: ContactPrediction) -> np.ndarray:
        """(K, K): [i, j] scores hypothesis j against the noise-free evidence of hypothesis i."""
        ll = chamfer_log_likelihood(pred.points_W, pred.mask, pred.in_contact, pred.points_W,
                                    pred.mask, pred.in_contact, self.cfg.sigma_c, self.cfg.d_max)
        return np.where(pred.valid[None, :], ll, -np.inf)

    def log_likelihood(self, poses, obs, action: ProbeAction | None = None) -> np.ndarray:
        poses = as_poses(poses)
        ev = self.evidence.get(obs)
        action = _action(obs, action)
        return self.score(self.model.simulate(poses, action), ev)


def _action(obs, action):
    if action is None:
        action = getattr(obs, "action", None)
    if not isinstance(action, ProbeAction):
        raise ObservationError("contact likelihood action: pass the ProbeAction of the probe "
                               "(a ContactEvidence does not carry it)")
    return action
