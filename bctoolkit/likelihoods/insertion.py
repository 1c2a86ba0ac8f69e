"""Insertion outcome as an observation: log p(success | x, u) and log p(fail | x, u).

An insertion commanded at the planar pose u (the tool frame T at u, peg tip down) enters the
pocket of a hole at hypothesis x when the peg's footprint, expressed in that hypothesis' hole
frame O (X_OT = X_WO⁻¹ X_WT, :func:`peg_overhang`), fits the pocket profile up to what the
compliant arm captures. The rigid criterion is the footprint inside the pocket; a peg that
overhangs the rim slightly still slides in (the contact model's slip-in alternative, the same
largest-overhang statistic d [m]). The success probability is logistic in d:

    P(success | x, u) = ε + (1 - 2ε) σ((d_0 - d(x, u)) / s),    P(fail | x, u) = 1 - P(success),

with d_0 = ``capture`` [m], s = ``capture_width`` [m] and the floor ε = ``eps`` so both stay
finite: a failed insertion at u gives every hypothesis under which u fits the pocket
log p(fail) ≈ log ε, and a hypothesis far from u (or in a yaw mode the peg does not fit)
log p(fail) ≈ 0.

:meth:`InsertionLikelihood.success_probability` is the belief's predicted success of candidate
insertion poses, Σ_i W_i P(success | x_i, u_k), from which a retry pose is chosen.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import shapely
from pydantic import Field
from scipy.special import log_expit

from bctoolkit.core.config import PluginConfig
from bctoolkit.core.errors import ObservationError
from bctoolkit.core.interfaces import Likelihood
from bctoolkit.core.pose import as_poses, relative
from bctoolkit.core.registry import register
from bctoolkit.sim.contact.quasistatic import apply_planar

__all__ = ["InsertionOutcome", "InsertionLikelihood", "peg_outline", "peg_overhang",
           "log_p_outcome"]


@dataclass(frozen=True)
class InsertionOutcome:
    """One insertion as an observation: the commanded planar pose u (3,) [m, m, rad] of the
    tool frame T, whether it succeeded, and the world's reason (``force_limit``, ...)."""

    pose: np.ndarray
    success: bool
    reason: str = ""


def peg_outline(peg_profile, spacing: float) -> np.ndarray:
    """Points (M, 2) [m, T] on the peg profile's outline: its vertices, and edges split so no
    gap exceeds ``spacing`` [m] (a non-convex pocket can meet an edge between vertices)."""
    ring = shapely.segmentize(peg_profile.exterior, max_segment_length=float(spacing))
    return np.asarray(ring.coords, dtype=np.float64)[:-1]


def peg_overhang(outline_T: np.ndarray, pocket, X_OT: np.ndarray) -> np.ndarray:
    """Largest distance d (N,) [m] of the peg outline ``outline_T`` (M, 2), placed at the planar
    poses X_OT (N, 3) of the tool in the hole frame, from the pocket profile (0: inside)."""
    pts = apply_planar(X_OT, outline_T[None]).reshape(-1, 2)
    outside = ~shapely.contains_xy(pocket, pts[:, 0], pts[:, 1])
    dist = np.zeros(len(pts))
    if np.any(outside):
        dist[outside] = shapely.distance(shapely.points(pts[outside]), pocket)
    return dist.reshape(len(X_OT), -1).max(axis=1)


def log_p_outcome(d: np.ndarray, success: bool, capture: float, width: float,
                  eps: float) -> np.ndarray:
    """log P(outcome | d) (N,) of the module's logistic model for overhangs d (N,) [m]: finite
    (between log ε and log(1 - ε)) for every d, +inf (off the block) included."""
    z = (capture - np.asarray(d, dtype=np.float64)) / width
    z = np.clip(np.where(np.isnan(z), -np.inf, z), -1e6, 1e6)
    log_sig = log_expit(z if success else -z)
    return np.logaddexp(np.log(eps), np.log1p(-2.0 * eps) + log_sig)


@register("likelihood", "insertion")
class InsertionLikelihood(Likelihood):
    """log p(insertion outcome | x): the logistic capture model of the module docstring."""

    class Config(PluginConfig):
        kind: Literal["insertion"] = "insertion"
        capture: float = Field(
            8.5e-4, ge=0, description="d_0: rim overhang [m] at which the compliant insertion "
            "enters with probability 1/2 (see docs/decisions.md, 'Insertion: failed "
            "insertion as evidence')")
        capture_width: float = Field(1.4e-4, gt=0, description="s: width [m] of the logistic "
                                     "P(success | overhang)")
        eps: float = Field(1e-3, gt=0, lt=0.5, description="floor ε of P(success) and "
                           "P(fail): a hypothesis never loses more than -log ε nats")
        outline_spacing: float = Field(1e-3, gt=0, description="m between the peg outline "
                                       "points tested against the pocket")

    def __init__(self, cfg: Config, task):
        self.cfg = cfg
        self.task = task
        g = task.geometry
        self.pocket = g.pocket_profile
        shapely.prepare(self.pocket)
        self.outline_T = peg_outline(g.peg_profile, cfg.outline_spacing)
        # screen of success_probability: the peg and pocket share their origin, so a tool
        # offset t (any yaw) leaves an overhang d >= |t| cos(φ) - clearance, φ the angle from t
        # to the nearest edge normal (≤ 60° unless the profile has fewer than three sides)
        self.reach = 2.0 * (float(g.clearance) + cfg.capture + 12.0 * cfg.capture_width)

    def overhang(self, poses: np.ndarray, u: np.ndarray) -> np.ndarray:
        """d (N,) [m] for hole hypotheses ``poses`` (N, 3) and the tool at u (3,) in W."""
        X_OT = relative(as_poses(poses), np.asarray(u, dtype=np.float64).reshape(1, 3))
        return peg_overhang(self.outline_T, self.pocket, X_OT)

    def log_likelihood(self, poses, obs, action=None) -> np.ndarray:
        """(N, 3) hypotheses -> (N,) log p(obs.success | x, obs.pose), finite."""
        if not isinstance(obs, InsertionOutcome):
            raise ObservationError("insertion likelihood obs: expected an InsertionOutcome, got "
                                   f"{type(obs).__name__}")
        u = as_poses(obs.pose, "InsertionOutcome.pose")[0]
        cfg = self.cfg
        d = self.overhang(poses, u)
        return log_p_outcome(d, bool(obs.success), cfg.capture, cfg.capture_width, cfg.eps)

    def success_probability(self, poses, W, candidates) -> np.ndarray:
        """Predicted success (K,) Σ_i W_i P(success | x_i, u_k) of candidate tool poses
        ``candidates`` (K, 3) under the weighted hypotheses (poses (N, 3), W (N,), normalised
        here); pairs farther apart than the capture reach in xy count with P = ε."""
        P, U = as_poses(poses), as_poses(candidates, "candidates")
        W = np.asarray(W, dtype=np.float64)
        W = W / W.sum()
        cfg = self.cfg
        out = np.full(len(U), cfg.eps)  # Σ_i W_i ε for the screened-out pairs
        for k, u in enumerate(U):
            near = np.hypot(P[:, 0] - u[0], P[:, 1] - u[1]) <= self.reach
            if np.any(near):
                d = self.overhang(P[near], u)
                p = np.exp(log_p_outcome(d, True, cfg.capture, cfg.capture_width, cfg.eps))
                out[k] += float(W[near] @ (p - cfg.eps))
        return out
