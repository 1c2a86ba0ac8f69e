"""Rendering-based depth likelihood (Eq. 6-7).

    L_depth(o^d | x) = 1/(HW) Σ_{u,v} ℓ_{u,v}(o^d | x)                                   (3)
    ℓ_{u,v} = log[ (1 - p_out) Lap(o_{u,v}; õ_{u,v}(x), b) + p_out exp(c_out) ]          (4)
    Lap(y; μ, b) = exp(-|y - μ| / b) / (2 b)

õ = R(x) is the depth image rendered for hypothesis x (``renderer`` plugin: ``profile``, the
default, a ray caster of the extruded profile compiled with numba with the fused hook, see
docs/decisions.md 'Depth: profile ray caster'; ``batched`` (software GL) or ``vtk``, the
references and the renderers for what ``profile`` does not model: a rim chamfer, a hole mesh
file) from the observation's camera (intrinsics, X_WC); o is the observed image [m].

- **Stable form.** With A = log((1 - p_out)/(2b)), c = log(p_out) + c_out and
  t = A - |o - õ|/b - c: ℓ = c + max(t, 0) + log1p(exp(-|t|)), in float32 (|t| is at most a
  few hundred; sums over pixels are accumulated in float64).
- **Missing pixels (documented rule: outlier-only).** A pixel missing in the observation
  (NaN, ±inf, 0: ``valid`` False) or with no return in the rendering (õ = 0) scores the
  outlier term alone, ℓ = c = log(p_out) + c_out: the lowest score a pixel can get, the same
  for every hypothesis where the observation is missing, never NaN.
- **reduce.** ``mean`` (Eq. 6) divides by HW, the number of pixels of the full image, which
  tempers the image's evidence to that of one pixel and makes scores comparable across
  resolutions; ``sum`` is the untempered product over pixels.
- **Region of interest.** With ``roi: auto``, only the window that can contain the block for
  poses in the prior support (grown by ``roi_margin``) is rendered; every pixel outside it
  shows the background (table) whatever the hypothesis, so its score is computed once per
  observation and added: the result equals the full-image Eq. 6 for poses in that support.
- **Chunking.** Hypotheses are scored in chunks of at most ``chunk_pixels`` rendered pixels,
  so memory stays bounded for any N. With ``fused: true`` and the batched renderer, ℓ is
  computed in the fragment shader and only per-hypothesis sums return to NumPy.
- The renderer is built once and its camera set only when the observation's camera (intrinsics,
  X_WC) changes. With the ``profile`` renderer (camera state in plain arrays) each of the
  last ``CAMERAS`` cameras keeps its own camera-set copy of the renderer (the SDF shared), and
  the per-observation arrays of the last ``CAMERAS`` observations are kept: the tempered
  sampler's moves score every frame so far in turn, and switching between them then costs no
  camera set-up (the same arrays, so the same scores). Other renderers are re-pointed.
- **pixel_stride k > 1 (approximation, off by default).** Eq. 6 is evaluated on the pixel
  subgrid u = k u' + (k-1)//2 (v alike): the renderer samples exactly those pixel centres
  (intrinsics fx/k, (cx - (k-1)//2)/k), so each scored pixel is exact and the mean over the
  subgrid estimates the full mean (``sum`` is rescaled by HW / #subgrid pixels).
- **Self-occlusion (``self_occlusion: true``, default).** The peg on the tool is in the
  wrist camera's view (with the default mount its tip shows in the top rows). It is rigidly
  attached, at the nominal X_CT = X_TC⁻¹ in the camera frame, so its depth image õ_peg (mesh
  ``geometry.peg_mesh()`` in T, rasterised once per intrinsics by
  :func:`~bctoolkit.sim.render.base.mesh_depth`) is the same for every hypothesis and every
  camera pose. It is composited into each hypothesis' rendering by a per-pixel min, õ(x) =
  min(õ_block+table(x), õ_peg) (exact occlusion; 0 = no return ignored), rather than masking
  those pixels like missing ones: the peg's pixels then score as inliers (they are seen),
  and where the peg hides part of the block the hidden part correctly carries no evidence.
  It is valid for an eye-in-hand camera whose X_WC is the tool's pose ∘ X_TC (all this
  toolkit's observations). In the fused path the background scores include the peg; only
  hypotheses whose block image may reach the peg's pixels (a conservative separating-axis
  test) are drawn by a shader that scores fragments behind the peg as background, in their
  own tiles (same rasterisation). Where the peg's silhouette misses the image (or the ROI)
  nothing changes: bit-for-bit the ``false`` path, no extra cost.
- **Fallback.** Where no EGL/OpenGL 3.3 driver exists, the batched renderer raises
  :class:`~bctoolkit.core.errors.NotAvailableError`; set ``renderer: vtk`` (same results,
  slower: one image per render, see docs/decisions.md, 'Depth: batched vs VTK renderer').
  llvmpipe's raster threads follow ``LP_NUM_THREADS`` (default: all cores; on an
  oversubscribed machine ``LP_NUM_THREADS=0`` can be faster in wall time).
"""

from __future__ import annotations

import copy
import math
import weakref
from collections import OrderedDict
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from bctoolkit.core.actions import PoseBounds
from bctoolkit.core.config import Plugin, PluginConfig, build
from bctoolkit.core.errors import ObservationError
from bctoolkit.core.interfaces import FusedDepthScorer, Likelihood
from bctoolkit.core.observations import CameraIntrinsics, DepthObservation
from bctoolkit.core.pose import as_poses
from bctoolkit.core.registry import register
from bctoolkit.sim.render.base import (
    mesh_depth,
    roi_for_bounds,
    stable_pixel_scores,
    table_depth,
)
from bctoolkit.sim.render.profile import ProfileRenderer

__all__ = ["DepthLikelihood", "pixel_log_likelihood", "depth_log_likelihood"]

CAMERAS = 8  # cameras (and observations) whose renderer set-up and arrays are kept


def _remember(cache: OrderedDict, key, value, size: int = CAMERAS) -> None:
    """Put ``value`` under ``key`` in a least-recently-used cache of at most ``size`` entries."""
    cache[key] = value
    cache.move_to_end(key)
    while len(cache) > size:
        cache.popitem(last=False)


def _constants(b: float, p_out: float, c_out: float) -> tuple[float, float, float]:
    """(A, 1/b, c) of the stable form."""
    return math.log((1.0 - p_out) / (2.0 * b)), 1.0 / b, math.log(p_out) + c_out


def pixel_log_likelihood(obs_depth: np.ndarray, rendered: np.ndarray, b: float, p_out: float,
                         c_out: float) -> np.ndarray:
    """Eq. 7 per pixel, float32, broadcasting ``obs_depth`` (..., H, W) against ``rendered``
    (N, H, W) [m]; 0 (or non-finite) in either means missing -> the outlier-only score."""
    A, inv_b, c = _constants(b, p_out, c_out)
    o = np.asarray(obs_depth, dtype=np.float32)
    r = np.asarray(rendered, dtype=np.float32)
    ok = np.isfinite(o) & (o > 0)
    o = np.where(ok, o, np.float32(0.0))
    s = stable_pixel_scores(o, r, A, inv_b, c)
    hit = ok & (r > 0) & np.isfinite(r)
    return np.where(hit, s, np.float32(c))


def depth_log_likelihood(obs_depth, rendered, b, p_out, c_out,
                         reduce: str = "mean") -> np.ndarray:
    """Eq. 6 for rendered images (N, H, W) against one observed image (H, W): (N,) float64."""
    s = pixel_log_likelihood(obs_depth, rendered, b, p_out, c_out)
    tot = s.reshape(s.shape[0], -1).sum(axis=1, dtype=np.float64)
    return tot / (s.shape[-1] * s.shape[-2]) if reduce == "mean" else tot


@register("likelihood", "depth")
class DepthLikelihood(Likelihood):
    """Eq. 6-7: Laplace + constant-outlier pixel score of rendered vs observed depth."""

    class Config(PluginConfig):
        kind: Literal["depth"] = "depth"
        renderer: Plugin("renderer") = Field(default_factory=lambda: {"kind": "profile"})
        b: float = Field(0.003, gt=0, description="Laplace scale of the inlier model, m")
        p_out: float = Field(0.1, gt=0, lt=1, description="outlier probability")
        c_out: float = Field(0.0, description="constant outlier log-density, log(1/m): "
                             "0 = uniform over 1 m")
        reduce: Literal["mean", "sum"] = Field(
            "mean", description="mean: Eq. 6 (tempered by 1/HW); sum: untempered")
        roi: Literal["none", "auto"] = Field(
            "auto", description="render only the window the block can reach")
        roi_margin: float = Field(0.01, ge=0,
                                  description="m added to the prior support for the auto ROI")
        fused: bool = Field(True, description="score in the renderer's pass when it supports "
                            "it (batched, profile)")
        chunk_pixels: int = Field(1 << 22, ge=1 << 12, description="max rendered pixels per chunk")
        pixel_stride: int = Field(1, ge=1, le=16, description="score every k-th pixel in u and v "
                                  "(1: exact Eq. 6; k > 1: ~k² faster approximation, see "
                                  "module doc)")
        self_occlusion: bool = Field(True, description="composite the peg on the tool (nominal "
                                     "X_CT) into every rendering (per-pixel min); false: block "
                                     "and table only")

        @model_validator(mode="after")
        def _finite(self):
            for k in ("b", "p_out", "c_out", "roi_margin"):
                if not math.isfinite(getattr(self, k)):
                    raise ValueError(f"{k} must be finite")
            return self

    def __init__(self, cfg, task):
        self.cfg = cfg
        self.task = task
        self.renderer = build("renderer", cfg.renderer, task)
        self._camera_key = None
        self._renderers: OrderedDict = OrderedDict()  # camera key -> camera-set renderer copy
        self._prepared: OrderedDict = OrderedDict()  # (camera, obs) key -> per-obs arrays
        self._view_cache = None
        self._peg_key = None
        self._peg_full = None

    def _view(self, obs: DepthObservation) -> DepthObservation:
        """The observation on the scored pixel subgrid (itself when pixel_stride == 1)."""
        k = self.cfg.pixel_stride
        if k == 1:
            return obs
        hit = self._view_cache
        if hit is not None and hit[0]() is obs:
            return hit[1]
        K, off = obs.intrinsics, (k - 1) // 2
        depth, valid = obs.depth[off::k, off::k], obs.valid[off::k, off::k]
        Ks = CameraIntrinsics(depth.shape[1], depth.shape[0], K.fx / k, K.fy / k,
                              (K.cx - off) / k, (K.cy - off) / k, K.near, K.far)
        view = DepthObservation(depth, Ks, obs.X_WC, valid, obs.t)
        self._view_cache = (weakref.ref(obs), view)
        return view

    # ------------------------------------------------------------------ caching
    def _set_camera(self, obs: DepthObservation) -> None:
        """Point the renderer at the observation's camera (and ROI) when it changed."""
        K = obs.intrinsics
        key = (K, obs.X_WC.tobytes())
        if type(self.renderer) is ProfileRenderer:
            self._point_profile(key, K, obs.X_WC)
        elif key != self._camera_key:
            self.renderer.set_camera(K, obs.X_WC, roi=self._roi(K, obs.X_WC))
        self._camera_key = key

    def _point_profile(self, key, K, X_WC) -> None:
        """The kept copy of the profile renderer set to this camera, or a new one (shallow: the
        SDF and the kernels shared, the camera arrays its own)."""
        kept = self._renderers.get(key)
        if kept is None or not self._camera_is(kept, K, X_WC):
            kept = copy.copy(self.renderer) if self._renderers else self.renderer
            kept.set_camera(K, X_WC, roi=self._roi(K, X_WC))
        _remember(self._renderers, key, kept)
        self.renderer = kept

    @staticmethod
    def _camera_is(renderer, K, X_WC) -> bool:
        """Whether ``renderer`` is set to this camera (not re-pointed from outside)."""
        return renderer.intrinsics == K and np.array_equal(renderer.X_WC, X_WC)

    def _roi(self, K, X_WC) -> tuple[int, int, int, int]:
        """The rendered window (u0, v0, u1, v1) of a camera."""
        if self.cfg.roi == "auto":
            bb = self.task.bounds
            m = np.array([self.cfg.roi_margin, self.cfg.roi_margin, 0.0])
            grown = PoseBounds(bb.lo - m, bb.hi + m)
            return roi_for_bounds(self.task, K, X_WC, margin_px=2, bounds=grown)
        return (0, 0, K.width, K.height)

    def peg_depth(self, intrinsics) -> np.ndarray | None:
        """(H, W) float32 depth [m] of the peg on the tool seen by the wrist camera (X_CT =
        X_TC⁻¹, nominal; 0 = not covered), or None when its silhouette misses the image or
        ``self_occlusion`` is off. Cached per intrinsics (it does not depend on X_WC)."""
        if not self.cfg.self_occlusion:
            return None
        if self._peg_key != intrinsics:
            verts, faces, _ = self.task.geometry.peg_arrays()
            rc = self.renderer.cfg
            X_CT = np.linalg.inv(self.task.X_TC)
            d = mesh_depth(verts, faces, X_CT, intrinsics, rc.near, rc.far)
            self._peg_full = d if np.any(d > 0) else None
            self._peg_key = intrinsics
        return self._peg_full

    @staticmethod
    def _composite(depth: np.ndarray, peg: np.ndarray) -> np.ndarray:
        """Per-pixel min of two depth images with 0 = no return (float32)."""
        in_front = (peg > 0) & ((depth <= 0) | (peg < depth))
        return np.where(in_front, peg, depth).astype(np.float32)

    def _pixel_scores(self, obs_depth, rendered) -> np.ndarray:
        """Eq. 7 with this likelihood's b, p_out, c_out."""
        cfg = self.cfg
        return pixel_log_likelihood(obs_depth, rendered, cfg.b, cfg.p_out, cfg.c_out)

    def _outside_roi_sum(self, o: np.ndarray, obs: DepthObservation, peg_full) -> float:
        """Σ ℓ_{u,v} over the pixels outside the rendered window: they show the background
        (table, and the peg) whatever the hypothesis."""
        u0, v0, u1, v1 = self.renderer.roi
        if (u1 - u0, v1 - v0) == (obs.intrinsics.width, obs.intrinsics.height):
            return 0.0
        rcfg = self.renderer.cfg
        if rcfg.table == "none":
            bg_full = np.zeros_like(o)
        else:
            bg_full = table_depth(obs.intrinsics, obs.X_WC, rcfg.far)
            bg_full[bg_full < rcfg.near] = 0.0
        if peg_full is not None:
            bg_full = self._composite(bg_full, peg_full)
        s_full = self._pixel_scores(o, bg_full[None])[0]
        outside = np.ones(o.shape, dtype=bool)
        outside[v0:v1, u0:u1] = False
        return float(np.sum(s_full[outside], dtype=np.float64))

    def _prepare(self, obs: DepthObservation):
        """Per-observation arrays: observed window, background scores, outside-ROI sum, peg
        depth in the window (None: no self-occlusion)."""
        key = (self._camera_key, self.renderer.roi, id(obs), obs.depth.tobytes(),
               obs.valid.tobytes())
        hit = self._prepared.get(key)
        if hit is not None and hit[0]() is obs:
            self._prepared.move_to_end(key)
            return hit[1]
        u0, v0, u1, v1 = self.renderer.roi
        o = np.where(obs.valid, obs.depth, 0.0).astype(np.float32)
        window = np.ascontiguousarray(o[v0:v1, u0:u1])
        bg_window = self.renderer.background()
        peg_full = self.peg_depth(obs.intrinsics)
        peg_window = None
        if peg_full is not None:
            peg_window = np.ascontiguousarray(peg_full[v0:v1, u0:u1])
            if np.any(peg_window > 0):
                bg_window = self._composite(bg_window, peg_window)
            else:
                peg_window = None
        bg_scores = self._pixel_scores(window, bg_window[None])[0]
        outside = self._outside_roi_sum(o, obs, peg_full)
        prepared = (window, bg_scores, outside, peg_window)
        _remember(self._prepared, key, (weakref.ref(obs), prepared))
        return prepared

    # ------------------------------------------------------------------ Eq. 6-7
    def _window_sums(self, poses, window, bg_scores, peg) -> np.ndarray:
        """(N,) Σ ℓ_{u,v} over the rendered window, in chunks of at most ``chunk_pixels``
        rendered pixels: in the renderer's pass (fused) or rendered and scored in NumPy."""
        cfg = self.cfg
        h, w = self.renderer.shape
        chunk = max(1, cfg.chunk_pixels // (h * w))
        A, inv_b, c = _constants(cfg.b, cfg.p_out, cfg.c_out)
        fused = cfg.fused and isinstance(self.renderer, FusedDepthScorer)
        out = np.empty(len(poses), dtype=np.float64)
        for s in range(0, len(poses), chunk):
            P = poses[s:s + chunk]
            if fused:
                out[s:s + len(P)] = self.renderer.render_scores(P, window, bg_scores, A, inv_b,
                                                                c, occluder=peg)
            else:
                rendered = self.renderer.render(P)
                if peg is not None:
                    rendered = self._composite(rendered, peg[None])
                out[s:s + len(P)] = depth_log_likelihood(window, rendered, cfg.b, cfg.p_out,
                                                         cfg.c_out, "sum")
        return out

    def log_likelihood(self, poses, obs, action=None) -> np.ndarray:
        """(N, 3) hole poses -> (N,) Eq. 6 scores (finite; float64)."""
        if not isinstance(obs, DepthObservation):
            raise ObservationError(
                f"depth likelihood obs: expected a DepthObservation, got {type(obs).__name__}")
        poses = as_poses(poses, "depth likelihood poses")
        full = obs.intrinsics.width * obs.intrinsics.height  # HW of Eq. 6
        obs = self._view(obs)
        self._set_camera(obs)
        window, bg_scores, outside, peg = self._prepare(obs)
        out = self._window_sums(poses, window, bg_scores, peg)
        out += outside
        scored = obs.intrinsics.width * obs.intrinsics.height
        if self.cfg.reduce == "mean":
            out /= scored
        elif scored != full:
            out *= full / scored
        return out
