import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")


# ---- contact-likelihood test task (shared by the contact evidence/likelihood/model tests) ----
def make_contact_task(kind="rectangle_teeth", **geom):
    """A small task for the contact tests: geometry ``kind`` (with ``geom`` overrides), prior
    ±15 mm about (0.55, 0, 0), a 32x32 wrist camera 8 cm above and 6 cm behind the tool tip."""
    import numpy as np

    from bctoolkit.core.actions import PoseBounds
    from bctoolkit.core.config import build
    from bctoolkit.core.observations import CameraIntrinsics
    from bctoolkit.core.task import TaskModel

    g = build("geometry", {"kind": kind, **geom})
    bounds = PoseBounds.around([0.55, 0.0, 0.0], 0.015)
    X_TC = np.eye(4)
    X_TC[:3, 3] = [0.0, -0.06, 0.08]
    return TaskModel(g, bounds, CameraIntrinsics.from_fov(32, 32, 0.6), X_TC,
                     np.array([0.55, 0.0, 0.0]), 0.01, 0.02, 5.0, 0.02, 0.12)
# ---- end of contact-likelihood test task ----

# ----------------------------------------------------------------------------- baselines (base)
# Shared by tests/test_icp.py, test_icp_foundationpose.py, test_ukf.py, test_factor_graph.py.
def make_baseline_task(geometry=None, half_xy=0.015, half_theta=None, center=(0.55, 0.0, 0.0)):
    """The default scenario's nominal task (as ``TaskModel.from_config`` builds it) on
    ``geometry`` (default: the asymmetric ``rectangle_teeth`` plugin), with a 64 × 64 camera;
    prior support ±half_xy [m] and ±half_theta [rad] (default π: full yaw) around center."""
    import math

    import numpy as np

    from bctoolkit.core.actions import PoseBounds
    from bctoolkit.core.config import build
    from bctoolkit.core.observations import CameraIntrinsics
    from bctoolkit.core.task import TaskModel, look_at

    half_theta = math.pi if half_theta is None else half_theta
    g = geometry if geometry is not None else build("geometry", {"kind": "rectangle_teeth"})
    bounds = PoseBounds.around(center, half_xy, half_theta)
    p_TC, look = np.array([0.0, -0.06, 0.08]), np.array([0.0, 0.0, -0.12])
    X_TC = np.eye(4)
    X_TC[:3, 3] = p_TC
    X_TC[:3, :3] = look_at(p_TC, look)
    return TaskModel(g, bounds, CameraIntrinsics.from_fov(64, 64, 0.6), X_TC, bounds.center,
                     0.01, 0.02, 5.0, 0.02, 0.12)


def surface_contact_evidence(task, pose, n, rng, scores=None):
    """ContactEvidence of n points sampled on the top face/rim of the hole model (those a
    probe from above can touch) at the planar pose ``pose``, in W; scores default to 1."""
    import numpy as np

    from bctoolkit.core.observations import ContactEvidence
    from bctoolkit.core.pose import to_se3

    p_O, _ = task.geometry.sample_hole_surface(10 * n + 40, rng)
    p_O = p_O[p_O[:, 2] > -0.01][:n]
    X = to_se3(np.asarray(pose), task.hole_z)
    p_W = p_O @ X[:3, :3].T + X[:3, 3]
    sc = np.ones(len(p_W)) if scores is None else scores
    return ContactEvidence(p_W, sc, True, task.hole_z, np.eye(4)[None])
# ----------------------------------------------------------------------------- end baselines (base)


# --- shared helpers (experiments) ---
# Small fake plugins (geometry, world adapter, estimator, policy, likelihood) for the
# experiment-runner tests: they implement bctoolkit.core.interfaces with trivial physics, so
# runner, sweep, resume and report tests are fast and independent of the Drake world. Sweep
# tests import this file in their workers through ``plugin_modules`` (by path, FAKE_FILE), so
# the plugins register there too. ``fake_episode`` is an episode config dict on the fakes.
import time  # noqa: E402
from typing import Literal  # noqa: E402

import numpy as np  # noqa: E402
from pydantic import Field  # noqa: E402

from bctoolkit.core.actions import ProbeAction  # noqa: E402
from bctoolkit.core.belief import ParticleBelief  # noqa: E402
from bctoolkit.core.config import PluginConfig  # noqa: E402
from bctoolkit.core.interfaces import Estimator, Policy, RobotAdapter  # noqa: E402
from bctoolkit.core.observations import (  # noqa: E402
    ContactObservation,
    DepthObservation,
    StopReason,
)
from bctoolkit.core.pose import to_se3, wrap_yaw  # noqa: E402
from bctoolkit.core.registry import register  # noqa: E402
from bctoolkit.metrics.insertion import InsertionResult  # noqa: E402

FAKE_FILE = os.path.abspath(__file__)
HALF = 0.01  # m, half side of the fake square peg


@register("geometry", "fake_square")
class FakeSquare:
    """Fake 2 cm square block (C2 symmetry declared) for runner tests."""

    class Config(PluginConfig):
        kind: Literal["fake_square"] = "fake_square"
        block_height: float = 0.03

    def __init__(self, cfg=None):
        self.cfg = cfg or self.Config()
        self.name = "fake_square"
        self.block_height = self.cfg.block_height
        self.symmetry = np.array([0.0, np.pi])
        self.clearance = 5e-4

    def model_points(self, n, rng):
        """Points on the square's outline at z = 0, in O (asymmetric marker at +x)."""
        t = rng.uniform(0, 4, size=n)
        side = np.floor(t).astype(int)
        u = (t - side) * 2 * HALF - HALF
        xy = np.zeros((n, 2))
        xy[side == 0] = np.c_[np.full((side == 0).sum(), HALF), u[side == 0]]
        xy[side == 1] = np.c_[u[side == 1], np.full((side == 1).sum(), HALF)]
        xy[side == 2] = np.c_[np.full((side == 2).sum(), -HALF), u[side == 2]]
        xy[side == 3] = np.c_[u[side == 3], np.full((side == 3).sum(), -HALF)]
        return np.c_[xy, np.zeros(n)]


@register("adapter", "fake_world")
class FakeWorld(RobotAdapter):
    """Fake world: depth pixels encode a noisy (x, y, θ mod π) reading; probes a precise one."""

    class Config(PluginConfig):
        kind: Literal["fake_world"] = "fake_world"
        sigma_xy: float = 0.003
        sigma_theta: float = 0.3
        contact_sigma_xy: float = 0.0005
        contact_sigma_theta: float = 0.02
        sleep_s: float = 0.0
        fail_on: Literal["none", "vision", "probe", "insert"] = "none"

    def __init__(self, cfg, scenario, task, rng):
        self.cfg, self.task, self.rng = cfg, task, rng
        if scenario.hole_pose is not None:
            self.gt = np.asarray(scenario.hole_pose, float)
        else:
            self.gt = task.bounds.sample(1, rng)[0]
        self.closed = False

    def _maybe(self, where):
        if self.cfg.sleep_s:
            time.sleep(self.cfg.sleep_s)
        if self.cfg.fail_on == where:
            raise RuntimeError(f"fake world failure in {where}")

    def observe_depth(self):
        self._maybe("vision")
        sigma = [self.cfg.sigma_xy, self.cfg.sigma_xy, self.cfg.sigma_theta]
        z = self.gt + self.rng.normal(0, sigma)
        d = np.ones((4, 4))
        d[0, :3] = [z[0] + 1.0, z[1] + 1.0, np.mod(z[2], np.pi) + 1.0]
        return DepthObservation(d, self.task.intrinsics.scaled(4, 4), self.task.observe_X_WC())

    def probe(self, action):
        self._maybe("probe")
        z = self.gt + self.rng.normal(0, [self.cfg.contact_sigma_xy, self.cfg.contact_sigma_xy,
                                          self.cfg.contact_sigma_theta])
        w = np.zeros((2, 6))
        w[:, :3] = z
        X = to_se3(np.tile(self.task.probe_tool_pose(action), (2, 1)), self.task.hole_z + 0.01)
        return ContactObservation(np.array([0.0, 0.1]), w, X, StopReason.FORCE_THRESHOLD, action)

    def insert(self, pose):
        self._maybe("insert")
        d = np.asarray(pose) - self.gt
        dth = np.min(np.abs(wrap_yaw(d[2] - np.array([0.0, np.pi]))))
        ok = bool(np.hypot(d[0], d[1]) < 0.002 and dth < 0.1)
        return InsertionResult(ok, 0.02 if ok else 0.0, 1.0)

    def ground_truth(self):
        return self.gt.copy()

    def close(self):
        self.closed = True


@register("estimator", "fake_pf")
class FakePF(Estimator):
    """Fake particle filter with Gaussian likelihoods on the fake world's readings."""

    class Config(PluginConfig):
        kind: Literal["fake_pf"] = "fake_pf"
        num_particles: int = Field(400, ge=1)
        vision_only: bool = False
        crash: bool = False

    def __init__(self, cfg, task):
        self.cfg, self.task = cfg, task
        self.uses_contact = not cfg.vision_only

    def reset(self, bounds, rng):
        if self.cfg.crash:
            os._exit(7)  # a worker process dying mid-episode
        self.rng = rng
        self.poses = bounds.sample(self.cfg.num_particles, rng)
        self.log_w = np.zeros(len(self.poses))

    def update(self, obs, action=None):
        p = self.poses
        if isinstance(obs, DepthObservation):
            z = obs.depth[0, :3] - 1.0
            dth = np.abs(wrap_yaw(2 * (p[:, 2] - z[2]))) / 2  # θ mod π
            ll = -0.5 * (((p[:, 0] - z[0]) / 0.003) ** 2 + ((p[:, 1] - z[1]) / 0.003) ** 2
                         + (dth / 0.3) ** 2)
        else:
            z = obs.wrench_S[0, :3]
            dth = np.abs(wrap_yaw(p[:, 2] - z[2]))
            ll = -0.5 * (((p[:, 0] - z[0]) / 0.001) ** 2 + ((p[:, 1] - z[1]) / 0.001) ** 2
                         + (dth / 0.05) ** 2)
        self.log_w = self.log_w + ll
        b = ParticleBelief(self.poses, self.log_w)
        ess = b.ess
        # resample + jitter so the set keeps resolution
        idx = self.rng.choice(len(p), size=len(p), p=b.weights)
        self.poses = p[idx] + self.rng.normal(0, [3e-4, 3e-4, 0.01], size=p.shape)
        self.poses[:, 2] = wrap_yaw(self.poses[:, 2])
        self.log_w = np.zeros(len(p))
        return {"ess": ess}

    def belief(self):
        return ParticleBelief(self.poses, self.log_w)

    def estimate(self):
        return self.belief().mean()


@register("policy", "fake_first")
class FakeFirst(Policy):
    """Fake policy: a random candidate of a 3x3 grid."""

    class Config(PluginConfig):
        kind: Literal["fake_first"] = "fake_first"

    def __init__(self, cfg, task):
        self.cfg = cfg
        self.bound = None

    def bind(self, estimator):
        self.bound = estimator

    def candidates(self, belief):
        return [ProbeAction(dx, dy, 0.0) for dx in (-0.005, 0, 0.005) for dy in (-0.005, 0, 0.005)]

    def select(self, belief, candidates, rng):
        return candidates[int(rng.integers(len(candidates)))]


@register("likelihood", "fake_reading")
class FakeReadingLikelihood:
    """Fake likelihood: Gaussian on the fake world's encoded readings (depth or probe)."""

    class Config(PluginConfig):
        kind: Literal["fake_reading"] = "fake_reading"
        flip: bool = False  # a deliberately wrong model (reads θ + π)

    def __init__(self, cfg, task):
        self.cfg = cfg

    def log_likelihood(self, poses, obs, action=None):
        p = np.asarray(poses, dtype=np.float64)
        z = obs.depth[0, :3] - 1.0 if isinstance(obs, DepthObservation) else obs.wrench_S[0, :3]
        th = z[2] + (np.pi if self.cfg.flip else 0.0)
        if isinstance(obs, DepthObservation):
            dth = np.abs(wrap_yaw(2 * (p[:, 2] - th))) / 2
        else:
            dth = np.abs(wrap_yaw(p[:, 2] - th))
        return -0.5 * (((p[:, 0] - z[0]) / 0.002) ** 2 + ((p[:, 1] - z[1]) / 0.002) ** 2
                       + (dth / 0.2) ** 2)


def fake_episode(**over) -> dict:
    """An episode config dict on the fakes."""
    d = {"seed": 0, "scenario": {"geometry": {"kind": "fake_square"},
                                 "world": {"kind": "fake_world"},
                                 "hole_pose": [0.551, -0.002, 0.4]},
         "estimator": {"kind": "fake_pf", "num_particles": 300}, "policy": {"kind": "fake_first"},
         "vision": {"frames": 2}, "budget": {"probes": 3}}
    for k, v in over.items():
        d[k] = v
    return d
# --- end shared helpers (experiments) ---


# --- shared helpers (depth) ---
def make_camera_task(kind="rectangle_teeth", w=48, h=48, half_xy=0.015, half_theta=None):
    """The depth tests' task: geometry ``kind``, prior ±half_xy [m] and ±half_theta [rad]
    (default π) about (0.55, 0, 0), a w × h wrist camera 8 cm above and 6 cm behind the tip,
    looking 12 cm below the tool."""
    import math

    import numpy as np

    from bctoolkit.core.actions import PoseBounds
    from bctoolkit.core.config import build
    from bctoolkit.core.observations import CameraIntrinsics
    from bctoolkit.core.task import TaskModel, look_at

    half_theta = math.pi if half_theta is None else half_theta
    g = build("geometry", {"kind": kind})
    p_TC = np.array([0.0, -0.06, 0.08])
    X_TC = np.eye(4)
    X_TC[:3, 3] = p_TC
    X_TC[:3, :3] = look_at(p_TC, [0.0, 0.0, -0.12])
    return TaskModel(g, PoseBounds.around([0.55, 0.0, 0.0], half_xy, half_theta),
                     CameraIntrinsics.from_fov(w, h, 0.6), X_TC, np.array([0.55, 0.0, 0.0]),
                     0.01, 0.02, 5.0, 0.02, 0.12)
# --- end shared helpers (depth) ---


# --- shared helpers (grid targets: a likelihood plugin of Gaussian bumps) ---
from scipy.special import logsumexp  # noqa: E402

SIGMA = (1.5e-3, 1.5e-3, 0.08)  # one frame's bump (m, m, rad)


@register("likelihood", "_grid_bumps")
class GridBumps:
    """log L(x) = log Σ_m a_m exp(-½ |(x - μ_m) / σ|²) (yaw wrapped); ignores the observation."""

    class Config(PluginConfig):
        kind: Literal["_grid_bumps"] = "_grid_bumps"
        modes: list[list[float]]
        amplitudes: list[float]
        sigma: list[float] = list(SIGMA)

    def __init__(self, cfg, task):
        self.mu = np.asarray(cfg.modes, dtype=np.float64)
        self.log_a = np.log(np.asarray(cfg.amplitudes, dtype=np.float64))
        self.sigma = np.asarray(cfg.sigma, dtype=np.float64)
        self.evals = 0

    def log_likelihood(self, poses, obs=None, action=None):
        self.evals += len(poses)
        d = np.asarray(poses)[:, None, :] - self.mu[None]
        d[..., 2] = wrap_yaw(d[..., 2])
        return logsumexp(self.log_a - 0.5 * np.sum((d / self.sigma) ** 2, axis=-1), axis=1)


# exact grid: FINE points per COARSE bin (x, y, θ) over the prior bounds
GRID_FINE = (6, 6, 10)
GRID_COARSE = (10, 10, 36)


def fine_grid(bounds):
    """Cell-centre poses (m, m, rad) of the fine grid over ``bounds``."""
    n = [c * f for c, f in zip(GRID_COARSE, GRID_FINE, strict=True)]
    axes = [bounds.lo[i] + (np.arange(n[i]) + 0.5) * (bounds.hi[i] - bounds.lo[i]) / n[i]
            for i in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


def coarse_probs(log_post) -> np.ndarray:
    """Bin masses (10·10·36,) of a log density on the fine grid (midpoint rule)."""
    p = np.exp(log_post - log_post.max())
    p = p.reshape(GRID_COARSE[0], GRID_FINE[0], GRID_COARSE[1], GRID_FINE[1], GRID_COARSE[2],
                  GRID_FINE[2])
    p = p.sum(axis=(1, 3, 5)).ravel()
    return p / p.sum()


def coarse_hist(bounds, poses, W) -> np.ndarray:
    """Weighted histogram of poses over the coarse bins."""
    idx = []
    for i in range(3):
        u = (poses[:, i] - bounds.lo[i]) / (bounds.hi[i] - bounds.lo[i])
        idx.append(np.clip((u * GRID_COARSE[i]).astype(int), 0, GRID_COARSE[i] - 1))
    flat = np.ravel_multi_index(idx, GRID_COARSE)
    return np.bincount(flat, weights=W, minlength=int(np.prod(GRID_COARSE)))


def tv(p, q) -> float:
    """Total-variation distance of two bin-mass vectors."""
    return 0.5 * float(np.abs(p - q).sum())


def iid_floor(p, n, reps=200, seed=0) -> float:
    """Mean TV of the empirical bin masses of n i.i.d. draws from p."""
    rng = np.random.default_rng(seed)
    return float(np.mean([tv(rng.multinomial(n, p) / n, p) for _ in range(reps)]))


def chains_in_target(lik, bounds, rng, n=4000, frames=2):
    """``n`` particles drawn from the exact ``frames``-frame target of ``lik`` on the fine
    grid (drawn with ``rng``), jittered within a cell, as TemperedParticles; with the target's
    coarse bin masses."""
    from bctoolkit.estimators.tempering import TemperedParticles

    G = fine_grid(bounds)
    lp = frames * lik.log_likelihood(G)
    p = coarse_probs(lp)
    x = G[rng.choice(len(G), size=n, p=np.exp(lp - logsumexp(lp)))]
    x = x + rng.uniform(-0.5, 0.5, x.shape) * (bounds.hi - bounds.lo) / np.array([60, 60, 360])
    tp = TemperedParticles(x, np.zeros(len(x)), bounds.log_density(x),
                           np.column_stack([lik.log_likelihood(x)] * frames))
    return tp, p


# --- end shared helpers (grid targets) ---


# --- shared helpers (insertion recovery) ---
# A fake world that jams its first ``jams`` insertions, and a fake particle filter with the
# insertion update (HasInsertionUpdate) that moves its estimate by ``retry_offset`` per failure.
@register("adapter", "fake_jam_world")
class FakeJamWorld(FakeWorld):
    """Fake world whose first ``jams`` insertions stop at the force limit; later ones as
    FakeWorld's (success within 2 mm and 0.1 rad of the truth, θ mod π)."""

    class Config(FakeWorld.Config):
        kind: Literal["fake_jam_world"] = "fake_jam_world"
        jams: int = 1

    def __init__(self, cfg, scenario, task, rng):
        super().__init__(cfg, scenario, task, rng)
        self.inserted_at: list[np.ndarray] = []

    def insert(self, pose):
        self.inserted_at.append(np.asarray(pose, float).copy())
        if len(self.inserted_at) <= self.cfg.jams:
            return InsertionResult(False, 0.0, 3.0, 26.0, 0.1, "force_limit")
        return super().insert(pose)


@register("estimator", "fake_pf_insert")
class FakePFInsert(FakePF):
    """FakePF with the insertion update: each failure is recorded and shifts the retry pose
    by ``retry_offset`` (m, m, rad)."""

    class Config(FakePF.Config):
        kind: Literal["fake_pf_insert"] = "fake_pf_insert"
        retry_offset: list[float] = Field(default_factory=lambda: [0.0, 0.0, 0.0])

    def __init__(self, cfg, task):
        super().__init__(cfg, task)
        self.failures: list[tuple] = []

    def update_insertion(self, pose, success, reason=""):
        self.failures.append((np.asarray(pose, float).copy(), bool(success), reason))
        return {"ess": float(len(self.poses)), "log_evidence": -1.0}

    def insertion_pose(self):
        return self.estimate() + len(self.failures) * np.asarray(self.cfg.retry_offset)
# --- end shared helpers (insertion recovery) ---
