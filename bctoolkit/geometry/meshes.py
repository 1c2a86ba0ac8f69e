"""Triangle meshes of the hole block and the peg (trimesh, imported lazily), built directly
from the profile rings so that they are watertight, consistently wound with outward normals,
and share the exact vertices of the profiles (no re-meshing).

Hole block in O: top face z = 0, bottom z = -block_height, pocket floor z = -pocket_depth;
with a rim chamfer c > 0 the pocket outline at z = 0 is the pocket grown (mitred) by c and
the chamfer faces are planar quads from the grown ring at z = 0 down to the pocket ring at
z = -c. Peg in T: the peg profile extruded over z ∈ [0, peg_length].
"""

from __future__ import annotations

import io

import numpy as np
from shapely.geometry import Polygon

from bctoolkit.core.errors import GeometryError
from bctoolkit.geometry.planar import edge_normals, ring

__all__ = ["hole_block_mesh", "prism_mesh", "check_mesh", "mesh_to_obj", "load_user_mesh",
           "sample_surface", "mesh_distance"]


def _triangulate(outer: np.ndarray, holes=()) -> np.ndarray:
    """(K, 3, 2) triangles of a polygon with holes (earcut: no Steiner points)."""
    from trimesh.creation import triangulate_polygon

    poly = Polygon(outer, [h for h in holes])
    v, f = triangulate_polygon(poly, engine="earcut")
    return np.asarray(v, dtype=np.float64)[np.asarray(f)]


class _Soup:
    """Triangles with a desired outward direction each; wound to match it."""

    def __init__(self):
        self.tris: list[np.ndarray] = []

    def add(self, tri: np.ndarray, outward: np.ndarray):
        tri = np.asarray(tri, dtype=np.float64).reshape(-1, 3, 3)
        outward = np.broadcast_to(np.asarray(outward, dtype=np.float64), (len(tri), 3))
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        flip = np.einsum("ij,ij->i", n, outward) < 0
        tri = tri.copy()
        tri[flip] = tri[flip][:, [0, 2, 1]]
        self.tris.append(tri)

    def add_flat(self, tri2: np.ndarray, z: float, up: bool):
        t = np.concatenate([tri2, np.full(tri2.shape[:2] + (1,), z)], axis=2)
        self.add(t, (0.0, 0.0, 1.0 if up else -1.0))

    def add_band(self, lo: np.ndarray, z_lo: float, hi: np.ndarray, z_hi: float, sign: float):
        """Quads between ring ``lo`` at z_lo and ring ``hi`` at z_hi (same vertex count and
        order, CCW); outward = sign × the ring's outward edge normal."""
        lo_n = np.roll(lo, -1, axis=0)
        hi_n = np.roll(hi, -1, axis=0)
        n2 = edge_normals(lo) * sign
        out = np.concatenate([n2, np.zeros((len(lo), 1))], axis=1)
        L = lambda a, z: np.concatenate([a, np.full((len(a), 1), z)], axis=1)  # noqa: E731
        a, b, c, d = L(lo, z_lo), L(lo_n, z_lo), L(hi_n, z_hi), L(hi, z_hi)
        self.add(np.stack([a, b, c], axis=1), out)
        self.add(np.stack([a, c, d], axis=1), out)

    def mesh(self, what: str):
        import trimesh

        tri = np.concatenate(self.tris, axis=0)
        m = trimesh.Trimesh(vertices=tri.reshape(-1, 3),
                            faces=np.arange(len(tri) * 3).reshape(-1, 3),
                            process=True, validate=False)
        m.merge_vertices(digits_vertex=10)
        m.remove_unreferenced_vertices()
        check_mesh(m, what)
        _ = m.vertex_normals  # computed and cached for export
        return m


def check_mesh(m, what: str) -> None:
    """Raise :class:`GeometryError` unless ``m`` is watertight, consistently wound, outward."""
    if not m.is_watertight:
        raise GeometryError(
            f"{what}: mesh is not watertight ({len(m.faces)} faces); close its holes "
            f"(e.g. trimesh.repair.fill_holes) or give a closed solid")
    if not m.is_winding_consistent:
        raise GeometryError(f"{what}: mesh winding is inconsistent; fix the face orientation")
    if not m.volume > 0:
        raise GeometryError(f"{what}: mesh normals point inwards (volume {m.volume:.3g} m³); "
                            f"invert the faces")


def prism_mesh(poly: Polygon, z0: float, z1: float, what: str = "peg"):
    """The profile ``poly`` extruded over z ∈ [z0, z1] (watertight, outward)."""
    v = ring(poly)
    s = _Soup()
    tri = _triangulate(v)
    s.add_flat(tri, z0, up=False)
    s.add_flat(tri, z1, up=True)
    s.add_band(v, z0, v, z1, +1.0)
    return s.mesh(what)


def hole_block_mesh(footprint: Polygon, pocket: Polygon, pocket_top: Polygon,
                    block_height: float, pocket_depth: float, chamfer: float):
    """The hole block: ``footprint`` × [-H, 0] minus the pocket (``pocket`` × [-d, 0], with
    the chamfer band between ``pocket`` at z = -c and ``pocket_top`` at z = 0)."""
    F = ring(footprint)
    P = ring(pocket)
    Pt = ring(pocket_top) if chamfer > 0 else P
    if len(Pt) != len(P):
        raise GeometryError(
            "chamfer: the chamfered pocket outline lost vertices; use a smaller chamfer")
    H, d, c = block_height, pocket_depth, chamfer
    s = _Soup()
    s.add_flat(_triangulate(F, [Pt[::-1]]), 0.0, up=True)  # top face with the pocket opening
    s.add_flat(_triangulate(F), -H, up=False)  # bottom
    s.add_band(F, -H, F, 0.0, +1.0)  # outer walls
    if c > 0:
        s.add_band(P, -c, Pt, 0.0, -1.0)  # chamfer faces (outward = into the pocket)
    s.add_band(P, -d, P, -c if c > 0 else 0.0, -1.0)  # pocket walls
    s.add_flat(_triangulate(P), -d, up=True)  # pocket floor
    return s.mesh("hole block")


def mesh_to_obj(m) -> str:
    """Wavefront OBJ text with vertex normals (``vn``) and ``f v//vn`` faces (Drake needs them)."""
    v = np.asarray(m.vertices)
    vn = np.asarray(m.vertex_normals)
    f = np.asarray(m.faces) + 1
    buf = io.StringIO()
    buf.write("# bctoolkit geometry, metres\n")
    np.savetxt(buf, v, fmt="v %.9g %.9g %.9g")
    np.savetxt(buf, vn, fmt="vn %.6f %.6f %.6f")
    np.savetxt(buf, np.repeat(f, 2, axis=1), fmt="f %d//%d %d//%d %d//%d")
    return buf.getvalue()


def load_user_mesh(path: str, scale: float = 1.0, what: str = "hole_mesh_file"):
    """A user OBJ/STL mesh (in O, metres after ``scale``), checked watertight and outward."""
    import os

    import trimesh

    if not os.path.isfile(path):
        raise GeometryError(f"{what}: file {path!r} does not exist")
    try:
        m = trimesh.load(path, force="mesh", process=True)
    except Exception as e:  # trimesh raises many types for bad files
        raise GeometryError(
            f"{what}: cannot read {path!r} as a mesh ({e}); give an OBJ or STL file") from None
    if len(m.faces) == 0:
        raise GeometryError(f"{what}: {path!r} has no faces")
    m.apply_scale(float(scale))
    m.merge_vertices()
    check_mesh(m, f"{what} {path!r}")
    _ = m.vertex_normals
    return m


def sample_surface(m, n: int, rng: np.random.Generator):
    """(points (n, 3), normals (n, 3)): area-uniform samples on mesh ``m`` and the outward
    face normals there, deterministic given ``rng``."""
    if not isinstance(rng, np.random.Generator):
        raise GeometryError("rng: pass a numpy Generator (np.random.default_rng(seed))")
    n = int(n)
    area = np.asarray(m.area_faces, dtype=np.float64)
    fi = rng.choice(len(area), size=n, p=area / area.sum())
    u = rng.random((n, 2))
    flip = u.sum(axis=1) > 1.0
    u[flip] = 1.0 - u[flip]
    tri = np.asarray(m.triangles)[fi]
    pts = tri[:, 0] + u[:, :1] * (tri[:, 1] - tri[:, 0]) + u[:, 1:] * (tri[:, 2] - tri[:, 0])
    return pts, np.asarray(m.face_normals)[fi].copy()


def _seg_dist2(p, a, b):
    ab = b - a
    ab2 = np.maximum(np.einsum("tj,tj->t", ab, ab), 1e-300)
    t = np.clip(np.einsum("mtj,tj->mt", p - a[None], ab) / ab2, 0, 1)
    d = p - (a[None] + t[..., None] * ab[None])
    return np.einsum("mtj,mtj->mt", d, d)


def mesh_distance(triangles: np.ndarray, points: np.ndarray, chunk: int = 1 << 20) -> np.ndarray:
    """(M,) exact Euclidean distance [m] from points (M, 3) to a triangle soup (T, 3, 3):
    the plane distance where the projection falls inside a triangle, else the nearest edge.
    Vectorised over points × triangles (O(M·T) memory per chunk)."""
    tri = np.asarray(triangles, dtype=np.float64)
    pts = np.asarray(points, dtype=np.float64)
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    step = max(1, chunk // max(len(tri), 1))
    out = np.empty(len(pts))
    for s in range(0, len(pts), step):
        p = pts[s:s + step, None, :]  # (m, 1, 3)
        h = np.einsum("mtj,tj->mt", p - a[None], n)
        q = p - h[..., None] * n[None]
        inside = np.ones(h.shape, bool)
        for u, v in ((a, b), (b, c), (c, a)):
            inside &= np.einsum("mtj,tj->mt", np.cross(v - u, q - u[None]), n) >= 0
        d2 = np.minimum(np.minimum(_seg_dist2(p, a, b), _seg_dist2(p, b, c)), _seg_dist2(p, c, a))
        d2 = np.where(inside, h * h, d2)
        out[s:s + step] = np.sqrt(d2.min(axis=1))
    return out
