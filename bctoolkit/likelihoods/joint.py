"""Joint contact-phase likelihood (Eq. 12):

    L_joint = w_c · L_contact(o^f | x, a) + w_d · L_depth(o^d | x) + w_t · L_traj(τ^cam | x, a)

Each term can be switched off (``use_*``) or reweighted (``w_*``) for ablations. The contact
model is simulated **once** per (hypotheses, action) and feeds both the contact and the
trajectory term. Two mixtures make the contact + trajectory part robust:

- **Probe outlier** (``p_out``, ``c_out``): log((1 - p_out) e^L + p_out e^c_out), as the depth
  likelihood's pixel outliers. A probe the forward model cannot explain (a near-edge slip,
  positioning error) then costs at most ~ -log p_out - c_out instead of the ~150 nats of a
  10 mm stop-height mismatch. ``p_out = 0`` gives Eq. 12 exactly.
- **Slip-in alternative** (``slip_overhang`` d_0 [m], ``slip_width`` s [m]): the rigid contact
  model predicts a stop on the rim whenever the peg footprint overlaps the top face at all,
  but a compliant world lets a peg that overhangs the rim slightly (largest footprint-vertex
  overhang d) slide into the pocket. For hypotheses predicted to stop on the top face or
  chamfer the term is log((1 - p) e^{L_rigid} + p e^{L_slip}), p = σ((d_0 - d)/s), L_slip
  scoring the prediction had the peg entered (the contact model's ``entry_alternative``;
  models without it: off). ``slip_overhang: null`` is the rigid model alone. The defaults
  are a logistic fit of P(slip | d) (see docs/decisions.md, 'Joint likelihood: slip-in
  alternative').

The depth term is the ``depth`` likelihood plugin (built lazily from ``depth``), used when
the contact observation carries a depth image (``ContactObservation.depth``).

:meth:`JointLikelihood.pairwise_log_likelihood` gives the (K, K) matrix of Alg. 1: entry
[i, j] is the log-likelihood of hypothesis j for the noise-free observation simulated from
hypothesis i (its predicted contact points, stop height and trajectory; see
:func:`~bctoolkit.likelihoods.contact_evidence.evidence_from_prediction`). It uses the contact
and trajectory terms only; Alg. 1's depth evidence (line 6, an end-of-probe image per
hypothesis: K renders and K² image comparisons per candidate) is the info_gain policy's
``ig_depth`` term, built on this likelihood's ``depth`` plugin and ``w_depth``.

The contact and trajectory parameters (``sigma_c``, ``d_max``, ``sigma_cop``, ``contact_mode``;
``sigma_t``, ``sigma_R``, ``use_camera``) are those of the ``contact`` and ``trajectory``
likelihoods, with the same defaults (one definition, :class:`ContactTermConfig` and
:class:`TrajectoryTermConfig`).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.config import PluginSection, build
from bctoolkit.core.interfaces import (
    BatchedContactModel,
    BatchedEntryAlternative,
    HasEntryAlternative,
    Likelihood,
)
from bctoolkit.core.observations import ContactEvidence, ContactObservation, ContactPrediction
from bctoolkit.core.pose import as_poses
from bctoolkit.core.registry import register
from bctoolkit.likelihoods.contact import (
    ContactLikelihood,
    ContactMode,
    ContactTermConfig,
    EvidenceCache,
    ProbeLikelihoodConfig,
    probe_action,
)
from bctoolkit.likelihoods.trajectory import TrajectoryLikelihood, TrajectoryTermConfig

__all__ = ["JointLikelihood"]

_CONTACT_MODE = ContactLikelihood.Config.model_fields["mode"]


def _valid_base(pred: ContactPrediction) -> np.ndarray:
    """(N,) 0 where hypothesis j's simulation succeeded, -inf where it failed."""
    return np.where(pred.valid, 0.0, -np.inf)


def _many_distinct(rows: np.ndarray, A: int, K: int) -> bool:
    """True when some block of K rows (rows (A·K, m), col 0 the block) holds more than K // 2
    distinct rows of their random projection (which never counts more than the exact
    number): the cheap early exit of :func:`_distinct_columns`."""
    key = rows @ np.random.default_rng(0).uniform(0.5, 1.5, rows.shape[1])
    _, first = np.unique(key, return_index=True)
    return bool(np.bincount(first // K, minlength=A).max() > K // 2)


def _distinct_columns(pred: ContactPrediction, n_blocks: int):
    """Per action block (A = ``n_blocks`` blocks of K hypotheses, action-major), its distinct
    predictions: ``sel`` (A, n) rows of ``pred`` (padded with the block's first row) and ``col``
    (A, K) the position of each hypothesis' prediction among its block's; (None, None) when
    deduplication would not save much. Rows are grouped by a random projection and verified
    exactly."""
    A, n = n_blocks, len(pred)
    K = n // A
    block = np.repeat(np.arange(A, dtype=float), K)[:, None]
    if _many_distinct(np.concatenate([block, pred.points_W.reshape(n, -1)], axis=1), A, K):
        return None, None  # the full rows are at least as distinct: nothing to save
    parts = [block, pred.points_W.reshape(n, -1),
             pred.mask, pred.in_contact[:, None], pred.valid[:, None]]
    if pred.X_WT_traj is not None:
        parts.append(pred.X_WT_traj.reshape(n, -1))
    rows = np.concatenate([np.asarray(p, float) for p in parts], axis=1)
    key = rows @ np.random.default_rng(0).uniform(0.5, 1.5, rows.shape[1])
    _, first, inv = np.unique(key, return_index=True, return_inverse=True)
    blk = first // K
    counts = np.bincount(blk, minlength=A)
    if counts.max() > K // 2 or not np.array_equal(rows[first][inv], rows, equal_nan=True):
        return None, None
    order = np.argsort(blk, kind="stable")
    rank = np.empty(len(first), int)
    rank[order] = np.arange(len(first)) - np.repeat(np.cumsum(counts) - counts, counts)
    sel = np.repeat((np.arange(A) * K)[:, None], counts.max(), axis=1)
    sel[blk, rank] = first
    return sel, rank[inv].reshape(A, K)


@register("likelihood", "joint")
class JointLikelihood(Likelihood):
    """Eq. 12: weighted contact + depth + trajectory log-likelihood of a probe."""

    class Config(TrajectoryTermConfig, ContactTermConfig, ProbeLikelihoodConfig):
        kind: Literal["joint"] = "joint"
        use_contact: bool = True
        use_depth: bool = True
        use_trajectory: bool = True
        w_contact: float = Field(1.0, ge=0)
        w_depth: float = Field(1.0, ge=0)
        w_trajectory: float = Field(1.0, ge=0)
        contact_mode: ContactMode = Field(_CONTACT_MODE.default,
                                          description="``mode`` of the contact likelihood")
        p_out: float = Field(0.01, ge=0, lt=1, description="probability that a probe is an "
                             "outlier the forward model cannot explain (near-edge slips, "
                             "positioning error)")
        c_out: float = Field(-20.0, description="log-likelihood of the contact + trajectory "
                             "terms under the outlier model")
        slip_overhang: float | None = Field(
            3.5e-4, gt=0, description="d_0 [m] of the slip-in alternative (see the module "
            "docstring); None: off (the rigid model alone, Eq. 12 as written)")
        slip_width: float = Field(8e-5, gt=0,
                                  description="m, logistic width of P(slip | overhang d)")
        depth: PluginSection("likelihood") = Field(
            default_factory=lambda: {"kind": "depth"},
            description="config of the depth likelihood plugin (Eq. 6-7)")

        def contact_config(self) -> ContactLikelihood.Config:
            """The contact likelihood's config with this config's contact parameters."""
            shared = {name: getattr(self, name) for name in ContactTermConfig.model_fields}
            return ContactLikelihood.Config(contact_model=self.contact_model,
                                            evidence=self.evidence, mode=self.contact_mode,
                                            **shared)

        def trajectory_config(self) -> TrajectoryLikelihood.Config:
            """The trajectory likelihood's config with this config's trajectory parameters."""
            shared = {name: getattr(self, name) for name in TrajectoryTermConfig.model_fields}
            return TrajectoryLikelihood.Config(contact_model=self.contact_model,
                                               evidence=self.evidence, **shared)

    def __init__(self, cfg: Config, task):
        self.cfg = cfg
        self.task = task
        self.model = build("contact_model", cfg.contact_model, task)
        self.contact = ContactLikelihood(cfg.contact_config(), task, model=self.model)
        self.trajectory = TrajectoryLikelihood(cfg.trajectory_config(), task, model=self.model)
        self.evidence = EvidenceCache(task, cfg.evidence)
        self._depth = None
        self.last_terms: dict[str, np.ndarray] = {}

    @property
    def depth(self):
        """The depth likelihood plugin, built on first use."""
        if self._depth is None:
            self._depth = build("likelihood", self.cfg.depth, self.task)
        return self._depth

    # ------------------------------------------------------------------ the terms of Eq. 12
    def _weights(self) -> dict[str, float]:
        """w_c, w_t of the contact and trajectory terms that are switched on."""
        cfg = self.cfg
        w = {}
        if cfg.use_contact and cfg.w_contact > 0:
            w["contact"] = cfg.w_contact
        if cfg.use_trajectory and cfg.w_trajectory > 0:
            w["trajectory"] = cfg.w_trajectory
        return w

    def _terms(self, pred: ContactPrediction, ev: ContactEvidence, poses=None) -> dict:
        """L_contact and L_traj (N,) of a prediction against one evidence (switched-on only)."""
        terms = {}
        for name in self._weights():
            if name == "contact":
                terms[name] = self.contact.score(pred, ev, poses)
            else:
                terms[name] = self.trajectory.score(pred, ev)
        return terms

    def _cross_terms(self, pred_obs: ContactPrediction, pred: ContactPrediction) -> dict:
        """L_contact and L_traj (K, K) of ``pred``'s hypotheses j against the noise-free
        observations of ``pred_obs``'s hypotheses i (switched-on only)."""
        terms = {}
        for name in self._weights():
            lik = self.contact if name == "contact" else self.trajectory
            terms[name] = lik.cross(pred_obs, pred)
        return terms

    def _cross_blocks(self, pred_obs: ContactPrediction, pred: ContactPrediction,
                      n_blocks: int) -> dict:
        """:meth:`_cross_terms` of A = ``n_blocks`` action blocks at once: (A, K, K) each. Each
        term's column j depends on hypothesis j's prediction alone, so a block's repeated
        predictions (the slip-in alternatives of one action are all alike) are scored once."""
        sel, col = _distinct_columns(pred, n_blocks)
        if sel is not None:
            pred = pred.take(sel.ravel())
        terms = {}
        for name in self._weights():
            lik = self.contact if name == "contact" else self.trajectory
            t = lik.cross_blocks(pred_obs, pred, n_blocks)
            terms[name] = t if sel is None else np.take_along_axis(t, col[:, None, :], axis=2)
        return terms

    def _weighted_sum(self, base: np.ndarray, terms: dict) -> np.ndarray:
        """base + w_c L_contact + w_t L_traj."""
        ll = base
        weights = self._weights()
        for name, term in terms.items():
            ll = ll + weights[name] * term
        return ll

    def score(self, pred: ContactPrediction, ev: ContactEvidence, poses=None) -> np.ndarray:
        """Contact + trajectory terms of a prediction for hypotheses ``poses`` against one
        evidence, in the probe outlier mixture (N,)."""
        terms = self._terms(pred, ev, poses)
        self.last_terms = terms
        return self._robust(self._weighted_sum(_valid_base(pred), terms))

    # ------------------------------------------------------------------ mixtures
    def _slip(self, poses, action, pred):
        """(log p, log(1-p), alt) of the slip-in alternative, or None when off / not offered."""
        d0 = self.cfg.slip_overhang
        if d0 is None or not isinstance(self.model, HasEntryAlternative):
            return None
        overhang, alt = self.model.entry_alternative(poses, action, pred)
        z = (d0 - overhang) / self.cfg.slip_width  # -inf where no alternative
        with np.errstate(over="ignore", divide="ignore"):
            log_p = -np.logaddexp(0.0, -z)  # log σ(z)
            log_q = -np.logaddexp(0.0, z)  # log(1 - σ(z))
        return log_p, log_q, alt

    def _slip_actions(self, poses, actions: list, pred: ContactPrediction):
        """:meth:`_slip` of every action at once for a prediction of |A|·K hypotheses
        (action-major): (log p, log(1-p)) (|A|·K,) and the alternatives, or None."""
        if self.cfg.slip_overhang is None or not isinstance(self.model, HasEntryAlternative):
            return None
        if isinstance(self.model, BatchedEntryAlternative):
            overhang, alt = self.model.entry_alternative_actions(poses, actions, pred)
        else:
            K = len(poses)
            outs = [self.model.entry_alternative(poses, a, pred.take(np.arange(m * K, m * K + K)))
                    for m, a in enumerate(actions)]
            overhang = np.concatenate([o[0] for o in outs])
            alt = ContactPrediction.concat([o[1] for o in outs])
        z = (self.cfg.slip_overhang - overhang) / self.cfg.slip_width
        with np.errstate(over="ignore", divide="ignore"):
            log_p = -np.logaddexp(0.0, -z)
            log_q = -np.logaddexp(0.0, z)
        return log_p, log_q, alt

    @staticmethod
    def _mix(ll_rigid, ll_slip, log_p, log_q):
        """log((1 - p) e^{ll_rigid} + p e^{ll_slip}) (broadcasting over the last axis:
        hypotheses)."""
        with np.errstate(invalid="ignore"):
            out = np.logaddexp(log_q + ll_rigid, log_p + ll_slip)
        return np.where(np.isneginf(log_p), ll_rigid, out)

    def _robust(self, ll: np.ndarray) -> np.ndarray:
        """Probe-level outlier mixture log((1 - p_out) e^ll + p_out e^c_out); -inf (failed
        simulation) stays -inf."""
        p = self.cfg.p_out
        if p <= 0:
            return ll
        with np.errstate(divide="ignore"):
            mixed = np.logaddexp(np.log1p(-p) + ll, np.log(p) + self.cfg.c_out)
        return np.where(np.isneginf(ll), -np.inf, mixed)

    def _raised(self, pred: ContactPrediction, h) -> ContactPrediction:
        """``pred`` with the part raised by the height offset h [m] (None: as it is)."""
        if h is None:
            return pred
        task = self.task
        return pred.raised(h, task.hole_z + task.approach_height, task.max_displacement)

    def _probe_log_likelihood(self, poses, action, pred: ContactPrediction,
                              ev: ContactEvidence, h=None) -> np.ndarray:
        """w_c L_contact + w_t L_traj (N,) with the slip-in and probe outlier mixtures, the part
        raised by h [m] per hypothesis (None: at its nominal height)."""
        slip = self._slip(poses, action, pred)
        if slip is None:
            return self.score(self._raised(pred, h), ev, poses)
        log_p, log_q, alt = slip
        pred, alt = self._raised(pred, h), self._raised(alt, h)
        ll_rigid = self._weighted_sum(_valid_base(pred), self._terms(pred, ev, poses))
        self.last_terms = {"rigid": ll_rigid, "slip_log_p": log_p}
        ll_slip = self._weighted_sum(_valid_base(alt), self._terms(alt, ev, poses))
        ll = self._mix(ll_rigid, ll_slip, log_p, log_q)
        return self._robust(np.where(pred.valid, ll, -np.inf))

    # ------------------------------------------------------------------ Eq. 12
    def log_likelihood(self, poses, obs, action: ProbeAction | None = None,
                       height=None) -> np.ndarray:
        """(N, 3) poses -> (N,) Eq. 12 for one probe (finite or -inf); ``height`` (N,): the
        part's apparent height offset h [m] in the robot's frame per hypothesis (None: 0)."""
        poses = as_poses(poses)
        action = probe_action(obs, action)
        ev = self.evidence.get(obs)
        pred = self.model.simulate(poses, action)
        if height is not None:
            height = np.asarray(height, dtype=np.float64).reshape(len(poses))
        ll = self._probe_log_likelihood(poses, action, pred, ev, height)
        depth_obs = obs.depth if isinstance(obs, ContactObservation) else None
        if self.cfg.use_depth and self.cfg.w_depth > 0 and depth_obs is not None:
            ld = np.asarray(self.depth.log_likelihood(poses, depth_obs), dtype=np.float64)
            self.last_terms["depth"] = ld
            ll = ll + self.cfg.w_depth * ld
        return np.where(np.isnan(ll), -np.inf, ll)

    def pairwise_log_likelihood(self, poses, action: ProbeAction) -> np.ndarray:
        """(K, K): [i, j] = joint log-likelihood (contact + trajectory terms, with their
        weights) of hypothesis j given the observation simulated from hypothesis i (its
        rigid-model prediction); hypothesis j's slip-in alternative enters as in
        :meth:`log_likelihood`; each hypothesis is simulated once. Rows of hypotheses whose
        simulation failed are -inf."""
        poses = as_poses(poses)
        pred = self.model.simulate(poses, action)
        base = _valid_base(pred)[None, :] * np.ones((len(pred), 1))
        ll = self._weighted_sum(base, self._cross_terms(pred, pred))
        slip = self._slip(poses, action, pred)
        if slip is not None:  # hypothesis j may slip in: õ_i (rigid) scored against alt_j
            log_p, log_q, alt = slip
            ll_slip = self._weighted_sum(base, self._cross_terms(pred, alt))
            ll = self._mix(ll, ll_slip, log_p[None, :], log_q[None, :])
        ll = self._robust(ll)
        ll[~pred.valid, :] = -np.inf
        return ll

    def simulate_actions(self, poses, actions: list) -> ContactPrediction:
        """The contact model's predictions of every hypothesis under every action (|A|·K,
        action-major): one batched call when the model offers it, else one call per action."""
        poses = as_poses(poses)
        if isinstance(self.model, BatchedContactModel):
            return self.model.simulate_actions(poses, actions)
        return ContactPrediction.concat([self.model.simulate(poses, a) for a in actions])

    def pairwise_log_likelihoods(self, poses, actions: list) -> np.ndarray:
        """(|A|, K, K): :meth:`pairwise_log_likelihood` of every candidate action, with the
        simulations of all |A|·K (particle, action) pairs in one batch and the pairwise scores
        of all actions as array operations (the same values as |A| separate calls)."""
        poses = as_poses(poses)
        actions = list(actions)
        A, K = len(actions), len(poses)
        pred = self.simulate_actions(poses, actions)
        base = _valid_base(pred).reshape(A, 1, K) * np.ones((1, K, 1))
        ll = self._weighted_sum(base, self._cross_blocks(pred, pred, A))
        slip = self._slip_actions(poses, actions, pred)
        if slip is not None:  # hypothesis j may slip in: õ_i (rigid) scored against alt_j
            log_p, log_q, alt = slip
            ll_slip = self._weighted_sum(base, self._cross_blocks(pred, alt, A))
            ll = self._mix(ll, ll_slip, log_p.reshape(A, 1, K), log_q.reshape(A, 1, K))
        ll = self._robust(ll)
        ll[~pred.valid.reshape(A, K), :] = -np.inf
        return ll
