"""Depth image -> point cloud (camera or world frame), for the ICP baselines."""

from __future__ import annotations

import numpy as np

from bctoolkit.core.observations import CameraIntrinsics, DepthObservation


def unproject(depth: np.ndarray, intrinsics: CameraIntrinsics, mask: np.ndarray | None = None) -> np.ndarray:
    """Pixels with depth z [m] -> (M, 3) points p_C in the camera frame (z forward)."""
    H, W = depth.shape
    v, u = np.nonzero(mask if mask is not None else depth > 0)
    z = depth[v, u]
    x = (u - intrinsics.cx) * z / intrinsics.fx
    y = (v - intrinsics.cy) * z / intrinsics.fy
    return np.stack([x, y, z], axis=1)


def depth_to_points(obs: DepthObservation, frame: str = "W") -> np.ndarray:
    """Points (M, 3) of the valid pixels of ``obs``, in world ("W") or camera ("C") frame."""
    p_C = unproject(obs.depth, obs.intrinsics, obs.valid)
    if frame == "C":
        return p_C
    if frame != "W":
        raise ValueError(f"depth_to_points: frame must be 'W' or 'C', got {frame!r}")
    return p_C @ obs.X_WC[:3, :3].T + obs.X_WC[:3, 3]
