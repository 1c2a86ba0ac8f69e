"""Vision-only geometric baselines: ``ransac_icp``, ``planar_icp`` and ``kiss_icp``.

All accumulate the segmented block points of every depth frame
(``PlanarRegistration.scene_points``: table levelling, block segmentation) and register them
to the nominal model surface for the planar pose x = (x, y, θ) of O in W
(``bctoolkit.estimators.registration``).

- ``ransac_icp`` (the paper's RANSAC+ICP): open3d FPFH + RANSAC global registration and ICP,
  projected to the plane, then 3-DoF point-to-plane ICP; no table levelling
  (``RansacRegistrationConfig``); the previous estimate is an extra start.
- ``planar_icp``: the planar multi-start yaw sweep of 3-DoF point-to-plane ICP on the
  table-levelled cloud (``RegistrationConfig``); the previous estimate is an extra start. The
  same registration is the default vision measurement of ``manifold_ukf`` and ``gtsam``.
- ``kiss_icp``: KISS-ICP's ``Registration.align_points_to_map`` (6-DoF point-to-point on a
  voxel hash map of the model) as the refinement step from a global initial guess (the
  planar multi-start with few iterations, or the prior centre).

All produce a point estimate: ``belief()`` is a ``GaussianBelief`` at the registered pose with
the configured covariance (the moment-matched prior support before the first registration).
Contact observations are ignored (``uses_contact = False``).
"""

from __future__ import annotations

import math
from abc import abstractmethod
from typing import Literal

import numpy as np
from pydantic import Field

from bctoolkit.core.actions import PoseBounds, check_reset_args
from bctoolkit.core.belief import GaussianBelief
from bctoolkit.core.config import PluginConfig, PositiveFloat
from bctoolkit.core.errors import ObservationError
from bctoolkit.core.interfaces import Estimator
from bctoolkit.core.observations import ContactObservation, DepthObservation
from bctoolkit.core.pose import from_se3
from bctoolkit.core.registry import register
from bctoolkit.estimators.registration import (
    PlanarRegistration,
    RansacRegistrationConfig,
    RegistrationConfig,
    RegistrationResult,
    planar_icp,
)

__all__ = ["RansacICPEstimator", "PlanarICPEstimator", "KissICPEstimator"]


class _PointEstimator(Estimator):
    """Shared machinery: accumulate segmented block points over frames, register, report a
    GaussianBelief with the configured covariance."""

    uses_contact = False
    #: no particle likelihood to share with an information-gain policy
    joint_likelihood = None

    def __init__(self, cfg, task):
        self.cfg = cfg
        self.task = task
        self.reg = PlanarRegistration(cfg.registration, task)
        self._bounds = task.bounds
        self._points: list[np.ndarray] = []
        self._pose: np.ndarray | None = None

    def reset(self, bounds: PoseBounds, rng: np.random.Generator) -> None:
        check_reset_args(type(self).__name__, bounds, rng)
        self._bounds = bounds
        self._points = []
        self._pose = None
        self.reg.reseed(rng)

    def _cov(self) -> np.ndarray:
        s = self.cfg.sigma
        return np.diag([s[0] ** 2, s[1] ** 2, s[2] ** 2])

    def belief(self) -> GaussianBelief:
        if self._pose is None:  # no registration yet: the prior support as a broad Gaussian
            return GaussianBelief(*self._bounds.moment_matched())
        return GaussianBelief(self._pose, self._cov())

    def estimate(self) -> np.ndarray:
        return self.belief().mean()

    def update(self, obs, action=None) -> dict:
        if isinstance(obs, ContactObservation):
            return {"ignored": "contact", "reason": f"{self.plugin_name} is vision-only"}
        if not isinstance(obs, DepthObservation):
            raise ObservationError(
                f"{type(self).__name__}.update: obs must be a DepthObservation or "
                f"ContactObservation, got {type(obs).__name__}")
        self._points.append(self.reg.scene_points(obs, self._bounds))
        res = self._register(np.vstack(self._points))
        if res.ok:
            self._pose = res.pose.copy()
        return res.diagnostics()

    @abstractmethod
    def _register(self, p_W: np.ndarray) -> RegistrationResult:
        """Register world-frame depth points against the model (each subclass's method)."""


_SIGMA_DOC = "point-estimate std (x [m], y [m], θ [rad]) reported as the belief covariance"


@register("estimator", "ransac_icp")
class RansacICPEstimator(_PointEstimator):
    """The paper's RANSAC+ICP baseline (vision only): FPFH + RANSAC, then ICP, on the plane."""

    class Config(PluginConfig):
        kind: Literal["ransac_icp"] = "ransac_icp"
        registration: RansacRegistrationConfig = Field(default_factory=RansacRegistrationConfig)
        sigma: list[PositiveFloat] = Field(
            default_factory=lambda: [0.002, 0.002, math.radians(2.0)],
            min_length=3, max_length=3, description=_SIGMA_DOC)

    def _register(self, p_W):
        return self.reg.register_points(p_W, self._bounds, init=self._pose)


@register("estimator", "planar_icp")
class PlanarICPEstimator(_PointEstimator):
    """Planar multi-start ICP baseline (vision only): yaw sweep of 3-DoF point-to-plane ICP on
    the table-levelled cloud."""

    class Config(PluginConfig):
        kind: Literal["planar_icp"] = "planar_icp"
        registration: RegistrationConfig = Field(default_factory=RegistrationConfig)
        sigma: list[PositiveFloat] = Field(
            default_factory=lambda: [0.002, 0.002, math.radians(2.0)],
            min_length=3, max_length=3, description=_SIGMA_DOC)

    def _register(self, p_W):
        return self.reg.register_points(p_W, self._bounds, init=self._pose)


@register("estimator", "kiss_icp")
class KissICPEstimator(_PointEstimator):
    """KISS-ICP refinement (voxel hash map of the model) from a global planar initial guess."""

    class Config(PluginConfig):
        kind: Literal["kiss_icp"] = "kiss_icp"
        registration: RegistrationConfig = Field(default_factory=RegistrationConfig)
        sigma: list[PositiveFloat] = Field(
            default_factory=lambda: [0.002, 0.002, math.radians(2.0)],
            min_length=3, max_length=3, description=_SIGMA_DOC)
        initial_guess: Literal["multistart", "center"] = "multistart"
        coarse_iterations: int = Field(
            10, ge=1, description="ICP iterations of the global multi-start guess")
        voxel_size: float = Field(0.002, gt=0, description="m, KISS voxel hash map voxel size")
        max_points_per_voxel: int = Field(20, ge=1)
        max_iterations: int = Field(100, ge=1, description="KISS registration iterations")
        convergence: float = Field(1e-5, gt=0, description="KISS convergence criterion")
        max_correspondence: float = Field(0.006, gt=0, description="m, KISS correspondence gate")
        kernel: float = Field(0.001, gt=0, description="m, KISS robust kernel scale")

    def __init__(self, cfg, task):
        super().__init__(cfg, task)
        from kiss_icp.mapping import VoxelHashMap
        from kiss_icp.registration import Registration

        self._map = VoxelHashMap(cfg.voxel_size, 10.0, cfg.max_points_per_voxel)
        self._map.add_points(self.reg.model.points)  # the model, in O
        self._kiss = Registration(cfg.max_iterations, cfg.convergence, 1)

    def _initial_guess(self, p_W: np.ndarray) -> RegistrationResult:
        """The prior centre (``initial_guess = "center"``, first frame) or a short planar
        multi-start registration."""
        if self.cfg.initial_guess == "center" and self._pose is None:
            return RegistrationResult(True, self._bounds.center, 0.0, 0.0, len(p_W), "center")
        return self.reg.register_points(p_W, self._bounds, init=self._pose,
                                        iterations=self.cfg.coarse_iterations)

    def _register(self, p_W):
        cfg = self.cfg
        init = self._initial_guess(p_W)
        if not init.ok:
            return init
        # KISS aligns source points onto the map: T maps scene (W) into O, i.e. T = X_OW.
        X_OW0 = np.linalg.inv(self.task.X_WO(init.pose[None, :])[0])
        pts = self.reg.subsample(p_W, cfg.registration.max_scene_points)
        X_OW = np.asarray(self._kiss.align_points_to_map(pts, self._map, X_OW0,
                                                         cfg.max_correspondence, cfg.kernel))
        pose = from_se3(np.linalg.inv(X_OW))
        tau = cfg.registration.min_correspondence
        _, cost, inl = planar_icp(pts, self.reg.model, pose[None, :], self.task.hole_z, 0,
                                  tau, tau)  # zero iterations: only the truncated cost at τ
        return RegistrationResult(True, pose, float(cost[0]), float(inl[0]), len(pts),
                                  "kiss_icp")
