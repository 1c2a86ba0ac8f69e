"""Probing actions a = (Δx, Δy, Δθ) (Eq. 20) and the prior support ``PoseBounds``.

A probe action is the planar pose of the peg (tool frame T) relative to the probe reference
pose X_WR of the task (usually the centre of the prior support, θ = 0): the peg is moved to
X_WR ∘ a above the workspace and then dipped along -z.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bctoolkit.core import _validate as v
from bctoolkit.core.errors import ConfigError, ObservationError
from bctoolkit.core.pose import compose, wrap_yaw

__all__ = ["ProbeAction", "PoseBounds", "resample_descent", "check_reset_args"]


@dataclass(frozen=True)
class ProbeAction:
    """Planar probe offset: dx, dy [m] and dtheta [rad] relative to the probe reference."""

    dx: float
    dy: float
    dtheta: float = 0.0

    def __post_init__(self):
        for name in ("dx", "dy", "dtheta"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, (int, float, np.integer, np.floating)):
                raise ObservationError(
                    f"ProbeAction.{name}: expected a number, got {type(val).__name__}")
            if not np.isfinite(val):
                raise ObservationError(f"ProbeAction.{name}: must be finite, got {val}")
            object.__setattr__(self, name, float(val))
        object.__setattr__(self, "dtheta", float(wrap_yaw(self.dtheta)))

    @classmethod
    def from_array(cls, a) -> ProbeAction:
        a = v.array(a, "ProbeAction", (3,))
        return cls(float(a[0]), float(a[1]), float(a[2]))

    def as_array(self) -> np.ndarray:
        return np.array([self.dx, self.dy, self.dtheta])

    def tool_pose(self, reference) -> np.ndarray:
        """Planar peg pose in world, X_WR ∘ a, for reference planar pose X_WR (3,)."""
        return compose(np.asarray(reference, dtype=np.float64), self.as_array())


@dataclass(frozen=True)
class PoseBounds:
    """Axis-aligned support of the uniform prior p_0 over (x [m], y [m], θ [rad]).

    The yaw interval [lo[2], hi[2]] may be the full circle (width 2π).
    """

    lo: np.ndarray
    hi: np.ndarray

    def __post_init__(self):
        lo = v.array(self.lo, "PoseBounds.lo", (3,))
        hi = v.array(self.hi, "PoseBounds.hi", (3,))
        if np.any(hi <= lo):
            raise ObservationError(f"PoseBounds: need hi > lo on every axis, got lo={lo}, hi={hi}")
        if hi[2] - lo[2] > 2 * np.pi + 1e-9:
            raise ObservationError(f"PoseBounds: yaw range {hi[2] - lo[2]:.3f} rad exceeds 2π")
        lo.setflags(write=False)
        hi.setflags(write=False)
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)

    @classmethod
    def around(cls, center, half_xy: float, half_theta: float = np.pi) -> PoseBounds:
        c = np.asarray(center, dtype=np.float64)
        h = np.array([half_xy, half_xy, half_theta])
        lo, hi = c - h, c + h
        if half_theta >= np.pi:
            lo[2], hi[2] = -np.pi, np.pi
        return cls(lo, hi)

    @property
    def full_yaw(self) -> bool:
        return bool(self.hi[2] - self.lo[2] >= 2 * np.pi - 1e-9)

    @property
    def center(self) -> np.ndarray:
        c = 0.5 * (self.lo + self.hi)
        if self.full_yaw:
            c[2] = 0.0
        return c

    @property
    def volume(self) -> float:
        return float(np.prod(self.hi - self.lo))

    def moment_matched(self) -> tuple[np.ndarray, np.ndarray]:
        """Mean (3,) and covariance (3, 3) of the uniform prior: the centre, width² / 12."""
        return self.center, np.diag((self.hi - self.lo) ** 2 / 12.0)

    def contains(self, poses) -> np.ndarray:
        """(N,) bool: inside the box; yaw tested modulo 2π."""
        p = np.atleast_2d(np.asarray(poses, dtype=np.float64))
        inside = np.all((p[:, :2] >= self.lo[:2]) & (p[:, :2] <= self.hi[:2]), axis=1)
        if self.full_yaw:
            return inside
        dth = np.mod(p[:, 2] - self.lo[2], 2 * np.pi)
        return inside & (dth <= self.hi[2] - self.lo[2] + 1e-12)

    def log_density(self, poses) -> np.ndarray:
        """log p_0(x) of the uniform prior: -log(volume) inside, -inf outside."""
        inside = self.contains(poses)
        return np.where(inside, -np.log(self.volume), -np.inf)

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """n uniform samples (n, 3), yaw wrapped."""
        s = rng.uniform(self.lo, self.hi, size=(int(n), 3))
        s[:, 2] = wrap_yaw(s[:, 2])
        return s


def resample_descent(X_WT: np.ndarray, max_displacement: float, K: int) -> np.ndarray:
    """Poses (K, 4, 4) on the descent grid d_i = i·max_displacement/(K-1) below X_WT[0]:
    the first pose that reached d_i, else the last pose."""
    X = np.asarray(X_WT, float)
    d = np.maximum.accumulate(X[0, 2, 3] - X[:, 2, 3])
    grid = np.linspace(0.0, max_displacement, K)
    idx = np.searchsorted(d, grid - 1e-9, side="left")
    idx = np.minimum(idx, X.shape[0] - 1)
    out = X[idx].copy()
    # the grid heights themselves where they were reached (exact), else the stop height
    reached = grid <= d[-1] + 1e-12
    out[reached, 2, 3] = X[0, 2, 3] - grid[reached]
    return out


def check_reset_args(owner: str, bounds, rng) -> None:
    """The arguments of ``Estimator.reset``: a :class:`PoseBounds` and a np.random.Generator
    (a ConfigError naming the argument otherwise)."""
    if not isinstance(bounds, PoseBounds):
        raise ConfigError(f"{owner}.reset bounds: expected a PoseBounds (e.g. task.bounds), "
                          f"got {type(bounds).__name__}")
    if not isinstance(rng, np.random.Generator):
        raise ConfigError(f"{owner}.reset rng: expected a np.random.Generator "
                          f"(np.random.default_rng(seed)), got {type(rng).__name__}")
