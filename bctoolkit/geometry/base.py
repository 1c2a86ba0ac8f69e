"""Common machinery of the geometry plugins: a peg profile (shapely Polygon in T's xy), the
pocket (profile grown by the clearance, mitred), a rectangular block, meshes, convex pieces,
signed distance and surface sampling. Subclasses only define ``make_profile(cfg)``.

Frames: hole frame O on the block's top face at the pocket axis, z up, block z ∈ [-H, 0];
peg frame T at the peg tip centre, peg z ∈ [0, peg_length]. Profiles are given in the same
planar coordinates in T and O (the peg inserted at the identity pose is centred in the
pocket).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from functools import cached_property
from typing import Literal

import numpy as np
import shapely
from pydantic import Field
from shapely.geometry import Polygon, box

from bctoolkit.core.config import PluginConfig
from bctoolkit.core.errors import GeometryError
from bctoolkit.geometry import convex as _convex
from bctoolkit.geometry import meshes as _meshes
from bctoolkit.geometry.planar import (
    boundary_distance,
    box_sdf2,
    contains,
    edge_normals,
    mitre_offset,
    ring,
    ring_edges,
    round_offset,
)
from bctoolkit.geometry.symmetry import common_symmetry, maps_onto_itself, symmetry_angles

__all__ = ["GeometryConfig", "ProfileGeometry"]


class GeometryConfig(PluginConfig):
    """Fields shared by all geometry kinds (metres)."""

    clearance: float = Field(0.0005, ge=0.0, description="pocket clearance per side [m]")
    block_footprint: tuple[float, float] = Field((0.08, 0.08), description="block size x, y [m]")
    block_height: float = Field(0.04, gt=0.0, description="block height [m]")
    pocket_depth: float = Field(0.025, gt=0.0, description="pocket depth below the top face [m]")
    pocket_corners: Literal["mitre", "round"] = Field(
        "mitre", description="how the clearance grows convex corners: 'mitre' keeps sharp corners "
                             "(gap up to clearance/sin(half-angle) at acute tips); 'round' follows "
                             "the Minkowski offset with tangent chords of <= 22.5 deg (gap in "
                             "[clearance, clearance/cos(11.25 deg)])")
    chamfer: float = Field(0.0, ge=0.0, description="rim chamfer (45°) width and depth [m]")
    peg_length: float = Field(0.06, gt=0.0, description="peg length [m]")
    symmetry_order: int | None = Field(
        None, ge=1, description="declared order n of the yaw symmetry group C_n; None: computed")
    hole_mesh_file: str | None = Field(
        None, description="OBJ/STL hole mesh in O (for rendering); the profile still defines "
                          "contact, decomposition and signed distance")
    mesh_scale: float = Field(1.0, gt=0.0, description="scale applied to hole_mesh_file")

MIN_WALL = 1e-3  # m: thinnest block wall around the pocket


class ProfileGeometry(ABC):
    """A peg/hole pair from a planar peg profile (see the module docstring for frames)."""

    Config = GeometryConfig
    #: the registry name, set by ``@register("geometry", name)``; None: unregistered
    plugin_name: str | None = None

    def __init__(self, cfg: GeometryConfig):
        self.cfg = cfg
        self.name = str(type(self).plugin_name or type(self).__name__.lower())
        self.peg_profile: Polygon = self.make_profile(cfg)
        self.clearance = float(cfg.clearance)
        self.block_height = float(cfg.block_height)
        self.pocket_depth = float(cfg.pocket_depth)
        self.peg_length = float(cfg.peg_length)
        self.chamfer = float(cfg.chamfer)
        if min(cfg.block_footprint) <= 0:
            raise GeometryError("block_footprint: sizes must be positive [m], "
                                f"got {list(cfg.block_footprint)}")
        if self.pocket_depth >= self.block_height:
            raise GeometryError(
                f"pocket_depth: {self.pocket_depth} m breaks through the block bottom "
                f"(block_height {self.block_height} m); make pocket_depth < block_height")
        if self.chamfer >= self.pocket_depth:
            raise GeometryError(
                f"chamfer: {self.chamfer} m must be smaller than pocket_depth "
                f"{self.pocket_depth} m")
        if cfg.pocket_corners == "round" and self.clearance > 0:
            self.pocket_profile: Polygon = round_offset(self.peg_profile, self.clearance)
        else:
            self.pocket_profile = mitre_offset(self.peg_profile, self.clearance, "clearance")
        self.pocket_top: Polygon = (mitre_offset(self.pocket_profile, self.chamfer, "chamfer")
                                    if self.chamfer > 0 else self.pocket_profile)
        hx, hy = 0.5 * float(cfg.block_footprint[0]), 0.5 * float(cfg.block_footprint[1])
        self._half = np.array([hx, hy])
        self.block_footprint: Polygon = box(-hx, -hy, hx, hy)
        if not self.block_footprint.buffer(-MIN_WALL).contains(self.pocket_top):
            raise GeometryError(
                f"clearance/chamfer: the pocket (profile grown by clearance {self.clearance} m"
                f"{f' and chamfer {self.chamfer} m' if self.chamfer else ''}, bounds "
                f"{np.round(self.pocket_top.bounds, 4).tolist()}) breaks through the block's side "
                f"wall (block_footprint {list(cfg.block_footprint)} m, wall ≥ {MIN_WALL} m); "
                f"enlarge block_footprint or reduce clearance/chamfer/the profile")
        for poly in (self.peg_profile, self.pocket_profile, self.pocket_top):
            shapely.prepare(poly)  # fast point-in-polygon queries
        self._P_edges = ring_edges(ring(self.pocket_profile))
        self._T_edges = ring_edges(ring(self.pocket_top))
        self.symmetry_order = self._symmetry_order(cfg)
        self.symmetry: np.ndarray = symmetry_angles(self.symmetry_order)

    # -- profile ------------------------------------------------------------------------
    @abstractmethod
    def make_profile(self, cfg) -> Polygon:
        """The peg profile (shapely Polygon in T's xy, m) of this family."""

    def _symmetry_order(self, cfg) -> int:
        if cfg.symmetry_order is not None:
            n = int(cfg.symmetry_order)
            for poly, what in ((self.pocket_profile, "pocket profile"),
                               (self.block_footprint, "block footprint")):
                if n > 1 and not maps_onto_itself(poly, 2 * np.pi / n, rtol=1e-3):
                    raise GeometryError(
                        f"symmetry_order: a rotation by 360°/{n} does not map the {what} onto "
                        f"itself; declare a divisor of its true order or leave it null (computed)")
            return n
        return common_symmetry([self.peg_profile, self.block_footprint])

    def __repr__(self) -> str:
        b = self.peg_profile.bounds
        return (f"{type(self).__name__}(name={self.name!r}, peg {1e3 * (b[2] - b[0]):.1f}×"
                f"{1e3 * (b[3] - b[1]):.1f} mm, clearance {1e3 * self.clearance:.2f} mm, "
                f"C{self.symmetry_order})")

    def summary(self) -> dict:
        """Plain-data description (m, rad) for logs and reports."""
        b = self.peg_profile.bounds
        return {"name": self.name, "kind": self.cfg.kind, "peg_size": [b[2] - b[0], b[3] - b[1]],
                "peg_area": float(self.peg_profile.area), "clearance": self.clearance,
                "block_footprint": list(self.cfg.block_footprint),
                "block_height": self.block_height, "pocket_depth": self.pocket_depth,
                "chamfer": self.chamfer, "peg_length": self.peg_length,
                "symmetry_order": self.symmetry_order, "symmetry": self.symmetry.tolist(),
                "convex_pieces": len(self._pieces)}

    # -- meshes -------------------------------------------------------------------------
    @cached_property
    def _profile_hole_mesh(self):
        return _meshes.hole_block_mesh(self.block_footprint, self.pocket_profile, self.pocket_top,
                                       self.block_height, self.pocket_depth, self.chamfer)

    @cached_property
    def _hole_mesh(self):
        if self.cfg.hole_mesh_file:
            return _meshes.load_user_mesh(self.cfg.hole_mesh_file, self.cfg.mesh_scale)
        return self._profile_hole_mesh

    @cached_property
    def _peg_mesh(self):
        return _meshes.prism_mesh(self.peg_profile, 0.0, self.peg_length, "peg")

    def hole_mesh(self):
        """The hole block as a trimesh mesh in O (watertight, outward, vertex normals); the
        user's ``hole_mesh_file`` if given."""
        return self._hole_mesh.copy()

    def peg_mesh(self):
        """The peg as a trimesh mesh in T (watertight, outward, vertex normals)."""
        return self._peg_mesh.copy()

    def hole_obj(self, path=None) -> str:
        """OBJ text (with ``vn``) of the hole mesh; also written to ``path`` if given."""
        return _write(_meshes.mesh_to_obj(self._hole_mesh), path)

    def peg_obj(self, path=None) -> str:
        """OBJ text (with ``vn``) of the peg mesh; also written to ``path`` if given."""
        return _write(_meshes.mesh_to_obj(self._peg_mesh), path)

    def hole_arrays(self):
        """(vertices (V, 3) float64, faces (F, 3) int64, vertex normals (V, 3)) in O."""
        m = self._hole_mesh
        return np.array(m.vertices), np.array(m.faces, dtype=np.int64), np.array(m.vertex_normals)

    def peg_arrays(self):
        """(vertices (V, 3) float64, faces (F, 3) int64, vertex normals (V, 3)) in T."""
        m = self._peg_mesh
        return np.array(m.vertices), np.array(m.faces, dtype=np.int64), np.array(m.vertex_normals)

    # -- convex decomposition -----------------------------------------------------------
    @cached_property
    def _pieces(self):
        return _convex.block_pieces(self.block_footprint, self.pocket_profile, self.pocket_top,
                                    self.block_height, self.pocket_depth, self.chamfer)

    def convex_pieces(self) -> list[np.ndarray]:
        """Vertex arrays (k, 3) in O of convex prisms (and chamfer wedges) whose union is the
        block minus the pocket, interiors disjoint (for Drake ``Convex`` shapes)."""
        return [p.copy() for p in self._pieces]

    @cached_property
    def _peg_pieces(self):
        out = []
        for v in _convex.convex_partition(self.peg_profile):
            k = len(v)
            out.append(np.concatenate([np.c_[v, np.zeros(k)],
                                       np.c_[v, np.full(k, self.peg_length)]]))
        return out

    def peg_convex_pieces(self) -> list[np.ndarray]:
        """Vertex arrays (k, 3) in T of convex prisms whose union is the peg."""
        return [p.copy() for p in self._peg_pieces]

    def convex_piece_obj(self, k: int, path=None) -> str:
        """OBJ text of the convex hull of piece ``k`` (for ``Convex(InMemoryMesh(...))``)."""
        import trimesh

        m = trimesh.convex.convex_hull(self._pieces[k])
        return _write(_meshes.mesh_to_obj(m), path)

    # -- distances ----------------------------------------------------------------------
    def contains_O(self, points_O) -> np.ndarray:
        """(M,) bool: points (M, 3) in O inside the hole block's solid (boundary included)."""
        p = _points(points_O)
        xy, z = p[:, :2], p[:, 2]
        H, d, c = self.block_height, self.pocket_depth, self.chamfer
        in_box = np.all(np.abs(xy) <= self._half, axis=1) & (z >= -H) & (z <= 0.0)
        in_P = contains(self.pocket_profile, xy)
        out = in_box & ~(in_P & (z > -d))
        if c > 0:
            in_top = contains(self.pocket_top, xy) & ~in_P & (z > -c)
            if np.any(in_top):
                t = self._chamfer_level(xy[in_top])
                cut = np.zeros(len(p), bool)
                cut[in_top] = t < z[in_top] + c
                out &= ~cut
        return out

    def _chamfer_level(self, xy: np.ndarray) -> np.ndarray:
        """Mitre-offset level t ∈ [0, c] of points in the ring between the pocket and its
        chamfered top outline (the ring is tiled by one trapezoid per pocket edge)."""
        P, Pt = ring(self.pocket_profile), ring(self.pocket_top)
        quads = np.stack([P, Pt, np.roll(Pt, -1, 0), np.roll(P, -1, 0)], axis=1)  # (E, 4, 2) CCW
        e = np.roll(quads, -1, axis=1) - quads
        rel = xy[:, None, None, :] - quads[None]  # (M, E, 4, 2)
        cr = e[None, ..., 0] * rel[..., 1] - e[None, ..., 1] * rel[..., 0]
        inside = np.all(cr >= -1e-12, axis=2)  # (M, E)
        n = edge_normals(P)
        t = np.einsum("med,ed->me", xy[:, None, :] - P[None], n)
        t = np.where(inside, t, -np.inf).max(axis=1)
        return np.where(np.isfinite(t), t, 0.0)

    def signed_distance(self, points_O) -> np.ndarray:
        """(M,) signed Euclidean distance [m] from points (M, 3) in O to the hole block's
        surface, negative inside the solid; exact. Without a chamfer it is closed-form (the
        block is the union of two prisms); with one, the minimum over the surface patches
        (top, bottom, outer walls, pocket walls, floor in closed form; the chamfer quads only
        for points whose lower bound could beat the rest)."""
        p = _points(points_O)
        if self.chamfer > 0:
            return self._chamfered_signed_distance(p)
        xy, z = p[:, :2], p[:, 2]
        H, d = self.block_height, self.pocket_depth
        sdF = box_sdf2(xy, self._half)
        in_P = contains(self.pocket_profile, xy)
        dP = boundary_distance(self._P_edges, xy)
        # outside: distance to the union of F × [-H, -d] and (F − P) × [-d, 0]
        dz1 = np.maximum(np.maximum(-H - z, z + d), 0.0)
        d1 = np.hypot(np.maximum(sdF, 0.0), dz1)
        d2xy = np.where(in_P, dP, np.maximum(sdF, 0.0))
        dz2 = np.maximum(np.maximum(-d - z, z), 0.0)
        d2 = np.hypot(d2xy, dz2)
        outside = np.minimum(d1, d2)
        # inside: distance to the complement = outside of the box ∪ pocket prism P × [-d, ∞)
        sd_box = _box_sdf3(xy, z, self._half, H)
        dpock = np.where(in_P, np.maximum(-d - z, 0.0), np.hypot(dP, np.maximum(-d - z, 0.0)))
        depth = np.minimum(-sd_box, dpock)
        solid = (sd_box <= 0.0) & ~(in_P & (z > -d))
        return np.where(solid, -np.maximum(depth, 0.0), outside)

    @cached_property
    def _chamfer_triangles(self) -> np.ndarray:
        P, Pt, c = ring(self.pocket_profile), ring(self.pocket_top), self.chamfer
        lo = np.c_[P, np.full(len(P), -c)]
        hi = np.c_[Pt, np.zeros(len(Pt))]
        lo_n, hi_n = np.roll(lo, -1, axis=0), np.roll(hi, -1, axis=0)
        return np.concatenate([np.stack([lo, lo_n, hi_n], 1), np.stack([lo, hi_n, hi], 1)])

    def _chamfered_signed_distance(self, p: np.ndarray) -> np.ndarray:
        xy, z = p[:, :2], p[:, 2]
        H, d, c = self.block_height, self.pocket_depth, self.chamfer
        sdF = box_sdf2(xy, self._half)
        in_P = contains(self.pocket_profile, xy)
        dP = boundary_distance(self._P_edges, xy)
        in_T = contains(self.pocket_top, xy)
        dT = boundary_distance(self._T_edges, xy)

        def dz(lo, hi):
            return np.maximum(np.maximum(lo - z, z - hi), 0.0)

        D = np.minimum.reduce([
            np.hypot(np.where(in_T, dT, np.maximum(sdF, 0.0)), z),  # top face (F − P_top) at z = 0
            np.hypot(np.maximum(sdF, 0.0), z + H),  # bottom face
            np.hypot(sdF, dz(-H, 0.0)),  # outer walls ∂F × [-H, 0]
            np.hypot(dP, dz(-d, -c)),  # pocket walls ∂P × [-d, -c]
            np.hypot(np.where(in_P, 0.0, dP), z + d),  # pocket floor
        ])
        lb = np.hypot(np.where(in_T, 0.0, dT), dz(-c, 0.0))  # chamfer faces lie in P_top × [-c, 0]
        near = lb < D
        if np.any(near):
            D[near] = np.minimum(D[near], _meshes.mesh_distance(self._chamfer_triangles, p[near]))
        return np.where(self.contains_O(p), -D, D)

    # -- sampling -----------------------------------------------------------------------
    def sample_peg_surface(self, n: int, rng: np.random.Generator):
        """(points (n, 3), outward normals (n, 3)) uniform on the peg surface, in T."""
        return _meshes.sample_surface(self._peg_mesh, n, rng)

    def sample_hole_surface(self, n: int, rng: np.random.Generator):
        """(points (n, 3), outward normals (n, 3)) uniform on the hole mesh surface, in O."""
        return _meshes.sample_surface(self._hole_mesh, n, rng)

    def model_points(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """(n, 3) points on the hole object's surface in O: the model M of ADD/ADD-S."""
        return self.sample_hole_surface(n, rng)[0]


def _box_sdf3(xy, z, half, H):
    q = np.concatenate([np.abs(xy) - half, np.abs(z + 0.5 * H)[:, None] - 0.5 * H], axis=1)
    return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(np.max(q, axis=1), 0.0)


def _points(points) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim == 1:
        p = p[None]
    if p.ndim != 2 or p.shape[1] != 3 or not np.all(np.isfinite(p)):
        raise GeometryError(
            f"points_O: expected finite (M, 3) points in metres, got shape {p.shape}")
    return p


def _write(text: str, path) -> str:
    if path is not None:
        from pathlib import Path

        Path(path).write_text(text)
    return text
