"""Shared parts of the depth renderers: config, camera handling, region of interest.

Both renderers draw the hole block (``task.geometry.hole_mesh()`` in frame O, placed at
``X_WO = task.X_WO(pose)``, standing on the table) and the table plane z = 0 in W, seen from
a pinhole camera C (z forward, x right, y down) at ``X_WC``. Depth is the camera-frame z [m]
of the nearest surface at each pixel centre; **0 marks "no return"** (nothing between the
``near`` and ``far`` clipping planes). An optional region of interest ``roi = (u0, v0, u1,
v1)`` (pixel columns u0..u1-1, rows v0..v1-1) crops the image: ``render`` then returns
(N, v1 - v0, u1 - u0) images of that window (same camera, shifted principal point).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, field_validator

from bctoolkit.core.config import PluginConfig
from bctoolkit.core.errors import ConfigError, ObservationError
from bctoolkit.core.interfaces import Renderer
from bctoolkit.core.observations import CameraIntrinsics
from bctoolkit.core.pose import as_poses

__all__ = ["RendererConfig", "DepthRendererBase", "roi_for_bounds", "table_depth", "mesh_depth",
           "stable_pixel_scores"]



def stable_pixel_scores(o, r, A: float, inv_b: float, c: float) -> np.ndarray:
    """The eq. 7 pixel score in its stable float32 form, c + max(t, 0) + log1p(exp(-|t|)) with
    t = A - |o - r| / b - c, for observed o and rendered r depths [m], unmasked (callers set
    the outlier-only score c where either is missing)."""
    o = np.asarray(o, dtype=np.float32)
    r = np.asarray(r, dtype=np.float32)
    t = np.abs(o - r)
    t *= np.float32(-inv_b)
    t += np.float32(A - c)
    s = np.maximum(t, np.float32(0.0))
    np.abs(t, out=t)
    np.negative(t, out=t)
    np.exp(t, out=t)
    np.log1p(t, out=t)
    s += t
    s += np.float32(c)
    return s

class RendererConfig(PluginConfig):
    near: float = Field(0.01, gt=0, description="near clipping plane, m")
    far: float = Field(5.0, gt=0, description="far clipping plane, m (farther = no return)")
    table: Literal["analytic", "gpu", "none"] = Field(
        "analytic", description="table plane z = 0: 'analytic' (ray-plane depth composited behind "
        "the block, exact while the camera is above the table), 'gpu' (drawn as geometry), 'none'")
    table_half_size: float = Field(4.0, gt=0, description="half side of the table square "
                                   "about the camera, m")
    roi: list[int] | None = Field(None, description="[u0, v0, u1, v1] pixel window, or null "
                                  "for the full image")

    @field_validator("roi")
    @classmethod
    def _roi(cls, v):
        if v is None:
            return v
        if len(v) != 4 or v[2] <= v[0] or v[3] <= v[1] or min(v) < 0:
            raise ValueError("roi: expected [u0, v0, u1, v1] with 0 <= u0 < u1 and "
                             "0 <= v0 < v1 (pixels)")
        return [int(x) for x in v]


class DepthRendererBase(Renderer):
    """Camera / ROI bookkeeping shared by the batched and the VTK renderers."""

    Config = RendererConfig

    def __init__(self, cfg: RendererConfig, task):
        if cfg.far <= cfg.near:
            raise ConfigError(f"renderer.far ({cfg.far}) must exceed renderer.near ({cfg.near})")
        self.cfg = cfg
        self.task = task
        self.geometry = task.geometry
        self.hole_z = float(task.hole_z)
        self.intrinsics: CameraIntrinsics | None = None
        self.X_WC: np.ndarray | None = None
        self.roi: tuple[int, int, int, int] | None = None

    # ------------------------------------------------------------------ camera
    def set_camera(self, intrinsics: CameraIntrinsics, X_WC: np.ndarray, roi=None) -> None:
        """Set the camera (intrinsics of the full image, pose X_WC (4, 4)) and optionally a
        region of interest (u0, v0, u1, v1); ``roi=None`` falls back to ``cfg.roi``."""
        if not isinstance(intrinsics, CameraIntrinsics):
            raise ObservationError("renderer.set_camera: intrinsics must be a CameraIntrinsics")
        X_WC = np.asarray(X_WC, dtype=np.float64)
        if X_WC.shape != (4, 4) or not np.all(np.isfinite(X_WC)):
            raise ObservationError("renderer.set_camera: X_WC must be a finite (4, 4) "
                                   f"transform, got {X_WC.shape}")
        roi = roi if roi is not None else self.cfg.roi
        if roi is None:
            roi = (0, 0, intrinsics.width, intrinsics.height)
        u0, v0, u1, v1 = (int(r) for r in roi)
        if not (0 <= u0 < u1 <= intrinsics.width and 0 <= v0 < v1 <= intrinsics.height):
            raise ConfigError(f"renderer roi {roi} must lie inside the "
                              f"{intrinsics.width}x{intrinsics.height} image")
        if self.cfg.table == "analytic" and X_WC[2, 3] <= 0:
            raise ObservationError(
                f"renderer.set_camera: camera height {X_WC[2, 3]:.3f} m is not above the table; "
                "the analytic table needs p_WC.z > 0 (use renderer.table: gpu)")
        self.intrinsics = intrinsics
        self.X_WC = X_WC
        self.roi = (u0, v0, u1, v1)
        self._background = None
        self._on_camera()

    def _on_camera(self) -> None:  # subclass hook
        pass

    @property
    def render_intrinsics(self) -> CameraIntrinsics:
        """Intrinsics of the rendered (cropped) window."""
        K = self.intrinsics
        u0, v0, u1, v1 = self.roi
        return CameraIntrinsics(u1 - u0, v1 - v0, K.fx, K.fy, K.cx - u0, K.cy - v0)

    @property
    def shape(self) -> tuple[int, int]:
        u0, v0, u1, v1 = self.roi
        return (v1 - v0, u1 - u0)

    def background(self) -> np.ndarray:
        """(h, w) float32 depth of the scene without the block: the analytic table plane in
        'analytic' mode, else zeros (in 'gpu' mode the table is drawn with each hypothesis)."""
        if self._background is None:
            if self.cfg.table == "analytic":
                bg = table_depth(self.render_intrinsics, self.X_WC, self.cfg.far)
                bg[bg < self.cfg.near] = 0.0
            else:
                bg = np.zeros(self.shape)
            self._background = bg.astype(np.float32)
        return self._background

    def _check(self, poses) -> np.ndarray:
        if self.intrinsics is None:
            self.set_camera(self.task.intrinsics, self.task.observe_X_WC())
        return as_poses(poses, "renderer.render(poses)")

    def X_CO(self, poses: np.ndarray) -> np.ndarray:
        """Object poses in the camera frame, (N, 4, 4)."""
        X_CW = np.linalg.inv(self.X_WC)
        return X_CW @ self.task.X_WO(poses)


def table_depth(intrinsics: CameraIntrinsics, X_WC: np.ndarray, far: float = np.inf) -> np.ndarray:
    """Analytic depth (H, W) of the table plane z = 0 in W (0 where the ray misses it or
    beyond ``far``)."""
    v, u = np.mgrid[0:intrinsics.height, 0:intrinsics.width].astype(np.float64)
    d_C = np.stack([(u - intrinsics.cx) / intrinsics.fx, (v - intrinsics.cy) / intrinsics.fy,
                    np.ones_like(u)], axis=-1)  # rays with z = 1 in C
    d_Wz = d_C @ X_WC[2, :3]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -X_WC[2, 3] / d_Wz  # = camera-frame depth, since d_C.z = 1
    ok = np.isfinite(t) & (t > 0) & (t <= far)
    return np.where(ok, t, 0.0)


def roi_for_bounds(task, intrinsics: CameraIntrinsics, X_WC: np.ndarray, margin_px: int = 2,
                   bounds=None) -> tuple[int, int, int, int]:
    """Pixel window (u0, v0, u1, v1) containing the block's image for every pose in the prior
    support (``task.bounds`` or ``bounds``): the support's xy box grown by the mesh's
    footprint radius, between the table and the block top, projected, plus ``margin_px``."""
    b = bounds if bounds is not None else task.bounds
    verts = np.asarray(task.geometry.hole_mesh().vertices)
    r = float(np.max(np.hypot(verts[:, 0], verts[:, 1])))
    lo, hi = b.lo[:2] - r, b.hi[:2] + r
    zs = (0.0, task.hole_z + float(np.max(verts[:, 2])))
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in zs])
    X_CW = np.linalg.inv(X_WC)
    p_C = corners @ X_CW[:3, :3].T + X_CW[:3, 3]
    if np.any(p_C[:, 2] <= 0):
        return (0, 0, intrinsics.width, intrinsics.height)
    u = intrinsics.fx * p_C[:, 0] / p_C[:, 2] + intrinsics.cx
    v = intrinsics.fy * p_C[:, 1] / p_C[:, 2] + intrinsics.cy
    u0 = int(np.clip(np.floor(u.min()) - margin_px, 0, intrinsics.width - 1))
    v0 = int(np.clip(np.floor(v.min()) - margin_px, 0, intrinsics.height - 1))
    u1 = int(np.clip(np.ceil(u.max()) + margin_px + 1, u0 + 1, intrinsics.width))
    v1 = int(np.clip(np.ceil(v.max()) + margin_px + 1, v0 + 1, intrinsics.height))
    return (u0, v0, u1, v1)


def _clip_near(P: np.ndarray, near: float) -> list[np.ndarray]:
    """Triangle P (3, 3) in C clipped to Z >= near: a list of 0, 1 or 2 triangles."""
    inside = P[:, 2] >= near
    if inside.all():
        return [P]
    if not inside.any():
        return []
    poly = []
    for i in range(3):
        a, b = P[i], P[(i + 1) % 3]
        if a[2] >= near:
            poly.append(a)
        if (a[2] >= near) != (b[2] >= near):
            t = (near - a[2]) / (b[2] - a[2])
            poly.append(a + t * (b - a))
    return [np.array([poly[0], poly[k], poly[k + 1]]) for k in range(1, len(poly) - 1)]


def mesh_depth(vertices: np.ndarray, faces: np.ndarray, X_CM: np.ndarray,
               intrinsics: CameraIntrinsics, near: float = 0.0,
               far: float = np.inf) -> np.ndarray:
    """Depth image (H, W) float32 [m] of a mesh (vertices (V, 3) in its frame M, faces (F, 3))
    at ``X_CM`` in the camera frame: the camera-frame z of the nearest triangle at each pixel
    centre (integer (u, v), as in :class:`CameraIntrinsics`), perspective-correct (1/z is
    affine in the image), clipped to [near, far]; 0 = no return. A NumPy rasteriser, exact at
    pixel centres (edges inclusive), vectorised over each triangle's pixel bounding box: meant
    for a small fixed mesh rendered once per camera (the peg on the tool), not per hypothesis.
    """
    K = intrinsics
    V = np.asarray(vertices, dtype=np.float64) @ X_CM[:3, :3].T + X_CM[:3, 3]
    out = np.full((K.height, K.width), np.inf)
    nz = max(float(near), 1e-9)
    for f in np.asarray(faces, dtype=np.int64):
        for P in _clip_near(V[f], nz):
            x = K.fx * P[:, 0] / P[:, 2] + K.cx
            y = K.fy * P[:, 1] / P[:, 2] + K.cy
            u0, u1 = max(int(np.ceil(x.min())), 0), min(int(np.floor(x.max())), K.width - 1)
            v0, v1 = max(int(np.ceil(y.min())), 0), min(int(np.floor(y.max())), K.height - 1)
            if u0 > u1 or v0 > v1:
                continue
            area = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0])
            if abs(area) < 1e-12:
                continue
            vv, uu = np.mgrid[v0:v1 + 1, u0:u1 + 1].astype(np.float64)
            # barycentric weights of the pixel centre (screen space)
            w0 = ((x[1] - uu) * (y[2] - vv) - (x[2] - uu) * (y[1] - vv)) / area
            w1 = ((x[2] - uu) * (y[0] - vv) - (x[0] - uu) * (y[2] - vv)) / area
            w2 = 1.0 - w0 - w1
            eps = -1e-9
            ins = (w0 >= eps) & (w1 >= eps) & (w2 >= eps)
            if not ins.any():
                continue
            z = 1.0 / (w0 / P[0, 2] + w1 / P[1, 2] + w2 / P[2, 2])
            win = out[v0:v1 + 1, u0:u1 + 1]
            np.minimum(win, np.where(ins, z, np.inf), out=win)
    out[(out > far) | ~np.isfinite(out)] = 0.0
    return out.astype(np.float32)
