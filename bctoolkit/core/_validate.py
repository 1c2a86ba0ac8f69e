"""Small validators shared by the typed containers; each error names the field."""

from __future__ import annotations

import numpy as np

from bctoolkit.core.errors import ObservationError


def array(value, field: str, shape: tuple, *, dtype=np.float64, finite: bool = True,
          fix: str = "") -> np.ndarray:
    """Coerce ``value`` to an array of ``dtype`` and check its shape (None = any size)."""
    try:
        raw = np.asarray(value)
    except Exception as e:  # ragged lists etc.
        raise ObservationError(f"{field}: cannot convert to an array ({e})") from None
    if raw.dtype == object or raw.dtype.kind in "USV":
        raise ObservationError(f"{field}: expected a numeric array, got dtype {raw.dtype}")
    if np.issubdtype(dtype, np.floating) and raw.dtype.kind == "c":
        raise ObservationError(f"{field}: expected real numbers, got complex dtype {raw.dtype}")
    if dtype is bool and raw.dtype != bool:
        raise ObservationError(f"{field}: expected a boolean array, got dtype {raw.dtype}")
    a = raw.astype(dtype, copy=True)
    if len(shape) != a.ndim or any(s is not None and s != d
                                   for s, d in zip(shape, a.shape, strict=True)):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise ObservationError(f"{field}: expected shape {want}, got {a.shape}")
    if finite and np.issubdtype(a.dtype, np.floating) and not np.all(np.isfinite(a)):
        bad = int(np.size(a) - np.count_nonzero(np.isfinite(a)))
        raise ObservationError(
            f"{field}: contains {bad} NaN/inf value(s); values must be finite"
            + (f". {fix}" if fix else "")
        )
    return a


def transform(value, field: str) -> np.ndarray:
    """A homogeneous 4×4 rigid transform (rotation orthonormal to 1e-6, last row 0 0 0 1)."""
    T = array(value, field, (4, 4))
    R = T[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise ObservationError(f"{field}: rotation block is not a proper rotation matrix")
    if not np.allclose(T[3], [0, 0, 0, 1]):
        raise ObservationError(f"{field}: last row must be [0, 0, 0, 1], got {T[3]}")
    return T


def transforms(value, field: str, n: int | None = None) -> np.ndarray:
    """A stack (N, 4, 4) of rigid transforms."""
    T = array(value, field, (n, 4, 4))
    R = T[:, :3, :3]
    if not np.allclose(R @ np.swapaxes(R, 1, 2), np.eye(3), atol=1e-6):
        raise ObservationError(f"{field}: some rotation blocks are not orthonormal")
    return T
