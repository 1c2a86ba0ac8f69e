"""Yaw modes of a particle belief modulo the part's symmetry group.

A belief over planar poses of a C_n part is reduced to yaw φ = wrap(n θ) / n ∈ (-π/n, π/n]
(poses related by the symmetry are the same hypothesis); the reduced yaw circle is cut into
bins of ``bin_width``, bins with less than ``min_bin_mass`` of the mass count as empty, and
each circular run of non-empty bins is one mode (particles in empty bins join the nearest
run). Per mode: mass, mean pose (x, y and the circular mean of φ), position and yaw spread.
The truth's mode (:func:`true_mode`) is the run whose bins (widened by 10°) hold the true
reduced yaw; see
docs/decisions.md, 'Exact SMC: mode diagnostics'.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bctoolkit.core.pose import wrap_yaw

__all__ = ["YawMode", "ModeSet", "reduced_yaw", "yaw_modes", "true_mode", "mode_stats",
           "symmetry_order"]


def symmetry_order(task) -> int:
    """C_n order of the pocket from ``task.geometry.symmetry`` (n angles in [0, 2π)); 1 for a
    task without a geometry."""
    geom = getattr(task, "geometry", None)
    return max(1, len(np.atleast_1d(getattr(geom, "symmetry", [0.0]))))


def reduced_yaw(theta, order: int = 1) -> np.ndarray:
    """Yaw modulo C_order: wrap(order·θ) / order ∈ (-π/order, π/order]."""
    n = max(int(order), 1)
    return wrap_yaw(n * np.asarray(theta, dtype=np.float64)) / n


@dataclass(frozen=True)
class YawMode:
    """One mode: mass, mean (x, y, φ) with φ the reduced yaw, spreads [m, rad], bin run."""

    mass: float
    mean: np.ndarray
    position_spread: float
    yaw_spread: float
    bins: tuple[int, ...]

    def to_dict(self) -> dict:
        return {"mass": self.mass, "mean": self.mean.tolist(),
                "position_spread_m": self.position_spread, "yaw_spread_rad": self.yaw_spread}


@dataclass(frozen=True)
class ModeSet:
    """The modes of a belief, heaviest first; ``labels`` (N,) the mode of each particle."""

    modes: list[YawMode]
    labels: np.ndarray
    order: int
    bin_width: float

    def bin_of(self, theta: float) -> int:
        n_bins = _n_bins(self.order, self.bin_width)
        return _bins(np.array([theta]), self.order, n_bins)[0]


def _n_bins(order: int, bin_width: float) -> int:
    return max(int(round(2 * np.pi / max(int(order), 1) / bin_width)), 4)


def _bins(theta, order: int, n_bins: int) -> np.ndarray:
    u = (reduced_yaw(theta, order) * max(int(order), 1) + np.pi) / (2 * np.pi)
    return np.minimum((u * n_bins).astype(int), n_bins - 1)


def _runs(occupied: np.ndarray) -> list[list[int]]:
    """Circular runs of True bins (one run covering everything if all are True)."""
    n = len(occupied)
    if occupied.all():
        return [list(range(n))]
    start = int(np.flatnonzero(~occupied)[0])  # begin after an empty bin: no run wraps
    runs, cur = [], []
    for i in range(start, start + n):
        b = i % n
        if occupied[b]:
            cur.append(b)
        elif cur:
            runs.append(cur)
            cur = []
    if cur:
        runs.append(cur)
    return runs


def _label(bins: np.ndarray, runs: list[list[int]], n_bins: int) -> np.ndarray:
    """The run of each bin: its own, else the circularly nearest run."""
    owner = np.full(n_bins, -1)
    for r, run in enumerate(runs):
        owner[run] = r
    members = np.flatnonzero(owner >= 0)
    for b in np.flatnonzero(owner < 0):
        d = np.abs(members - b)
        owner[b] = owner[members[np.argmin(np.minimum(d, n_bins - d))]]
    return owner[bins]


def _summarise(P, W, phi, run) -> YawMode:
    m = float(W.sum())
    Wn = W / m
    xy = Wn @ P[:, :2]
    z = Wn @ np.exp(1j * phi)
    mu_phi = float(np.angle(z))
    pos = float(np.sqrt(Wn @ np.sum((P[:, :2] - xy) ** 2, axis=1)))
    yaw = float(np.sqrt(Wn @ wrap_yaw(phi - mu_phi) ** 2))
    return YawMode(m, np.array([xy[0], xy[1], mu_phi]), pos, yaw, tuple(run))


def yaw_modes(poses, W, order: int = 1, bin_width: float = np.deg2rad(5.0),
              min_bin_mass: float = 1e-3) -> ModeSet:
    """The symmetry-distinct yaw modes of the weighted particles (poses (N, 3), W (N,))."""
    P = np.asarray(poses, dtype=np.float64)
    W = np.asarray(W, dtype=np.float64)
    W = W / W.sum()
    n_bins = _n_bins(order, bin_width)
    bins = _bins(P[:, 2], order, n_bins)
    mass = np.bincount(bins, weights=W, minlength=n_bins)
    occupied = mass >= min_bin_mass
    if not occupied.any():
        occupied = mass >= mass.max()
    runs = _runs(occupied)
    labels = _label(bins, runs, n_bins)
    phi = reduced_yaw(P[:, 2], order) * max(int(order), 1)  # on the full circle
    modes = []
    for r, run in enumerate(runs):
        sel = labels == r
        if W[sel].sum() <= 0:
            continue
        md = _summarise(P[sel], W[sel], phi[sel], run)
        md = YawMode(md.mass, md.mean / np.array([1.0, 1.0, max(int(order), 1)]),
                     md.position_spread, md.yaw_spread / max(int(order), 1), md.bins)
        modes.append((md, r))
    modes.sort(key=lambda t: -t[0].mass)
    relabel = np.full(len(runs), -1)
    for i, (_, r) in enumerate(modes):
        relabel[r] = i
    return ModeSet([m for m, _ in modes], relabel[labels], int(order), float(bin_width))


def true_mode(ms: ModeSet, true_theta: float, tol: float = np.deg2rad(10.0)) -> int | None:
    """Index (heaviest first) of the truth's mode: among the modes whose bin run, widened by
    ``tol`` on each side, holds the true reduced yaw, the one whose mean is nearest to it; None
    if there is none (the belief keeps no mass near the true yaw)."""
    n_bins = _n_bins(ms.order, ms.bin_width)
    b = ms.bin_of(true_theta)
    widen = int(np.ceil(tol / (2 * np.pi / max(ms.order, 1) / n_bins)))
    best, best_d = None, np.inf
    for i, m in enumerate(ms.modes):
        d_bins = np.abs(np.asarray(m.bins) - b)
        if np.min(np.minimum(d_bins, n_bins - d_bins)) > widen:
            continue
        d = abs(float(reduced_yaw(m.mean[2] - true_theta, ms.order)))
        if d < best_d:
            best, best_d = i, d
    return best


def mode_stats(poses, W, order: int, true_pose=None, recall_mass: float = 0.01,
               max_modes: int = 8, **kw) -> dict:
    """JSON-able mode summary: the modes (heaviest first, at most ``max_modes``) and, with
    ``true_pose``, the true mode's index and mass, ``true_mode_kept`` (mass >= recall_mass)
    and ``true_mode_heaviest``."""
    ms = yaw_modes(poses, W, order, **kw)
    out: dict = {"n_modes": len(ms.modes), "symmetry_order": int(order),
                 "modes": [m.to_dict() for m in ms.modes[:max_modes]]}
    if true_pose is not None:
        i = true_mode(ms, float(np.asarray(true_pose)[2]))
        mass = 0.0 if i is None else ms.modes[i].mass
        out.update(true_mode=i, true_mode_mass=mass, true_mode_kept=bool(mass >= recall_mass),
                   true_mode_heaviest=bool(i == 0))
    return out
