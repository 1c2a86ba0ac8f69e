"""Typed, validated observation containers. Frames (Drake monogram notation):

- W world (z up, table top at z = 0); O hole object (origin at the pocket axis on the block's
  top face, z up); T tool = peg (origin at the peg tip centre, z along the peg axis, up);
  S the F/T sensor frame; C the depth camera (OpenCV/Drake: z forward, x right, y down).
- Depth values are the camera-frame z [m]. Wrenches are [f_x, f_y, f_z, τ_x, τ_y, τ_z]
  (N, N·m), the wrench *applied on the tool by the sensor*, expressed in S, about S's origin.

Constructors reject NaN/inf, wrong shapes and wrong dtypes with an :class:`ObservationError`
naming the field. Raw sensor images with NaN/inf/zero "no return" pixels go through
:meth:`DepthObservation.from_raw`, which turns them into ``valid == False``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from bctoolkit.core import _validate as v
from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.errors import ObservationError

__all__ = [
    "CameraIntrinsics",
    "DepthObservation",
    "StopReason",
    "ContactObservation",
    "ContactEvidence",
    "ContactPrediction",
    "unproject",
    "depth_to_points",
]


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics: image size [px], focal lengths and principal point [px]."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self):
        for name in ("width", "height"):
            val = getattr(self, name)
            if isinstance(val, bool) or int(val) != val or int(val) <= 0:
                raise ObservationError(
                    f"CameraIntrinsics.{name}: expected a positive integer, got {val!r}")
            object.__setattr__(self, name, int(val))
        for name in ("fx", "fy", "cx", "cy"):
            val = float(getattr(self, name))
            if not np.isfinite(val) or (name in ("fx", "fy") and val <= 0):
                raise ObservationError(f"CameraIntrinsics.{name}: expected a finite (positive "
                                       f"for f) number, got {val}")
            object.__setattr__(self, name, val)

    @classmethod
    def from_fov(cls, width: int, height: int, fov_y: float) -> CameraIntrinsics:
        """Square pixels, principal point at the image centre, vertical field of view [rad]."""
        f = 0.5 * height / np.tan(0.5 * fov_y)
        return cls(width, height, f, f, 0.5 * (width - 1), 0.5 * (height - 1))

    @property
    def fov_y(self) -> float:
        return float(2.0 * np.arctan(0.5 * self.height / self.fy))

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    def scaled(self, width: int, height: int) -> CameraIntrinsics:
        """The same camera at another resolution (same field of view)."""
        sx, sy = width / self.width, height / self.height
        return CameraIntrinsics(width, height, self.fx * sx, self.fy * sy,
                                (self.cx + 0.5) * sx - 0.5, (self.cy + 0.5) * sy - 0.5)


@dataclass(frozen=True)
class DepthObservation:
    """A depth image o^d: ``depth`` (H, W) camera-frame z [m], ``valid`` (H, W) bool mask of
    pixels with a return, ``intrinsics``, camera pose ``X_WC`` (4, 4) and time ``t`` [s].

    Invalid pixels hold depth 0. Use :meth:`from_raw` for images with NaN/inf/0 holes.
    """

    depth: np.ndarray
    intrinsics: CameraIntrinsics
    X_WC: np.ndarray
    valid: np.ndarray | None = None
    t: float = 0.0

    def __post_init__(self):
        if not isinstance(self.intrinsics, CameraIntrinsics):
            raise ObservationError("DepthObservation.intrinsics: expected a CameraIntrinsics")
        H, W = self.intrinsics.height, self.intrinsics.width
        depth = v.array(self.depth, "DepthObservation.depth", (H, W),
                        fix="Use DepthObservation.from_raw(...) to mark NaN/inf/0 pixels as "
                        "missing")
        if np.any(depth < 0):
            raise ObservationError("DepthObservation.depth: negative depths; depth is "
                                   "camera-frame z >= 0 [m]")
        if self.valid is None:
            valid = depth > 0
        else:
            valid = v.array(self.valid, "DepthObservation.valid", (H, W), dtype=bool)
            if np.any(valid & (depth <= 0)):
                raise ObservationError(
                    "DepthObservation.valid: pixels marked valid have depth <= 0")
        depth = np.where(valid, depth, 0.0)
        X_WC = v.transform(self.X_WC, "DepthObservation.X_WC")
        t = float(self.t)
        if not np.isfinite(t):
            raise ObservationError(f"DepthObservation.t: must be finite, got {self.t}")
        for a in (depth, valid, X_WC):
            a.setflags(write=False)
        object.__setattr__(self, "depth", depth)
        object.__setattr__(self, "valid", valid)
        object.__setattr__(self, "X_WC", X_WC)
        object.__setattr__(self, "t", t)

    @classmethod
    def from_raw(cls, depth, intrinsics: CameraIntrinsics, X_WC,
                 t: float = 0.0) -> DepthObservation:
        """Accept a raw sensor image: NaN, ±inf, 0 and negative pixels become missing."""
        d = v.array(depth, "DepthObservation.depth", (intrinsics.height, intrinsics.width),
                    finite=False)
        valid = np.isfinite(d) & (d > 0)
        return cls(np.where(valid, d, 0.0), intrinsics, X_WC, valid, t)

    @property
    def shape(self) -> tuple[int, int]:
        return self.depth.shape


class StopReason(str, Enum):  # noqa: UP042 - StrEnum would change str(member)
    """Why a guarded probe stopped."""

    FORCE_THRESHOLD = "force_threshold"
    MAX_DISPLACEMENT = "max_displacement"


@dataclass(frozen=True)
class ContactObservation:
    """What a guarded probe returns (the raw o^f before contact localisation).

    t: (T,) sample times [s]; wrench_S: (T, 6) [f; τ] on the tool, in sensor frame S (N, N·m);
    X_WT: (T, 4, 4) observed tool (peg) poses (through the arm's kinematics, with encoder
    noise); X_WC: (T, 4, 4) observed camera poses or None; stop_reason; the action; X_TS the
    known (nominal) pose of the sensor frame in the tool frame; depth: an optional depth image
    taken at the end of the probe.
    """

    t: np.ndarray
    wrench_S: np.ndarray
    X_WT: np.ndarray
    stop_reason: StopReason
    action: ProbeAction
    X_WC: np.ndarray | None = None
    X_TS: np.ndarray = field(default_factory=lambda: np.eye(4))
    depth: DepthObservation | None = None

    def __post_init__(self):
        t = v.array(self.t, "ContactObservation.t", (None,))
        n = t.shape[0]
        if n < 1:
            raise ObservationError("ContactObservation.t: need at least one sample")
        if np.any(np.diff(t) < 0):
            raise ObservationError("ContactObservation.t: sample times must be non-decreasing")
        wrench = v.array(self.wrench_S, "ContactObservation.wrench_S", (n, 6),
                         fix="Filter or drop non-finite F/T samples before building the "
                         "observation")
        X_WT = v.transforms(self.X_WT, "ContactObservation.X_WT", n)
        X_WC = None if self.X_WC is None else v.transforms(self.X_WC, "ContactObservation.X_WC", n)
        X_TS = v.transform(self.X_TS, "ContactObservation.X_TS")
        try:
            reason = StopReason(self.stop_reason)
        except ValueError:
            raise ObservationError(
                f"ContactObservation.stop_reason: {self.stop_reason!r} is not one of "
                f"{[r.value for r in StopReason]}"
            ) from None
        if not isinstance(self.action, ProbeAction):
            raise ObservationError("ContactObservation.action: expected a ProbeAction")
        if self.depth is not None and not isinstance(self.depth, DepthObservation):
            raise ObservationError("ContactObservation.depth: expected a DepthObservation or None")
        for a in (t, wrench, X_WT, X_TS) + ((X_WC,) if X_WC is not None else ()):
            a.setflags(write=False)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "wrench_S", wrench)
        object.__setattr__(self, "X_WT", X_WT)
        object.__setattr__(self, "X_WC", X_WC)
        object.__setattr__(self, "X_TS", X_TS)
        object.__setattr__(self, "stop_reason", reason)

    @property
    def in_contact(self) -> bool:
        return self.stop_reason == StopReason.FORCE_THRESHOLD


@dataclass(frozen=True)
class ContactEvidence:
    """F/T-localised contact evidence o^f (Eq. 6-7), in world frame.

    points_W: (M, 3) the selected contact candidates [m]; scores: (M,) s_j in (0, 1];
    in_contact: False for an explicit "no contact" probe (then M may be 0);
    stop_z: observed tool-origin height at the stop [m]; X_WT_traj, X_WC_traj: (K, 4, 4)
    observed tool/camera trajectories resampled for the trajectory term (X_WC may be None).
    """

    points_W: np.ndarray
    scores: np.ndarray
    in_contact: bool
    stop_z: float
    X_WT_traj: np.ndarray
    X_WC_traj: np.ndarray | None = None
    normals_W: np.ndarray | None = None

    def __post_init__(self):
        pts = v.array(self.points_W, "ContactEvidence.points_W", (None, 3))
        sc = v.array(self.scores, "ContactEvidence.scores", (pts.shape[0],))
        if self.in_contact and pts.shape[0] == 0:
            raise ObservationError(
                "ContactEvidence.points_W: in_contact=True needs at least one point")
        stop_z = float(v.array(self.stop_z, "ContactEvidence.stop_z", ()))
        X_WT_traj = v.transforms(self.X_WT_traj, "ContactEvidence.X_WT_traj")
        object.__setattr__(self, "points_W", pts)
        object.__setattr__(self, "scores", sc)
        object.__setattr__(self, "in_contact", bool(self.in_contact))
        object.__setattr__(self, "stop_z", stop_z)
        object.__setattr__(self, "X_WT_traj", X_WT_traj)
        if self.X_WC_traj is not None:
            X_WC_traj = v.transforms(self.X_WC_traj, "ContactEvidence.X_WC_traj")
            object.__setattr__(self, "X_WC_traj", X_WC_traj)
        if self.normals_W is not None:
            normals_W = v.array(self.normals_W, "ContactEvidence.normals_W", (pts.shape[0], 3))
            object.__setattr__(self, "normals_W", normals_W)


@dataclass(frozen=True)
class ContactPrediction:
    """Batched output of a contact forward model S(x, a) for N pose hypotheses.

    in_contact: (N,) bool, the peg met the block before the max displacement;
    stop_z: (N,) tool-origin height at the stop [m]; points_W: (N, M, 3) predicted contact
    points (padded) with mask (N, M); valid: (N,) False where the simulation failed (the
    likelihood gives -inf there); X_WT_traj: optional (N, K, 4, 4) simulated tool trajectory.
    """

    in_contact: np.ndarray
    stop_z: np.ndarray
    points_W: np.ndarray
    mask: np.ndarray
    valid: np.ndarray
    X_WT_traj: np.ndarray | None = None

    def __post_init__(self):
        c = np.asarray(self.in_contact, dtype=bool).reshape(-1)
        n = c.shape[0]
        z = np.asarray(self.stop_z, dtype=np.float64).reshape(n)
        pts = np.asarray(self.points_W, dtype=np.float64)
        if pts.ndim != 3 or pts.shape[0] != n or pts.shape[2] != 3:
            raise ObservationError(
                f"ContactPrediction.points_W: expected ({n}, M, 3), got {pts.shape}")
        m = np.asarray(self.mask, dtype=bool)
        if m.shape != pts.shape[:2]:
            raise ObservationError(
                f"ContactPrediction.mask: expected {pts.shape[:2]}, got {m.shape}")
        ok = np.asarray(self.valid, dtype=bool).reshape(n)
        # invalid hypotheses keep no contact points and a finite stop height
        ok = ok & np.isfinite(z) & np.all(np.isfinite(pts) | ~m[..., None], axis=(1, 2))
        z = np.where(ok, z, 0.0)
        m = m & ok[:, None]
        pts = np.where(m[..., None], pts, 0.0)
        object.__setattr__(self, "in_contact", c)
        object.__setattr__(self, "stop_z", z)
        object.__setattr__(self, "points_W", pts)
        object.__setattr__(self, "mask", m)
        object.__setattr__(self, "valid", ok)
        if self.X_WT_traj is not None:
            X = np.asarray(self.X_WT_traj, dtype=np.float64)
            if X.ndim != 4 or X.shape[0] != n or X.shape[2:] != (4, 4):
                raise ObservationError(
                    f"ContactPrediction.X_WT_traj: expected ({n}, K, 4, 4), got {X.shape}")
            object.__setattr__(self, "X_WT_traj", X)

    def __len__(self) -> int:
        return self.in_contact.shape[0]

    def take(self, idx) -> ContactPrediction:
        """Sub-batch by index array."""
        idx = np.asarray(idx)
        return ContactPrediction(
            self.in_contact[idx], self.stop_z[idx], self.points_W[idx], self.mask[idx],
            self.valid[idx], None if self.X_WT_traj is None else self.X_WT_traj[idx],
        )


def unproject(depth: np.ndarray, intrinsics: CameraIntrinsics,
              mask: np.ndarray | None = None) -> np.ndarray:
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
