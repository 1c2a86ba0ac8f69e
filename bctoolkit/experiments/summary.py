"""Scoring an episode against ground truth, shared by the episode runner and the report.

- :func:`seed_streams`: the episode's independent random streams (world, estimator, policy,
  metrics);
- :class:`Scorer`: ADD-S, ADD, position and (symmetry-aware) rotation error of planar pose
  estimates, on model points closed under the part's symmetry group;
- :func:`belief_stats`: a JSON-able summary of a belief (ESS, spreads, entropy);
- :func:`probes_to`: contact probes an episode took until an error fell to a threshold;
- :func:`episode_summary`: the per-episode summary (``summary.json``, :data:`SUMMARY_KEYS`);
- :func:`probe_summary`: the probes used against the cap and the stop test's last figures.
"""

from __future__ import annotations

import numpy as np

from bctoolkit.core.belief import GaussianBelief, ParticleBelief
from bctoolkit.core.modes import mode_stats
from bctoolkit.experiments.store import to_jsonable
from bctoolkit.metrics import (
    add,
    add_s,
    rotation_error,
    symmetric_rotation_error,
    translation_error,
)

__all__ = ["ADD_S_THRESHOLD_M", "MODEL_POINTS", "SUMMARY_KEYS", "seed_streams", "Scorer",
           "belief_stats", "probes_to", "episode_summary", "insertion_attempt_stats",
           "probe_summary"]

ADD_S_THRESHOLD_M = 0.002  # "probes to ADD-S <= 2 mm" (paper Fig. 6)
MODEL_POINTS = 1024  # model points for ADD/ADD-S (closed under the symmetry group)
SUMMARY_KEYS = ("add_s_m", "pos_err_m", "rot_err_rad", "rot_err_sym_rad", "inserted",
                "inserted_first_attempt", "insert_attempts", "num_probes", "probes_to_add_s_2mm",
                "wall_s", "estimator", "policy", "geometry", "seed")


def seed_streams(seed: int) -> dict[str, np.random.Generator]:
    """Independent generators for the world, the estimator, the policy and the metrics."""
    ss = np.random.SeedSequence(int(seed))
    world, estimator, policy, metrics = ss.spawn(4)
    return {"world": np.random.default_rng(world),
            "estimator": np.random.default_rng(estimator),
            "policy": np.random.default_rng(policy),
            "metrics": np.random.default_rng(metrics)}


class Scorer:
    """Pose errors of planar estimates against the ground truth, symmetry-aware where asked."""

    def __init__(self, geometry, hole_z: float, rng: np.random.Generator,
                 n_points: int = MODEL_POINTS):
        self.geometry = geometry
        self.hole_z = float(hole_z)
        self.symmetry = np.asarray(geometry.symmetry, dtype=np.float64).reshape(-1)
        if self.symmetry.size == 0:
            self.symmetry = np.zeros(1)
        # The model M, closed under the object's symmetry group: a pose that differs from the
        # truth by a symmetry maps M exactly onto itself, so its ADD-S is 0 and not the
        # nearest-neighbour spacing of a random sample (mm for a few hundred points).
        n_sym = len(self.symmetry)
        base = np.asarray(geometry.model_points(max(1, n_points // n_sym), rng), dtype=np.float64)
        self.points = self._close(base)
        self.points_coarse = self._close(base[::4])  # a cheaper subset, on request

    def _close(self, points_O: np.ndarray) -> np.ndarray:
        """(M, 3) model points -> (S·M, 3): their images under every symmetry rotation."""
        c, s = np.cos(self.symmetry), np.sin(self.symmetry)
        R = np.zeros((len(self.symmetry), 3, 3))
        R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1.0
        return np.einsum("sij,mj->smi", R, points_O).reshape(-1, 3)

    def errors(self, est, gt, coarse: bool = False) -> dict[str, np.ndarray]:
        """est (K, 3) or (3,), gt (3,) planar poses -> dict of (K,) arrays [m, rad];
        ``coarse`` uses a quarter of the model points (cheaper, with a higher sampling floor)."""
        points = self.points_coarse if coarse else self.points
        est = np.atleast_2d(np.asarray(est, dtype=np.float64))
        gt = np.asarray(gt, dtype=np.float64).reshape(1, 3)

        def arr(v):
            return np.asarray(v, dtype=np.float64).reshape(-1)

        return {
            "add_s_m": arr(add_s(est, gt, points)),
            "add_m": arr(add(est, gt, points)),
            "pos_err_m": arr(translation_error(est, gt)),
            "rot_err_rad": arr(rotation_error(est, gt)),
            "rot_err_sym_rad": arr(symmetric_rotation_error(est, gt, self.symmetry)),
        }

    def one(self, est, gt) -> dict[str, float]:
        """The errors of one estimate (3,) as floats."""
        return {k: float(v[0]) for k, v in self.errors(est, gt).items()}


def belief_stats(belief, symmetry_order: int, true_pose=None) -> dict:
    """JSON-able summary of a belief: type, size, ESS, spreads [m, rad], entropy; with
    ``true_pose`` also its yaw modes (``modes``: :func:`bctoolkit.core.modes.mode_stats`, the
    truth's mode kept / heaviest; a Gaussian has one mode, at its mean)."""
    d: dict = {"type": type(belief).__name__}
    try:
        if isinstance(belief, ParticleBelief):
            d.update(n=len(belief), ess=belief.ess, entropy=belief.entropy(),
                     position_spread_m=belief.position_spread(),
                     yaw_spread_rad=belief.yaw_spread(symmetry_order))
            if true_pose is not None:
                d["modes"] = mode_stats(belief.poses, belief.weights, symmetry_order, true_pose)
        elif isinstance(belief, GaussianBelief) and true_pose is not None:
            d["modes"] = mode_stats(belief.mean()[None], np.ones(1), symmetry_order, true_pose)
        if isinstance(belief, GaussianBelief):
            d.update(entropy=belief.entropy(), position_spread_m=belief.position_spread(),
                     yaw_spread_rad=belief.yaw_spread(),
                     std=np.sqrt(np.clip(np.diag(belief.cov), 0, None)))
    except Exception as e:  # noqa: BLE001 - statistics must not kill an episode
        d["error"] = repr(e)
    return to_jsonable(d)


def mode_flags(step: dict) -> dict | None:
    """The truth's yaw mode in a step's belief (``belief.modes``, see :func:`belief_stats`):
    kept (>= 1 % of the mass), heaviest, its mass, the number of modes; None without modes."""
    md = (step.get("belief") or {}).get("modes")
    if not md or "true_mode_kept" not in md:
        return None
    return {"kept": md["true_mode_kept"], "heaviest": md["true_mode_heaviest"],
            "mass": md["true_mode_mass"], "n_modes": md["n_modes"]}


def probes_to(steps: list[dict], thr: float, key: str = "add_s_m", scale: float = 1.0):
    """Contact probes taken when ``step[key] * scale`` first falls to ``thr`` or below
    (0: already after the vision phase); None if it never does. ``scale = 1e3`` compares in
    mm a key recorded in m."""
    for step in steps:
        if step.get("phase") == "prior":
            continue
        v = step.get(key)
        if v is not None and v * scale <= thr:
            return int(step.get("probe", 0)) if step.get("phase") == "contact" else 0
    return None


def insertion_attempt_stats(insertion: dict | None) -> dict:
    """``inserted_first_attempt``, ``insert_attempts`` and ``insert_recovery`` of an insertion
    record (all None when there was none; a record without ``attempts`` is one attempt)."""
    if insertion is None:
        return {"inserted_first_attempt": None, "insert_attempts": None, "insert_recovery": None}
    attempts = insertion.get("attempts") or [insertion]
    return {"inserted_first_attempt": bool(attempts[0].get("success")),
            "insert_attempts": len(attempts), "insert_recovery": insertion.get("recovery")}


def episode_summary(cfg, steps: list[dict], hole_pose: np.ndarray, estimate: np.ndarray,
                    insertion: dict | None, num_probes: int, stop_reason: str,
                    timings: dict[str, float], wall_s: float) -> dict:
    """The episode's summary (JSON-able): the final step's errors, the vision phase's ADD-S,
    insertion, probes, probes to ADD-S (and ADD) <= 2 mm, the final belief, timings [s]."""
    final = steps[-1]
    vision_last = [s for s in steps if s["phase"] in ("prior", "vision")][-1]
    summary = {
        "name": cfg.name,
        "estimator": cfg.estimator.kind,
        "policy": cfg.policy.kind,
        "geometry": cfg.scenario.geometry.kind,
        "seed": cfg.seed,
        "hole_pose": hole_pose,
        "estimate": estimate,
        "add_s_m": final["add_s_m"],
        "add_m": final["add_m"],
        "pos_err_m": final["pos_err_m"],
        "rot_err_rad": final["rot_err_rad"],
        "rot_err_sym_rad": final["rot_err_sym_rad"],
        "vision_add_s_m": vision_last["add_s_m"],
        "inserted": None if insertion is None else bool(insertion.get("success")),
        **insertion_attempt_stats(insertion),
        "insertion": insertion,
        "num_probes": num_probes,
        "vision_frames": cfg.vision.frames,
        "stop_reason": stop_reason,
        "probes_to_add_s_2mm": probes_to(steps, ADD_S_THRESHOLD_M, "add_s_m"),
        "probes_to_add_2mm": probes_to(steps, ADD_S_THRESHOLD_M, "add_m"),
        "belief": final["belief"],
        "vision_modes": mode_flags(vision_last),
        "final_modes": mode_flags(final),
        "timings": timings,
        "wall_s": wall_s,
    }
    return to_jsonable(summary)


def probe_summary(cfg, probes_used: int, stop_info: dict) -> dict:
    """``probes_used`` (contact probes taken), ``probe_cap`` (``budget.probes``), ``stop_rule``
    and ``stop`` (the stop test's figures when the contact phase ended: mode mass, spreads [m,
    rad] and thresholds; empty for rules without figures)."""
    return to_jsonable({"probes_used": int(probes_used), "probe_cap": int(cfg.budget.probes),
                        "stop_rule": cfg.stop.rule, "stop": dict(stop_info)})
