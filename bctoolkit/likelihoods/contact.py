"""Geometry-conditioned contact likelihood (Eq. 8): a Chamfer score between contact sets.

    L_contact(o^f | x, a) = - Σ_{p ∈ õ^f(x, a)} min( min_{q ∈ o^f} ||p - q||², d_max² ) / (2 σ_c²)

õ^f = S(x, a) are the contact points predicted by the contact model (``contact_model``
plugin) and o^f the F/T-localised evidence
(:func:`~bctoolkit.likelihoods.contact_evidence.extract_evidence`), both in W [m].

- **Scale.** Eq. 8 in m² is rescaled by the temperature 1 / (2 σ_c²) (σ_c [m], default 2 mm:
  the F/T localisation error plus the model's centre-of-pressure error).
- **Robustness.** Each squared distance is truncated at d_max² (default 10 mm), so one wild
  point cannot dominate.
- **Empty sets (finite).** Predicted contact but none observed, or observed contact but none
  predicted: the mismatch costs d_max² / (2 σ_c²) per predicted point (the former) or once
  (the latter), i.e. exactly as much as a maximally wrong contact. Neither predicted nor
  observed: 0.
- A hypothesis whose simulation failed (``valid`` False) gets -inf.

Two modes (``mode``):

- ``centroid``: Eq. 8 literally, õ^f = the predicted centre(s) of pressure.
- ``patch`` (default): õ^f is the predicted contact *patch* (the model's points: centre of
  pressure + patch outline) and the score is -min_q d(q, conv(õ^f))² / (2σ_c²) over the
  observed points q (planar distance to the patch's convex hull, plus the height difference).
  An F/T-localised centre of pressure lies anywhere in the contact patch's convex hull, so the
  patch rule keeps where the peg met the block without an overconfident centroid (see
  docs/decisions.md, 'Contact likelihood: patch mode'); a wide centre-of-pressure term
  (``sigma_cop``, Eq. 8 on point 0) keeps the preference for hypotheses whose patch is
  centred on the observation (a patch covering most of the peg explains any centre of
  pressure).

Point 0 of a prediction is its centre of pressure (the contact models' convention); the
synthetic observation of hypothesis i in :meth:`ContactLikelihood.pairwise` is that point.
"""

from __future__ import annotations

import weakref
from typing import Literal

import numpy as np
from numba import njit
from pydantic import Field

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.config import Plugin, PluginConfig, StrictModel, build
from bctoolkit.core.errors import ObservationError
from bctoolkit.core.interfaces import Likelihood
from bctoolkit.core.observations import ContactEvidence, ContactObservation, ContactPrediction
from bctoolkit.core.pose import as_poses
from bctoolkit.core.registry import register
from bctoolkit.likelihoods.contact_evidence import EvidenceConfig, extract_evidence

__all__ = ["ContactLikelihood", "ContactTermConfig", "EvidenceCache", "ProbeLikelihoodConfig",
           "chamfer_log_likelihood", "chamfer_log_likelihood_blocks", "evidence_arrays",
           "patch_log_likelihood", "patch_log_likelihood_blocks", "probe_action"]


class ProbeLikelihoodConfig(PluginConfig):
    """Sections every probe likelihood shares: the contact forward model S(x, a) and the F/T
    contact localisation that turns a probe into evidence o^f."""

    contact_model: Plugin("contact_model") = Field(
        default_factory=lambda: {"kind": "quasistatic"})
    evidence: EvidenceConfig = Field(default_factory=EvidenceConfig)


class ContactTermConfig(StrictModel):
    """Parameters of the contact term (Eq. 8), shared by the contact and joint likelihoods."""

    sigma_c: float = Field(2e-3, gt=0, description="σ_c [m]: temperature 1/(2σ_c²) of Eq. 8")
    d_max: float = Field(0.01, gt=0, description="m; squared distances truncated at d_max², "
                         "empty-set cost of Eq. 8")
    sigma_cop: float | None = Field(0.005, gt=0, description="patch mode: σ [m] of an added, "
                                    "wide centre-of-pressure term (Eq. 8 on point 0); None: off")


ContactMode = Literal["patch", "centroid"]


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
                "contact likelihood obs: expected a ContactObservation or ContactEvidence, "
                f"got {type(obs).__name__}")
        hit = self._d.get(id(obs))
        if hit is not None and hit[0]() is obs:
            return hit[1]
        ev = extract_evidence(obs, self.task, self.cfg)
        if len(self._d) >= self.size:
            self._d.pop(next(iter(self._d)))
        self._d[id(obs)] = (weakref.ref(obs), ev)
        return ev


def _contact_sets(p, p_mask, sim_contact, q, q_mask, obs_contact):
    """Float arrays and the masks of the points that count: a point belongs to its set only
    where its probe (or hypothesis) is in contact."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    p_mask = np.asarray(p_mask, bool) & np.asarray(sim_contact, bool)[:, None]
    q_mask = np.asarray(q_mask, bool) & np.asarray(obs_contact, bool)[:, None]
    return p, p_mask, q, q_mask


def chamfer_log_likelihood(P, P_mask, sim_contact, Q, Q_mask, obs_contact, sigma: float,
                           d_max: float, chunk: int = 64) -> np.ndarray:
    """Eq. 8 for Kq observations × N hypotheses -> (Kq, N).

    P (N, M, 3), P_mask (N, M), sim_contact (N,): predicted points p; Q (Kq, Mq, 3), Q_mask
    (Kq, Mq), obs_contact (Kq,): observed evidence points q [m]. Rules in the module docstring.
    """
    p, p_mask, q, q_mask = _contact_sets(P, P_mask, sim_contact, Q, Q_mask, obs_contact)
    predicted = p_mask.any(axis=1)
    observed = q_mask.any(axis=1)
    cap = d_max ** 2
    n_predicted = p_mask.sum(axis=1)
    Kq, N = q.shape[0], p.shape[0]
    out = np.empty((Kq, N))
    for i0 in range(0, Kq, chunk):
        qc, qc_mask = q[i0:i0 + chunk], q_mask[i0:i0 + chunk]
        # min_q ||p - q||², truncated at d_max², summed over the predicted points p
        d2 = np.sum((p[None, :, :, None, :] - qc[:, None, None, :, :]) ** 2, axis=-1)
        d2 = np.where(qc_mask[:, None, None, :], d2, np.inf).min(axis=-1)  # (k, N, M)
        d2 = np.minimum(d2, cap)
        cost = np.where(p_mask[None], d2, 0.0).sum(axis=-1)  # (k, N)
        obs_c = observed[i0:i0 + chunk, None]
        cost = np.where(~obs_c & predicted[None], n_predicted[None] * cap, cost)
        cost = np.where(obs_c & ~predicted[None], cap, cost)
        cost = np.where(~obs_c & ~predicted[None], 0.0, cost)
        out[i0:i0 + chunk] = -cost / (2.0 * sigma ** 2)
    return out


@njit(cache=True, error_model="numpy")
def _masked_max_kernel(pu, mask, h):
    """h[n, k] = max over m with mask[n, m] of pu[n, m, k] (-inf if none)."""
    for n in range(pu.shape[0]):
        for k in range(pu.shape[2]):
            best = -np.inf
            for m in range(pu.shape[1]):
                if mask[n, m] and pu[n, m, k] > best:
                    best = pu[n, m, k]
            h[n, k] = best


@njit(cache=True, error_model="numpy")
def _patch_d2_kernel(qu, qz, q_mask, h, z, d2):
    """d2[a, i, j] = min over observed points q of block a's observation i (``q_mask``) of
    max(max_k (q·u_k - h[a, j, k]), 0)² + (q_z - z[a, j])² (inf if none): the planar support
    gap and the height difference of :func:`patch_log_likelihood`, element for element."""
    A, Kq, Mq, U = qu.shape
    N = h.shape[1]
    for a in range(A):
        for i in range(Kq):
            for j in range(N):
                best = np.inf
                for m in range(Mq):
                    if not q_mask[a, i, m]:
                        continue
                    g = -np.inf
                    for k in range(U):
                        v = qu[a, i, m, k] - h[a, j, k]
                        if v > g:
                            g = v
                    g = max(g, 0.0)
                    dz = qz[a, i, m] - z[a, j]
                    v = g ** 2 + dz ** 2
                    if v < best:
                        best = v
                d2[a, i, j] = best


def _patch_d2(q, q_mask, u, h, z) -> np.ndarray:
    """(A, Kq, N) the compiled :func:`_patch_d2_kernel` for observations q (A, Kq, Mq, 3) and
    patch supports h (A, N, U), mean heights z (A, N)."""
    A, Kq, Mq = q.shape[:3]
    d2 = np.empty((A, Kq, h.shape[1]))
    _patch_d2_kernel(np.ascontiguousarray(q[..., :2] @ u.T), np.ascontiguousarray(q[..., 2]),
                     np.ascontiguousarray(q_mask), np.ascontiguousarray(h),
                     np.ascontiguousarray(z), d2)
    return d2


def _patch_support(p, p_mask, n_dirs: int):
    """Support function h (N, U) of each predicted patch's planar convex hull along the unit
    directions u (U, 2), and the patch's mean height z (N,) [m]."""
    predicted = p_mask.any(axis=1)
    ang = np.arange(n_dirs) * (2 * np.pi / n_dirs)
    u = np.stack([np.cos(ang), np.sin(ang)], 1)
    h = np.empty((len(p), n_dirs))
    _masked_max_kernel(np.ascontiguousarray(p[..., :2] @ u.T), p_mask, h)
    h = np.where(predicted[:, None], h, 0.0)
    z_sum = np.sum(np.where(p_mask, p[..., 2], 0.0), 1)
    z = np.where(predicted, z_sum / np.maximum(p_mask.sum(1), 1), 0.0)
    return u, h, z


def patch_log_likelihood(P, P_mask, sim_contact, Q, Q_mask, obs_contact, sigma: float,
                         d_max: float, n_dirs: int = 32) -> np.ndarray:
    """Patch variant of Eq. 8 for Kq observations × N hypotheses -> (Kq, N): the squared
    distance of the best-explained observed point q to the convex hull of hypothesis j's
    predicted contact points (centre of pressure + patch outline), planar distance by support
    functions along ``n_dirs`` directions (exact to cos(π/n_dirs)), plus the height difference
    to the patch's mean height. Same truncation and empty-set rules as
    :func:`chamfer_log_likelihood`."""
    p, p_mask, q, q_mask = _contact_sets(P, P_mask, sim_contact, Q, Q_mask, obs_contact)
    predicted, observed = p_mask.any(axis=1), q_mask.any(axis=1)
    u, h, z = _patch_support(p, p_mask, n_dirs)
    cap = d_max ** 2
    d2 = np.minimum(_patch_d2(q[None], q_mask[None], u, h[None], z[None])[0], cap)  # (Kq, N)
    obs_c, sim_c = observed[:, None], predicted[None, :]
    cost = np.where(obs_c & sim_c, d2, np.where(obs_c ^ sim_c, cap, 0.0))
    return -cost / (2.0 * sigma ** 2)


def _block_sets(P, P_mask, sim_contact, Q, Q_mask, obs_contact):
    """:func:`_contact_sets` of A blocks: P (A, N, M, 3), Q (A, Kq, Mq, 3) and their masks,
    flattened over the blocks for the per-hypothesis work."""
    A, N = P.shape[:2]
    Kq = Q.shape[1]
    p, p_mask, q, q_mask = _contact_sets(
        np.reshape(P, (A * N,) + P.shape[2:]), np.reshape(P_mask, (A * N, -1)),
        np.reshape(sim_contact, -1), np.reshape(Q, (A * Kq,) + Q.shape[2:]),
        np.reshape(Q_mask, (A * Kq, -1)), np.reshape(obs_contact, -1))
    return p, p_mask, q.reshape((A, Kq) + q.shape[1:]), q_mask.reshape(A, Kq, -1)


def chamfer_log_likelihood_blocks(P, P_mask, sim_contact, Q, Q_mask, obs_contact, sigma: float,
                                  d_max: float, chunk: int = 4) -> np.ndarray:
    """:func:`chamfer_log_likelihood` of A independent blocks at once: block m scores its N
    hypotheses P[m] (A, N, M, 3) against its Kq observations Q[m] (A, Kq, Mq, 3) -> (A, Kq, N),
    element for element the same arithmetic as A separate calls."""
    A, N = P.shape[:2]
    p, p_mask, q, q_mask = _block_sets(P, P_mask, sim_contact, Q, Q_mask, obs_contact)
    p, p_mask = p.reshape((A, N) + p.shape[1:]), p_mask.reshape(A, N, -1)
    predicted, observed = p_mask.any(axis=2), q_mask.any(axis=2)
    cap = d_max ** 2
    n_predicted = p_mask.sum(axis=2)
    out = np.empty((A, q.shape[1], N))
    for a0 in range(0, A, chunk):
        s = slice(a0, a0 + chunk)
        qc, qc_mask = q[s], q_mask[s]
        d2 = np.sum((p[s, None, :, :, None, :] - qc[:, :, None, None, :, :]) ** 2, axis=-1)
        d2 = np.where(qc_mask[:, :, None, None, :], d2, np.inf).min(axis=-1)  # (c, Kq, N, M)
        d2 = np.minimum(d2, cap)
        cost = np.where(p_mask[s, None], d2, 0.0).sum(axis=-1)  # (c, Kq, N)
        obs_c, pred_c = observed[s, :, None], predicted[s, None, :]
        cost = np.where(~obs_c & pred_c, n_predicted[s, None] * cap, cost)
        cost = np.where(obs_c & ~pred_c, cap, cost)
        cost = np.where(~obs_c & ~pred_c, 0.0, cost)
        out[s] = -cost / (2.0 * sigma ** 2)
    return out


def patch_log_likelihood_blocks(P, P_mask, sim_contact, Q, Q_mask, obs_contact, sigma: float,
                                d_max: float, n_dirs: int = 32) -> np.ndarray:
    """:func:`patch_log_likelihood` of A independent blocks at once (shapes as
    :func:`chamfer_log_likelihood_blocks`) -> (A, Kq, N)."""
    A, N = P.shape[:2]
    p, p_mask, q, q_mask = _block_sets(P, P_mask, sim_contact, Q, Q_mask, obs_contact)
    predicted = p_mask.any(axis=1).reshape(A, N)
    observed = q_mask.any(axis=2)
    u, h, z = _patch_support(p, p_mask, n_dirs)
    h, z = h.reshape(A, N, -1), z.reshape(A, N)
    cap = d_max ** 2
    d2 = np.minimum(_patch_d2(q, q_mask, u, h, z), cap)  # (A, Kq, N)
    obs_c, sim_c = observed[:, :, None], predicted[:, None, :]
    cost = np.where(obs_c & sim_c, d2, np.where(obs_c ^ sim_c, cap, 0.0))
    return -cost / (2.0 * sigma ** 2)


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
    """Chamfer contact likelihood (Eq. 8) between simulated and F/T-localised contact points."""

    class Config(ContactTermConfig, ProbeLikelihoodConfig):
        kind: Literal["contact"] = "contact"
        mode: ContactMode = Field(
            "patch", description="centroid: Eq. 8 on the predicted centres of pressure; patch: "
            "distance of the observed contact to the predicted contact region (robust to the "
            "world's unmodelled pressure distribution, see the module docstring)")

    def __init__(self, cfg: Config, task, model=None):
        self.cfg = cfg
        self.task = task
        self.model = model if model is not None else build("contact_model", cfg.contact_model,
                                                           task)
        self.evidence = EvidenceCache(task, cfg.evidence)

    def _ll(self, pred: ContactPrediction, Q, Qm, oc) -> np.ndarray:
        """(Kq, N) Eq. 8 of the prediction against Kq evidence point sets (``mode``)."""
        cfg = self.cfg
        # point 0 of each hypothesis is its predicted centre of pressure
        cop, cop_mask = pred.points_W[:, :1], pred.mask[:, :1]
        if cfg.mode == "centroid":
            return chamfer_log_likelihood(cop, cop_mask, pred.in_contact, Q, Qm, oc,
                                          cfg.sigma_c, cfg.d_max)
        ll = patch_log_likelihood(pred.points_W, pred.mask, pred.in_contact, Q, Qm, oc,
                                  cfg.sigma_c, cfg.d_max)
        if cfg.sigma_cop is not None:
            ll = ll + chamfer_log_likelihood(cop, cop_mask, pred.in_contact, Q, Qm, oc,
                                             cfg.sigma_cop, cfg.d_max)
        return ll

    def score(self, pred: ContactPrediction, ev: ContactEvidence, poses=None) -> np.ndarray:
        """(N,) log-likelihood of a prediction against one evidence (``poses`` unused; kept
        for plugins whose score depends on them)."""
        Q, Qm, oc = evidence_arrays([ev])
        return np.where(pred.valid, self._ll(pred, Q, Qm, oc)[0], -np.inf)

    def pairwise(self, pred: ContactPrediction, poses=None) -> np.ndarray:
        """(K, K): [i, j] scores hypothesis j against the noise-free evidence of hypothesis i
        (its predicted centre of pressure, :func:`evidence_from_prediction`)."""
        return self.cross(pred, pred)

    def cross(self, pred_obs: ContactPrediction, pred: ContactPrediction) -> np.ndarray:
        """(K, K): [i, j] scores ``pred`` of hypothesis j against the noise-free evidence of
        ``pred_obs`` of hypothesis i (``pairwise`` is ``cross(pred, pred)``)."""
        ll = self._ll(pred, pred_obs.points_W[:, :1], pred_obs.mask[:, :1], pred_obs.in_contact)
        return np.where(pred.valid[None, :], ll, -np.inf)

    def cross_blocks(self, pred_obs: ContactPrediction, pred: ContactPrediction,
                     n_blocks: int) -> np.ndarray:
        """(A, K, K): :meth:`cross` of A = ``n_blocks`` action blocks at once (both predictions
        hold A·K hypotheses, action-major; block m scores ``pred``'s block m against
        ``pred_obs``'s block m)."""
        cfg, A = self.cfg, n_blocks
        K = len(pred) // A

        def blk(x):
            return x.reshape((A, -1) + x.shape[1:])

        Q, Qm, oc = blk(pred_obs.points_W[:, :1]), blk(pred_obs.mask[:, :1]), blk(
            pred_obs.in_contact)
        cop, cop_mask, ic = blk(pred.points_W[:, :1]), blk(pred.mask[:, :1]), blk(pred.in_contact)
        if cfg.mode == "centroid":
            ll = chamfer_log_likelihood_blocks(cop, cop_mask, ic, Q, Qm, oc, cfg.sigma_c,
                                               cfg.d_max)
        else:
            ll = patch_log_likelihood_blocks(blk(pred.points_W), blk(pred.mask), ic, Q, Qm, oc,
                                             cfg.sigma_c, cfg.d_max)
            if cfg.sigma_cop is not None:
                ll = ll + chamfer_log_likelihood_blocks(cop, cop_mask, ic, Q, Qm, oc,
                                                        cfg.sigma_cop, cfg.d_max)
        return np.where(pred.valid.reshape(A, 1, K), ll, -np.inf)

    def log_likelihood(self, poses, obs, action: ProbeAction | None = None) -> np.ndarray:
        poses = as_poses(poses)
        ev = self.evidence.get(obs)
        action = probe_action(obs, action)
        return self.score(self.model.simulate(poses, action), ev, poses)


def probe_action(obs: ContactObservation | ContactEvidence,
                 action: ProbeAction | None) -> ProbeAction:
    """The probe's action a: ``action`` if given, else the observation's own (a
    ContactEvidence does not carry one)."""
    if action is None and isinstance(obs, ContactObservation):
        action = obs.action
    if not isinstance(action, ProbeAction):
        raise ObservationError("contact likelihood action: pass the ProbeAction of the probe "
                               "(a ContactEvidence does not carry it)")
    return action
