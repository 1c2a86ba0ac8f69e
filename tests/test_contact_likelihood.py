"""Contact likelihood (Eq. 8): known answers, empty-set rules, peak at the truth."""

import numpy as np
import pytest
from conftest import make_contact_task

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.config import build
from bctoolkit.core.observations import ContactEvidence, ContactPrediction
from bctoolkit.core.pose import compose, to_se3
from bctoolkit.likelihoods.contact import chamfer_log_likelihood, patch_log_likelihood
from bctoolkit.likelihoods.contact_evidence import extract_evidence, synthetic_observation


@pytest.fixture(scope="module")
def task():
    return make_contact_task()


def test_chamfer_known_answers_and_empty_set_rules():
    sigma, d_max = 0.002, 0.01
    cap = d_max ** 2 / (2 * sigma ** 2)
    P = np.array([[[0.0, 0.0, 0.0], [0.003, 0.0, 0.0]],  # two predicted points
                  [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],  # none predicted
                  [[0.5, 0.0, 0.0], [0.0, 0.0, 0.0]]])  # one far point: truncated
    Pm = np.array([[True, True], [False, False], [True, False]])
    sim_c = np.array([True, False, True])
    Q = np.array([[[0.0, 0.001, 0.0]], [[0.0, 0.0, 0.0]]])
    Qm = np.array([[True], [False]])
    obs_c = np.array([True, False])
    ll = chamfer_log_likelihood(P, Pm, sim_c, Q, Qm, obs_c, sigma, d_max)
    expect0 = -((1e-6) + (9e-6 + 1e-6)) / (2 * sigma ** 2)
    assert ll[0, 0] == pytest.approx(expect0)
    assert ll[0, 1] == pytest.approx(-cap)  # observed contact, none predicted
    assert ll[0, 2] == pytest.approx(-cap)  # truncated at d_max
    assert ll[1, 0] == pytest.approx(-2 * cap)  # two predicted points, no contact observed
    assert ll[1, 1] == 0.0  # neither
    assert ll[1, 2] == pytest.approx(-cap)
    assert np.all(np.isfinite(ll))


def test_invalid_hypotheses_get_minus_inf_and_never_nan(task):
    lik = build("likelihood", {"kind": "contact", "mode": "centroid"}, task)
    N = 3
    pred = ContactPrediction(np.array([True, True, False]), np.array([0.04, np.nan, 0.03]),
                             np.zeros((N, 1, 3)), np.array([[True], [True], [False]]),
                             np.array([True, True, True]))
    ev = ContactEvidence(np.zeros((1, 3)), np.ones(1), True, 0.04, to_se3(np.zeros((2, 3)), 0.05))
    ll = lik.score(pred, ev)
    assert np.isfinite(ll[0]) and ll[1] == -np.inf and np.isfinite(ll[2])
    assert not np.any(np.isnan(ll))


@pytest.mark.parametrize("mode", ["patch", "centroid"])
def test_contact_likelihood_peaks_near_truth(task, mode):
    rng = np.random.default_rng(1)
    m = build("contact_model", {"kind": "quasistatic"}, task)
    lik = build("likelihood", {"kind": "contact", "mode": mode}, task)
    x_true = np.array([[0.553, -0.004, 0.7]])
    H = np.c_[x_true[0, 0] + rng.uniform(-0.006, 0.006, 1500),
              x_true[0, 1] + rng.uniform(-0.006, 0.006, 1500), rng.uniform(-np.pi, np.pi, 1500)]
    H = np.r_[H, x_true]  # the truth last: ties would not pick it
    total = np.zeros(len(H))
    # rim probes at informative offsets (each lands on a different side of the pocket)
    for a in (
        ProbeAction(0.0, 0.0, 0.0),
        ProbeAction(-0.006, 0.002, 0.7),
        ProbeAction(0.009, -0.004, 0.7),
        ProbeAction(0.003, 0.002, 2.3),
        ProbeAction(0.003, -0.010, 0.7),
    ):
        pred = m.simulate(x_true, a)
        obs = synthetic_observation(task, pred, 0, a, rng=rng, f_noise=0.05, t_noise=0.002)
        total += lik.log_likelihood(H, obs)
    assert np.all(np.isfinite(total))
    best = H[np.argmax(total)]
    assert np.linalg.norm(best[:2] - x_true[0, :2]) < 1.5e-3
    assert total[-1] > np.quantile(total, 0.99)


def test_evidence_is_cached_per_observation(task):
    m = build("contact_model", {"kind": "quasistatic"}, task)
    lik = build("likelihood", {"kind": "contact"}, task)
    a = ProbeAction(0.004, 0.0, 0.0)
    pred = m.simulate(compose(task.probe_tool_pose(a), [-0.003, 0.0, 0.0])[None], a)
    assert pred.in_contact[0]
    obs = synthetic_observation(task, pred, 0, a)
    ev1 = lik.evidence.get(obs)
    assert lik.evidence.get(obs) is ev1
    np.testing.assert_allclose(ev1.points_W, extract_evidence(obs, task).points_W)


def test_patch_mode_known_answers():
    sigma, d_max = 0.001, 0.01
    z = 0.04
    mm = 1e-3
    # hypothesis 0: a 2 x 2 mm patch (centre of pressure + its 4 corners); 1: no contact
    P = np.zeros((2, 5, 3))
    P[0, :, :2] = np.array([[1, 1], [0, 0], [2, 0], [2, 2], [0, 2]]) * mm
    P[..., 2] = z
    Pm = np.array([[True] * 5, [False] * 5])
    sim_c = np.array([True, False])
    Q = np.array(
        [[[1.5 * mm, 0.2 * mm, z]], [[3 * mm, 1 * mm, z]], [[3 * mm, 3 * mm, z + 0.5 * mm]]]
    )
    Qm = np.ones((3, 1), bool)
    ll = patch_log_likelihood(P, Pm, sim_c, Q, Qm, np.ones(3, bool), sigma, d_max)
    assert ll[0, 0] == 0.0  # inside the patch: no penalty, unlike the centroid rule
    assert ll[1, 0] == pytest.approx(-((1 * mm) ** 2) / (2 * sigma**2))
    assert ll[2, 0] == pytest.approx(-(2 * mm**2 + (0.5 * mm) ** 2) / (2 * sigma**2))
    np.testing.assert_allclose(ll[:, 1], -(d_max**2) / (2 * sigma**2))  # observed, not predicted
    c = chamfer_log_likelihood(P[:, :1], Pm[:, :1], sim_c, Q, Qm, np.ones(3, bool), sigma, d_max)
    assert c[0, 0] == pytest.approx(-((0.5 * mm) ** 2 + (0.8 * mm) ** 2) / (2 * sigma**2))
