"""Exact convex decomposition of the hole block (block minus pocket) into convex prisms,
for Drake point contact (which treats a ``Mesh`` as its convex hull).

2-D (``ring_partition``): the region between the convex hull of the pocket and the (convex)
footprint is cut by "spokes", rays from each hull vertex along its outward bisector to the
footprint boundary: one convex piece behind every hull edge, as thick as the edge is long,
extending straight out to the block side (what point contact wants: a point pushed through a
pocket wall ends up in the piece behind that wall, whose nearest face is the wall). The
small regions hull − pocket (between teeth) and any non-convex case are triangulated
(constrained Delaunay, shapely) and merged greedily across shared diagonals while the union
stays convex (Hertel–Mehlhorn: at most 4× the optimal piece count). 3-D pieces (all exact,
disjoint up to shared faces):
- the floor slab: footprint × [-block_height, -pocket_depth] (footprint pieces);
- the wall prisms: (footprint − pocket) pieces × [-pocket_depth, -c];
- with a rim chamfer c > 0: (footprint − pocket_top) pieces × [-c, 0] and, per pocket
  edge, the wedge under its chamfer face (hull of the edge's trapezoid between the pocket
  ring at z = -c and the mitre-grown ring, plus the grown edge at z = 0).
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon

from bctoolkit.core.errors import GeometryError
from bctoolkit.geometry.planar import ring

__all__ = ["convex_partition", "ring_partition", "block_pieces", "is_convex", "pieces_contain"]


def _cross(o, a, b):
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def is_convex(v: np.ndarray, tol: float = 1e-12) -> bool:
    """True if the CCW ring ``v`` (V, 2) is convex (collinear vertices allowed)."""
    n = len(v)
    return all(_cross(v[i - 1], v[i], v[(i + 1) % n]) >= -tol for i in range(n))


def _drop_collinear(v: list, tol: float = 1e-14) -> list:
    out = list(v)
    changed = True
    while changed and len(out) > 3:
        changed = False
        for i in range(len(out)):
            if abs(_cross(out[i - 1], out[i], out[(i + 1) % len(out)])) <= tol:
                del out[i]
                changed = True
                break
    return out


def convex_partition(region: Polygon) -> list[np.ndarray]:
    """Convex CCW polygons (list of (k, 2) arrays) whose union is ``region`` (holes allowed)
    and whose interiors are disjoint."""
    tris = shapely.constrained_delaunay_triangles(region)
    pieces: list[list[tuple]] = []
    for t in tris.geoms:
        c = [tuple(map(float, p)) for p in np.asarray(t.exterior.coords)[:-1]]
        if _cross(*c) < 0:
            c = c[::-1]
        if abs(_cross(*c)) > 0:
            pieces.append(c)
    total = sum(Polygon(p).area for p in pieces)
    if abs(total - region.area) > 1e-9 * max(region.area, 1e-12) + 1e-15:
        raise GeometryError(
            f"convex decomposition: triangulation area {total} != region area {region.area}")

    def edge_map(ps):
        m = {}
        for k, p in enumerate(ps):
            if p is None:
                continue
            for i in range(len(p)):
                m[(p[i], p[(i + 1) % len(p)])] = k
        return m

    alive: list = list(pieces)
    merged = True
    while merged:
        merged = False
        em = edge_map(alive)
        # try long diagonals first: removing them tends to give fewer, fatter pieces
        cands = sorted(((a, b) for (a, b), k in em.items() if (b, a) in em and em[(b, a)] != k),
                       key=lambda e: -np.hypot(e[0][0] - e[1][0], e[0][1] - e[1][1]))
        for a, b in cands:
            ka, kb = em.get((a, b)), em.get((b, a))
            if ka is None or kb is None or ka == kb or alive[ka] is None or alive[kb] is None:
                continue
            A, B = alive[ka], alive[kb]
            ia, ib = A.index(b), B.index(a)  # A has edge a->b, B has b->a
            # walk A starting at b until a, then B starting at a (after a) until b (exclusive)
            seq = [A[(ia + i) % len(A)] for i in range(len(A))]  # b ... a
            seqB = [B[(ib + i) % len(B)] for i in range(len(B))]  # a ... b
            poly = seq + seqB[1:-1]
            if is_convex(np.asarray(poly)):
                alive[ka] = _drop_collinear(poly)
                alive[kb] = None
                merged = True
                em = edge_map(alive)
        alive = [p for p in alive if p is not None]
    return [np.asarray(p, dtype=np.float64) for p in alive]


def _spokes(footprint: Polygon, hull: Polygon) -> list[np.ndarray] | None:
    """Convex pieces of footprint − hull (both convex) cut by the hull's vertex bisector
    rays; None if the construction does not tile the region (then use CDT + merging)."""
    from bctoolkit.geometry.planar import edge_normals

    F, H = ring(footprint), np.asarray(_drop_collinear([tuple(p) for p in ring(hull)]))
    if not is_convex(F) or len(H) < 3:
        return None
    mF = edge_normals(F)
    cF = np.einsum("ij,ij->i", mF, F)
    nH = edge_normals(H)
    bis = nH + np.roll(nH, 1, axis=0)
    bis /= np.linalg.norm(bis, axis=1, keepdims=True)
    hits, kk = [], []
    for p, b in zip(H, bis, strict=True):
        den = mF @ b
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(den > 1e-12, (cF - mF @ p) / den, np.inf)
        k = int(np.argmin(s))
        hits.append(p + s[k] * b)
        kk.append(k)
    pieces = []
    nF = len(F)
    for i in range(len(H)):
        j = (i + 1) % len(H)
        poly = [tuple(H[i]), tuple(hits[i])]
        k = kk[i]
        while k != kk[j]:
            k = (k + 1) % nF
            poly.append(tuple(F[k]))
            if len(poly) > nF + 4:
                return None
        poly += [tuple(hits[j]), tuple(H[j])]
        dedup = [q for t, q in enumerate(poly) if np.hypot(*np.subtract(q, poly[t - 1])) > 1e-12]
        dedup = _drop_collinear(dedup)
        v = np.asarray(dedup)
        if len(v) < 3 or not is_convex(v):
            return None
        pieces.append(v)
    area = sum(Polygon(v).area for v in pieces)
    if abs(area - (footprint.area - hull.area)) > 1e-9 * footprint.area:
        return None
    return pieces


def ring_partition(footprint: Polygon, pocket: Polygon) -> list[np.ndarray]:
    """Convex pieces of footprint − pocket: spokes outside the pocket's convex hull, CDT +
    merging inside it (see the module docstring)."""
    hull = pocket.convex_hull
    spokes = _spokes(footprint, hull)
    if spokes is None:
        return convex_partition(Polygon(ring(footprint), [ring(pocket)[::-1]]))
    rest = hull.difference(pocket)
    parts = [] if rest.is_empty else list(shapely.get_parts(rest))
    for part in parts:
        if part.geom_type == "Polygon" and part.area > 1e-14:
            spokes += convex_partition(part)
    return spokes


def _prism(v2: np.ndarray, z0: float, z1: float) -> np.ndarray:
    k = len(v2)
    return np.concatenate([np.c_[v2, np.full(k, z0)], np.c_[v2, np.full(k, z1)]], axis=0)


def block_pieces(footprint: Polygon, pocket: Polygon, pocket_top: Polygon,
                 block_height: float, pocket_depth: float, chamfer: float) -> list[np.ndarray]:
    """Vertex arrays (k, 3) in O of convex pieces whose union is the hole block."""
    H, d, c = block_height, pocket_depth, chamfer
    out = [_prism(p, -H, -d) for p in convex_partition(footprint)]
    out += [_prism(p, -d, -c if c > 0 else 0.0) for p in ring_partition(footprint, pocket)]
    if c > 0:
        out += [_prism(p, -c, 0.0) for p in ring_partition(footprint, pocket_top)]
        P, Pt = ring(pocket), ring(pocket_top)
        Pn, Ptn = np.roll(P, -1, axis=0), np.roll(Pt, -1, axis=0)
        for i in range(len(P)):
            bot = np.array([P[i], Pn[i], Ptn[i], Pt[i]])
            out.append(np.concatenate([np.c_[bot, np.full(4, -c)],
                                       np.c_[np.array([Ptn[i], Pt[i]]), np.zeros(2)]], axis=0))
    return out


def pieces_contain(pieces: list[np.ndarray], points: np.ndarray, tol: float = 0.0) -> np.ndarray:
    """(M, P) bool: point m lies in convex piece p (within ``tol`` m of its half-spaces)."""
    from scipy.spatial import ConvexHull

    pts = np.asarray(points, dtype=np.float64)
    out = np.empty((len(pts), len(pieces)), dtype=bool)
    for k, v in enumerate(pieces):
        eq = ConvexHull(v).equations  # n·x + b ≤ 0 inside
        out[:, k] = np.all(pts @ eq[:, :3].T + eq[:, 3] <= tol, axis=1)
    return out
