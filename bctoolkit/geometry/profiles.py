"""The geometry plugins: the paper's five peg/hole families and user polygons.

| kind                | default peg profile                                 | yaw symmetry  |
|---------------------|-----------------------------------------------------|---------------|
| ``rectangle``       | 30 × 20 mm rectangle                                | C2            |
| ``ellipse``         | 32 × 22 mm ellipse (64-gon)                         | C2            |
| ``rectangle_teeth`` | 30 × 22 mm rectangle, 4 mm teeth on both long sides | C1 (mirror    |
|                     | at x = +7 mm                                        | about x only) |
| ``ellipse_teeth``   | 30 × 26 mm near-circular ellipse, teeth at 0°, 90°, | C1 (looks     |
|                     | 180°                                                | near-C4)      |
| ``arch``            | D-shape: 26 mm wide, 12 mm straight + semicircle    | C1 (mirror    |
|                     |                                                     | about y)      |
| ``polygon``         | any simple outline (list of [x, y] in m), from YAML | computed      |
|                     | or Python                                           |               |

From near-symmetric (rectangle, ellipse: two indistinguishable yaws) to subtly broken
symmetry (teeth: small features that vision barely sees and contact can feel) and the arch.
A tooth is a ``tooth_width`` × ``tooth_height`` box on the profile boundary point nearest to
the given [x, y] (m), along the outward normal of that edge (``tooth_height`` < 0 cuts a
notch instead). The block is ``block_footprint`` × ``block_height`` with the pocket (profile
grown by ``clearance``, mitred corners) ``pocket_depth`` deep; see ``base.GeometryConfig``.
Shapes are in metres; the peg profile is centred on the pocket axis (the origin).
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field
from shapely import affinity
from shapely.geometry import Point, Polygon, box

from bctoolkit.core.errors import GeometryError
from bctoolkit.core.registry import register
from bctoolkit.geometry.base import GeometryConfig, ProfileGeometry
from bctoolkit.geometry.planar import drop_short_edges, edge_normals, ring, validate_outline

__all__ = ["RectangleGeometry", "EllipseGeometry", "RectangleTeethGeometry",
           "EllipseTeethGeometry", "ArchGeometry", "PolygonGeometry",
           "rectangle_profile", "ellipse_profile", "arch_profile", "add_teeth"]


# ----------------------------------------------------------------------------- profiles
def rectangle_profile(size) -> Polygon:
    sx, sy = float(size[0]), float(size[1])
    return validate_outline([[-sx / 2, -sy / 2], [sx / 2, -sy / 2], [sx / 2, sy / 2],
                             [-sx / 2, sy / 2]], "size")


def ellipse_profile(diameters, segments: int) -> Polygon:
    a, b = 0.5 * float(diameters[0]), 0.5 * float(diameters[1])
    phi = 2.0 * math.pi * np.arange(int(segments)) / int(segments)
    return validate_outline(np.c_[a * np.cos(phi), b * np.sin(phi)], "diameters")


def arch_profile(width: float, straight: float, segments: int) -> Polygon:
    """D-shape: a flat bottom of ``width``, straight sides ``straight`` high, a semicircular
    top of radius width/2; centred on its area centroid."""
    r = 0.5 * float(width)
    phi = math.pi * np.arange(int(segments) + 1) / int(segments)
    arc = np.c_[r * np.cos(phi), r * np.sin(phi)]
    pts = np.concatenate([[[-r, -float(straight)], [r, -float(straight)]], arc], axis=0)
    poly = validate_outline(pts, "width/straight")
    c = poly.centroid
    return validate_outline(ring(affinity.translate(poly, -c.x, -c.y)), "width/straight")


def add_teeth(poly: Polygon, teeth, width: float, height: float) -> Polygon:
    """Boxes ``width`` wide protruding ``height`` (< 0: notches) at the boundary points
    nearest to ``teeth`` [[x, y], ...] (m), along the outward normal of the nearest edge."""
    if len(teeth) == 0 or height == 0:
        return poly
    if width <= 0:
        raise GeometryError(f"tooth_width: must be > 0 m, got {width}")
    v = ring(poly)
    n = edge_normals(v)
    ext = poly.exterior
    out = poly
    for q in teeth:
        p = np.asarray(ext.interpolate(ext.project(Point(q))).coords[0])
        # nearest edge to p
        a, b = v, np.roll(v, -1, axis=0)
        ab = b - a
        u = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.einsum("ij,ij->i", ab, ab), 0, 1)
        k = int(np.argmin(np.linalg.norm(a + u[:, None] * ab - p, axis=1)))
        nk = n[k]
        tk = np.array([-nk[1], nk[0]])
        ov = max(width, abs(height))  # reach into the body so the union has no gap
        lo, hi = (-ov, height) if height > 0 else (height, ov)
        corners = [p + s * 0.5 * width * tk + h * nk
                   for s, h in ((-1, lo), (1, lo), (1, hi), (-1, hi))]
        tooth = Polygon(corners)
        out = out.union(tooth) if height > 0 else out.difference(tooth)
    if out.geom_type != "Polygon" or len(out.interiors):
        raise GeometryError(
            "teeth: the teeth split the profile or enclose a hole; move/shrink them")
    # union with a curved boundary leaves slivers of edges next to the teeth: remove them so
    # that the clearance/chamfer offsets stay simple
    return drop_short_edges(validate_outline(ring(out), "teeth"), 0.25 * width)


Size2 = tuple[float, float]


# ----------------------------------------------------------------------------- plugins
@register("geometry", "rectangle")
class RectangleGeometry(ProfileGeometry):
    """Rectangle peg (C2 symmetric) in a rectangular pocket."""

    class Config(GeometryConfig):
        kind: Literal["rectangle"] = "rectangle"
        size: Size2 = Field((0.030, 0.020), description="peg size x, y [m]")

    def make_profile(self, cfg):
        return rectangle_profile(cfg.size)


@register("geometry", "ellipse")
class EllipseGeometry(ProfileGeometry):
    """Elliptic peg (C2 symmetric), a polygon of ``segments`` vertices."""

    class Config(GeometryConfig):
        kind: Literal["ellipse"] = "ellipse"
        diameters: Size2 = Field((0.032, 0.022), description="ellipse diameters x, y [m]")
        segments: int = Field(64, ge=8, description="polygon vertices on the ellipse")

    def make_profile(self, cfg):
        return ellipse_profile(cfg.diameters, cfg.segments)


@register("geometry", "rectangle_teeth")
class RectangleTeethGeometry(ProfileGeometry):
    """Rectangle peg with small teeth that break its C2 symmetry (mirror about x only)."""

    class Config(GeometryConfig):
        kind: Literal["rectangle_teeth"] = "rectangle_teeth"
        size: Size2 = Field((0.030, 0.022), description="base rectangle x, y [m]")
        teeth: list[Size2] = Field([(0.007, 0.011), (0.007, -0.011)],
                                   description="[x, y] near the boundary where teeth sit [m]")
        tooth_width: float = Field(0.004, gt=0.0, description="tooth width along the edge [m]")
        tooth_height: float = Field(0.0025, description="tooth protrusion [m] (< 0: notch)")

    def make_profile(self, cfg):
        return add_teeth(rectangle_profile(cfg.size), cfg.teeth, cfg.tooth_width, cfg.tooth_height)


@register("geometry", "ellipse_teeth")
class EllipseTeethGeometry(ProfileGeometry):
    """Near-circular elliptic peg with teeth at 0°, 90°, 180° (C1; near-C4 to the eye)."""

    class Config(GeometryConfig):
        kind: Literal["ellipse_teeth"] = "ellipse_teeth"
        diameters: Size2 = Field((0.030, 0.026), description="ellipse diameters x, y [m]")
        segments: int = Field(64, ge=8, description="polygon vertices on the ellipse")
        teeth: list[Size2] = Field([(0.015, 0.0), (0.0, 0.013), (-0.015, 0.0)],
                                   description="[x, y] near the boundary where teeth sit [m]")
        tooth_width: float = Field(0.004, gt=0.0, description="tooth width along the edge [m]")
        tooth_height: float = Field(0.0025, description="tooth protrusion [m] (< 0: notch)")

    def make_profile(self, cfg):
        return add_teeth(ellipse_profile(cfg.diameters, cfg.segments), cfg.teeth,
                         cfg.tooth_width, cfg.tooth_height)


@register("geometry", "arch")
class ArchGeometry(ProfileGeometry):
    """Arch (D-shape) peg: flat bottom, semicircular top (C1, mirror about y)."""

    class Config(GeometryConfig):
        kind: Literal["arch"] = "arch"
        width: float = Field(0.026, gt=0.0, description="width and semicircle diameter [m]")
        straight: float = Field(0.012, ge=0.0, description="height of the straight sides [m]")
        segments: int = Field(32, ge=4, description="polygon segments on the semicircle")

    def make_profile(self, cfg):
        return arch_profile(cfg.width, cfg.straight, cfg.segments)


@register("geometry", "polygon")
class PolygonGeometry(ProfileGeometry):
    """User polygon peg: any simple outline [[x, y], ...] in metres (YAML or Python)."""

    class Config(GeometryConfig):
        kind: Literal["polygon"] = "polygon"
        outline: list[Size2] = Field(..., description="peg outline vertices [m]")
        recenter: bool = Field(True, description="move the outline's area centroid to the origin")
        label: str | None = Field(None, description="display name (defaults to 'polygon')")

    def __init__(self, cfg):
        super().__init__(cfg)
        if cfg.label:
            self.name = cfg.label

    def make_profile(self, cfg):
        poly = validate_outline(cfg.outline, "outline")
        if cfg.recenter:
            c = poly.centroid
            poly = validate_outline(ring(affinity.translate(poly, -c.x, -c.y)), "outline")
        return poly


_ = box  # re-exported helper for users composing footprints
