"""Contact metrics: the centre of pressure of a resultant wrench, and the fidelity of a contact
model's prediction against a world's true contacts (issue 6, ``bench/contact.py``).

Frames and units: any frame F in which all arguments are expressed (W in the world, O in the
drake model); metres, newtons, N·m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["centre_of_pressure", "ProbeFidelity", "probe_fidelity", "distance_to_hull", "hull_chamfer"]


def centre_of_pressure(f_F: np.ndarray, M_F: np.ndarray, z_c: float,
                       p_hint_F: np.ndarray | None = None) -> np.ndarray | None:
    """The point (3,) where the line of action of the resultant contact wrench meets the plane
    z = z_c: f_F (3,) [N] the resultant force, M_F (3,) [N·m] its moment about F's origin.
    This is what F/T localisation (Eq. 6) recovers from a single-patch contact. For a mostly
    lateral force (|f_z| < 1e-6 |f|) the line does not cross the plane; the point of the line
    closest to ``p_hint_F`` (e.g. the mean contact point) is returned instead. None if |f| is
    (numerically) zero: no contact, no centre of pressure."""
    f = np.asarray(f_F, float).reshape(3)
    M = np.asarray(M_F, float).reshape(3)
    ff = float(f @ f)
    if not np.isfinite(ff) or ff < 1e-18:
        return None
    r0 = np.cross(f, M) / ff  # the point of the line of action closest to F's origin
    if abs(f[2]) < 1e-6 * np.sqrt(ff):
        q = r0 if p_hint_F is None else np.asarray(p_hint_F, float).reshape(3)
        return r0 + ((q - r0) @ f) / ff * f
    return r0 + (z_c - r0[2]) / f[2] * f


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
        return np.asarray(hull.coords if hull.geom_type == "Point" else hull.centroid.coords, float)[:, :2]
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
    """Symmetric mean Chamfer distance [m] between the planar convex hulls of two contact point
    sets P (M, 2+) and Q (K, 2+), each hull sampled uniformly by area at spacing h [m] (so the
    number of points either side reports does not matter): ½ (mean_{a∈A} d(a, B) + mean_{b∈B} d(b, A)).
    0 when both are empty, inf when only one is."""
    import shapely

    P, Q = np.asarray(P, float), np.asarray(Q, float)
    if len(P) == 0 and len(Q) == 0:
        return 0.0
    if len(P) == 0 or len(Q) == 0:
        return np.inf
    A, B = _hull(P), _hull(Q)
    sa, sb = _area_samples(A, h), _area_samples(B, h)
    da = shapely.distance(shapely.points(sa), B)
    db = shapely.distance(shapely.points(sb), A)
    return float(0.5 * (da.mean() + db.mean()))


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
