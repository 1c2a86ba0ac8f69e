"""Typed, validated observation containers. Frames (Drake monogram notation):

- W world (z up, table top at z = 0); O hole object (origin at the pocket axis on the block's
  top face, z up); T tool = peg (origin at the peg tip centre, z along the peg axis, up);
  S the F/T sensor frame; C the depth camera (OpenCV/Drake: z forward, x right, y down).
- Depth values are the camera-frame z [m]. Wrenches are [f_x, f_y, f_z, τ_x, τ_y, τ_z]
  (N, N·m), the wrench *applied on the tool by the sensor*, expressed in S, about S's origin.

Constructors reject NaN/inf, wrong shapes and wrong dtypes with an :class:`ObservationError`
naming the field, and physically implausible values: intrinsics whose field of view is not
below :data:`MAX_FOV` (a pinhole camera sees less than a half-space), depths outside the
camera's working range ``[near, far]`` (:data:`DEPTH_NEAR`, :data:`DEPTH_FAR`, a wrist
camera's; set them on :class:`CameraIntrinsics`), a force-threshold stop without any force,
and tool poses farther than :data:`WORKSPACE_RADIUS` from the robot base (the world origin).
Raw sensor images with NaN/inf/zero "no return" pixels, or in an integer encoding, go
through :meth:`DepthObservation.from_raw`, which turns missing returns into ``valid == False``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from bctoolkit.core import _validate as v
from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.errors import ObservationError

__all__ = [
    "DEPTH_NEAR",
    "DEPTH_FAR",
    "MAX_FOV",
    "WORKSPACE_RADIUS",
    "MIN_STOP_FORCE",
    "DEPTH_ENCODINGS",
    "CameraIntrinsics",
    "DepthObservation",
    "StopReason",
    "ContactObservation",
    "ContactEvidence",
    "ContactPrediction",
    "unproject",
    "depth_to_points",
]


#: default working range of the depth camera [m]: a wrist camera sees its scene from a few
#: cm (RealSense D405 min-Z 7 cm) to a few metres; depths outside are not in metres
DEPTH_NEAR, DEPTH_FAR = 0.05, 5.0
#: largest field of view [rad] of a pinhole camera, on either axis (170°; 180° is f = 0)
MAX_FOV = np.deg2rad(170.0)
#: largest distance [m] of an observed tool (or wrist camera) pose from the robot base at the
#: world origin: the iiwa14's 0.82 m reach from its shoulder (0.36 m above the base) plus the
#: tool is at most ~1.25 m; anything beyond is a wrong frame or unit
WORKSPACE_RADIUS = 1.5
#: a force-threshold stop needs a force: the largest |f| [N] of its samples must exceed this
MIN_STOP_FORCE = 1e-3
#: raw depth encodings (ROS sensor_msgs/Image, REP 118) -> (dtype, metres per unit)
DEPTH_ENCODINGS = {"32FC1": (np.float32, 1.0), "64FC1": (np.float64, 1.0),
                   "16UC1": (np.uint16, 1e-3)}


def _number(owner: str, name: str, val) -> float:
    if isinstance(val, (bool, np.bool_)) or not isinstance(val, (int, float, np.number)):
        raise ObservationError(f"{owner}.{name}: expected a number, got {val!r}")
    return float(val)


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics: image size [px], focal lengths and principal point [px], and the
    depth camera's working range ``near``-``far`` [m] that valid depths must lie in."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    near: float = DEPTH_NEAR
    far: float = DEPTH_FAR

    def __post_init__(self):
        for name in ("width", "height"):
            val = getattr(self, name)
            if isinstance(val, bool) or int(val) != val or int(val) <= 0:
                raise ObservationError(
                    f"CameraIntrinsics.{name}: expected a positive integer, got {val!r}")
            object.__setattr__(self, name, int(val))
        for name in ("fx", "fy", "cx", "cy", "near", "far"):
            val = _number("CameraIntrinsics", name, getattr(self, name))
            if not np.isfinite(val) or (name not in ("cx", "cy") and val <= 0):
                raise ObservationError(f"CameraIntrinsics.{name}: expected a finite (positive "
                                       f"for f, near, far) number, got {val}")
            object.__setattr__(self, name, val)
        for f, n, axis in ((self.fx, self.width, "x"), (self.fy, self.height, "y")):
            fov = 2.0 * np.arctan(0.5 * n / f)
            if fov >= MAX_FOV:
                raise ObservationError(
                    f"CameraIntrinsics.f{axis}: focal length {f:.3g} px gives a {axis} field of "
                    f"view of {np.degrees(fov):.1f}° for {n} px, not a pinhole camera's (< "
                    f"{np.degrees(MAX_FOV):.0f}°); focal lengths are in pixels: f = "
                    f"0.5·size / tan(fov/2)")
        if not 0.25 <= self.fx / self.fy <= 4.0:
            raise ObservationError(f"CameraIntrinsics.fx/fy: pixel aspect {self.fx / self.fy:.3g}"
                                   " is implausible (expected 0.25-4, ~1 for real cameras)")
        if self.near >= self.far:
            raise ObservationError(f"CameraIntrinsics.near: the working range needs near < far "
                                   f"[m], got near={self.near}, far={self.far}")

    @classmethod
    def from_fov(cls, width: int, height: int, fov_y: float, near: float = DEPTH_NEAR,
                 far: float = DEPTH_FAR) -> CameraIntrinsics:
        """Square pixels, principal point at the image centre, vertical field of view [rad]."""
        fov = _number("CameraIntrinsics.from_fov", "fov_y", fov_y)
        if not 0.0 < fov < MAX_FOV:
            raise ObservationError(
                f"CameraIntrinsics.from_fov: fov_y must be in (0, {MAX_FOV:.3f}) rad "
                f"(0-{np.degrees(MAX_FOV):.0f}°), got {fov_y!r}; it is the vertical field of "
                f"view in radians (e.g. 0.6)")
        f = 0.5 * height / np.tan(0.5 * fov)
        return cls(width, height, f, f, 0.5 * (width - 1), 0.5 * (height - 1), near, far)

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
                                (self.cx + 0.5) * sx - 0.5, (self.cy + 0.5) * sy - 0.5,
                                self.near, self.far)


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
        K = self.intrinsics
        H, W = K.height, K.width
        kind = _dtype_kind(self.depth)
        if kind in "biu":
            raise ObservationError(
                f"DepthObservation.depth: dtype {np.asarray(self.depth).dtype} is not depth in "
                f"metres (float32/float64); {_ENCODING_FIX}")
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
        z = depth[valid]
        outside = (z < K.near) | (z > K.far)
        if np.any(outside):
            raise ObservationError(_range_message(z, outside, K))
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
    def from_raw(cls, depth, intrinsics: CameraIntrinsics, X_WC, t: float = 0.0, *,
                 encoding: str | None = None,
                 depth_scale: float | None = None) -> DepthObservation:
        """Accept a raw sensor image: float metres, or ``encoding`` (ROS ``"32FC1"``,
        ``"64FC1"`` metres, ``"16UC1"`` uint16 millimetres) / ``depth_scale`` [m per unit].
        NaN, ±inf, 0, negative pixels and a minority outside ``[near, far]`` become missing;
        most returns outside the working range mean a wrong unit: an ObservationError."""
        if not isinstance(intrinsics, CameraIntrinsics):
            raise ObservationError("DepthObservation.intrinsics: expected a CameraIntrinsics")
        scale = _raw_scale(depth, encoding, depth_scale)
        d = v.array(depth, "DepthObservation.depth", (intrinsics.height, intrinsics.width),
                    finite=False) * scale
        valid = np.isfinite(d) & (d > 0)
        outside = valid & ((d < intrinsics.near) | (d > intrinsics.far))
        if np.count_nonzero(outside) * 2 > np.count_nonzero(valid):
            raise ObservationError(_range_message(d[valid], outside[valid], intrinsics))
        valid &= ~outside
        return cls(np.where(valid, d, 0.0), intrinsics, X_WC, valid, t)

    @property
    def shape(self) -> tuple[int, int]:
        return self.depth.shape


_ENCODING_FIX = ("give float32/float64 metres (ROS 32FC1/64FC1), or uint16 through "
                 "DepthObservation.from_raw(img, K, X_WC, encoding='16UC1') (millimetres) or "
                 "depth_scale=<metres per unit>; a boolean image is a mask, not depths")


def _dtype_kind(value) -> str:
    """numpy dtype kind of ``value`` ("" when it is not array-like: v.array reports that)."""
    try:
        return np.asarray(value).dtype.kind
    except Exception:  # ragged lists etc.
        return ""


def _range_message(z: np.ndarray, outside: np.ndarray, K: CameraIntrinsics) -> str:
    return (f"DepthObservation.depth: {np.count_nonzero(outside)} of {z.size} returns lie "
            f"outside the camera's working range [{K.near:g}, {K.far:g}] m (found "
            f"{z.min():.4g} to {z.max():.4g}); depth is camera-frame z in metres: millimetres "
            f"need depth_scale=1e-3 in DepthObservation.from_raw (uint16: encoding='16UC1'), "
            f"another camera CameraIntrinsics(..., near=, far=)")


def _raw_scale(depth, encoding: str | None, depth_scale) -> float:
    """Metres per unit of a raw depth image, from its dtype, ``encoding`` and ``depth_scale``."""
    dtype = np.asarray(depth).dtype if _dtype_kind(depth) else None
    unit = 1.0
    if encoding is not None:
        if encoding not in DEPTH_ENCODINGS:
            raise ObservationError(f"DepthObservation.from_raw: encoding {encoding!r} is not "
                                   f"one of {sorted(DEPTH_ENCODINGS)}")
        want, unit = DEPTH_ENCODINGS[encoding]
        if dtype != want:
            raise ObservationError(f"DepthObservation.from_raw: encoding {encoding!r} is "
                                   f"{np.dtype(want)}, but the image has dtype {dtype}")
    elif dtype == np.uint16 and depth_scale is None:
        raise ObservationError("DepthObservation.depth: a uint16 image needs its unit: pass "
                               "encoding='16UC1' (ROS: millimetres) or depth_scale=<metres per "
                               "unit> (e.g. 1e-4 for a RealSense D405's 0.1 mm unit)")
    elif dtype is not None and dtype.kind in "biu" and dtype != np.uint16:
        raise ObservationError(f"DepthObservation.depth: dtype {dtype} is not a depth "
                               f"encoding; {_ENCODING_FIX}")
    if depth_scale is None:
        return unit
    scale = _number("DepthObservation.from_raw", "depth_scale", depth_scale)
    if not (np.isfinite(scale) and scale > 0):
        raise ObservationError(f"DepthObservation.from_raw: depth_scale must be a finite number "
                               f"> 0 [m per unit], got {depth_scale!r}")
    return scale


def _within_workspace(X: np.ndarray, field: str) -> None:
    """Poses (N, 4, 4) must lie within WORKSPACE_RADIUS [m] of the robot base (world origin)."""
    r = np.linalg.norm(X[:, :3, 3], axis=1)
    if np.any(r > WORKSPACE_RADIUS):
        i = int(np.argmax(r))
        raise ObservationError(
            f"{field}: pose {i} is {r[i]:.3g} m from the robot base (the world origin), beyond "
            f"the arm's workspace ({WORKSPACE_RADIUS} m); poses are in the world frame W, in "
            f"metres")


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
        f_max = float(np.max(np.linalg.norm(wrench[:, :3], axis=1)))
        if reason == StopReason.FORCE_THRESHOLD and f_max <= MIN_STOP_FORCE:
            raise ObservationError(
                f"ContactObservation.wrench_S: stop_reason is force_threshold but the largest "
                f"|f| is {f_max:.3g} N (a force stop needs the force that stopped it); check "
                f"the F/T channel and its units [N], or use stop_reason='max_displacement'")
        _within_workspace(X_WT, "ContactObservation.X_WT")
        if X_WC is not None:
            _within_workspace(X_WC, "ContactObservation.X_WC")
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
    """F/T-localised contact evidence o^f (Eq. 9-10), in world frame.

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

    @classmethod
    def concat(cls, preds: list[ContactPrediction]) -> ContactPrediction:
        """One batch of the hypotheses of ``preds`` in order (contact points padded to the
        widest; no trajectories unless every prediction has them, on one grid)."""
        M = max(p.points_W.shape[1] for p in preds)

        def pad(x, fill):
            w = [(0, 0), (0, M - x.shape[1])] + [(0, 0)] * (x.ndim - 2)
            return np.pad(x, w, constant_values=fill)

        X = [p.X_WT_traj for p in preds]
        keep_X = all(x is not None for x in X) and len({x.shape[1] for x in X}) == 1
        return cls(np.concatenate([p.in_contact for p in preds]),
                   np.concatenate([p.stop_z for p in preds]),
                   np.concatenate([pad(p.points_W, 0.0) for p in preds]),
                   np.concatenate([pad(p.mask, False) for p in preds]),
                   np.concatenate([p.valid for p in preds]),
                   np.concatenate(X) if keep_X else None)

    def raised(self, h, z0: float, max_displacement: float) -> ContactPrediction:
        """The prediction with the part raised by h [m] (scalar or (N,)): for the hypotheses in
        contact, stop height and contact points up by h, and tool heights max(z0 − d_i, stop)
        on the descent grid d_i = i·max_displacement/(K − 1) from the dip's start z0 [m]."""
        n = len(self)
        h = np.broadcast_to(np.asarray(h, dtype=np.float64), (n,))
        s = np.where(self.in_contact & self.valid, h, 0.0)
        pts = self.points_W.copy()
        pts[..., 2] += np.where(self.mask, s[:, None], 0.0)
        stop_z = self.stop_z + s
        X = None
        if self.X_WT_traj is not None:
            X = self.X_WT_traj.copy()
            grid = np.linspace(0.0, max_displacement, X.shape[1])
            z = np.maximum(z0 - grid[None, :], stop_z[:, None])
            X[..., 2, 3] = np.where((s != 0.0)[:, None], z, X[..., 2, 3])
        return ContactPrediction(self.in_contact, stop_z, pts, self.mask, self.valid, X)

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
