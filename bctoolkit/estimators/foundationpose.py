"""FoundationPose adapter (``foundationpose``): the paper's FP baseline, through a user's own
installation. Not run in this project.

FoundationPose (Wen et al., CVPR 2024, https://github.com/NVlabs/FoundationPose) needs a CUDA
GPU, its compiled extensions (nvdiffrast, ``mycpp``) and network weights that are in no package
registry, so it cannot be installed by ``pip`` here. This plugin does not emulate it: it
imports a FoundationPose checkout the user points to and otherwise refuses with a
``NotAvailableError`` that says what is missing. Reports list its row as "not run".

Use::

    estimator:
      kind: foundationpose
      repo_path: /path/to/FoundationPose     # the checkout with estimater.py and weights/

What it does with an installation (written against the upstream API: ``FoundationPose(
model_pts, model_normals, mesh=..., scorer=ScorePredictor(), refiner=PoseRefinePredictor(),
glctx=dr.RasterizeCudaContext())`` and ``register(K, rgb, depth, ob_mask, iteration)``, which
returns the object pose in the camera frame; untested here, since no installation exists):
each depth frame is passed with a flat grey RGB image (the simulated camera has no colour)
and an object mask of the pixels whose back-projected points lie on the block (the same
segmentation as the ICP baselines); X_WO = X_WC · X_CO is projected to the planar pose.
Contact observations are ignored (vision only).
"""

from __future__ import annotations

import importlib
import math
import sys
from typing import Literal

import numpy as np
from pydantic import Field

from bctoolkit.core.actions import PoseBounds, check_reset_args
from bctoolkit.core.belief import GaussianBelief
from bctoolkit.core.config import PluginConfig, PositiveFloat
from bctoolkit.core.errors import NotAvailableError, ObservationError
from bctoolkit.core.interfaces import Estimator
from bctoolkit.core.observations import ContactObservation, DepthObservation
from bctoolkit.core.pose import from_se3
from bctoolkit.core.registry import register
from bctoolkit.estimators.registration import ModelCloud, RegistrationConfig

__all__ = ["FoundationPoseEstimator", "load_foundationpose"]

_HOW = ("FoundationPose needs a CUDA GPU, its compiled extensions (nvdiffrast, mycpp) and its "
        "network weights (not on any package registry). Install it from "
        "https://github.com/NVlabs/FoundationPose (weights under weights/) and set "
        "estimator.repo_path to the checkout; otherwise pick another estimator "
        "(smc, pf, manifold_ukf, gtsam, ransac_icp, planar_icp, kiss_icp).")


def load_foundationpose(repo_path: str | None):
    """Import the upstream modules; returns (FoundationPose, ScorePredictor, PoseRefinePredictor,
    nvdiffrast.torch) or raises ``NotAvailableError`` naming what is missing. ``repo_path`` is
    appended to ``sys.path`` (code there runs; it cannot shadow installed modules)."""
    if repo_path is not None and repo_path not in sys.path:
        sys.path.append(repo_path)
    missing = []
    mods = {}
    for name in ("torch", "nvdiffrast.torch", "estimater", "learning.training.predict_score",
                 "learning.training.predict_pose_refine"):
        try:
            mods[name] = importlib.import_module(name)
        except Exception as e:  # ImportError, or a CUDA extension failing to load
            first_line = str(e).splitlines()[0] if str(e) else ""
            missing.append(f"{name} ({type(e).__name__}: {first_line})")
    if missing:
        where = f"repo_path={repo_path!r}" if repo_path else "repo_path not set"
        raise NotAvailableError(
            f"estimator 'foundationpose' is not available ({where}); cannot import: "
            f"{'; '.join(missing)}. {_HOW}")
    if not mods["torch"].cuda.is_available():
        raise NotAvailableError(f"estimator 'foundationpose': torch sees no CUDA device. {_HOW}")
    return (mods["estimater"].FoundationPose,
            mods["learning.training.predict_score"].ScorePredictor,
            mods["learning.training.predict_pose_refine"].PoseRefinePredictor,
            mods["nvdiffrast.torch"])


@register("estimator", "foundationpose")
class FoundationPoseEstimator(Estimator):
    """FoundationPose (user installation; refuses with NotAvailableError if absent). Not run
    here."""

    class Config(PluginConfig):
        kind: Literal["foundationpose"] = "foundationpose"
        repo_path: str | None = Field(
            None, description="path of a FoundationPose checkout (with weights); appended to "
                              "sys.path, so its modules are imported and run (trusted code)")
        iterations: int = Field(
            5, ge=1, description="FoundationPose register() refinement iterations")
        model_points: int = Field(
            4000, ge=100, description="model surface samples passed to FoundationPose")
        sigma: list[PositiveFloat] = Field(
            default_factory=lambda: [0.002, 0.002, math.radians(2.0)], min_length=3,
            max_length=3, description="point-estimate std (m, m, rad) of the belief")

    uses_contact = False
    #: no particle likelihood to share with an information-gain policy
    joint_likelihood = None

    @staticmethod
    def available(repo_path: str | None = None) -> bool:
        try:
            load_foundationpose(repo_path)
            return True
        except NotAvailableError:
            return False

    def __init__(self, cfg: Config, task):
        FP, Scorer, Refiner, dr = load_foundationpose(cfg.repo_path)
        self.cfg = cfg
        self.task = task
        rng = np.random.default_rng(0)
        pts, nrm = task.geometry.sample_hole_surface(cfg.model_points, rng)
        self._fp = FP(model_pts=np.asarray(pts), model_normals=np.asarray(nrm),
                      mesh=task.geometry.hole_mesh(), scorer=Scorer(), refiner=Refiner(),
                      glctx=dr.RasterizeCudaContext())
        self._seg = RegistrationConfig()
        self._radius = ModelCloud.from_geometry(task.geometry, 500, rng).radius
        self._bounds = task.bounds
        self._pose = None

    def reset(self, bounds: PoseBounds, rng: np.random.Generator) -> None:
        check_reset_args("FoundationPoseEstimator", bounds, rng)
        self._bounds = bounds
        self._pose = None

    def _mask(self, obs: DepthObservation) -> np.ndarray:
        """(H, W) bool: the pixels whose world points lie above the table inside the prior
        support grown by the block's footprint radius."""
        from bctoolkit.core.observations import unproject

        v, u = np.nonzero(obs.valid)
        p_C = unproject(obs.depth, obs.intrinsics, obs.valid)
        p_W = p_C @ obs.X_WC[:3, :3].T + obs.X_WC[:3, 3]
        r = self._radius + self._seg.crop_margin
        lo, hi = self._bounds.lo[:2] - r, self._bounds.hi[:2] + r
        keep = (p_W[:, 2] > self._seg.table_margin) & np.all(
            (p_W[:, :2] >= lo) & (p_W[:, :2] <= hi), axis=1)
        mask = np.zeros(obs.depth.shape, dtype=bool)
        mask[v[keep], u[keep]] = True
        return mask

    def update(self, obs, action=None) -> dict:
        if isinstance(obs, ContactObservation):
            return {"ignored": "contact", "reason": "foundationpose is vision-only"}
        if not isinstance(obs, DepthObservation):
            raise ObservationError("FoundationPoseEstimator.update: expected a DepthObservation, "
                                   f"got {type(obs).__name__}")
        mask = self._mask(obs)
        H, W = obs.depth.shape
        rgb = np.full((H, W, 3), 128, dtype=np.uint8)
        X_CO = np.asarray(self._fp.register(K=obs.intrinsics.K, rgb=rgb,
                                            depth=obs.depth.astype(np.float32), ob_mask=mask,
                                            iteration=self.cfg.iterations), dtype=np.float64)
        self._pose = from_se3(obs.X_WC @ X_CO)
        return {"registered": True, "pose": [float(v) for v in self._pose],
                "mask_pixels": int(mask.sum())}

    def belief(self) -> GaussianBelief:
        if self._pose is None:  # nothing registered yet: the moment-matched prior support
            return GaussianBelief(*self._bounds.moment_matched())
        return GaussianBelief(self._pose, np.diag(np.square(self.cfg.sigma)))

    def estimate(self) -> np.ndarray:
        return self.belief().mean()
