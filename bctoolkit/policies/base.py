"""Shared pieces of the probing policies: the candidate action set A_dip, the concentration
stopping criterion, and a base class whose config carries both.

ProbeAction semantics (docs/architecture.md): the peg goes to X_WR ∘ a with X_WR =
``task.reference``; "probe the hypothesis x" means a = relative(X_WR, x), i.e. the peg placed
at the hole pose hypothesis x (same planar position and yaw).
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.belief import ParticleBelief
from bctoolkit.core.config import PluginConfig, StrictModel
from bctoolkit.core.errors import ConfigError
from bctoolkit.core.interfaces import Policy
from bctoolkit.core.modes import symmetry_order
from bctoolkit.core.pose import compose, relative
from bctoolkit.estimators.proposal import compress_particles

__all__ = ["CandidateConfig", "StopConfig", "PolicyConfig", "ProbePolicy", "hypothesis_action",
           "point_of", "merged_particles", "particles_of", "candidate_actions", "symmetry_order",
           "is_concentrated"]


_Finite = Annotated[float, Field(allow_inf_nan=False)]


class CandidateConfig(StrictModel):
    """A_dip: a grid of offsets (Δx, Δy in the centre's frame, Δθ) around a belief centre,
    plus optionally the probe-the-hypothesis actions of the top particles; with ``source:
    modes`` also the placements that separate the belief's yaw modes most (``policies.modes``,
    built by the info_gain policy)."""

    center: Literal["map", "mean", "reference"] = Field(
        "map", description="grid centre: MAP or mean particle, or X_WR")
    dxy: list[_Finite] = Field(
        default_factory=lambda: [-0.004, -0.002, 0.0, 0.002, 0.004],
        description="offsets along the centre's x and y axes, m (grid = dxy × dxy)")
    dtheta: list[_Finite] = Field(default_factory=lambda: [0.0], description="yaw offsets, rad")
    top_particles: int = Field(
        0, ge=0, description="also add a = relative(X_WR, x_i) for the top-k particles")
    source: Literal["local", "modes"] = Field(
        "local", description="local: the grid alone; modes: the grid plus the mode-"
        "discriminating placements (info_gain policy only)")
    mode_candidates: int = Field(
        3, ge=0, description="modes: how many of the most mode-separating placements to add")
    mode_min_mass: float = Field(
        0.005, ge=0, lt=1, description="modes: modes lighter than this get no placements")
    max_modes: int = Field(4, ge=2, description="modes: at most this many modes, heaviest first")
    per_mode: int = Field(
        2, ge=1, description="modes: representatives per mode (its heaviest particles) on "
        "which the modes' predicted outcomes are compared")
    mode_shifts: list[Annotated[float, Field(gt=0, allow_inf_nan=False)]] = Field(
        default_factory=lambda: [0.0015, 0.003],
        description="modes: shifts δ of the peg from a mode's pose along each rim feature's "
        "outward normal, m")
    mode_grid_radius: float | None = Field(
        0.0045, gt=0, description="modes: while the belief keeps two or more modes, the local "
        "grid's offsets farther than this from its centre are dropped (the grid's corners), so "
        "that Alg. 1 scores about as many actions as over the grid alone, m; null: keep all")
    mode_yaw_offsets: list[_Finite] = Field(
        default_factory=lambda: [-0.1, 0.1],
        description="modes: yaw offsets Δθ of the peg at a mode's pose, rad")


class StopConfig(StrictModel):
    """Stop probing when the belief is concentrated (besides the probe budget)."""

    enabled: bool = True
    position_spread: float | None = Field(
        None, gt=0, description="weighted RMS position spread threshold, m; "
        "null: the geometry's clearance")
    yaw_spread: float = Field(
        0.03, gt=0, description="circular yaw spread threshold modulo the symmetry, rad")


class PolicyConfig(PluginConfig):
    candidates: CandidateConfig = Field(default_factory=CandidateConfig)
    stop: StopConfig = Field(default_factory=StopConfig)


def merged_particles(belief: ParticleBelief) -> tuple[np.ndarray, np.ndarray]:
    """Unique particles (C, 3) and their summed normalised weights (C,), heaviest first.

    After resampling every particle has the same weight and a state's mass is its number of
    copies, so the highest-*weight* particle is just a random draw and ``top_k`` the first k
    slots (possibly k copies of one state). Merging duplicates gives the belief's actual top
    states."""
    C, Wc = compress_particles(belief.poses, belief.weights)
    order = np.argsort(-Wc, kind="stable")
    return C[order], Wc[order]


def point_of(belief, which: str = "map") -> np.ndarray:
    """The MAP state (``which="map"``; for a particle belief the unique particle with the most
    mass, duplicates merged) or the mean; a Gaussian belief's MAP is its mean."""
    if which != "map":
        return np.asarray(belief.mean(), dtype=np.float64)
    if isinstance(belief, ParticleBelief):
        return merged_particles(belief)[0][0].copy()
    return np.asarray(belief.map(), dtype=np.float64)


def particles_of(belief, k: int, rng) -> ParticleBelief:
    """The top-k unique particles (duplicates merged, renormalised) of a particle belief, or k
    draws of another belief."""
    if isinstance(belief, ParticleBelief):
        C, Wc = merged_particles(belief)
        C, Wc = C[:int(k)], Wc[:int(k)]
        return ParticleBelief(C, np.log(Wc))
    return ParticleBelief.uniform(belief.sample(k, rng))


def hypothesis_action(task, pose) -> ProbeAction:
    """The action that places the peg at hole-pose hypothesis ``pose`` (3,)."""
    return ProbeAction.from_array(relative(np.asarray(task.reference, dtype=np.float64),
                                           np.asarray(pose, dtype=np.float64)))


def candidate_actions(belief, task, cfg: CandidateConfig | None = None,
                      radius: float | None = None) -> list[ProbeAction]:
    """A_dip around the belief: X_WR⁻¹ ∘ c ∘ (Δx, Δy, Δθ) for every grid offset, c the centre
    (with ``radius`` [m], only the offsets with √(Δx² + Δy²) ≤ radius)."""
    cfg = cfg or CandidateConfig()
    ref = np.asarray(task.reference, dtype=np.float64)
    c = {"map": point_of(belief, "map"), "mean": point_of(belief, "mean")}.get(cfg.center, ref)
    dx, dy, dt = np.meshgrid(cfg.dxy, cfg.dxy, cfg.dtheta, indexing="ij")
    offs = np.stack([dx.ravel(), dy.ravel(), dt.ravel()], axis=1)
    if radius is not None:
        offs = offs[np.hypot(offs[:, 0], offs[:, 1]) <= radius]
    targets = compose(np.broadcast_to(c, offs.shape), offs)
    if cfg.top_particles and isinstance(belief, ParticleBelief):
        targets = np.concatenate([targets, particles_of(belief, cfg.top_particles, None).poses])
    acts = relative(np.broadcast_to(ref, targets.shape), targets)
    if len(acts) == 0:
        raise ConfigError("policy.candidates: the candidate set is empty; "
                          "give dxy and dtheta at least one value")
    return [ProbeAction.from_array(a) for a in acts]


def is_concentrated(belief, task, cfg: StopConfig | None = None) -> tuple[bool, dict]:
    """Concentration test: position spread and symmetry-aware yaw spread below thresholds."""
    cfg = cfg or StopConfig()
    n = symmetry_order(task)
    ps, ys = float(belief.position_spread()), float(belief.yaw_spread(n))
    p_thr = cfg.position_spread
    if p_thr is None:
        p_thr = float(task.geometry.clearance)
    stop = bool(cfg.enabled and ps < p_thr and ys < cfg.yaw_spread)
    return stop, {"position_spread": ps, "yaw_spread": ys, "symmetry_order": n,
                  "position_threshold": p_thr, "yaw_threshold": cfg.yaw_spread}


class ProbePolicy(Policy):
    """Base: holds the task, builds A_dip (``candidates``) and the stop test (``should_stop``)."""

    Config = PolicyConfig

    def __init__(self, cfg, task):
        self.cfg = cfg
        self.task = task
        self.estimator = None

    def bind(self, estimator) -> None:
        self.estimator = estimator

    def candidates(self, belief) -> list[ProbeAction]:
        if self.cfg.candidates.source != "local":
            raise ConfigError(f"policy.candidates.source: {self.cfg.candidates.source!r} is "
                              f"built by the info_gain policy; the {self.cfg.kind!r} policy "
                              f"takes source: local")
        return candidate_actions(belief, self.task, self.cfg.candidates)

    def should_stop(self, belief) -> bool:
        return is_concentrated(belief, self.task, self.cfg.stop)[0]
