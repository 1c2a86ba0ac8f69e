"""Joint contact-phase likelihood (Eq. 9):

    L_joint = w_c · L_contact(o^f | x, a) + w_d · L_depth(o^d | x) + w_t · L_traj(τ^cam | x, a)

Each term can be switched off (``use_*``) or reweighted (``w_*``) for ablations. The contact +
trajectory part is wrapped in a probe-level outlier mixture, log((1 - p_out) e^L + p_out e^c_out)
(as the depth likelihood's pixel outliers): a probe the forward model cannot explain (the world's
peg slipping into the pocket past a 0.1 mm corner overlap, positioning error) then costs at most
~ -log p_out - c_out instead of the ~150 nats of a 10 mm stop-height mismatch. ``p_out = 0``
gives Eq. 9 exactly.
**Slip-in alternative** (``slip_overhang`` d_0, ``slip_width`` s): the rigid contact model
predicts a stop on the rim whenever the peg footprint overlaps the top face at all, but the
compliant world lets a peg that overhangs the rim slightly slide into the pocket. Measured on the
tuning set (configs/tuning_contact.yaml, pose seed 7, seed 100: 115 probes of BC-IG
episodes), 14 of the 17 probes that went in (max displacement) were predicted as rim stops at
the true pose (largest footprint-vertex overhang d = 0.05-0.47 mm), so the truth got the
outlier floor and hypotheses shifted off it were preferred; stops on the rim occurred from
d = 0.20 mm. A logistic fit of P(slip | d) to those probes gave d_0 = 0.34 mm, s = 0.08 mm. For
hypotheses predicted to stop on the top face or chamfer, the contact + trajectory term is
log((1 - p) e^{L_rigid} + p e^{L_slip}), p = σ((d_0 - d)/s), L_slip scoring the prediction
had the peg entered (``entry_alternative`` of the contact model; models without it: off).
``slip_overhang: null`` is the rigid model alone. Episode effect (same tuning sweep, 16 paired
BC-IG episodes, contact_target full, mean estimate): mean final ADD-S over the geometries
1.00 mm without, 0.76 mm with (after vision 2.51 mm); after the fit the truth got the floor on
2 of the 115 recorded probes instead of 16. The contact
model is simulated **once** per (hypotheses, action) and feeds both the contact and the
trajectory term. The depth term is the ``depth`` likelihood plugin (built lazily from
``depth``), used when the contact observation carries a depth image (``obs.depth``).

:meth:`JointLikelihood.pairwise_log_likelihood` gives the (K, K) matrix of Alg. 1: entry
[i, j] is the log-likelihood of hypothesis j for the noise-free observation simulated from
hypothesis i (its predicted contact points, stop height and trajectory; see
:func:`~bctoolkit.likelihoods.contact_evidence.evidence_from_prediction`). It uses the contact
and trajectory terms only: a synthetic depth image per hypothesis would cost K renders and K²
image comparisons per candidate action, and the depth of an end-of-probe image mostly repeats
the vision phase.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.config import Plugin, PluginConfig, build
from bctoolkit.core.interfaces import Likelihood
from bctoolkit.core.observations import ContactEvidence, ContactPrediction
from bctoolkit.core.pose import as_poses
from bctoolkit.core.registry import register
from bctoolkit.likelihoods.contact import ContactLikelihood, EvidenceCache, _action
from bctoolkit.likelihoods.contact_evidence import EvidenceConfig
from bctoolkit.likelihoods.trajectory import TrajectoryLikelihood

__all__ = ["JointLikelihood"]


@register("likelihood", "joint")
class JointLikelihood(Likelihood):
    """Eq. 9: weighted contact + depth + trajectory log-likelihood of a probe."""

    class Config(PluginConfig):
        kind: Literal["joint"] = "joint"
        contact_model: Plugin("contact_model") = Field(default_factory=lambda: {"kind": "quasistatic"})
        evidence: EvidenceConfig = Field(default_factory=EvidenceConfig)
        use_contact: bool = True
        use_depth: bool = True
        use_trajectory: bool = True
        w_contact: float = Field(1.0, ge=0)
        w_depth: float = Field(1.0, ge=0)
        w_trajectory: float = Field(1.0, ge=0)
        sigma_c: float = Field(2e-3, gt=0, description="σ_c [m] of Eq. 5")
        contact_mode: Literal["patch", "centroid"] = Field("patch", description="see the contact likelihood")
        sigma_cop: float | None = Field(0.005, gt=0, description="patch mode: σ [m] of the centre-of-pressure term")
        d_max: float = Field(0.01, gt=0, description="m, truncation / empty-set cost of Eq. 5")
        sigma_t: float = Field(1e-3, gt=0, description="σ_t [m] of Eq. 10")
        sigma_R: float = Field(0.02, gt=0, description="σ_R [rad] of Eq. 10")
        use_camera: bool = Field(True, description="trajectory on camera poses when observed")
        p_out: float = Field(0.01, ge=0, lt=1, description="probability that a probe is an outlier "
                             "the forward model cannot explain (near-edge slips, positioning error)")
        c_out: float = Field(-20.0, description="log-likelihood of the contact + trajectory terms "
                             "under the outlier model")
        slip_overhang: float | None = Field(
            3.5e-4, gt=0, description="d_0 [m] of the slip-in alternative (see the module docstring); "
            "None: off (the rigid model alone, Eq. 9 as written)")
        slip_width: float = Field(8e-5, gt=0, description="m, logistic width of P(slip | overhang d)")
        depth: dict = Field(default_factory=lambda: {"kind": "depth"},
                            description="config of the depth likelihood plugin (Eq. 3-4)")

    def __init__(self, cfg: Config, task):
        self.cfg = cfg
        self.task = task
        self.model = build("contact_model", cfg.contact_model, task)
        self.contact = ContactLikelihood(
            ContactLikelihood.Config(contact_model=cfg.contact_model, evidence=cfg.evidence,
                                     sigma_c=cfg.sigma_c, d_max=cfg.d_max, mode=cfg.contact_mode,
                                     sigma_cop=cfg.sigma_cop),
            task, model=self.model)
        self.trajectory = TrajectoryLikelihood(
            TrajectoryLikelihood.Config(contact_model=cfg.contact_model, evidence=cfg.evidence,
                                        sigma_t=cfg.sigma_t, sigma_R=cfg.sigma_R,
                                        use_camera=cfg.use_camera), task, model=self.model)
        self.evidence = EvidenceCache(task, cfg.evidence)
        self._depth = None
        self.last_terms: dict[str, np.ndarray] = {}

    @property
    def depth(self):
        """The depth likelihood plugin, built on first use."""
        if self._depth is None:
            self._depth = build("likelihood", self.cfg.depth, self.task)
        return self._depth

    def score(self, pred: ContactPrediction, ev: ContactEvidence, poses=None) -> np.ndarray:
        """Contact + trajectory terms of a prediction for hypotheses ``poses`` against one
        evidence (N,)."""
        cfg = self.cfg
        ll = np.where(pred.valid, 0.0, -np.inf)
        terms = {}
        if cfg.use_contact and cfg.w_contact > 0:
            terms["contact"] = self.contact.score(pred, ev, poses)
            ll = ll + cfg.w_contact * terms["contact"]
        if cfg.use_trajectory and cfg.w_trajectory > 0:
            terms["trajectory"] = self.trajectory.score(pred, ev)
            ll = ll + cfg.w_trajectory * terms["trajectory"]
        self.last_terms = terms
        return self._robust(ll)

    def _terms(self, pred: ContactPrediction, ev: ContactEvidence, poses=None) -> np.ndarray:
        """Weighted contact + trajectory terms (N,) before the outlier mixture."""
        cfg = self.cfg
        ll = np.where(pred.valid, 0.0, -np.inf)
        if cfg.use_contact and cfg.w_contact > 0:
            ll = ll + cfg.w_contact * self.contact.score(pred, ev, poses)
        if cfg.use_trajectory and cfg.w_trajectory > 0:
            ll = ll + cfg.w_trajectory * self.trajectory.score(pred, ev)
        return ll

    def _slip(self, poses, action, pred):
        """(log p, log(1-p), alt) of the slip-in alternative, or None when off / not offered."""
        d0 = self.cfg.slip_overhang
        alt_fn = getattr(self.model, "entry_alternative", None)
        if d0 is None or alt_fn is None:
            return None
        d, alt = alt_fn(poses, action, pred)
        z = (d0 - d) / self.cfg.slip_width  # -inf where no alternative
        with np.errstate(over="ignore", divide="ignore"):
            lp = -np.logaddexp(0.0, -z)  # log σ(z)
            lq = -np.logaddexp(0.0, z)  # log(1 - σ(z))
        return lp, lq, alt

    @staticmethod
    def _mix(ll_rigid, ll_slip, lp, lq):
        """log((1 - p) e^{ll_rigid} + p e^{ll_slip}) (broadcasting over the last axis: hypotheses)."""
        with np.errstate(invalid="ignore"):
            out = np.logaddexp(lq + ll_rigid, lp + ll_slip)
        return np.where(np.isneginf(lp), ll_rigid, out)

    def _robust(self, ll: np.ndarray) -> np.ndarray:
        """Probe-level outlier mixture log((1 - p_out) e^ll + p_out e^c_out); -inf (failed
        simulation) stays -inf."""
        p = self.cfg.p_out
        if p <= 0:
            return ll
        with np.errstate(divide="ignore"):
            mixed = np.logaddexp(np.log1p(-p) + ll, np.log(p) + self.cfg.c_out)
        return np.where(np.isneginf(ll), -np.inf, mixed)

    def log_likelihood(self, poses, obs, action: ProbeAction | None = None) -> np.ndarray:
        poses = as_poses(poses)
        action = _action(obs, action)
        ev = self.evidence.get(obs)
        pred = self.model.simulate(poses, action)
        slip = self._slip(poses, action, pred)
        if slip is None:
            ll = self.score(pred, ev, poses)
        else:
            lp, lq, alt = slip
            rigid = self._terms(pred, ev, poses)
            self.last_terms = {"rigid": rigid, "slip_log_p": lp}
            ll = self._mix(rigid, self._terms(alt, ev, poses), lp, lq)
            ll = self._robust(np.where(pred.valid, ll, -np.inf))
        depth_obs = getattr(obs, "depth", None)
        if self.cfg.use_depth and self.cfg.w_depth > 0 and depth_obs is not None:
            ld = np.asarray(self.depth.log_likelihood(poses, depth_obs), dtype=np.float64)
            self.last_terms["depth"] = ld
            ll = ll + self.cfg.w_depth * ld
        return np.where(np.isnan(ll), -np.inf, ll)

    def pairwise_log_likelihood(self, poses, action: ProbeAction) -> np.ndarray:
        """(K, K): [i, j] = joint log-likelihood (contact + trajectory terms, with their weights)
        of hypothesis j given the observation simulated from hypothesis i (its rigid-model
        prediction); hypothesis j's slip-in alternative enters as in :meth:`log_likelihood`;
        each hypothesis is simulated once. Rows of hypotheses whose simulation failed are -inf."""
        poses = as_poses(poses)
        pred = self.model.simulate(poses, action)
        cfg = self.cfg
        K = len(pred)
        ll = np.where(pred.valid[None, :], 0.0, -np.inf) * np.ones((K, 1))
        if cfg.use_contact and cfg.w_contact > 0:
            ll = ll + cfg.w_contact * self.contact.pairwise(pred, poses)
        if cfg.use_trajectory and cfg.w_trajectory > 0:
            ll = ll + cfg.w_trajectory * self.trajectory.pairwise(pred)
        slip = self._slip(poses, action, pred)
        if slip is not None:  # hypothesis j may slip in: observations õ_i (rigid) scored against alt_j
            lp, lq, alt = slip
            la = np.where(pred.valid[None, :], 0.0, -np.inf) * np.ones((K, 1))
            if cfg.use_contact and cfg.w_contact > 0:
                la = la + cfg.w_contact * self.contact.cross(pred, alt)
            if cfg.use_trajectory and cfg.w_trajectory > 0:
                la = la + cfg.w_trajectory * self.trajectory.cross(pred, alt)
            ll = self._mix(ll, la, lp[None, :], lq[None, :])
        ll = self._robust(ll)
        ll[~pred.valid, :] = -np.inf
        return ll
