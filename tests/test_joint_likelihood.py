"""Joint likelihood (Eq. 12): term switches and weights, the depth term, 180° flips, pairwise."""

import numpy as np
import pytest
from conftest import make_contact_task

from bctoolkit.core import registry
from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.config import PluginConfig, build, plugin_class
from bctoolkit.core.interfaces import Likelihood
from bctoolkit.core.observations import DepthObservation
from bctoolkit.core.pose import compose
from bctoolkit.likelihoods.contact_evidence import evidence_from_prediction, synthetic_observation


@pytest.fixture(scope="module")
def task():
    return make_contact_task()


@pytest.fixture(scope="module")
def model(task):
    return build("contact_model", {"kind": "quasistatic"}, task)


X_TRUE = np.array([[0.552, 0.003, -0.4]])


def test_terms_switch_and_weight(task, model):
    """Eq. 12 term by term (the rigid model alone: slip_overhang None)."""
    rng = np.random.default_rng(2)
    a = ProbeAction(0.004, 0.002, -0.4)
    obs = synthetic_observation(task, model.simulate(X_TRUE, a), 0, a)
    H = np.c_[
        X_TRUE[0, 0] + rng.uniform(-0.01, 0.01, 50),
        X_TRUE[0, 1] + rng.uniform(-0.01, 0.01, 50),
        rng.uniform(-np.pi, np.pi, 50),
    ]
    c = build("likelihood", {"kind": "contact"}, task).log_likelihood(H, obs)
    t = build("likelihood", {"kind": "trajectory"}, task).log_likelihood(H, obs)
    j = build(
        "likelihood", {"kind": "joint", "p_out": 0.0, "slip_overhang": None}, task
    ).log_likelihood(H, obs)
    np.testing.assert_allclose(j, c + t)
    jw = build(
        "likelihood",
        {
            "kind": "joint",
            "w_contact": 2.0,
            "w_trajectory": 0.5,
            "p_out": 0.0,
            "slip_overhang": None,
        },
        task,
    )
    np.testing.assert_allclose(jw.log_likelihood(H, obs), 2 * c + 0.5 * t)
    jc = build(
        "likelihood",
        {"kind": "joint", "use_trajectory": False, "p_out": 0.0, "slip_overhang": None},
        task,
    )
    np.testing.assert_allclose(jc.log_likelihood(H, obs), c)
    jt = build(
        "likelihood",
        {"kind": "joint", "use_contact": False, "p_out": 0.0, "slip_overhang": None},
        task,
    )
    np.testing.assert_allclose(jt.log_likelihood(H, obs), t)
    # the probe-level outlier mixture: log((1 - p) e^L + p e^c_out), bounded below
    jr = build(
        "likelihood", {"kind": "joint", "p_out": 0.02, "c_out": -15.0, "slip_overhang": None}, task
    ).log_likelihood(H, obs)
    np.testing.assert_allclose(jr, np.logaddexp(np.log(0.98) + c + t, np.log(0.02) - 15.0))
    assert np.all(jr >= np.log(0.02) - 15.0)


class _FakeDepth(Likelihood):
    """Depth stand-in: -|x - 0.55| per hypothesis (test only)."""

    class Config(PluginConfig):
        kind: str = "_test_fake_depth"

    def __init__(self, cfg, task):
        self.calls = 0

    def log_likelihood(self, poses, obs, action=None):
        assert isinstance(obs, DepthObservation)
        return -np.abs(poses[:, 0] - 0.55)


def test_depth_term_is_used_when_the_probe_has_a_depth_image(task, model):
    registry.register("likelihood", "_test_fake_depth")(_FakeDepth)
    try:
        a = ProbeAction(0.004, 0.002, -0.4)
        img = DepthObservation(
            np.full((task.intrinsics.height, task.intrinsics.width), 0.1),
            task.intrinsics,
            task.observe_X_WC(),
        )
        pred = model.simulate(X_TRUE, a)
        obs_d = synthetic_observation(task, pred, 0, a, depth=img)
        obs = synthetic_observation(task, pred, 0, a)
        H = compose(X_TRUE[0], np.array([[0, 0, 0], [0.002, 0, 0], [0, 0, 1.0]]))
        j = build(
            "likelihood",
            {"kind": "joint", "depth": {"kind": "_test_fake_depth"}, "w_depth": 3.0},
            task,
        )
        base = j.log_likelihood(H, obs)
        np.testing.assert_allclose(j.log_likelihood(H, obs_d), base - 3.0 * np.abs(H[:, 0] - 0.55))
        off = build(
            "likelihood",
            {"kind": "joint", "depth": {"kind": "_test_fake_depth"}, "use_depth": False},
            task,
        )
        np.testing.assert_allclose(off.log_likelihood(H, obs_d), base)
    finally:
        registry._unregister("likelihood", "_test_fake_depth")


@pytest.mark.parametrize("mode", ["patch", "centroid"])
def test_distinguishes_the_180_degree_flip_of_a_toothed_profile(task, model, mode):
    """Depth of the block's top alone cannot tell the flipped pocket (the footprint is
    symmetric); a probe that would enter the true pocket hits the top face under the flip."""
    g = task.geometry
    assert not any(abs(s - np.pi) < 1e-6 for s in g.symmetry)  # the pocket is not C2
    flip = compose(X_TRUE[0], [0.0, 0.0, np.pi])[None]
    joint = build("likelihood", {"kind": "joint", "contact_mode": mode}, task)
    contact = build("likelihood", {"kind": "contact", "mode": mode}, task)
    rng = np.random.default_rng(4)
    H = np.r_[X_TRUE, flip]
    total_j, total_c = np.zeros(2), np.zeros(2)
    for a in (ProbeAction(0.002, 0.003, -0.4), ProbeAction(0.0, 0.004, -0.4)):
        obs = synthetic_observation(
            task, model.simulate(X_TRUE, a), 0, a, rng=rng, f_noise=0.05, t_noise=0.002
        )
        total_j += joint.log_likelihood(H, obs)
        total_c += contact.log_likelihood(H, obs)
    assert total_j[0] - total_j[1] > 20.0
    assert total_c[0] - total_c[1] > 5.0


@pytest.mark.parametrize("mode", ["patch", "centroid"])
def test_pairwise_rows_equal_log_likelihood_of_synthesised_observations(task, mode):
    rng = np.random.default_rng(7)
    joint = build("likelihood", {"kind": "joint", "contact_mode": mode}, task)
    a = ProbeAction(0.003, -0.002, 0.2)
    K = 24
    P = np.c_[
        0.55 + rng.uniform(-0.006, 0.006, K),
        rng.uniform(-0.006, 0.006, K),
        rng.uniform(-np.pi, np.pi, K),
    ]
    P[:3] = compose(
        task.probe_tool_pose(a), np.array([[0, 0, 0], [0.0002, 0, 0.001], [-0.003, 0, 0]])
    )
    W = joint.pairwise_log_likelihood(P, a)
    assert W.shape == (K, K) and not np.any(np.isnan(W))
    p, c_out = joint.cfg.p_out, joint.cfg.c_out
    best = np.logaddexp(np.log1p(-p), np.log(p) + c_out)  # each hypothesis explains itself: L = 0
    np.testing.assert_allclose(np.diag(W), best, atol=1e-9)
    pred = joint.model.simulate(P, a)
    assert pred.in_contact.any() and (~pred.in_contact).any()
    for i in range(K):
        ev = evidence_from_prediction(pred, i, task.X_TC)
        np.testing.assert_allclose(W[i], joint.log_likelihood(P, ev, a), rtol=1e-10, atol=1e-9)


def test_slip_in_alternative_known_answer():
    """A peg that overhangs the rim by d < d_0 and went in (max displacement): the rigid model
    gives it the outlier floor, the slip mixture ≈ log σ((d_0 - d)/s) (the slid-in prediction
    explains the probe exactly). A large overhang is unchanged; rim stops are hardly changed."""
    import shapely

    from bctoolkit.policies.base import hypothesis_action

    task = make_contact_task("rectangle")
    model = build("contact_model", {"kind": "quasistatic"}, task)
    x = np.array([0.552, 0.003, 0.3])
    a = hypothesis_action(task, x)  # the peg placed at x
    clear = float(task.geometry.clearance)
    R = np.array([[np.cos(x[2]), -np.sin(x[2])], [np.sin(x[2]), np.cos(x[2])]])
    H = np.array([x + np.r_[R @ [dx, 0.0], 0.0] for dx in (0.0, clear + 1e-4, clear + 3e-3)])
    # the world's outcome: the peg went in (the prediction at x, which fits the pocket)
    obs = synthetic_observation(task, model.simulate(x[None], a), 0, a)
    rigid = build("likelihood", {"kind": "joint", "slip_overhang": None}, task).log_likelihood(
        H, obs
    )
    J = build("likelihood", {"kind": "joint"}, task)
    mixed = J.log_likelihood(H, obs)
    pred = model.simulate(H, a)
    d, alt = model.entry_alternative(H, a, pred)
    ring = model.footprints_O(H[1:2], a)[0, :-1]
    d_ref = shapely.distance(shapely.points(ring), task.geometry.pocket_profile).max()
    assert d[1] == pytest.approx(d_ref) and 5e-5 < d[1] < 2e-4  # overhang ≈ 0.1 mm
    assert np.isinf(d[0])  # fits: the model already predicts entry, no alternative
    p = 1.0 / (1.0 + np.exp(-(J.cfg.slip_overhang - d[1]) / J.cfg.slip_width))
    assert rigid[1] < -15.0  # rigid: stop on the rim vs. a probe that went in -> outlier floor
    assert mixed[1] == pytest.approx(np.log(p), abs=0.5) and mixed[1] > rigid[1] + 10
    assert mixed[0] == pytest.approx(rigid[0]) and mixed[2] == pytest.approx(rigid[2], abs=1e-3)
    # pairwise: column 1 against row 0's (went-in) observation takes the same mixture
    P = J.pairwise_log_likelihood(H, a)
    assert P[0, 1] == pytest.approx(mixed[1], abs=1.0) and P[0, 1] > rigid[1] + 10


@pytest.mark.parametrize(
    "component, renamed", [("contact", {"mode": "contact_mode"}), ("trajectory", {})]
)
def test_joint_config_defaults_equal_the_component_likelihoods(component, renamed):
    """The joint likelihood's contact / trajectory parameters default to exactly those of the
    component likelihoods (one definition), and it builds their configs from its own."""
    joint = plugin_class("likelihood", "joint").Config()
    part = plugin_class("likelihood", component).Config()
    joint_values = joint.model_dump()
    for name, value in part.model_dump(exclude={"kind"}).items():
        assert joint_values[renamed.get(name, name)] == value, name
    built = joint.contact_config() if component == "contact" else joint.trajectory_config()
    assert built == part
