"""Reference depth renderer: Drake ``RenderEngineVtk`` (EGL backend), one image at a time.

Behind the same interface as the batched renderer; used to validate it and as the benchmark
baseline. The engine holds the hole block (OBJ with vertex normals from
``geometry.hole_obj``) fixed at X_W'O = (0, 0, hole_z) and the table as a box with its top at
z = 0. A hypothesis X_WO is rendered by moving the *camera* instead: X_W'C = X_W'O X_WO⁻¹
X_WC, which is the same image because the table plane z = 0 is invariant under planar
motions (the pydrake RenderEngine exposes no pose update for registered geometry).

Pixel convention: ``CameraIntrinsics`` (like OpenCV) puts pixel (u, v)'s centre at integer
coordinates (cx = (W - 1)/2 for a centred camera), while RenderEngineVtk given CameraInfo(cx,
cy) renders as if centres were at u + 0.5; ``pixel_center_offset`` (0.5) corrects that
half-pixel shift (see docs/decisions.md, 'VTK renderer: pixel_center_offset = 0.5').
"""

from __future__ import annotations

import hashlib
import tempfile
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field

from bctoolkit.core.errors import NotAvailableError
from bctoolkit.core.pose import to_se3
from bctoolkit.core.registry import register
from bctoolkit.sim.render.base import DepthRendererBase, RendererConfig

__all__ = ["VtkRenderer"]

# Engines live for the whole process and are shared by renderers of the same mesh/table: a
# destroyed RenderEngineVtk (EGL) terminates the process's shared EGL display, which kills
# every other EGL context (moderngl's, other engines'); each engine only holds the fixed scene.
_ENGINES: dict = {}


@register("renderer", "vtk")
class VtkRenderer(DepthRendererBase):
    """Drake RenderEngineVtk reference depth renderer (one hypothesis per render)."""

    class Config(RendererConfig):
        kind: Literal["vtk"] = "vtk"
        backend: Literal["EGL", "GLX", ""] = "EGL"
        pixel_center_offset: float = Field(
            0.5, description="px added to (cx, cy) for Drake: RenderEngineVtk samples pixel "
            "(u, v) at u + 0.5, v + 0.5 in CameraInfo's principal-point coordinates, while "
            "CameraIntrinsics puts pixel centres at integer coordinates")

    def __init__(self, cfg, task):
        super().__init__(cfg, task)
        try:
            from pydrake.geometry import (
                Box,
                GeometryId,
                MakeRenderEngineVtk,
                Mesh,
                PerceptionProperties,
                RenderEngineVtkParams,
                RenderLabel,
            )
            from pydrake.math import RigidTransform
        except ImportError as e:
            raise NotAvailableError(f"renderer 'vtk' needs pydrake ({e}); pip install drake") from e
        self._X_WpO = to_se3(np.zeros(3), self.hole_z)
        with tempfile.TemporaryDirectory(prefix="bctoolkit_vtk_") as tmp:
            obj = Path(tmp) / "hole.obj"
            self.geometry.hole_obj(str(obj))
            text = obj.read_text()
            key = (hashlib.sha1(text.encode()).hexdigest(), self.hole_z, cfg.table != "none",
                   cfg.table_half_size, cfg.backend)
            self.engine = _ENGINES.get(key)
            if self.engine is not None:
                return
            try:
                engine = MakeRenderEngineVtk(RenderEngineVtkParams(backend=cfg.backend))
            except Exception as e:
                raise NotAvailableError(
                    f"renderer 'vtk': RenderEngineVtk({cfg.backend}) failed: {e}") from e

            def props(label):
                p = PerceptionProperties()
                p.AddProperty("label", "id", RenderLabel(label))
                return p

            engine.RegisterVisual(GeometryId.get_new_id(), Mesh(str(obj)), props(1),
                                  RigidTransform(self._X_WpO), needs_updates=False)
        if cfg.table != "none":
            s = 2.0 * cfg.table_half_size + 2.0  # covers any camera offset the batch may have
            X = np.eye(4)
            X[2, 3] = -0.05
            engine.RegisterVisual(GeometryId.get_new_id(), Box(2 * s, 2 * s, 0.1), props(2),
                                  RigidTransform(X), needs_updates=False)
        _ENGINES[key] = self.engine = engine

    def _on_camera(self) -> None:
        from pydrake.geometry import ClippingRange, DepthRange, DepthRenderCamera, RenderCameraCore
        from pydrake.math import RigidTransform
        from pydrake.systems.sensors import CameraInfo, ImageDepth32F

        K = self.render_intrinsics
        o = self.cfg.pixel_center_offset
        info = CameraInfo(K.width, K.height, K.fx, K.fy, K.cx + o, K.cy + o)
        near, far = self.cfg.near, self.cfg.far
        core = RenderCameraCore("vtk", info, ClippingRange(near, far), RigidTransform())
        self._camera = DepthRenderCamera(core, DepthRange(near * 1.0001, far * 0.9999))
        self._image = ImageDepth32F(K.width, K.height)
        self._RigidTransform = RigidTransform

    def render(self, poses) -> np.ndarray:
        """(N, 3) planar hole poses -> (N, h, w) float32 depth [m], 0 = no return."""
        poses = self._check(poses)
        h, w = self.shape
        out = np.empty((len(poses), h, w), dtype=np.float32)
        X_OC = np.linalg.inv(self.task.X_WO(poses)) @ self.X_WC  # (N, 4, 4)
        for i in range(len(poses)):
            self.engine.UpdateViewpoint(self._RigidTransform(self._X_WpO @ X_OC[i]))
            self.engine.RenderDepthImage(self._camera, self._image)
            d = np.asarray(self._image.data)[:, :, 0]
            out[i] = np.where(np.isfinite(d) & (d > 0), d, 0.0)
        return out

