"""Rotational symmetry group of a planar profile: the yaw angles about the origin that map
the profile onto itself.

A rotation mapping a polygon onto itself permutes its (non-collinear) vertices without fixed
points, so its order divides the vertex count V; the group is the cyclic group C_n of the
largest n | V whose rotation by 2π/n keeps the polygon (relative symmetric-difference area
below ``rtol``). Reflections are not part of the group (a yaw estimate cannot be mirrored).
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import Polygon

__all__ = ["symmetry_order", "symmetry_angles", "maps_onto_itself", "common_symmetry"]


def maps_onto_itself(poly: Polygon, angle: float, rtol: float = 1e-6) -> bool:
    """True if rotating ``poly`` by ``angle`` [rad] about the origin leaves it unchanged
    (symmetric-difference area ≤ rtol · area)."""
    rot = affinity.rotate(poly, angle, origin=(0.0, 0.0), use_radians=True)
    return float(shapely.symmetric_difference(poly, rot).area) <= rtol * float(poly.area)


def _vertex_count(poly: Polygon) -> int:
    return len(shapely.simplify(poly, 0.0).exterior.coords) - 1


def symmetry_order(poly: Polygon, rtol: float = 1e-6, max_order: int | None = None) -> int:
    """Order n of the cyclic rotation group C_n of ``poly`` about the origin (1 if none)."""
    v = _vertex_count(poly)
    cands = [n for n in range(v, 1, -1) if v % n == 0 and (max_order is None or n <= max_order)]
    for n in cands:
        if maps_onto_itself(poly, 2.0 * math.pi / n, rtol):
            return n
    return 1


def symmetry_angles(order: int) -> np.ndarray:
    """The (order,) yaw angles 2πk/order, k = 0..order-1, in [0, 2π)."""
    return 2.0 * math.pi * np.arange(int(order), dtype=np.float64) / int(order)


def common_symmetry(polys, rtol: float = 1e-6) -> int:
    """Order of the largest cyclic group that maps every polygon in ``polys`` onto itself
    (gcd of their orders: C_a ∩ C_b = C_gcd(a, b) for rotations about the same centre)."""
    n = 0
    for p in polys:
        n = math.gcd(n, symmetry_order(p, rtol))
    return max(n, 1)
