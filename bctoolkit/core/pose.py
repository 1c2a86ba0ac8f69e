"""Planar poses x = (x, y, θ) as arrays of shape (..., 3), in metres and radians.

Conventions (Drake monogram notation): ``X_WO`` is the pose of frame O in frame W. A planar
pose (x, y, θ) embeds into SE(3) as translation (x, y, z) and rotation Rz(θ), with a fixed
height z and zero roll/pitch. Yaw is wrapped to (-π, π].
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "distinct_rows",
    "rodrigues",
    "wrap_yaw",
    "yaw_distance",
    "circular_mean",
    "weighted_mean_pose",
    "compose",
    "inverse",
    "relative",
    "rotz",
    "to_se3",
    "from_se3",
    "to_rigid_transform",
    "from_rigid_transform",
    "rotation_geodesic",
    "as_poses",
]


def as_poses(poses, name: str = "poses") -> np.ndarray:
    """Return ``poses`` as a float64 (N, 3) array; a single (3,) pose becomes (1, 3)."""
    from bctoolkit.core.errors import ObservationError

    a = np.asarray(poses, dtype=np.float64)
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != 3:
        raise ObservationError(
            f"{name}: expected shape (N, 3) of (x [m], y [m], theta [rad]), got {a.shape}"
        )
    if not np.all(np.isfinite(a)):
        raise ObservationError(f"{name}: contains NaN or inf; poses must be finite")
    return a


def wrap_yaw(theta):
    """Wrap angles [rad] to (-π, π]."""
    t = np.asarray(theta, dtype=np.float64)
    w = np.pi - np.mod(np.pi - t, 2.0 * np.pi)
    return w if w.ndim else float(w)


def yaw_distance(a, b):
    """Geodesic distance on SO(2) between yaws, in [0, π]."""
    return np.abs(wrap_yaw(np.asarray(a) - np.asarray(b)))


def circular_mean(theta, w=None, axis: int = -1):
    """Weighted circular mean atan2(Σ w sin θ, Σ w cos θ); weights need not be normalised."""
    theta = np.asarray(theta, dtype=np.float64)
    if w is None:
        w = np.ones_like(theta)
    w = np.asarray(w, dtype=np.float64)
    s = np.sum(w * np.sin(theta), axis=axis)
    c = np.sum(w * np.cos(theta), axis=axis)
    return wrap_yaw(np.arctan2(s, c))


def weighted_mean_pose(poses, w=None) -> np.ndarray:
    """Weighted mean of (N, 3) poses: arithmetic in (x, y), circular in θ."""
    p = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    if w is None:
        w = np.full(len(p), 1.0 / len(p))
    w = np.asarray(w, dtype=np.float64)
    w = w / np.sum(w)
    xy = w @ p[:, :2]
    return np.array([xy[0], xy[1], circular_mean(p[:, 2], w)])


def rodrigues(k, sin_t: float, cos_t: float) -> np.ndarray:
    """Rodrigues' formula R = I + sin θ K + (1 - cos θ) K² (3, 3) for the unit axis k (3,), K
    its cross-product matrix; the package's one axis-angle rotation (hand-written, see
    docs/decisions.md, 'Hand-written Rodrigues')."""
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + sin_t * K + (1 - cos_t) * K @ K


def rotz(theta) -> np.ndarray:
    """Rotation matrices Rz(θ), shape (..., 3, 3)."""
    t = np.asarray(theta, dtype=np.float64)
    c, s = np.cos(t), np.sin(t)
    R = np.zeros(t.shape + (3, 3))
    R[..., 0, 0] = c
    R[..., 0, 1] = -s
    R[..., 1, 0] = s
    R[..., 1, 1] = c
    R[..., 2, 2] = 1.0
    return R


def compose(a, b) -> np.ndarray:
    """Planar composition X_AC = X_AB ∘ X_BC for pose arrays (broadcasting over leading dims)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    x = a[..., 0] + c * b[..., 0] - s * b[..., 1]
    y = a[..., 1] + s * b[..., 0] + c * b[..., 1]
    return np.stack([x, y, wrap_yaw(a[..., 2] + b[..., 2])], axis=-1)


def inverse(a) -> np.ndarray:
    """Planar inverse X_BA of X_AB."""
    a = np.asarray(a, dtype=np.float64)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    x = -(c * a[..., 0] + s * a[..., 1])
    y = -(-s * a[..., 0] + c * a[..., 1])
    return np.stack([x, y, wrap_yaw(-a[..., 2])], axis=-1)


def relative(a, b) -> np.ndarray:
    """X_AB given X_WA = a and X_WB = b: inverse(a) ∘ b."""
    return compose(inverse(a), b)


def to_se3(poses, z: float = 0.0) -> np.ndarray:
    """Embed planar poses (..., 3) into homogeneous transforms (..., 4, 4) at height z [m]."""
    p = np.asarray(poses, dtype=np.float64)
    T = np.zeros(p.shape[:-1] + (4, 4))
    T[..., :3, :3] = rotz(p[..., 2])
    T[..., 0, 3] = p[..., 0]
    T[..., 1, 3] = p[..., 1]
    T[..., 2, 3] = z
    T[..., 3, 3] = 1.0
    return T


def from_se3(T) -> np.ndarray:
    """Project transforms (..., 4, 4) to planar poses: (x, y) and the yaw of R's x-axis."""
    T = np.asarray(T, dtype=np.float64)
    yaw = np.arctan2(T[..., 1, 0], T[..., 0, 0])
    return np.stack([T[..., 0, 3], T[..., 1, 3], wrap_yaw(yaw)], axis=-1)


def to_rigid_transform(pose, z: float = 0.0):
    """A single planar pose (3,) as a pydrake ``RigidTransform`` at height z [m]."""
    from pydrake.math import RigidTransform

    return RigidTransform(to_se3(np.asarray(pose, dtype=np.float64).reshape(3), z))


def from_rigid_transform(X) -> np.ndarray:
    """Planar projection of a pydrake ``RigidTransform``."""
    return from_se3(X.GetAsMatrix4())


def rotation_geodesic(R_a, R_b) -> np.ndarray:
    """Geodesic angle arccos((tr(R_a R_bᵀ) - 1)/2) [rad] with the argument clipped to [-1, 1]."""
    R_a = np.asarray(R_a, dtype=np.float64)
    R_b = np.asarray(R_b, dtype=np.float64)
    tr = np.einsum("...ij,...ij->...", R_a, R_b)  # tr(R_a R_bᵀ)
    return np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0))


def distinct_rows(rows) -> tuple[np.ndarray, np.ndarray]:
    """(first, inv): indices of the distinct rows of ``rows`` (n, k) (bytewise, first
    occurrences in order) and, per row, its position among them, so rows[first][inv] == rows."""
    a = np.ascontiguousarray(rows, dtype=np.float64).reshape(len(rows), -1)
    _, first, inv = np.unique(a.view(np.dtype((np.void, a.itemsize * a.shape[1]))).ravel(),
                              return_index=True, return_inverse=True)
    order = np.argsort(first)
    pos = np.empty(len(first), dtype=np.intp)
    pos[order] = np.arange(len(first))
    return first[order], pos[inv.reshape(-1)]
