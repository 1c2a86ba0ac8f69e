"""Pose error metrics of the paper (Sec. V-A): ADD, ADD-S, translation error d_t and geodesic
rotation error d_R (Eq. 14), and a symmetry-aware rotation error.

Every function takes the estimate(s) and the ground truth as planar poses (3,) / (N, 3)
(x [m], y [m], θ [rad], embedded at z = 0) or homogeneous transforms (4, 4) / (N, 4, 4)
(X_WO), broadcasts a single pose against a batch, and returns (N,) float64 arrays (a float
when both inputs are single poses). Distances in metres, angles in radians.

ADD-S follows the paper's equation: for each model point under the *estimate*, the distance
to the nearest model point under the *ground truth*, averaged,

    ADD-S = 1/N Σ_i min_j ‖(R x_i + t) − (R* x_j + t*)‖.

Note on argument order: the BOP toolkit's ``adi(R_est, t_est, R_gt, t_gt, pts)`` builds the
KD-tree on the *estimated* points and queries the *ground-truth* ones (for each GT point the
nearest estimated point). The two averages differ in general (they agree for ADD and when
the model points are invariant under the relative pose); ``add_s(..., order="bop")`` gives
the BOP variant. Both are computed with one KD-tree on the model points in the object frame
(scipy ``cKDTree``): ‖X x_i − X* x_j‖ = ‖X*⁻¹ X x_i − x_j‖ for rigid X, X*.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from bctoolkit.core.errors import ObservationError
from bctoolkit.core.pose import distinct_rows, rotation_geodesic, rotz, to_se3

__all__ = ["as_transforms", "translation_error", "rotation_error", "symmetric_rotation_error",
           "add", "add_s", "pose_errors"]


def as_transforms(poses, name: str = "poses") -> tuple[np.ndarray, bool]:
    """(N, 4, 4) transforms from planar (3,)/(N, 3) or SE(3) (4, 4)/(N, 4, 4) poses, and
    whether the input was a single pose."""
    a = np.asarray(poses, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        raise ObservationError(f"{name}: contains NaN or inf; poses must be finite")
    if a.shape == (3,) or a.shape == (4, 4):
        single = True
        a = a[None]
    else:
        single = False
    if a.ndim == 2 and a.shape[1] == 3:
        return to_se3(a, 0.0), single
    if a.ndim == 3 and a.shape[1:] == (4, 4):
        return a, single
    raise ObservationError(
        f"{name}: expected planar poses (N, 3) of (x, y, θ) or transforms (N, 4, 4), got shape "
        f"{a.shape}")


def _pair(est, gt):
    X, s1 = as_transforms(est, "est")
    Xs, s2 = as_transforms(gt, "gt")
    if len(X) != len(Xs):
        if len(X) == 1:
            X = np.broadcast_to(X, Xs.shape)
        elif len(Xs) == 1:
            Xs = np.broadcast_to(Xs, X.shape)
        else:
            raise ObservationError(f"est and gt: batch sizes {len(X)} and {len(Xs)} differ; "
                                   f"give equal batches or a single pose")
    return X, Xs, s1 and s2


def _out(v: np.ndarray, single: bool):
    return float(v[0]) if single else v


def translation_error(est, gt):
    """d_t = ‖t − t*‖₂ [m] (Eq. 14)."""
    X, Xs, single = _pair(est, gt)
    return _out(np.linalg.norm(X[:, :3, 3] - Xs[:, :3, 3], axis=1), single)


def rotation_error(est, gt):
    """d_R = arccos((tr(R R*ᵀ) − 1)/2) [rad] ∈ [0, π], argument clipped to [-1, 1] (Eq. 14)."""
    X, Xs, single = _pair(est, gt)
    return _out(rotation_geodesic(X[:, :3, :3], Xs[:, :3, :3]), single)


def symmetric_rotation_error(est, gt, symmetry):
    """min over s in ``symmetry`` (yaw angles [rad] of the object's symmetry group about its
    z-axis, e.g. ``geometry.symmetry``) of d_R(R, R* Rz(s)) [rad]."""
    X, Xs, single = _pair(est, gt)
    s = np.atleast_1d(np.asarray(symmetry, dtype=np.float64))
    if s.ndim != 1 or len(s) == 0:
        raise ObservationError(f"symmetry: expected a 1-D array of yaw angles [rad], got {s.shape}")
    R_sym = np.einsum("nij,sjk->nsik", Xs[:, :3, :3], rotz(s))  # (N, S, 3, 3)
    d = rotation_geodesic(X[:, None, :3, :3], R_sym)
    return _out(d.min(axis=1), single)


def _model(model_points) -> np.ndarray:
    P = np.asarray(model_points, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 3 or len(P) == 0 or not np.all(np.isfinite(P)):
        raise ObservationError("model_points: expected finite (M, 3) points in the object frame "
                               f"[m], got {P.shape}")
    return P


_TREES: dict[bytes, object] = {}  # model points (bytes) -> their KD-tree, the last few kept


def _tree(P: np.ndarray):
    """scipy ``cKDTree`` of the model points P (M, 3), built once per point set."""
    from scipy.spatial import cKDTree

    key = P.tobytes()
    tree = _TREES.get(key)
    if tree is None:
        if len(_TREES) >= 8:
            _TREES.pop(next(iter(_TREES)))
        tree = _TREES[key] = cKDTree(P)
    return tree


def _transform(X: np.ndarray, P: np.ndarray) -> np.ndarray:
    return np.einsum("nij,mj->nmi", X[:, :3, :3], P) + X[:, None, :3, 3]


def add(est, gt, model_points):
    """ADD [m]: mean over model points x of ‖(R x + t) − (R* x + t*)‖."""
    X, Xs, single = _pair(est, gt)
    P = _model(model_points)
    keep, inv = distinct_rows(np.concatenate([X.reshape(len(X), -1), Xs.reshape(len(Xs), -1)], 1))
    d = np.linalg.norm(_transform(X[keep], P) - _transform(Xs[keep], P), axis=2)
    return _out(d.mean(axis=1)[inv], single)


def add_s(est, gt, model_points, order: Literal["paper", "bop"] = "paper", chunk: int = 256):
    """ADD-S [m] (paper's equation; ``order="bop"`` for the BOP toolkit's ``adi``, see the
    module docstring). KD-tree nearest neighbours, vectorised over the batch."""
    X, Xs, single = _pair(est, gt)
    P = _model(model_points)
    if order == "paper":
        rel = np.linalg.solve(Xs, X)  # X*⁻¹ X: estimate points in the GT object frame
    elif order == "bop":
        rel = np.linalg.solve(X, Xs)
    else:
        raise ObservationError(f"order: expected 'paper' or 'bop', got {order!r}")
    keep, inv = distinct_rows(rel.reshape(len(rel), -1))
    rel = rel[keep]
    tree = _tree(P)
    out = np.empty(len(rel))
    for s in range(0, len(rel), chunk):
        q = _transform(rel[s:s + chunk], P)
        d, _ = tree.query(q.reshape(-1, 3), k=1)
        out[s:s + chunk] = d.reshape(q.shape[:2]).mean(axis=1)
    return _out(out[inv], single)


def pose_errors(est, gt, geometry=None, model_points=None) -> dict:
    """All metrics at once: ``{"add", "add_s", "d_t", "d_R", "d_R_sym"}`` ((N,) or floats).
    ``geometry`` supplies the symmetry group (and model points if none are given)."""
    out = {"d_t": translation_error(est, gt), "d_R": rotation_error(est, gt)}
    if geometry is not None:
        out["d_R_sym"] = symmetric_rotation_error(est, gt, geometry.symmetry)
        if model_points is None:
            model_points = geometry.model_points(2000, np.random.default_rng(0))
    if model_points is not None:
        out["add"] = add(est, gt, model_points)
        out["add_s"] = add_s(est, gt, model_points)
    return out
