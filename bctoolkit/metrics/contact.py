"""Contact metrics: the fidelity of a contact model's prediction against a world's true
contacts (``bench/contact.py``) and the distances it is scored with.

Frames and units: any frame F in which all arguments are expressed (W in the world, O in the
drake model); metres, newtons, N·m. The centre of pressure of a resultant wrench is physics
and lives in :mod:`bctoolkit.sim.contact.wrench`; the scores here take it as an argument.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["ProbeFidelity", "probe_fidelity", "distance_to_hull", "chamfer_distance",
           "hull_chamfer"]


def chamfer_distance(P: np.ndarray, Q: np.ndarray,
                     to_P: Callable[[np.ndarray], np.ndarray] | None = None,
                     to_Q: Callable[[np.ndarray], np.ndarray] | None = None) -> float:
    """Symmetric mean Chamfer distance [m] of the point sets P (M, d) and Q (K, d):
    ½ (mean_{p∈P} d(p, Q) + mean_{q∈Q} d(q, P)), d the Euclidean distance to the other set's
    nearest point, or ``to_Q(P)`` / ``to_P(Q)`` (M,) / (K,) when given (e.g. the distance to
    the shape the other set samples). 0 when both are empty, inf when only one is."""
    P, Q = np.asarray(P, float), np.asarray(Q, float)
    if len(P) == 0 and len(Q) == 0:
        return 0.0
    if len(P) == 0 or len(Q) == 0:
        return np.inf
    d_PQ = _nearest_distances(P, Q) if to_Q is None else to_Q(P)
    d_QP = _nearest_distances(Q, P) if to_P is None else to_P(Q)
    return float(0.5 * (d_PQ.mean() + d_QP.mean()))


def _nearest_distances(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Euclidean distance (M,) of each point of X (M, d) to its nearest point of Y (K, d)."""
    return np.linalg.norm(X[:, None] - Y[None], axis=-1).min(1)


def distance_to_hull(q: np.ndarray, P: np.ndarray) -> float:
    """Planar distance [m] of the point q (2+,) to the convex hull of the points P (M, 2+)
    (0 inside; a point or a segment for degenerate sets; inf for an empty set)."""
    import shapely

    if len(P) == 0:
        return np.inf
    return float(shapely.distance(shapely.Point(*np.asarray(q, float)[:2]), _hull(P)))


def _hull(P: np.ndarray):
    """Planar convex hull (a shapely polygon, segment or point) of points P (M, 2+), M >= 1."""
    import shapely

    return shapely.MultiPoint(np.asarray(P, float)[:, :2]).convex_hull


def _area_samples(hull, h: float) -> np.ndarray:
    """Points (S, 2) spread uniformly over a convex hull (a polygon, segment or point): a grid
    of spacing h inside it plus its boundary at spacing h, so degenerate hulls are sampled too."""
    import shapely

    ring = hull.boundary if hull.geom_type == "Polygon" else hull
    L = float(ring.length)
    if L == 0.0:
        coords = hull.coords if hull.geom_type == "Point" else hull.centroid.coords
        return np.asarray(coords, float)[:, :2]
    t = np.linspace(0.0, L, max(2, int(np.ceil(L / h)) + 1))
    edge = shapely.get_coordinates(shapely.line_interpolate_point(ring, t))
    if hull.geom_type != "Polygon":
        return edge
    x0, y0, x1, y1 = hull.bounds
    X, Y = np.meshgrid(np.arange(x0 + h / 2, x1, h), np.arange(y0 + h / 2, y1, h), indexing="ij")
    X, Y = X.ravel(), Y.ravel()
    inside = shapely.contains_xy(hull, X, Y)
    return np.concatenate([np.c_[X[inside], Y[inside]], edge])


def hull_chamfer(P: np.ndarray, Q: np.ndarray, h: float = 2.5e-4) -> float:
    """Symmetric mean :func:`chamfer_distance` [m] between the planar convex hulls of two
    contact point sets P (M, 2+) and Q (K, 2+): each hull is sampled uniformly by area at
    spacing h [m] (so the number of points either side reports does not matter) and each
    sample scored by its distance to the other hull. 0 when both are empty, inf when only
    one is."""
    import shapely

    P, Q = np.asarray(P, float), np.asarray(Q, float)
    if len(P) == 0 or len(Q) == 0:
        return chamfer_distance(P, Q)
    A, B = _hull(P), _hull(Q)
    return chamfer_distance(_area_samples(A, h), _area_samples(B, h),
                            to_P=lambda X: shapely.distance(shapely.points(X), A),
                            to_Q=lambda X: shapely.distance(shapely.points(X), B))


@dataclass(frozen=True)
class ProbeFidelity:
    """One probe's agreement of a model with the world: dz [m] |stop height difference|;
    d_cop [m] predicted vs true centre of pressure; d_patch [m] the true centre of pressure's
    distance to the predicted contact patch's convex hull; d_region [m] the symmetric
    :func:`hull_chamfer` of the predicted contact points and the world's true contact region.
    Distances are 0 when both see no contact and inf on a contact / no-contact disagreement."""

    dz: float
    d_cop: float
    d_patch: float
    d_region: float
    world_contact: bool
    model_contact: bool

    def ok(self, tol_z: float = 5e-4, tol_c: float = 1e-3, criterion: str = "cop") -> bool:
        """Stop height within tol_z and the contact distance named by ``criterion``
        (``cop``, ``patch`` or ``region``) within tol_c."""
        d = {"cop": self.d_cop, "patch": self.d_patch, "region": self.d_region}[criterion]
        return bool(self.dz <= tol_z and d <= tol_c)


def probe_fidelity(z_world: float, world_contact: bool, cop_world: np.ndarray | None,
                   z_model: float, model_contact: bool, points_model: np.ndarray,
                   mask_model: np.ndarray, region_world: np.ndarray | None = None) -> ProbeFidelity:
    """Score one probe: the world's stop height z_world [m], whether its guard stopped on the
    force threshold (``world_contact``: a probe that reached the max displacement is a
    "no contact" observation even if the peg brushes a wall below the threshold), its true
    centre of pressure (3,) and contact region (K, 3) at the stop; the model's stop height,
    contact flag, and contact points (M, 3) with mask (M,): point 0 the predicted centre of
    pressure, the others the patch outline (``ContactPrediction`` layout)."""
    dz = abs(float(z_model) - float(z_world))
    inf = np.inf
    if bool(world_contact) != bool(model_contact):
        return ProbeFidelity(dz, inf, inf, inf, bool(world_contact), bool(model_contact))
    if not world_contact:
        return ProbeFidelity(dz, 0.0, 0.0, 0.0, False, False)
    mask = np.asarray(mask_model, bool)
    P = np.asarray(points_model)
    d_region = inf if region_world is None else hull_chamfer(P[mask], region_world)
    if cop_world is None or not mask[0]:
        return ProbeFidelity(dz, inf, inf, d_region, True, True)
    d_cop = float(np.linalg.norm(P[0] - np.asarray(cop_world)))
    d_patch = distance_to_hull(cop_world, P[mask])
    return ProbeFidelity(dz, d_cop, d_patch, d_region, True, True)
