"""Quasi-static geometric guarded dip S(x, a), batched over hole-pose hypotheses.

The peg is the extrusion of ``geometry.peg_profile`` P (T's xy) along T's z, and descends
vertically with a fixed yaw, so its first contact is with the *height field* of the block seen
from above (frame O of the hypothesis):

- 0 on the top face  B = footprint \\ pocket_top (pocket_top = pocket grown by the rim chamfer c),
- c-chamfer band     pocket_top \\ pocket: height dist(p, pocket) - c (45° chamfer faces),
- -pocket_depth      on the pocket floor (the whole peg inside the pocket),
- -block_height      on the table (the peg misses the block).

The tip stops at the highest level under the peg's footprint P_O (P in O under the relative
tool pose X_OT = X_WO⁻¹ X_WT), or at the max displacement if that is lower. This is exact for a
vertical dip of a rigid prism (side walls only meet rims laterally, which a vertical dip never
does). Per hypothesis it is one polygon intersection P_O ∩ B (vectorised with shapely 2 over
all hypotheses).

Predicted contact evidence: a rigid flat-on-flat contact has an indeterminate pressure; the
model predicts the **centre of pressure under uniform pressure**, the centroid of the contact
patch P_O ∩ B (the rim strip when the peg straddles the pocket edge, the whole footprint on the
floor or table), which is what F/T localisation (Eq. 9-10) recovers from a resultant wrench. On
a chamfer the contact is the footprint vertex highest on the chamfer. Point 0 of each
hypothesis is that centre of pressure; points 1..U (``patch_points``) outline the contact
patch (its points extreme along U directions), which the likelihood's patch mode uses.

Forward-model parameters (``penetration``, tolerances) are this model's own; probe settings
(approach height, max displacement) are the task's nominal ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import shapely
from numba import njit
from pydantic import Field

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.config import PluginConfig
from bctoolkit.core.interfaces import ContactModel
from bctoolkit.core.observations import ContactPrediction
from bctoolkit.core.pose import as_poses, relative, rotz
from bctoolkit.core.registry import register

__all__ = ["QuasiStaticContactModel", "descent_trajectory", "apply_planar", "ConvexPieces",
           "overlap_integrals", "overlap_with_outline", "support_directions", "extreme_points",
           "extreme_points_numpy", "clipped_integrals_numpy", "inside_any_numpy",
           "polygon_segments", "distance_to_polygon"]


def apply_planar(X: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Points P (N|1, M, 2) given in the frames of the planar poses X (N, 3), expressed in their
    parent frame: (N, M, 2)."""
    c, s = np.cos(X[:, 2])[:, None], np.sin(X[:, 2])[:, None]
    x = c * P[..., 0] - s * P[..., 1] + X[:, 0:1]
    y = s * P[..., 0] + c * P[..., 1] + X[:, 1:2]
    return np.stack([x, y], axis=-1)


def descent_trajectory(p_WT: np.ndarray, z0: float, stop_z: np.ndarray, max_displacement: float,
                       K: int, R_WT: np.ndarray | None = None) -> np.ndarray:
    """Simulated tool poses (N, K, 4, 4) on the descent grid of
    :func:`bctoolkit.core.actions.resample_descent`: planar tool pose p_WT (3,) or one per
    hypothesis (N, 3) (then ``R_WT`` (N, 3, 3), their rotations), tip heights
    max(z0 - d_i, stop_z)."""
    stop_z = np.asarray(stop_z, float).reshape(-1)
    N = stop_z.shape[0]
    grid = np.linspace(0.0, max_displacement, K)
    z = np.maximum(z0 - grid[None, :], stop_z[:, None])
    X = np.zeros((N, K, 4, 4))
    p_WT = np.asarray(p_WT, float)
    if p_WT.ndim == 1:
        X[:, :, :3, :3] = rotz(p_WT[2])
    else:
        X[:, :, :3, :3] = R_WT[:, None]
    X[:, :, 0, 3] = p_WT[..., 0, None]
    X[:, :, 1, 3] = p_WT[..., 1, None]
    X[:, :, 2, 3] = z
    X[:, :, 3, 3] = 1.0
    return X


def _halfplanes(V: np.ndarray):
    """Outward normals (..., H, 2) and offsets (..., H) of CCW convex polygons V (..., H, 2):
    inside is n·p <= c for every edge."""
    E = np.roll(V, -1, axis=-2) - V
    n = np.stack([E[..., 1], -E[..., 0]], axis=-1)
    return n, np.sum(n * V, axis=-1)


def clipped_integrals_numpy(A: np.ndarray, B: np.ndarray, n: np.ndarray, c: np.ndarray,
                            same_direction_inside: bool, endpoints: bool = False):
    """Boundary integrals of the parts of segments A→B (N|1, E, 2) inside convex polygons given
    by half-planes n (N|1, H, 2), c (N|1, H) (Cyrus-Beck clipping), summed over the segments:
    (N, 3) = [∮ ½(x dy - y dx), ∮ ½x² dy, -∮ ½y² dx] (area and first moments by Green).

    A segment lying on an edge line of the polygon (within 1 pm) counts as inside only if
    ``same_direction_inside`` and it runs the same way as that edge: with True for the subject
    polygon's edges and False for the clip polygon's, coincident boundaries and internal
    partition edges are counted exactly once."""
    D = B - A
    nx, ny, cc = n[:, None, :, 0], n[:, None, :, 1], c[:, None, :]
    fa = A[..., 0, None] * nx + A[..., 1, None] * ny - cc  # (N, E, H)
    den = -(D[..., 0, None] * nx + D[..., 1, None] * ny)  # fa - fb
    n_len = np.hypot(nx, ny)
    D_len = np.hypot(D[..., 0], D[..., 1])[..., None]
    par = np.abs(den) <= 1e-9 * n_len * D_len
    online = par & (np.abs(fa) <= 1e-12 * n_len)
    if same_direction_inside:  # edge direction of a CCW polygon: (-n_y, n_x)
        same = (-D[..., 0, None] * ny + D[..., 1, None] * nx) > 0
        excluded = online & ~same
    else:
        excluded = online
    out = (par & ~online & (fa > 0)) | excluded
    with np.errstate(divide="ignore", invalid="ignore"):
        t = fa / den
    lo = np.where(~par & (den > 0), t, -np.inf)  # entering half-plane: t >= t*
    hi = np.where(~par & (den < 0), t, np.inf)  # leaving: t <= t*
    t0 = np.maximum(0.0, lo.max(axis=-1))
    t1 = np.minimum(1.0, hi.min(axis=-1))
    t1 = np.where(out.any(axis=-1), t0, np.maximum(t1, t0))
    P = A + t0[..., None] * D
    Q = A + t1[..., None] * D
    area = 0.5 * (P[..., 0] * Q[..., 1] - Q[..., 0] * P[..., 1])
    mx = (Q[..., 1] - P[..., 1]) * (P[..., 0] ** 2 + P[..., 0] * Q[..., 0] + Q[..., 0] ** 2) / 6.0
    my = -(Q[..., 0] - P[..., 0]) * (P[..., 1] ** 2 + P[..., 1] * Q[..., 1] + Q[..., 1] ** 2) / 6.0
    integrals = np.stack([area.sum(-1), mx.sum(-1), my.sum(-1)], axis=-1)
    if endpoints:  # the clipped segments' ends (N, 2E, 2) and where a segment survived
        ok = t1 > t0 + 1e-12
        shape = np.broadcast_shapes(P.shape, (integrals.shape[0],) + P.shape[1:])
        pts = np.concatenate([np.broadcast_to(P, shape), np.broadcast_to(Q, shape)], axis=1)
        return integrals, pts, np.concatenate([ok, ok], axis=1)
    return integrals


@njit(cache=True, error_model="numpy")
def _clip_segment(ax, ay, dx, dy, n, c, ih, same_direction_inside):
    """(t0, t1) of the part of segment A + t D (t in [0, 1]) inside the half-planes n[ih],
    c[ih] (Cyrus-Beck), t1 = t0 where nothing is inside: the scalar form of
    :func:`clipped_integrals_numpy` (same tolerances)."""
    lo, hi, out = -np.inf, np.inf, False
    D_len = math.hypot(dx, dy)
    for h in range(n.shape[1]):
        nx, ny = n[ih, h, 0], n[ih, h, 1]
        fa = ax * nx + ay * ny - c[ih, h]
        den = -(dx * nx + dy * ny)
        n_len = math.hypot(nx, ny)
        par = abs(den) <= 1e-9 * n_len * D_len
        online = par and abs(fa) <= 1e-12 * n_len
        if online:
            if not same_direction_inside or not (-dx * ny + dy * nx) > 0:
                out = True
        elif par:
            if fa > 0:
                out = True
        else:
            t = fa / den
            if den > 0:
                lo = max(lo, t)
            else:
                hi = min(hi, t)
    t0 = max(0.0, lo)
    t1 = t0 if out else max(min(1.0, hi), t0)
    return t0, t1


@njit(cache=True, error_model="numpy")
def _clipped_integrals_kernel(A, B, n, c, same_direction_inside, integrals, pts, ok):
    """Kernel of :func:`clipped_integrals`: integrals (N, 3); segment ends pts (N, 2E, 2) and
    ok (N, 2E) written when pts has N rows."""
    N, E = integrals.shape[0], A.shape[1]
    for i in range(N):
        ia, ih = min(i, A.shape[0] - 1), min(i, n.shape[0] - 1)
        area, mx, my = 0.0, 0.0, 0.0
        for e in range(E):
            ax, ay = A[ia, e, 0], A[ia, e, 1]
            dx, dy = B[ia, e, 0] - ax, B[ia, e, 1] - ay
            t0, t1 = _clip_segment(ax, ay, dx, dy, n, c, ih, same_direction_inside)
            px, py, qx, qy = ax + t0 * dx, ay + t0 * dy, ax + t1 * dx, ay + t1 * dy
            area += 0.5 * (px * qy - qx * py)
            mx += (qy - py) * (px ** 2 + px * qx + qx ** 2) / 6.0
            my += -(qx - px) * (py ** 2 + py * qy + qy ** 2) / 6.0
            if pts.shape[0] == N:
                pts[i, e, 0], pts[i, e, 1], pts[i, E + e, 0], pts[i, E + e, 1] = px, py, qx, qy
                ok[i, e] = ok[i, E + e] = t1 > t0 + 1e-12
        integrals[i, 0], integrals[i, 1], integrals[i, 2] = area, mx, my


def _clipped_integrals(A: np.ndarray, B: np.ndarray, n: np.ndarray, c: np.ndarray,
                       same_direction_inside: bool, endpoints: bool = False):
    """:func:`clipped_integrals_numpy` by a compiled loop over (hypothesis, segment,
    half-plane): the same clipping and integrals (sums over segments in order)."""
    A, B = np.ascontiguousarray(A, dtype=np.float64), np.ascontiguousarray(B, dtype=np.float64)
    n, c = np.ascontiguousarray(n, dtype=np.float64), np.ascontiguousarray(c, dtype=np.float64)
    N, E = max(A.shape[0], n.shape[0]), A.shape[1]
    integrals = np.empty((N, 3))
    shape = (N, 2 * E) if endpoints else (0, 0)
    pts, ok = np.empty(shape + (2,)), np.empty(shape, dtype=np.bool_)
    _clipped_integrals_kernel(A, B, n, c, bool(same_direction_inside), integrals, pts, ok)
    return (integrals, pts, ok) if endpoints else integrals


def _split_edges_at(V: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """The polygon V (H, 2) with its edges split at the points of ``ring`` (R, 2) that lie on
    them (within 1 pm)."""
    out = []
    for a, b in zip(V, np.roll(V, -1, axis=0), strict=True):
        out.append(a)
        d = b - a
        L2 = d @ d
        t = (ring - a) @ d / L2
        off = np.abs((ring[:, 0] - a[0]) * d[1] - (ring[:, 1] - a[1]) * d[0]) / np.sqrt(L2)
        on = (t > 1e-9) & (t < 1 - 1e-9) & (off < 1e-12)
        out.extend(a + np.sort(t[on])[:, None] * d)
    return np.asarray(out)


class ConvexPieces:
    """Convex CCW pieces with their edges and half-planes, stacked for broadcasting."""

    def __init__(self, pieces: list, outline=None):
        pieces = [np.asarray(v, float) for v in pieces]
        if outline is not None:  # split piece edges at outline vertices lying on them
            ring = np.asarray(outline.exterior.coords, float)[:-1, :2]
            pieces = [_split_edges_at(V, ring) for V in pieces]
        self.V = pieces
        self.Vn = [np.roll(v, -1, axis=0) for v in self.V]
        hp = [_halfplanes(v) for v in self.V]
        self.n = [h[0] for h in hp]
        self.c = [h[1] for h in hp]
        if outline is not None:  # which edges lie on the outline (not internal partition edges)
            ring = outline.boundary
            self.on_outline = [shapely.distance(shapely.points(0.5 * (V + Vn)), ring) < 1e-9
                               for V, Vn in zip(self.V, self.Vn, strict=True)]
        else:
            self.on_outline = [np.ones(len(V), bool) for V in self.V]

    def to_frame(self, X: np.ndarray) -> list:
        """Pieces expressed in N frames whose planar poses in this frame are X (N, 3):
        [(A, B, n, c)] with A, B (N, H, 2) edge ends, n (N, H, 2), c (N, H)."""
        cT, sT = np.cos(X[:, 2])[:, None], np.sin(X[:, 2])[:, None]
        tx, ty = X[:, 0:1], X[:, 1:2]

        def tr(V):
            dx, dy = V[None, :, 0] - tx, V[None, :, 1] - ty
            return np.stack([cT * dx + sT * dy, -sT * dx + cT * dy], axis=-1)

        out = []
        for V, Vn, n, c in zip(self.V, self.Vn, self.n, self.c, strict=True):
            nT = np.stack([cT * n[None, :, 0] + sT * n[None, :, 1],
                           -sT * n[None, :, 0] + cT * n[None, :, 1]], -1)
            cTn = c[None, :] - (n[None, :, 0] * tx + n[None, :, 1] * ty)
            out.append((tr(V), tr(Vn), nT, cTn))
        return out

    def fixed(self) -> list:
        """The pieces as (A, B, n, c) tuples with a leading dimension 1 (a fixed frame)."""
        return [(V[None], Vn[None], n[None], c[None])
                for V, Vn, n, c in zip(self.V, self.Vn, self.n, self.c, strict=True)]


def overlap_integrals(P_fixed: list, C_moving: list) -> np.ndarray:
    """Area and first moments (N, 3) of (∪ P_k) ∩ (∪ C_l) for convex CCW pieces given as
    (A, B, n, c) edge/half-plane tuples (P: fixed, leading dim 1; C: per hypothesis, N).
    Pieces of each union must have disjoint interiors; the integrals then add up exactly
    (shared internal edges cancel)."""
    N = C_moving[0][0].shape[0]
    acc = np.zeros((N, 3))
    for Pa, Pb, nP, cP in P_fixed:
        for Ca, Cb, nC, cC in C_moving:
            acc += _clipped_integrals(Pa, Pb, nC, cC, True)  # ∂P_k inside C_l
            acc += _clipped_integrals(Ca, Cb, nP, cP, False)  # ∂C_l inside P_k
    return acc


def inside_any_numpy(pts: np.ndarray, pieces: list, strict: bool = True) -> np.ndarray:
    """(N, M) points (strictly) inside any of the per-hypothesis convex pieces (A, B, n, c)."""
    inside = np.zeros(pts.shape[:2], bool)
    tol = -1e-12 if strict else 1e-12
    for _, _, n, c in pieces:
        nx, ny = n[:, None, :, 0], n[:, None, :, 1]
        f = pts[..., 0, None] * nx + pts[..., 1, None] * ny - c[:, None, :]
        inside |= np.all(f < tol * np.hypot(nx, ny), axis=-1)
    return inside


def _inside_any(pts: np.ndarray, pieces: list, strict: bool = True) -> np.ndarray:
    """:func:`inside_any_numpy` by a compiled loop."""
    pts = np.ascontiguousarray(pts, dtype=np.float64)
    inside = np.zeros(pts.shape[:2], bool)
    tol = -1e-12 if strict else 1e-12
    for _, _, n, c in pieces:
        _inside_kernel(pts, np.ascontiguousarray(n, dtype=np.float64),
                       np.ascontiguousarray(c, dtype=np.float64), tol, inside)
    return inside


@njit(cache=True, error_model="numpy")
def _inside_kernel(pts, n, c, tol, inside):
    """inside |= every half-plane n·p - c < tol |n| of one convex piece (per hypothesis)."""
    for i in range(pts.shape[0]):
        ih = min(i, n.shape[0] - 1)
        for m in range(pts.shape[1]):
            if inside[i, m]:
                continue
            x, y = pts[i, m, 0], pts[i, m, 1]
            ok = True
            for h in range(n.shape[1]):
                nx, ny = n[ih, h, 0], n[ih, h, 1]
                if not (x * nx + y * ny - c[ih, h] < tol * math.hypot(nx, ny)):
                    ok = False
                    break
            inside[i, m] = ok


def polygon_segments(poly) -> np.ndarray:
    """Boundary segments (S, 4) (x0, y0, x1, y1) of a shapely polygon, every ring (exterior
    and holes)."""
    rings = [poly.exterior, *poly.interiors]
    segs = [np.concatenate([c[:-1], c[1:]], axis=1)
            for c in (np.asarray(r.coords, dtype=np.float64)[:, :2] for r in rings)]
    return np.ascontiguousarray(np.concatenate(segs))


def distance_to_polygon(pts: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """Planar distance (P,) [m] of points (P, 2) to the polygon of boundary segments ``segs``
    (:func:`polygon_segments`): 0 inside or on it, else the nearest segment's distance (the
    arithmetic of ``shapely.distance``, compiled)."""
    out = np.empty(len(pts))
    _distance_kernel(np.ascontiguousarray(pts, dtype=np.float64), segs, out)
    return out


@njit(cache=True, error_model="numpy")
def _distance_kernel(pts, segs, out):
    """out[i] = 0 where point i is inside (even-odd crossings), else min point-segment
    distance (GEOS's pointToSegment formula)."""
    for i in range(pts.shape[0]):
        px, py = pts[i, 0], pts[i, 1]
        inside = False
        best = np.inf
        for k in range(segs.shape[0]):
            ax, ay, bx, by = segs[k, 0], segs[k, 1], segs[k, 2], segs[k, 3]
            if (ay > py) != (by > py) and px < (bx - ax) * (py - ay) / (by - ay) + ax:
                inside = not inside
            dx, dy = bx - ax, by - ay
            len2 = dx * dx + dy * dy
            r = ((px - ax) * dx + (py - ay) * dy) / len2 if len2 > 0 else 0.0
            if r <= 0.0:
                d = math.sqrt((px - ax) * (px - ax) + (py - ay) * (py - ay))
            elif r >= 1.0:
                d = math.sqrt((px - bx) * (px - bx) + (py - by) * (py - by))
            else:
                d = abs(((ay - py) * dx - (ax - px) * dy) / len2) * math.sqrt(len2)
            best = min(best, d)
        out[i] = 0.0 if inside or best == 0.0 else best


def support_directions(U: int) -> np.ndarray:
    """U unit directions (U, 2), evenly spread, offset by 0.1 rad so that axis-aligned edges do
    not tie."""
    ang = 0.1 + np.arange(U) * (2 * np.pi / U)
    return np.stack([np.cos(ang), np.sin(ang)], 1)


def extreme_points_numpy(pts: np.ndarray, mask: np.ndarray,
                         U: int) -> tuple[np.ndarray, np.ndarray]:
    """For each hypothesis, the points of ``pts`` (N, C, 2) [mask (N, C)] extreme along U
    evenly spread directions: (N, U, 2) and a (N, U) mask (False where no point exists). Their
    convex hull approximates (from inside) the hull of the point set."""
    u = support_directions(U)
    sc = np.where(mask[..., None], pts @ u.T, -np.inf)  # (N, C, U)
    j = np.argmax(sc, axis=1)  # (N, U)
    ext = np.take_along_axis(pts, j[..., None], axis=1)
    return ext, np.isfinite(np.take_along_axis(sc, j[:, None, :], axis=1)[:, 0, :])


@njit(cache=True, error_model="numpy")
def _extreme_kernel(pts, mask, u, ext, ok):
    """Kernel of :func:`extreme_points`: the first point of largest projection per direction."""
    for i in range(pts.shape[0]):
        for k in range(u.shape[0]):
            best, j = -np.inf, 0
            for m in range(pts.shape[1]):
                if mask[i, m]:
                    v = pts[i, m, 0] * u[k, 0] + pts[i, m, 1] * u[k, 1]
                    if v > best:
                        best, j = v, m
            ext[i, k, 0], ext[i, k, 1] = pts[i, j, 0], pts[i, j, 1]
            ok[i, k] = best > -np.inf


def extreme_points(pts: np.ndarray, mask: np.ndarray, U: int) -> tuple[np.ndarray, np.ndarray]:
    """For each hypothesis, the points of ``pts`` (N, C, 2) [mask (N, C)] extreme along U
    evenly spread directions: (N, U, 2) and a (N, U) mask (False where no point exists); a
    compiled :func:`extreme_points_numpy`."""
    pts = np.ascontiguousarray(pts, dtype=np.float64)
    N = pts.shape[0]
    ext, ok = np.empty((N, U, 2)), np.empty((N, U), dtype=np.bool_)
    _extreme_kernel(pts, np.ascontiguousarray(mask, dtype=np.bool_), support_directions(U),
                    ext, ok)
    return ext, ok


def _inside_footprint(P_fixed: list, F_moving: list) -> np.ndarray:
    """(N,) every vertex of the fixed pieces inside (or on) the moving pieces, per hypothesis."""
    N = F_moving[0][0].shape[0]
    ok = np.ones(N, bool)
    for Pa, _, _, _ in P_fixed:
        ok &= np.all(_inside_any(np.broadcast_to(Pa, (N,) + Pa.shape[1:]), F_moving, strict=False),
                     axis=1)
    return ok


def overlap_with_outline(P_fixed: list, F_moving: list, top_moving: list, top_outline: list):
    """Integrals of P ∩ F and P ∩ top (each (N, 3), as :func:`overlap_integrals`) and the
    vertices of P ∩ (F \\ top) as candidate points (N, C, 2) with a mask: ends of P's edges
    inside F but not inside the pocket, ends of F's edges inside P, ends of the pocket
    outline's edges inside P (the pieces' edges are split at the outline's vertices, so an edge
    is either on the outline or internal)."""
    N = F_moving[0][0].shape[0]
    I_F, I_top = np.zeros((N, 3)), np.zeros((N, 3))
    pts, oks = [], []
    # fast path: the whole peg inside the (convex) footprint for every hypothesis, the usual case
    inside_F = bool(np.all(_inside_footprint(P_fixed, F_moving))) and len(F_moving) == 1
    for Pa, Pb, nP, cP in P_fixed:
        if inside_F:
            I_F += _clipped_integrals(Pa, Pb, np.zeros((1, 1, 2)), np.ones((1, 1)),
                                      True)  # no clipping
            p1 = np.broadcast_to(Pa, (N,) + Pa.shape[1:])
            pts.append(p1)
            oks.append(~_inside_any(p1, top_moving))
        for Ca, Cb, nC, cC in ([] if inside_F else F_moving):
            I1, p1, k1 = _clipped_integrals(Pa, Pb, nC, cC, True, endpoints=True)
            I2, p2, k2 = _clipped_integrals(Ca, Cb, nP, cP, False, endpoints=True)
            I_F += I1 + I2
            pts += [p1, p2]
            oks += [k1 & ~_inside_any(p1, top_moving), k2]
        for (Ca, Cb, nC, cC), on in zip(top_moving, top_outline, strict=True):
            I_top += _clipped_integrals(Pa, Pb, nC, cC, True)
            I2, p2, k2 = _clipped_integrals(Ca, Cb, nP, cP, False, endpoints=True)
            I_top += I2
            pts.append(p2[:, np.concatenate([on, on])])
            oks.append(k2[:, np.concatenate([on, on])])
    return I_F, I_top, np.concatenate(pts, axis=1), np.concatenate(oks, axis=1)


def _ccw_pieces(poly) -> list:
    """Convex partition of a polygon into CCW vertex arrays (k, 2)."""
    from bctoolkit.geometry.convex import convex_partition

    ccw = shapely.geometry.polygon.orient(poly, 1.0)
    return [np.asarray(v, float) for v in convex_partition(ccw)]


@dataclass
class _TopFaceOverlap:
    """The peg footprints' overlap with the block's top face, per hypothesis (N): whether the
    peg lands on it (``on_top``), its centroid ``cop_top_O`` (N, 2) in O, the patch outline
    ``patch_O`` (N, U, 2) with ``patch_ok``; the footprint's area inside the pocket
    ``a_pocket`` (clip method) or the footprints ``pegs`` (shapely method)."""

    on_top: np.ndarray
    cop_top_O: np.ndarray
    patch_O: np.ndarray
    patch_ok: np.ndarray
    a_pocket: np.ndarray | None = None
    pegs: np.ndarray | None = None


@dataclass
class _ToolPoses:
    """Per-hypothesis planar tool poses ``p`` (N, 3), their rotations ``R`` (N, 3, 3) and the
    peg footprint's centroid in W ``c_W`` (N, 2)."""

    p: np.ndarray
    R: np.ndarray
    c_W: np.ndarray

    def take(self, idx: np.ndarray) -> _ToolPoses:
        return _ToolPoses(self.p[idx], self.R[idx], self.c_W[idx])


def _scatter_predictions(parts: list, groups: list, n: int) -> ContactPrediction:
    """One prediction of n hypotheses from predictions of the index groups ``groups``."""
    M = parts[0].points_W.shape[1]
    T = parts[0].X_WT_traj.shape[1]
    c, z, v = np.zeros(n, bool), np.zeros(n), np.zeros(n, bool)
    pts, m, X = np.zeros((n, M, 3)), np.zeros((n, M), bool), np.zeros((n, T, 4, 4))
    for pr, g in zip(parts, groups, strict=True):
        c[g], z[g], v[g] = pr.in_contact, pr.stop_z, pr.valid
        pts[g], m[g], X[g] = pr.points_W, pr.mask, pr.X_WT_traj
    return ContactPrediction(c, z, pts, m, v, X)


@register("contact_model", "quasistatic")
class QuasiStaticContactModel(ContactModel):
    """Geometric guarded dip: vertical descent of the extruded peg onto the block's height field."""

    class Config(PluginConfig):
        kind: Literal["quasistatic"] = "quasistatic"
        penetration: float = Field(
            0.0, ge=0, description="m the stop is below first contact (model compliance)")
        area_tol: float = Field(1e-8, gt=0,
                                description="m²; smaller overlaps do not count as contact")
        patch_points: int = Field(16, ge=0, description="U: points outlining the contact patch "
                                  "(extreme along U directions) after the centre of pressure; "
                                  "0: none")
        traj_samples: int = Field(16, ge=2, description="K: simulated poses on the descent grid")
        method: Literal["auto", "clip", "shapely"] = Field(
            "auto", description="clip: vectorised convex-piece clipping (Green's theorem), fast "
            "for profiles with few edges; shapely: GEOS polygon intersections (reference, better "
            "for many-edge profiles); auto: clip when Σ edge pairs <= clip_max_pairs")
        clip_max_pairs: int = Field(2000, ge=0,
                                    description="auto: edge-pair budget of the clip method")

    def __init__(self, cfg: Config, task):
        self.cfg = cfg
        self.task = task
        g = task.geometry
        self._peg = shapely.geometry.polygon.orient(g.peg_profile, sign=1.0)
        self._V = np.asarray(self._peg.exterior.coords, dtype=np.float64)  # closed ring (V+1, 2)
        self._peg_area = float(self._peg.area)
        self._peg_centroid = np.asarray(self._peg.centroid.coords[0])
        c = float(g.chamfer)
        self._c = c
        self._pocket = g.pocket_profile
        self._pocket_segs = polygon_segments(g.pocket_profile)
        top = g.pocket_top  # the pocket at the top face (grown by the chamfer)
        self._B = g.block_footprint.difference(top)  # top face at z = 0 (O)
        self._band = top.difference(g.pocket_profile) if c > 0 else None
        self._F = g.block_footprint
        for geom in (self._B, self._pocket, self._F) + ((self._band,) if c > 0 else ()):
            shapely.prepare(geom)
        self._P_pieces = ConvexPieces(_ccw_pieces(self._peg))  # in T
        self._F_pieces = ConvexPieces(_ccw_pieces(g.block_footprint))  # in O
        self._top_pieces = ConvexPieces(_ccw_pieces(top), top)
        self._pocket_pieces = (self._top_pieces if c == 0
                               else ConvexPieces(_ccw_pieces(g.pocket_profile)))
        E = sum(len(p) for p in self._P_pieces.V)
        H = sum(len(p) for p in self._F_pieces.V + self._top_pieces.V
                + (self._pocket_pieces.V if c > 0 else []))
        self.method = cfg.method if cfg.method != "auto" else (
            "clip" if 2 * E * H <= cfg.clip_max_pairs else "shapely")

    # ------------------------------------------------------------------ geometry
    def _tools(self, actions: list, n: int) -> _ToolPoses:
        """The planar tool poses of ``actions``, each repeated for ``n`` hypotheses (action-major),
        computed per action exactly as a single-action call does."""
        pc = self._peg_centroid
        p, R, c_W = [], [], []
        for a in actions:
            p_WT = self.task.probe_tool_pose(a)
            c, s_ = np.cos(p_WT[2]), np.sin(p_WT[2])
            p.append(p_WT)
            R.append(rotz(p_WT[2]))
            c_W.append([p_WT[0] + c * pc[0] - s_ * pc[1], p_WT[1] + s_ * pc[0] + c * pc[1]])
        def rep(x):
            return np.repeat(np.asarray(x, float), n, axis=0)

        return _ToolPoses(rep(p), rep(R), rep(c_W))

    def _footprints(self, poses: np.ndarray, p_WT: np.ndarray) -> np.ndarray:
        """Peg footprint vertex rings (N, V+1, 2) in O for tool poses p_WT (N, 3)."""
        return apply_planar(relative(poses, p_WT), self._V[None])

    def footprints_O(self, poses: np.ndarray, action: ProbeAction) -> np.ndarray:
        """Peg footprint vertex rings (N, V+1, 2) in each hypothesis' O frame."""
        p_WT = self.task.probe_tool_pose(action)
        return self._footprints(poses, p_WT[None, :])

    def entry_alternative(self, poses, action: ProbeAction, pred: ContactPrediction):
        """The outcome this rigid model rules out but a compliant world shows: a peg that
        overhangs the rim slightly slides into the pocket. Returns (d (N,), alt): d [m] is the
        largest distance of a footprint vertex from the pocket profile for hypotheses predicted
        to stop on the top face or the chamfer (inf elsewhere: no alternative); alt is the
        prediction had the peg entered the pocket (floor contact at the peg's centroid, or the
        max displacement). The joint likelihood mixes the two (``slip_overhang``)."""
        poses = as_poses(poses)
        return self._entry(poses, self._tools([action], len(poses)), pred)

    def entry_alternative_actions(self, poses, actions: list, pred: ContactPrediction):
        """:meth:`entry_alternative` for every action at once: ``pred`` is
        :meth:`simulate_actions`' (A·K hypotheses, action-major); (d (A·K,), alt)."""
        poses = as_poses(poses)
        return self._entry(np.tile(poses, (len(actions), 1)), self._tools(actions, len(poses)),
                           pred)

    def _entry(self, poses, tools: _ToolPoses, pred: ContactPrediction):
        """:meth:`entry_alternative` for hypotheses with their own tool poses."""
        N = poses.shape[0]
        task, g = self.task, self.task.geometry
        hole_z = task.hole_z
        z0 = hole_z + task.approach_height
        z_low = z0 - task.max_displacement
        top = pred.in_contact & pred.mask[:, 0] & (pred.points_W[:, 0, 2] > hole_z - self._c - 1e-9)
        d = np.full(N, np.inf)
        idx = np.flatnonzero(top)
        if len(idx):
            ring = self._footprints(poses[idx], tools.p[idx])[:, :-1]  # (n, V, 2)
            dist = distance_to_polygon(ring.reshape(-1, 2), self._pocket_segs)
            d[idx] = dist.reshape(ring.shape[:2]).max(axis=1)
        z_floor = hole_z - float(g.pocket_depth)
        in_c = np.full(N, z_floor >= z_low)
        stop_z = np.maximum(np.where(in_c, z_floor - self.cfg.penetration, z_low), z_low)
        pts = np.zeros((N, 1, 3))
        pts[:, 0, :2] = tools.c_W
        pts[:, 0, 2] = z_floor
        X_traj = descent_trajectory(tools.p, z0, stop_z, task.max_displacement,
                                    self.cfg.traj_samples, tools.R)
        alt = ContactPrediction(in_c, stop_z, pts, in_c[:, None].copy(), pred.valid.copy(), X_traj)
        return d, alt

    def simulate(self, poses, action: ProbeAction) -> ContactPrediction:
        """The guarded dip under each hypothesis (module docstring): where the peg lands on the
        height field, its stop height, and the contact points in W (point 0 the centre of
        pressure, 1..U the patch outline)."""
        poses = as_poses(poses)
        return self._simulate(poses, self._tools([action], len(poses)))

    def simulate_actions(self, poses, actions: list) -> ContactPrediction:
        """Every hypothesis (K, 3) under every action in one batch: a prediction of A·K
        hypotheses, action-major (rows a·K .. a·K + K - 1 are ``simulate(poses, actions[a])``,
        bit for bit: an action whose footprints all lie inside the block takes the fast path
        of :func:`overlap_with_outline` exactly as its own call would)."""
        poses = as_poses(poses)
        K, A = len(poses), len(actions)
        P, tools = np.tile(poses, (A, 1)), self._tools(actions, K)
        groups = [np.arange(A * K)]
        if self.method == "clip" and self.cfg.patch_points:
            X_OT = relative(P, tools.p)
            inside = _inside_footprint(self._P_pieces.fixed(), self._F_pieces.to_frame(X_OT))
            fast = np.repeat(inside.reshape(A, K).all(axis=1), K)
            groups = [g for g in (np.flatnonzero(fast), np.flatnonzero(~fast)) if len(g)]
        if len(groups) == 1:
            return self._simulate(P, tools)
        parts = [self._simulate(P[g], tools.take(g)) for g in groups]
        return _scatter_predictions(parts, groups, A * K)

    def _simulate(self, poses, tools: _ToolPoses) -> ContactPrediction:
        """:meth:`simulate` for hypotheses with their own tool poses (N, 3)."""
        task, cfg = self.task, self.cfg
        X_OT = relative(poses, tools.p)
        if self.method == "clip":
            top = self._top_face_overlap_clip(X_OT)
        else:
            top = self._top_face_overlap_shapely(
                shapely.polygons(self._footprints(poses, tools.p)))
        h_O, cop_O = self._landing(poses, tools.p, X_OT, top)
        z0 = task.hole_z + task.approach_height
        z_low = z0 - task.max_displacement
        z_contact = task.hole_z + h_O
        in_contact = z_contact >= z_low
        stop_z = np.where(in_contact, z_contact - cfg.penetration, z_low)
        stop_z = np.maximum(stop_z, z_low)
        pts_O, mask = self._contact_points_O(poses, tools.p, top, h_O, cop_O, in_contact)
        pts_W = np.empty_like(pts_O)
        pts_W[..., :2] = apply_planar(poses, pts_O[..., :2])
        pts_W[..., 2] = pts_O[..., 2] + task.hole_z
        X_traj = descent_trajectory(tools.p, z0, stop_z, task.max_displacement,
                                    cfg.traj_samples, tools.R)
        return ContactPrediction(in_contact, stop_z, pts_W, mask, np.ones(len(poses), bool),
                                 X_traj)

    def _top_face_overlap_clip(self, X_OT: np.ndarray) -> _TopFaceOverlap:
        """Peg ∩ top face by convex-piece clipping: the overlap integrals give its area and
        centroid, the clipped edges' ends the patch outline."""
        U, N = self.cfg.patch_points, len(X_OT)
        P_fixed = self._P_pieces.fixed()
        top_moving = self._top_pieces.to_frame(X_OT)
        patch_O, patch_ok = np.zeros((N, U, 2)), np.zeros((N, U), bool)
        if U:
            I_F, I_top, cand_T, cand_ok = overlap_with_outline(
                P_fixed, self._F_pieces.to_frame(X_OT), top_moving, self._top_pieces.on_outline)
            patch_O, patch_ok = extreme_points(apply_planar(X_OT, cand_T), cand_ok, U)
        else:
            I_F = overlap_integrals(P_fixed, self._F_pieces.to_frame(X_OT))
            I_top = overlap_integrals(P_fixed, top_moving)
        I_B = I_F - I_top  # peg ∩ top face
        a_top = I_B[:, 0]
        on_top = a_top > self.cfg.area_tol
        I_pocket = (I_top if self._c == 0
                    else overlap_integrals(P_fixed, self._pocket_pieces.to_frame(X_OT)))
        centroid_T = I_B[:, 1:] / np.where(on_top, a_top, 1.0)[:, None]
        cop_top_O = apply_planar(X_OT, centroid_T[:, None, :])[:, 0]
        return _TopFaceOverlap(on_top, cop_top_O, patch_O, patch_ok, a_pocket=I_pocket[:, 0])

    def _top_face_overlap_shapely(self, pegs: np.ndarray) -> _TopFaceOverlap:
        """Peg ∩ top face by GEOS polygon intersections of the footprints ``pegs`` (N,) in O:
        its area and centroid, its vertices for the patch outline."""
        U, N = self.cfg.patch_points, len(pegs)
        overlap = shapely.intersection(pegs, self._B)
        on_top = shapely.area(overlap) > self.cfg.area_tol
        cop_top_O = np.zeros((N, 2))
        if np.any(on_top):
            cop_top_O[on_top] = shapely.get_coordinates(
                shapely.centroid(overlap[on_top])).reshape(-1, 2)
        patch_O, patch_ok = np.zeros((N, U, 2)), np.zeros((N, U), bool)
        if U:
            xy, idx = shapely.get_coordinates(overlap, return_index=True)
            count = np.bincount(idx, minlength=N)
            C = max(1, int(count.max()) if len(count) else 1)
            cand = np.zeros((N, C, 2))
            ok = np.zeros((N, C), bool)
            pos = np.arange(len(idx)) - np.repeat(np.cumsum(count) - count, count)
            cand[idx, pos] = xy
            ok[idx, pos] = True
            patch_O, patch_ok = extreme_points(cand, ok, U)
        return _TopFaceOverlap(on_top, cop_top_O, patch_O, patch_ok, pegs=pegs)

    def _landing(self, poses, p_WT, X_OT: np.ndarray, top: _TopFaceOverlap):
        """Height h_O (N,) [m, O] where the peg lands and the centre of pressure cop_O (N, 2):
        the top face (0, the overlap's centroid), else the pocket floor when the whole
        footprint is inside the pocket, else the chamfer band (its highest footprint vertex),
        else the table (both at the footprint's centroid)."""
        g = self.task.geometry
        N = len(X_OT)
        cop_O = apply_planar(X_OT, self._peg_centroid[None, None, :])[:, 0]  # floor / table
        h_O = np.full(N, -float(g.block_height))  # table
        rest = ~top.on_top
        if np.any(rest):
            if top.a_pocket is not None:
                a_pocket = top.a_pocket[rest]
            else:
                a_pocket = shapely.area(shapely.intersection(top.pegs[rest], self._pocket))
            in_pocket = a_pocket >= self._peg_area - self.cfg.area_tol
            idx = np.flatnonzero(rest)
            h_O[idx[in_pocket]] = -float(g.pocket_depth)
            on_band = idx[~in_pocket]
            if self._band is not None and len(on_band):
                pegs = top.pegs
                if pegs is None:
                    pegs = shapely.polygons(self._footprints(poses, p_WT))
                self._chamfer_landing(pegs[on_band], on_band, h_O, cop_O)
        if np.any(top.on_top):
            cop_O[top.on_top] = top.cop_top_O[top.on_top]
            h_O[top.on_top] = 0.0
        return h_O, cop_O

    def _chamfer_landing(self, pegs: np.ndarray, which: np.ndarray, h_O: np.ndarray,
                         cop_O: np.ndarray) -> None:
        """Footprints ``pegs`` (n,) over the chamfer band land on their vertex highest on the
        45° chamfer (height dist(p, pocket) - c): set h_O and cop_O at ``which`` (n,)."""
        band = shapely.intersection(pegs, self._band)
        hit = shapely.area(band) > self.cfg.area_tol
        for k in np.flatnonzero(hit):  # few hypotheses lie exactly on the chamfer
            xy = shapely.get_coordinates(band[k])
            d = shapely.distance(shapely.points(xy), self._pocket)
            j = int(np.argmax(d))
            h_O[which[k]] = min(0.0, float(d[j]) - self._c)
            cop_O[which[k]] = xy[j]

    def _contact_points_O(self, poses, p_WT, top: _TopFaceOverlap, h_O: np.ndarray,
                          cop_O: np.ndarray, in_contact: np.ndarray):
        """Contact points (N, 1 + U, 3) in O and their mask: the centre of pressure, then the
        patch outline: the overlap's on the top face, the whole footprint's on the floor or
        table, none on the chamfer (a point contact)."""
        U, N = self.cfg.patch_points, len(poses)
        pts_O = np.zeros((N, 1 + U, 3))
        mask = np.zeros((N, 1 + U), dtype=bool)
        pts_O[:, 0, :2] = cop_O
        pts_O[:, :, 2] = h_O[:, None]
        mask[:, 0] = in_contact
        if U:
            patch_O, patch_ok = top.patch_O, top.patch_ok
            on_floor = (in_contact & ~top.on_top
                        & (h_O <= -float(self.task.geometry.pocket_depth) + 1e-12))
            if np.any(on_floor):
                ring = self._footprints(poses[on_floor], p_WT[on_floor])[:, :-1]
                ext, ok = extreme_points(ring, np.ones(ring.shape[:2], bool), U)
                patch_O[on_floor], patch_ok[on_floor] = ext, ok
            keep = in_contact & (top.on_top | on_floor)
            pts_O[:, 1:, :2] = patch_O
            mask[:, 1:] = patch_ok & keep[:, None]
        return pts_O, mask
