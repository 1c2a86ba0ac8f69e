"""Contact-driven proposal centres: poses that put the forward model's predicted contact point
on the localised one.

For representative particles x_m (the most frequent distinct poses of the population) and one
probe (action a, localised contact point q_W: the score-weighted mean of the evidence's points),
one Gauss-Newton step on the part's translation: J_m = ∂p/∂t by forward differences of the
contact model's predicted centre of pressure p(x, a) (point 0 of its prediction),
δ_m = J_m⁺ (q − p(x_m)), x'_m = x_m + (δ_m, 0). The tempered sampler mixes Gaussians at x'_m
into its independence proposal (:class:`~bctoolkit.estimators.tempering.RegistrationMixture`),
whose exact density enters the MH ratio, so the target is unchanged.
"""

from __future__ import annotations

import numpy as np

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.observations import ContactEvidence
from bctoolkit.core.pose import distinct_rows

__all__ = ["representatives", "contact_point", "contact_centres"]


def representatives(poses: np.ndarray, m: int) -> np.ndarray:
    """The m most frequent distinct rows (m', 3) of an equally weighted population (ties in
    first-occurrence order)."""
    x = np.ascontiguousarray(np.asarray(poses, dtype=np.float64)[:, :3])
    first, inv = distinct_rows(x)
    counts = np.bincount(inv, minlength=len(first))
    order = np.argsort(-counts, kind="stable")[:m]
    return x[first[order]]


def contact_point(ev: ContactEvidence) -> np.ndarray | None:
    """q_W (3,) [m]: the score-weighted mean of the localised contact points, None without
    contact."""
    if not ev.in_contact or len(ev.points_W) == 0:
        return None
    w = np.asarray(ev.scores, dtype=np.float64)
    w = w / w.sum() if w.sum() > 0 else np.full(len(w), 1.0 / len(w))
    return w @ ev.points_W


def contact_centres(model, action: ProbeAction, q_W: np.ndarray, x: np.ndarray,
                    fd_step: float = 5e-4, max_shift: float = 5e-3,
                    min_gain: float = 0.05) -> np.ndarray:
    """The Gauss-Newton centres x'_m (k, 3), k <= len(x): only representatives whose prediction
    (and both differenced ones) is in contact at the observed height (within 5 mm) and whose
    contact point moves with the part (largest singular value of J >= ``min_gain``); the step
    uses J's pseudo-inverse (directions below ``min_gain`` dropped) and is capped at
    ``max_shift`` [m]."""
    x = np.asarray(x, dtype=np.float64).reshape(-1, 3)
    m = len(x)
    if m == 0:
        return np.zeros((0, 3))
    e = np.array([[fd_step, 0.0, 0.0], [0.0, fd_step, 0.0]])
    pred = model.simulate(np.vstack([x, x + e[0], x + e[1]]), action)
    ok = (pred.valid & pred.in_contact & pred.mask[:, 0]).reshape(3, m).all(axis=0)
    p = pred.points_W[:, 0].reshape(3, m, 3)
    ok &= np.abs(p[0, :, 2] - q_W[2]) < 5e-3
    J = np.stack([(p[1, :, :2] - p[0, :, :2]), (p[2, :, :2] - p[0, :, :2])], axis=-1) / fd_step
    s = np.linalg.svd(J, compute_uv=False)  # (m, 2), descending
    ok &= s[:, 0] >= min_gain
    if not ok.any():
        return np.zeros((0, 3))
    J, s = J[ok], s[ok]
    J_pinv = np.linalg.pinv(J, rcond=min_gain / s[:, 0])
    delta = np.einsum("mij,mj->mi", J_pinv, q_W[:2] - p[0, ok, :2])
    norm = np.linalg.norm(delta, axis=1, keepdims=True)
    delta *= np.minimum(1.0, max_shift / np.maximum(norm, 1e-12))
    out = x[ok].copy()
    out[:, :2] += delta
    return out
