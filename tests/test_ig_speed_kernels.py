"""The compiled kernels behind IG's select pass against their NumPy / GEOS references, bit for
bit: the point-to-pocket distance of the quasistatic model's slip-in alternative and the patch
contact likelihood's support and gap reductions."""

import numpy as np
import pytest
import shapely

from bctoolkit.core.config import build
from bctoolkit.likelihoods.contact import patch_log_likelihood, patch_log_likelihood_blocks
from bctoolkit.sim.contact.quasistatic import distance_to_polygon, polygon_segments

KINDS = ["rectangle", "ellipse", "rectangle_teeth", "ellipse_teeth", "arch"]


@pytest.mark.parametrize("kind", KINDS)
def test_distance_to_polygon_is_shapely_distance(kind):
    poly = build("geometry", {"kind": kind}).pocket_profile
    b = np.asarray(poly.bounds)
    pts = np.random.default_rng(0).uniform(b[:2] - 0.004, b[2:] + 0.004, (4000, 2))
    pts[:3] = np.asarray(poly.exterior.coords)[:3]  # on the boundary: 0
    ref = shapely.distance(shapely.points(pts), poly)
    got = distance_to_polygon(pts, polygon_segments(poly))
    assert np.array_equal(got, ref)
    assert 0.2 < np.mean(got == 0) < 0.8 and np.all(got[:3] == 0)


def _patch_reference(P, P_mask, sim_c, Q, Q_mask, obs_c, sigma, d_max, n_dirs=32):
    """The NumPy patch likelihood (Kq, N) the kernels replaced: support functions by masked
    max, the planar gap by broadcasting."""
    p_mask = P_mask & sim_c[:, None]
    q_mask = Q_mask & obs_c[:, None]
    predicted, observed = p_mask.any(axis=1), q_mask.any(axis=1)
    ang = np.arange(n_dirs) * (2 * np.pi / n_dirs)
    u = np.stack([np.cos(ang), np.sin(ang)], 1)
    h = np.where(p_mask[..., None], P[..., :2] @ u.T, -np.inf).max(axis=1)
    h = np.where(predicted[:, None], h, 0.0)
    z = np.where(predicted, np.sum(np.where(p_mask, P[..., 2], 0.0), 1)
                 / np.maximum(p_mask.sum(1), 1), 0.0)
    gap = (Q[..., :2] @ u.T)[:, :, None, :] - h[None, None]
    d2 = np.maximum(gap.max(axis=-1), 0.0) ** 2 + (Q[:, :, None, 2] - z[None, None]) ** 2
    d2 = np.minimum(np.where(q_mask[:, :, None], d2, np.inf).min(axis=1), d_max ** 2)
    o, s = observed[:, None], predicted[None, :]
    return -np.where(o & s, d2, np.where(o ^ s, d_max ** 2, 0.0)) / (2.0 * sigma ** 2)


def _sets(rng, n, m):
    pts = rng.normal(0, 3e-3, (n, m, 3))
    mask = rng.uniform(size=(n, m)) < 0.7
    return pts, mask, rng.uniform(size=n) < 0.8


def test_patch_kernels_are_the_numpy_reference():
    rng = np.random.default_rng(4)
    P, Pm, pc = _sets(rng, 40, 9)
    Q, Qm, qc = _sets(rng, 7, 3)
    ref = _patch_reference(P, Pm, pc, Q, Qm, qc, 1e-3, 0.01)
    got = patch_log_likelihood(P, Pm, pc, Q, Qm, qc, 1e-3, 0.01)
    assert np.array_equal(got, ref) and np.isfinite(got).all()
    A = 3
    PB, PBm, pbc = _sets(rng, A * 10, 9)
    QB, QBm, qbc = _sets(rng, A * 4, 1)
    blocks = patch_log_likelihood_blocks(
        PB.reshape(A, 10, 9, 3), PBm.reshape(A, 10, 9), pbc.reshape(A, 10),
        QB.reshape(A, 4, 1, 3), QBm.reshape(A, 4, 1), qbc.reshape(A, 4), 1e-3, 0.01)
    for a in range(A):
        s, t = slice(10 * a, 10 * a + 10), slice(4 * a, 4 * a + 4)
        assert np.array_equal(blocks[a], _patch_reference(PB[s], PBm[s], pbc[s], QB[t],
                                                          QBm[t], qbc[t], 1e-3, 0.01))
