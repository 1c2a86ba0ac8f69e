"""Mode-discriminating probe candidates and the mode-aware stop.

Candidates (``policy.candidates.source: modes``), one function per step:

1. :func:`belief_modes`: the belief's symmetry-distinct yaw modes (``core.modes.yaw_modes``
   on the merged particles), the ones holding at least ``mode_min_mass``;
2. :func:`mode_representatives`: per mode its heaviest ``per_mode`` particles;
3. :func:`rim_directions` and :func:`mode_probe_pool`: per mode, the peg placed at the mode's
   heaviest pose x_m (with the ``mode_yaw_offsets``) and shifted from it by δ along the outward
   normal of each rim feature of the pocket (flats, corners, teeth, key: edge normals and
   vertex bisectors), so that it overhangs the rim there;
4. :func:`mode_separation`: for each placement, the contact model's predicted outcomes under
   the representatives scored against each other (the likelihood's pairwise matrix, Alg. 1's
   õ_i): D(a) = Σ_{i,j in different modes} w_i w_j (L(õ_i | x_i, a) - L(õ_i | x_j, a)) / Σ w_i w_j
   [nats], the expected log-likelihood ratio between modes;
5. :func:`mode_candidates`: the ``mode_candidates`` placements with the largest D(a) > 0 (not
   already in the grid) plus the
   local grid (``base.candidate_actions``; while two or more modes are kept without its
   corners beyond ``mode_grid_radius``, so that Alg. 1 scores about as many actions as over
   the whole grid); IG (Alg. 1) then chooses among
   them. A belief with one mode gets the local grid alone.

Stop (``stop.rule: mode``, :func:`mode_stop_test`): the heaviest mode holds at least
``stop.mode_mass`` of the belief and its position and yaw spreads are below the clearance
(yaw: the angle that moves the peg's farthest rim point by the clearance).
"""

from __future__ import annotations

import numpy as np

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.belief import ParticleBelief
from bctoolkit.core.errors import ConfigError
from bctoolkit.core.interfaces import BatchedPairwiseLikelihood
from bctoolkit.core.modes import ModeSet, yaw_modes
from bctoolkit.core.pose import compose, relative
from bctoolkit.geometry.planar import edge_normals, ring
from bctoolkit.policies.base import (
    CandidateConfig,
    candidate_actions,
    merged_particles,
    symmetry_order,
)

__all__ = ["belief_modes", "mode_representatives", "rim_directions", "mode_probe_pool",
           "mode_separation", "mode_candidates", "peg_radius", "mode_stop_test",
           "STOP_SAMPLES"]

#: draws representing a non-particle (Gaussian) belief in the stop test (fixed seed 0)
STOP_SAMPLES = 512


def belief_modes(belief, order: int, min_mass: float = 0.0,
                 max_modes: int | None = None) -> tuple[np.ndarray, np.ndarray, ModeSet, list]:
    """(merged particles C (M, 3), their weights Wc (M,), the ModeSet, indices of the modes
    holding at least ``min_mass``, heaviest first, at most ``max_modes``)."""
    C, Wc = merged_particles(belief)
    ms = yaw_modes(C, Wc, order)
    keep = [i for i, m in enumerate(ms.modes) if m.mass >= min_mass]
    return C, Wc, ms, keep[:max_modes] if max_modes else keep


def mode_representatives(C: np.ndarray, Wc: np.ndarray, ms: ModeSet, keep: list,
                         per_mode: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The heaviest ``per_mode`` particles of each kept mode: poses (R, 3), their mode
    (R,), weights within the belief (R,). C is heaviest first (``merged_particles``)."""
    idx, lab = [], []
    for m in keep:
        members = np.flatnonzero(ms.labels == m)[:per_mode]
        idx.extend(members.tolist())
        lab.extend([m] * len(members))
    idx = np.asarray(idx, dtype=int)
    return C[idx], np.asarray(lab, dtype=int), Wc[idx]


def rim_directions(geometry, bin_deg: float = 15.0) -> np.ndarray:
    """Unit outward directions (U, 2) in O of the pocket rim's features: every edge normal
    (flats, teeth and key sides) and vertex bisector (corners, teeth corners), one per
    ``bin_deg`` bin of direction (the first met along the ring)."""
    v = ring(geometry.pocket_profile)
    n = edge_normals(v)
    bis = n + np.roll(n, 1, axis=0)
    bis /= np.maximum(np.linalg.norm(bis, axis=1, keepdims=True), 1e-12)
    u = np.concatenate([n, bis])
    ang = np.arctan2(u[:, 1], u[:, 0])
    b = np.floor((ang + np.pi) / np.deg2rad(bin_deg)).astype(int)
    _, first = np.unique(b, return_index=True)
    return u[np.sort(first)]


def mode_probe_pool(task, x_modes: np.ndarray, cfg: CandidateConfig) -> np.ndarray:
    """Peg target poses (P, 3) in W: per mode pose x_m, x_m ∘ (0, 0, Δθ) for Δθ in {0} ∪
    ``mode_yaw_offsets`` and x_m ∘ (δ u, 0) for δ in ``mode_shifts`` and u in
    :func:`rim_directions`."""
    u = rim_directions(task.geometry)
    offs = [np.array([0.0, 0.0, dt]) for dt in sorted({0.0, *cfg.mode_yaw_offsets})]
    offs += [np.array([d * ux, d * uy, 0.0]) for d in cfg.mode_shifts for ux, uy in u]
    offs = np.asarray(offs)
    return np.concatenate([compose(np.broadcast_to(x, offs.shape), offs) for x in x_modes])


def mode_separation(likelihood, reps: np.ndarray, labels: np.ndarray, w: np.ndarray,
                    actions: list[ProbeAction], cap: float = 50.0) -> np.ndarray:
    """D(a) (|A|,) [nats]: the weighted mean over representative pairs (i, j) of different
    modes of L(õ_i | x_i, a) - L(õ_i | x_j, a), each difference capped at ``cap`` (a failed
    simulation, -inf, counts as ``cap``; see the module docstring)."""
    if not isinstance(likelihood, BatchedPairwiseLikelihood):
        raise ConfigError("policy.candidates.source 'modes' needs a likelihood with "
                          "pairwise_log_likelihoods (the joint likelihood); set "
                          "policy.candidates.source: local for this one")
    P = np.asarray(likelihood.pairwise_log_likelihoods(reps, list(actions)), np.float64)
    self_ll = np.diagonal(P, axis1=1, axis2=2)[:, :, None]  # L(õ_i | x_i, a)
    with np.errstate(invalid="ignore"):
        diff = self_ll - P
    diff = np.where(np.isnan(diff), 0.0, np.minimum(diff, cap))
    pair = (labels[:, None] != labels[None, :]) * (w[:, None] * w[None, :])
    return np.einsum("aij,ij->a", diff, pair) / max(float(pair.sum()), 1e-300)


def mode_candidates(belief, task, likelihood, cfg: CandidateConfig) -> list[ProbeAction]:
    """A_dip built from the belief's modes: the ``mode_candidates`` placements of
    :func:`mode_probe_pool` that separate the modes most (:func:`mode_separation`), then the
    local grid. With fewer than two kept modes (or a non-particle belief): the local grid."""
    if not isinstance(belief, ParticleBelief) or cfg.mode_candidates == 0:
        return candidate_actions(belief, task, cfg)
    C, Wc, ms, keep = belief_modes(belief, symmetry_order(task), cfg.mode_min_mass,
                                   cfg.max_modes)
    if len(keep) < 2:
        return candidate_actions(belief, task, cfg)
    local = candidate_actions(belief, task, cfg, radius=cfg.mode_grid_radius)
    reps, labels, w = mode_representatives(C, Wc, ms, keep, cfg.per_mode)
    x_modes = np.stack([reps[labels == m][0] for m in keep])  # the heaviest of each mode
    targets = mode_probe_pool(task, x_modes, cfg)
    ref = np.asarray(task.reference, dtype=np.float64)
    pool = [ProbeAction.from_array(a)
            for a in relative(np.broadcast_to(ref, targets.shape), targets)]
    D = mode_separation(likelihood, reps, labels, w, pool)
    grid = np.array([a.as_array() for a in local])
    new = [i for i in np.argsort(-D, kind="stable")
           if D[i] > 0 and not np.any(np.all(np.abs(grid - pool[i].as_array()) < 1e-9, axis=1))]
    return [pool[i] for i in new[:cfg.mode_candidates]] + local


def peg_radius(geometry) -> float:
    """Distance [m] of the peg profile's farthest vertex from the peg axis."""
    return float(np.max(np.linalg.norm(ring(geometry.peg_profile), axis=1)))


def _weighted_particles(belief) -> tuple[np.ndarray, np.ndarray]:
    """(poses, normalised weights) of a particle belief; fixed-seed draws of another one."""
    if isinstance(belief, ParticleBelief):
        return belief.poses, belief.weights
    P = np.asarray(belief.sample(STOP_SAMPLES, np.random.default_rng(0)), dtype=np.float64)
    return P, np.full(len(P), 1.0 / len(P))


def mode_stop_test(belief, task, cfg) -> tuple[bool, dict]:
    """The mode-aware stop (``cfg`` a ``StopRuleConfig``): the heaviest yaw mode (modulo the
    part's symmetry) holds ≥ ``mode_mass`` and its position [m] and yaw [rad] spreads are
    below the thresholds (null: the clearance, and clearance / peg radius)."""
    clearance = float(task.geometry.clearance)
    p_thr = cfg.position_spread if cfg.position_spread is not None else clearance
    y_thr = (cfg.yaw_spread if cfg.yaw_spread is not None
             else clearance / peg_radius(task.geometry))
    P, W = _weighted_particles(belief)
    ms = yaw_modes(P, W, symmetry_order(task))
    top = ms.modes[0]
    stop = bool(top.mass >= cfg.mode_mass and top.position_spread < p_thr
                and top.yaw_spread < y_thr)
    return stop, {"mode_mass": top.mass, "mode_position_spread": top.position_spread,
                  "mode_yaw_spread": top.yaw_spread, "n_modes": len(ms.modes),
                  "position_threshold": p_thr, "yaw_threshold": y_thr}
