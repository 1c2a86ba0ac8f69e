"""The episode's insertion step: the first attempt at the estimate, and the recovery after a
failed one (``insert.recovery``), up to ``insert.max_attempts`` world insertions in all.

- ``belief``: the failure is an observation; the estimator weighs its belief by
  log p(fail | x, u) (:class:`~bctoolkit.core.interfaces.HasInsertionUpdate`) and the next
  attempt goes where the updated belief predicts the highest success. Estimators without the
  update (the parametric baselines) use ``spiral``; the episode records which ran.
- ``spiral``: the search a real cell runs after a jam: attempts on an Archimedean spiral
  r = b φ / 2π around the first pose (same yaw), successive points an arc length b apart
  (:func:`spiral_offsets`, b = ``insert.spiral_pitch``, default the geometry's clearance).
- ``none``: the first attempt only.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from bctoolkit.core.config import InsertionConfig
from bctoolkit.core.errors import ConfigError
from bctoolkit.core.interfaces import HasInsertionUpdate
from bctoolkit.metrics.insertion import InsertionResult

__all__ = ["spiral_offsets", "spiral_arc_length", "effective_recovery", "insert_with_recovery"]


def spiral_arc_length(phi, pitch: float) -> np.ndarray:
    """Arc length [m] of the Archimedean spiral r = b φ / 2π (b = ``pitch`` [m]) from 0 to φ."""
    phi = np.asarray(phi, dtype=np.float64)
    return pitch / (4.0 * np.pi) * (phi * np.sqrt(1.0 + phi * phi) + np.arcsinh(phi))


def spiral_offsets(n: int, pitch: float) -> np.ndarray:
    """The first ``n`` points (n, 2) [m] after the centre on the spiral r = b φ / 2π, the k-th
    at arc length k·b from the centre (Newton on the arc length)."""
    s = pitch * np.arange(1, int(n) + 1, dtype=np.float64)
    phi = np.sqrt(4.0 * np.pi * s / pitch)  # s ≈ b φ² / 4π, exact for large φ
    for _ in range(30):
        ds = pitch / (2.0 * np.pi) * np.sqrt(1.0 + phi * phi)
        phi = phi - (spiral_arc_length(phi, pitch) - s) / ds
    r = pitch * phi / (2.0 * np.pi)
    return np.stack([r * np.cos(phi), r * np.sin(phi)], axis=-1)


def effective_recovery(requested: str, estimator) -> str:
    """The recovery that runs: ``belief`` needs an estimator with the insertion update, else
    ``spiral``."""
    if requested == "belief" and not isinstance(estimator, HasInsertionUpdate):
        return "spiral"
    return requested


def _as_dict(res) -> dict:
    return res.to_dict() if isinstance(res, InsertionResult) else dict(res)


def insert_with_recovery(adapter, estimator, cfg: InsertionConfig, pitch: float,
                         score: Callable[[np.ndarray], dict]) -> dict:
    """Insert at ``estimator.estimate()``; after a failure recover (``cfg.recovery``) until a
    success or ``cfg.max_attempts`` insertions. ``score(pose)`` gives a commanded pose's errors
    against the truth (recorded per attempt). Returns the last attempt's result with
    ``attempts`` (one record each), ``first_success``, ``recovery`` (run) and
    ``recovery_requested``."""
    recovery = effective_recovery(cfg.recovery, estimator)
    first = np.asarray(estimator.estimate(), dtype=np.float64).reshape(3)
    n_max = 1 if recovery == "none" else cfg.max_attempts
    spiral = None
    if recovery == "spiral" and n_max > 1:
        if not pitch > 0:
            raise ConfigError(f"insert.spiral_pitch: the spiral needs a pitch > 0 m (the "
                              f"geometry's clearance is {pitch}); set insert.spiral_pitch")
        spiral = spiral_offsets(n_max - 1, pitch)
    pose, attempts = first, []
    for k in range(n_max):
        t0 = time.perf_counter()
        res = _as_dict(adapter.insert(pose))
        attempt = {"attempt": k + 1, "pose": pose.copy(), **res, **score(pose),
                   "insert_s": time.perf_counter() - t0}
        attempts.append(attempt)
        if bool(res.get("success")) or k == n_max - 1:
            break
        t0 = time.perf_counter()
        if recovery == "belief":
            diag = estimator.update_insertion(pose, False, str(res.get("reason", "")))
            pose = np.asarray(estimator.insertion_pose(), dtype=np.float64).reshape(3)
            attempt["update"] = {key: diag.get(key) for key in
                                 ("ess_pre_resample", "ess", "log_evidence", "degenerate")
                                 if key in diag}
        else:
            pose = first + np.array([spiral[k, 0], spiral[k, 1], 0.0])
        attempt["recover_s"] = time.perf_counter() - t0
    return {**res, "attempts": attempts, "first_success": bool(attempts[0].get("success")),
            "recovery": recovery, "recovery_requested": cfg.recovery}
