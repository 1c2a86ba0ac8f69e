"""Contact wrenches from Drake's contact results: the contacts acting on one body and the centre
of pressure of their resultant (what F/T localisation, Eq. 9, recovers).

Frames and units: everything is expressed in the plant's world frame W (the hypothesis' hole
frame O in the reduced Drake contact model); metres, newtons, N·m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["centre_of_pressure", "BodyContacts", "body_contacts"]


def centre_of_pressure(f_F: np.ndarray, M_F: np.ndarray, z_c: float,
                       p_hint_F: np.ndarray | None = None) -> np.ndarray | None:
    """The point (3,) where the line of action of the resultant contact wrench meets the plane
    z = z_c: f_F (3,) [N] the resultant force, M_F (3,) [N·m] its moment about F's origin.
    This is what F/T localisation (Eq. 9) recovers from a single-patch contact. For a mostly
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


@dataclass(frozen=True)
class BodyContacts:
    """The K contacts acting on one body, hydroelastic surfaces first, then point pairs.

    ``p_WC`` (K, 3): where each contact force acts (a hydroelastic surface's area centroid, or
    the point contact); ``f_C_W`` (K, 3) [N]: the force on the body there; ``tau_C_W`` (K, 3)
    [N·m]: the moment about p_WC that comes with it (a hydroelastic patch's own moment; 0 for
    point contacts); ``surfaces``: per contact, the contact-surface vertices (V_k, 3), or the
    contact point (1, 3) of a point contact."""

    p_WC: np.ndarray
    f_C_W: np.ndarray
    tau_C_W: np.ndarray
    surfaces: tuple

    def resultant(self) -> tuple[np.ndarray, np.ndarray]:
        """The resultant force f (3,) [N] and its moment M (3,) [N·m] about W's origin: the sum,
        contact by contact in order, of f_k and p_k × f_k + τ_k."""
        f, M = np.zeros(3), np.zeros(3)
        for p, f_k, tau_k in zip(self.p_WC, self.f_C_W, self.tau_C_W, strict=True):
            f = f + f_k
            M = M + (np.cross(p, f_k) + tau_k)
        return f, M

    def centre_of_pressure(self) -> np.ndarray | None:
        """:func:`centre_of_pressure` (3,) of the resultant at the force-weighted mean contact
        height (the mean contact point as the hint); None without contact force."""
        if not len(self.p_WC):
            return None
        f, M = self.resultant()
        weights = np.linalg.norm(self.f_C_W, axis=1) + 1e-12
        p_mean = (self.p_WC * weights[:, None]).sum(0) / weights.sum()
        return centre_of_pressure(f, M, float(p_mean[2]), p_mean)

    def region(self, min_force: float | None = None) -> np.ndarray:
        """The vertices (R, 3) of every contact surface (the points of point contacts); with
        ``min_force`` [N], only of the contacts carrying more than that."""
        if min_force is None:
            keep = [True] * len(self.surfaces)
        else:
            keep = list(np.linalg.norm(self.f_C_W, axis=1) > min_force)
        return np.reshape([v for k, s in zip(keep, self.surfaces, strict=True) if k for v in s],
                          (-1, 3))


def body_contacts(plant, inspector, contact_results, body_index) -> BodyContacts:
    """The contacts of Drake ``contact_results`` acting on the body ``body_index`` of ``plant``
    (every contact is assumed to involve it; ``inspector``: the scene graph's model inspector).
    Hydroelastic: Drake's ``F_Ac_W`` acts on the body of the surface's geometry M at its
    centroid; point pairs: ``contact_force`` acts on body B at the contact point."""
    points, forces, torques, surfaces = [], [], [], []
    for i in range(contact_results.num_hydroelastic_contacts()):
        info = contact_results.hydroelastic_contact_info(i)
        surface = info.contact_surface()
        body_M = plant.GetBodyFromFrameId(inspector.GetFrameId(surface.id_M())).index()
        sign = 1.0 if body_M == body_index else -1.0
        F_Ac_W = info.F_Ac_W()
        points.append(np.asarray(surface.centroid()))
        forces.append(sign * np.asarray(F_Ac_W.translational()))
        torques.append(sign * np.asarray(F_Ac_W.rotational()))
        mesh = surface.tri_mesh_W() if surface.is_triangle() else surface.poly_mesh_W()
        surfaces.append([np.asarray(mesh.vertex(j)) for j in range(mesh.num_vertices())])
    for i in range(contact_results.num_point_pair_contacts()):
        info = contact_results.point_pair_contact_info(i)
        sign = 1.0 if info.bodyB_index() == body_index else -1.0
        points.append(np.asarray(info.contact_point()))
        forces.append(sign * np.asarray(info.contact_force()))
        torques.append(np.zeros(3))
        surfaces.append([points[-1]])
    return BodyContacts(np.reshape(points, (-1, 3)), np.reshape(forces, (-1, 3)),
                        np.reshape(torques, (-1, 3)), tuple(surfaces))
