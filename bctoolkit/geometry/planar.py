"""2-D polygon helpers (m, in the profile plane): validation, mitre offsets, vectorised
point-to-boundary distances. Polygons are shapely Polygons without holes, CCW exteriors."""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from bctoolkit.core.errors import GeometryError

__all__ = ["validate_outline", "drop_short_edges", "ring", "edge_normals", "mitre_offset",
           "round_offset", "boundary_distance", "contains", "box_sdf2", "ring_edges"]

MIN_AREA = 1e-8  # m² (0.01 mm²): below this a profile is degenerate
MIN_EDGE = 1e-6  # m


def ring(poly: Polygon) -> np.ndarray:
    """Exterior vertices (V, 2), CCW, without the closing duplicate."""
    return np.asarray(orient(poly, 1.0).exterior.coords, dtype=np.float64)[:-1]


def validate_outline(coords, field: str = "outline") -> Polygon:
    """A simple polygon from (V, 2) vertices [m]: finite, ≥ 3 distinct vertices, no
    self-intersection, positive area. Returns it CCW with collinear vertices removed."""
    a = np.asarray(coords, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 2:
        raise GeometryError(
            f"{field}: expected a list of [x, y] vertices in metres, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise GeometryError(f"{field}: contains NaN or inf; give finite [x, y] vertices in metres")
    if len(a) > 1 and np.allclose(a[0], a[-1]):
        a = a[:-1]
    # drop consecutive duplicates
    keep = np.ones(len(a), bool)
    if len(a) > 1:
        keep[1:] = np.linalg.norm(np.diff(a, axis=0), axis=1) > MIN_EDGE
    a = a[keep]
    if len(a) < 3:
        raise GeometryError(f"{field}: a polygon needs at least 3 distinct vertices, got {len(a)}")
    x, y = a[:, 0], a[:, 1]
    area = 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
    if area < MIN_AREA:
        raise GeometryError(
            f"{field}: degenerate polygon (area {area:.3g} m²: collinear or tiny); vertices "
            f"are in metres, e.g. [[0, 0], [0.02, 0], [0, 0.02]]")
    poly = Polygon(a)
    if not poly.is_valid:
        why = shapely.is_valid_reason(poly)
        raise GeometryError(
            f"{field}: the outline is not a simple polygon ({why}); list the vertices in order "
            f"around the boundary without crossing edges")
    ext = float(np.max(np.ptp(a, axis=0)))
    if ext > 1.0:
        raise GeometryError(
            f"{field}: the outline spans {ext:.3g} m; vertices are in metres (a peg is a few cm), "
            f"did you give millimetres?")
    poly = shapely.simplify(orient(poly, 1.0), 0.0)
    return orient(poly, 1.0)


def edge_normals(v: np.ndarray) -> np.ndarray:
    """Outward unit normals (V, 2) of the CCW ring's edges v[i] -> v[i+1]."""
    d = np.roll(v, -1, axis=0) - v
    n = np.stack([d[:, 1], -d[:, 0]], axis=1)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def mitre_offset(poly: Polygon, t: float, field: str = "clearance") -> Polygon:
    """Grow ``poly`` by ``t`` [m] with mitred corners: every edge moves out by exactly t along
    its normal, vertex i moves along its bisector, so vertex i of the result corresponds to
    vertex i of the input (ring order preserved). Raises if the offset is not simple."""
    v = ring(poly)
    if t == 0.0:
        return Polygon(v)
    n = edge_normals(v)
    n_prev = np.roll(n, 1, axis=0)  # normal of edge (i-1 -> i)
    den = 1.0 + np.einsum("ij,ij->i", n, n_prev)
    if np.any(den < 1e-6):
        raise GeometryError(f"{field}: the profile has a hairpin vertex; cannot offset it by {t} m")
    out = v + t * (n + n_prev) / den[:, None]
    p = Polygon(out)
    d0 = np.roll(v, -1, axis=0) - v
    d1 = np.roll(out, -1, axis=0) - out
    folded = np.einsum("ij,ij->i", d0, d1) <= 0.0
    if np.any(folded):
        k = int(np.argmax(folded))
        raise GeometryError(
            f"{field}: offsetting the profile by {t} m collapses its edge {k} (length "
            f"{np.linalg.norm(d0[k]):.3g} m at a concave corner); use a smaller {field} or a "
            f"profile with longer edges there")
    if not p.is_valid or (t > 0 and not p.buffer(1e-12).contains(poly)):
        raise GeometryError(
            f"{field}: offsetting the profile by {t} m makes it self-intersect or fold over "
            f"({shapely.is_valid_reason(p)}); use a smaller {field} or a profile without "
            f"short edges/narrow notches")
    return p


def round_offset(poly: Polygon, t: float, max_turn: float = np.pi / 8,
                 field: str = "clearance") -> Polygon:
    """Grow ``poly`` by ``t`` [m] with rounded convex corners: each corner's arc is replaced
    by tangent chords (at most ``max_turn`` rad of turn each), so the result contains the
    exact Minkowski offset and every boundary point is between t and t/cos(max_turn/2) from
    ``poly``. Concave corners are mitred (exact)."""
    v = ring(poly)
    if t == 0.0:
        return Polygon(v)
    n = edge_normals(v)
    n_prev = np.roll(n, 1, axis=0)
    out = []
    for i in range(len(v)):
        a, b = n_prev[i], n[i]
        turn = float(np.arctan2(a[0] * b[1] - a[1] * b[0], a @ b))  # > 0: convex (CCW ring)
        k = max(1, int(np.ceil(turn / max_turn))) if turn > 0 else 1
        ang0 = np.arctan2(a[1], a[0])
        dirs = [np.array([np.cos(ang0 + j * turn / k), np.sin(ang0 + j * turn / k)])
                for j in range(k + 1)]
        dirs[-1] = b
        for u, w in zip(dirs[:-1], dirs[1:], strict=True):
            out.append(v[i] + t * (u + w) / (1.0 + u @ w))
    p = Polygon(out)
    if not p.is_valid or not p.contains(poly):
        raise GeometryError(
            f"{field}: offsetting the profile by {t} m makes it self-intersect "
            f"({shapely.is_valid_reason(p)}); use a smaller {field}")
    return p


def drop_short_edges(poly: Polygon, min_edge: float) -> Polygon:
    """Remove vertices until no edge is shorter than ``min_edge`` [m], each time deleting
    the endpoint of the shortest edge whose removal changes the area least."""
    v = [tuple(p) for p in ring(poly)]
    while len(v) > 3:
        a = np.asarray(v)
        L = np.linalg.norm(np.roll(a, -1, axis=0) - a, axis=1)
        k = int(np.argmin(L))
        if L[k] >= min_edge:
            break

        def tri(i, a=a):
            o, p, q = a[i - 1], a[i], a[(i + 1) % len(a)]
            return abs((p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0]))

        j = k if tri(k) <= tri((k + 1) % len(a)) else (k + 1) % len(a)
        del v[j]
    return validate_outline(v)


def contains(poly: Polygon, xy: np.ndarray) -> np.ndarray:
    """(M,) bool: points inside ``poly`` or on its boundary (shapely ``intersects_xy``;
    prepare the polygon with ``shapely.prepare`` for speed)."""
    xy = np.asarray(xy, dtype=np.float64)
    return shapely.intersects_xy(poly, xy[:, 0], xy[:, 1])


def boundary_distance(v, xy: np.ndarray, chunk: int = 8192) -> np.ndarray:
    """(M,) Euclidean distance [m] from points ``xy`` (M, 2) to the closed ring ``v`` (V, 2)
    (or its ``ring_edges(v)``), vectorised over points × edges."""
    a, ab, ab2 = v if isinstance(v, tuple) else ring_edges(v)
    xy = np.asarray(xy, dtype=np.float64)
    if len(xy) <= chunk:
        p = xy[:, None, :] - a[None]
        u = np.clip((p[..., 0] * ab[:, 0] + p[..., 1] * ab[:, 1]) / ab2, 0.0, 1.0)
        dx = p[..., 0] - u * ab[:, 0]
        dy = p[..., 1] - u * ab[:, 1]
        return np.sqrt(np.min(dx * dx + dy * dy, axis=1))
    return np.concatenate([boundary_distance((a, ab, ab2), xy[s:s + chunk], chunk)
                           for s in range(0, len(xy), chunk)])


def ring_edges(v: np.ndarray):
    """(start points (E, 2), edge vectors (E, 2), squared lengths (E,)) of the closed ring."""
    v = np.asarray(v, dtype=np.float64)
    ab = np.roll(v, -1, axis=0) - v
    return v, ab, np.einsum("ij,ij->i", ab, ab)


def box_sdf2(xy: np.ndarray, half: np.ndarray) -> np.ndarray:
    """(M,) signed distance [m] to the axis-aligned rectangle |x| ≤ hx, |y| ≤ hy."""
    q = np.abs(xy) - half
    return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(np.max(q, axis=1), 0.0)
