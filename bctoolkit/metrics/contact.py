"""Contact metrics: the centre of pressure of a resultant wrench, and the fidelity of a contact
model's prediction against a world's true contacts (issue 6, ``bench/contact.py``).

Frames and units: any frame F in which all arguments are expressed (W in the world, O in the
drake model); metres, newtons, N·m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["centre_of_pressure", "ProbeFidelity", "probe_fidelity", "distance_to_hull"]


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

    P = np.asarray(P, float).reshape(-1, np.asarray(P).shape[-1])[:, :2]
    if len(P) == 0:
        return np.inf
    hull = shapely.MultiPoint(P).convex_hull
    return float(shapely.distance(shapely.Point(*np.asarray(q, float)[:2]), hull))


@dataclass(frozen=True)
class ProbeFidelity:
    """One probe's agreement of a model with the world: dz [m] |stop height difference|;
    d_cop [m] predicted vs true centre of pressure (0 when both see no contact, inf on a
    contact / no-contact disagreement); d_patch [m] the true centre of pressure's distance to
    the predicted contact patch's convex hull (same conventions)."""

    dz: float
    d_cop: float
    d_patch: float
    world_contact: bool
    model_contact: bool

    def ok(self, tol_z: float = 5e-4, tol_c: float = 1e-3, patch: bool = False) -> bool:
        return bool(self.dz <= tol_z and (self.d_patch if patch else self.d_cop) <= tol_c)


def probe_fidelity(z_world: float, world_contact: bool, cop_world: np.ndarray | None,
                   z_model: float, model_contact: bool, points_model: np.ndarray,
                   mask_model: np.ndarray) -> ProbeFidelity:
    """Score one probe: the world's stop height z_world [m], whether its guard stopped on the
    force threshold (``world_contact``: a probe that reached the max displacement is a
    "no contact" observation even if the peg brushes a wall below the threshold) and its true
    centre of pressure (3,) at the stop; the model's stop height, contact flag, and contact
    points (M, 3) with mask (M,): point 0 the predicted centre of pressure, the others the
    patch outline (``ContactPrediction`` layout)."""
    dz = abs(float(z_model) - float(z_world))
    if bool(world_contact) != bool(model_contact):
        return ProbeFidelity(dz, np.inf, np.inf, bool(world_contact), bool(model_contact))
    if not world_contact:
        return ProbeFidelity(dz, 0.0, 0.0, False, False)
    if cop_world is None or not mask_model[0]:
        return ProbeFidelity(dz, np.inf, np.inf, True, True)
    P = np.asarray(points_model)
    d_cop = float(np.linalg.norm(P[0] - np.asarray(cop_world)))
    d_patch = distance_to_hull(cop_world, P[np.asarray(mask_model, bool)])
    return ProbeFidelity(dz, d_cop, d_patch, True, True)
