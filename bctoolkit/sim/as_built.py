"""The as-built world: where a real cell differs from the nominal task model.

The estimators know the NOMINAL task (``bctoolkit.core.task.TaskModel``: geometry, camera
intrinsics, hand-eye mount, F/T mount, kinematics). The world owns its own instances, each drawn
afresh per scenario from a world stream seeded by the scenario's identity (geometry, hole pose,
inference seed; :func:`scenario_stream`), which no estimator ever sees:

- :class:`PartToleranceConfig`: pocket and peg widths, pocket depth and block height within
  ISO 2768-m, a small rim edge break the model lacks, table height and tilt;
- :class:`CameraErrorConfig`: intrinsics error (focal length, principal point), residual radial
  distortion, spatially correlated depth noise, mixed ("flying") pixels at depth edges and a
  range-proportional bias (D405-class figures);
- :class:`MountErrorConfig`: F/T sensor mount error (the wrench is read in the TRUE sensor
  frame; observations carry the nominal ``X_TS``);
- :class:`KinematicErrorConfig`: joint zero offsets, so the true tool pose differs from the
  forward kinematics of the commanded joints by about an uncalibrated arm's absolute accuracy;
- :class:`LinkErrorConfig`: link-length (joint-origin) errors of the world's own arm;
- :class:`PegToleranceConfig`: peg length and the peg tip's edge break (ISO 2768-m);
- :class:`ApproachConfig`: the last part of the approach to each probe start executed by the
  impedance controller (the guarded move starts with a tracking error).

``profile`` (:data:`PROFILES`): ``ideal`` (the world equals the model: no noise, no error),
``nominal`` (sensor noise, hand-eye error, friction and compliance; no as-built deviation) and
``realistic`` (everything). Each deviation's ``enabled: null`` follows the profile (on only in
``realistic``); ``true``/``false`` overrides it.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from pydantic import Field

from bctoolkit.core.config import StrictModel

__all__ = ["PROFILES", "Profile", "PartToleranceConfig", "CameraErrorConfig", "MountErrorConfig",
           "KinematicErrorConfig", "LinkErrorConfig", "PegToleranceConfig", "ApproachConfig",
           "AsBuiltConfig", "approach_start", "AsBuilt", "scenario_stream", "draw_as_built",
           "deviation_on", "world_geometry", "table_offset", "X_WO_as_built", "true_intrinsics",
           "distort_depth", "flying_pixels", "correlated_field", "wrench_in_true_sensor_frame",
           "true_sensor_wrench_map"]

PROFILES = ("ideal", "nominal", "realistic")
Profile = Literal["ideal", "nominal", "realistic"]


# ----------------------------------------------------------------------------- configs
class PartToleranceConfig(StrictModel):
    """Part tolerances, ISO 2768-1 class m (medium) general tolerances for linear dimensions:
    ±0.1 mm for nominal sizes 3-6 mm, ±0.2 mm for 6-30 mm, ±0.3 mm for 30-120 mm. Each
    dimension is drawn uniformly within its limits. The pocket and peg widths change the
    clearance per side by (δ_pocket − δ_peg)/2 (a clearance fit: the default 0.5 mm per side
    stays ≥ 0.3 mm). Edge break: ISO 13715 "break sharp edges" on a machined rim, 0.1-0.3 mm,
    added to the nominal rim chamfer. Table: height error of a levelled table top
    relative to the robot base (a few tenths of a mm after a touch-off) and tilt (a precision
    level's 0.5 mm/m)."""

    enabled: bool | None = Field(None, description="null: on in the realistic profile only")
    width_tol: float = Field(0.0002, ge=0, description="± m on pocket and peg widths (6-30 mm)")
    min_clearance: float = Field(5e-5, ge=0, description="m per side the as-built fit keeps")
    depth_tol: float = Field(0.0002, ge=0, description="± m on the pocket depth (6-30 mm)")
    height_tol: float = Field(0.0003, ge=0, description="± m on the block height (30-120 mm)")
    edge_break: tuple[float, float] = Field((0.0001, 0.0003),
                                            description="m, range of the rim edge break")
    table_height_sigma: float = Field(0.0003, ge=0, description="m, table top vs robot base")
    table_tilt_sigma: float = Field(0.0005, ge=0, description="rad per axis (0.5 mm/m)")


class CameraErrorConfig(StrictModel):
    """Wrist depth camera, D405 class. Intrinsics: Intel's factory calibration of D4xx modules
    is specified to a focal-length error well under 1 % (``sigma_focal_rel`` 0.5 %) and a
    principal point within a few pixels at 1280×720 (``sigma_principal_rel`` 0.5 % of the
    image size); the depth stream is rectified, so only a residual radial distortion remains
    (``sigma_k1``). Correlated noise: stereo matching aggregates over a window, so depth error is
    spatially correlated (``correlated_rel`` × the range RMS, Gaussian correlation length
    ``correlation_px`` in this image's pixels). Flying pixels: a stereo matcher mixes foreground
    and background at depth edges (``p_flying`` of edge pixels take a depth between the two).
    Range bias: the datasheet's absolute accuracy (±2 % at 50 cm) as a per-scenario scale
    error of σ ``bias_rel``."""

    enabled: bool | None = Field(None, description="null: on in the realistic profile only")
    sigma_focal_rel: float = Field(0.005, ge=0, description="relative σ of fx, fy")
    sigma_principal_rel: float = Field(0.005, ge=0, description="σ of cx, cy / image size")
    sigma_k1: float = Field(0.01, ge=0, description="σ of the residual radial distortion k1")
    correlated_rel: float = Field(0.7, ge=0, description="correlated σ / range RMS")
    correlation_px: float = Field(1.5, gt=0, description="px, Gaussian correlation length")
    p_flying: float = Field(0.3, ge=0, le=1, description="flying-pixel probability at edges")
    edge_threshold: float = Field(0.004, gt=0, description="m, depth jump that marks an edge")
    bias_rel: float = Field(0.004, ge=0, description="σ of the range scale error")


class MountErrorConfig(StrictModel):
    """F/T sensor mount error: the true sensor frame is X_TS ∘ δ. The ATI adapter plates locate
    with dowel pins (ISO 2768-m hole positions: ±0.2 mm) and the sensor's angular alignment
    about its axis to the pin pattern is of order 0.5°."""

    enabled: bool | None = Field(None, description="null: on in the realistic profile only")
    sigma_translation: float = Field(0.0003, ge=0, description="m per axis")
    sigma_rotation: float = Field(0.0087, ge=0, description="rad per axis (0.5°)")


class KinematicErrorConfig(StrictModel):
    """Arm kinematic calibration error: joint zero offsets δq, so a commanded joint vector q
    (inverse kinematics of the nominal model) puts the arm at q − δq. An uncalibrated
    7-axis arm of the iiwa's size is accurate to about 1-2 mm absolute (KUKA states only the
    ±0.1 mm repeatability of the LBR iiwa 14, ISO 9283; kinematic calibration studies of serial
    arms of this class report 1-3 mm before calibration); σ = 1 mrad per joint gives ≈ 1-1.5 mm
    at the tool over the workspace (tests/test_world_as_built.py measures it)."""

    enabled: bool | None = Field(None, description="null: on in the realistic profile only")
    sigma_joint_offset: float = Field(0.001, ge=0, description="rad per joint")


class LinkErrorConfig(StrictModel):
    """Link-length (joint-origin) error: each joint's origin on its parent link (7 joints) and
    the flange on link 7 is displaced by δp (σ per axis), in the world's own plant only; the
    controller's IK and the reported poses keep the nominal model. σ 0.2 mm per axis is an
    assumption: machining and assembly tolerances of a serial arm's link castings of the order of
    ISO 2768-m (±0.2-0.3 mm over 100-400 mm), which with the joint zero offsets gives the 1-2 mm
    absolute accuracy of an uncalibrated arm (docs/world-gap.md measures the tool error)."""

    enabled: bool | None = Field(None, description="null: on in the realistic profile only")
    sigma_translation: float = Field(0.0002, ge=0, description="m per axis per joint origin")


class PegToleranceConfig(StrictModel):
    """Peg tolerances, ISO 2768-1 class m: its length (the default 60 mm: ±0.3 mm for 30-120 mm)
    drawn uniformly, and an edge break on the peg tip's bottom edge (a 45° chamfer the model
    lacks; ISO 13715 "break sharp edges" practice, 0.1-0.3 mm; assumption like the rim's)."""

    enabled: bool | None = Field(None, description="null: on in the realistic profile only")
    length_tol: float = Field(0.0003, ge=0, description="± m on the peg length (30-120 mm)")
    edge_break: tuple[float, float] = Field((0.0001, 0.0003),
                                            description="m, range of the peg tip's edge break")


class ApproachConfig(StrictModel):
    """The last ``distance`` of the move to each probe start is executed by the impedance
    controller: a straight-line setpoint from the direction the arm comes from, at ``speed``
    and over the last ``final_distance`` at ``final_speed`` (a coarse deceleration), then the
    world's ``settle_time`` and the tare, so the guarded move starts with the controller's
    tracking error. The speeds are an assumption (a slow final approach)."""

    enabled: bool | None = Field(None, description="null: on in the realistic profile only")
    distance: float = Field(0.01, gt=0, le=0.1, description="m of the approach simulated")
    speed: float = Field(0.05, gt=0, le=0.5, description="m/s of the approach setpoint")
    final_distance: float = Field(0.002, ge=0, le=0.1, description="m at final_speed at the end")
    final_speed: float = Field(0.01, gt=0, le=0.5, description="m/s over final_distance")


class AsBuiltConfig(StrictModel):
    """The world's as-built deviations from the nominal model (each with its own switch)."""

    parts: PartToleranceConfig = Field(default_factory=PartToleranceConfig)
    camera: CameraErrorConfig = Field(default_factory=CameraErrorConfig)
    mount: MountErrorConfig = Field(default_factory=MountErrorConfig)
    kinematics: KinematicErrorConfig = Field(default_factory=KinematicErrorConfig)
    links: LinkErrorConfig = Field(default_factory=LinkErrorConfig)
    peg: PegToleranceConfig = Field(default_factory=PegToleranceConfig)
    approach: ApproachConfig = Field(default_factory=ApproachConfig)


def deviation_on(section, profile: str) -> bool:
    """A deviation's switch: its ``enabled`` if set, else on in ``realistic`` only."""
    return bool(section.enabled) if section.enabled is not None else profile == "realistic"


# ----------------------------------------------------------------------------- the draw
def scenario_stream(geometry_cfg, hole_pose: np.ndarray, rng: np.random.Generator
                    ) -> np.random.Generator:
    """The world's per-scenario stream: seeded by the geometry config, the TRUE hole pose
    (which identifies the pose index within a sweep) and a number drawn from the episode's world
    stream ``rng`` (which follows the inference seed). Distinct scenarios get distinct seeds."""
    ident = json.dumps({"geometry": geometry_cfg.model_dump(mode="json"),
                        "hole_pose": [float(v).hex() for v in np.asarray(hole_pose).ravel()]},
                       sort_keys=True)
    h = int.from_bytes(hashlib.sha256(ident.encode()).digest()[:16], "little")
    seed_part = int(rng.integers(0, 2**63))
    return np.random.default_rng(np.random.SeedSequence([h, seed_part]))


@dataclass
class AsBuilt:
    """One scenario's draw (plain numbers, m, rad): what the world is, beyond the model."""

    profile: str
    parts: dict = field(default_factory=dict)
    camera: dict = field(default_factory=dict)
    mount: dict = field(default_factory=dict)
    kinematics: dict = field(default_factory=dict)
    links: dict = field(default_factory=dict)
    peg: dict = field(default_factory=dict)
    approach: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """JSON-able record of the draw (recordings and episode summaries); the new sections
        appear only when on, so the older profiles' records are unchanged."""
        out = {"profile": self.profile, "parts": self.parts, "camera": self.camera,
               "mount": self.mount, "kinematics": self.kinematics}
        out.update({k: v for k, v in (("links", self.links), ("peg", self.peg),
                                      ("approach", self.approach)) if v})
        return out

    @property
    def delta_p_joints(self) -> np.ndarray | None:
        """(8, 3) m: joint-origin displacements (joints 1-7, flange), None when off."""
        d = self.links.get("delta_p")
        return None if d is None else np.asarray(d, dtype=np.float64)

    @property
    def delta_q(self) -> np.ndarray:
        return np.asarray(self.kinematics.get("delta_q", np.zeros(7)), dtype=np.float64)


def _draw_parts(c: PartToleranceConfig, geometry, rng) -> dict:
    d_pocket, d_peg = rng.uniform(-c.width_tol, c.width_tol, 2)
    lo, hi = c.edge_break
    return {"clearance": max(c.min_clearance, geometry.clearance + 0.5 * (d_pocket - d_peg)),
            "pocket_depth": geometry.pocket_depth + rng.uniform(-c.depth_tol, c.depth_tol),
            "block_height": geometry.block_height + rng.uniform(-c.height_tol, c.height_tol),
            "chamfer": geometry.chamfer + rng.uniform(min(lo, hi), max(lo, hi)),
            "table_z": float(rng.standard_normal() * c.table_height_sigma),
            "table_tilt": (rng.standard_normal(2) * c.table_tilt_sigma).tolist()}


def _draw_camera(c: CameraErrorConfig, intrinsics, rng) -> dict:
    K = intrinsics
    e = rng.standard_normal(6)
    return {"fx": K.fx * (1 + c.sigma_focal_rel * e[0]),
            "fy": K.fy * (1 + c.sigma_focal_rel * e[1]),
            "cx": K.cx + c.sigma_principal_rel * K.width * e[2],
            "cy": K.cy + c.sigma_principal_rel * K.height * e[3],
            "k1": c.sigma_k1 * e[4], "bias_rel": c.bias_rel * e[5]}


def _draw_mount(c: MountErrorConfig, rng) -> dict:
    e = rng.standard_normal(6)
    return {"rotvec": (e[:3] * c.sigma_rotation).tolist(),
            "translation": (e[3:] * c.sigma_translation).tolist()}


def draw_as_built(cfg: AsBuiltConfig, profile: str, geometry, intrinsics,
                  rng: np.random.Generator) -> AsBuilt:
    """One scenario's as-built draw. Each deviation draws from its own child stream, so turning
    one on or off leaves the others' draws unchanged."""
    r_parts, r_cam, r_mount, r_kin = rng.spawn(4)
    r_links, r_peg = rng.spawn(2)  # spawned after the first four: their draws stay as they were
    out = AsBuilt(profile)
    if deviation_on(cfg.parts, profile):
        out.parts = _draw_parts(cfg.parts, geometry, r_parts)
    if deviation_on(cfg.camera, profile):
        out.camera = _draw_camera(cfg.camera, intrinsics, r_cam)
    if deviation_on(cfg.mount, profile):
        out.mount = _draw_mount(cfg.mount, r_mount)
    if deviation_on(cfg.kinematics, profile):
        dq = r_kin.standard_normal(7) * cfg.kinematics.sigma_joint_offset
        out.kinematics = {"delta_q": dq.tolist()}
    if deviation_on(cfg.links, profile):
        dp = r_links.standard_normal((8, 3)) * cfg.links.sigma_translation
        out.links = {"delta_p": dp.tolist()}
    if deviation_on(cfg.peg, profile):
        lo, hi = cfg.peg.edge_break
        out.peg = {"peg_length": geometry.peg_length + r_peg.uniform(-cfg.peg.length_tol,
                                                                      cfg.peg.length_tol),
                   "edge_break": float(r_peg.uniform(min(lo, hi), max(lo, hi)))}
    if deviation_on(cfg.approach, profile):  # nothing random: the controller makes the error
        out.approach = cfg.approach.model_dump(exclude={"enabled"})
    return out


def approach_start(p_from: np.ndarray, p_goal: np.ndarray, distance: float) -> np.ndarray:
    """Where the simulated approach starts (3,) [m, W]: ``distance`` back from ``p_goal``
    towards ``p_from`` (the arm's previous position), or straight above when they coincide."""
    d = np.asarray(p_goal, float) - np.asarray(p_from, float)
    n = float(np.linalg.norm(d))
    u = d / n if n > 1e-9 else np.array([0.0, 0.0, -1.0])
    return np.asarray(p_goal, float) - min(distance, n if n > 1e-9 else distance) * u


# ----------------------------------------------------------------------------- instances
def world_geometry(geometry, draw: AsBuilt):
    """The world's own geometry instance (as built: parts, peg length), or the nominal one when
    both deviations are off."""
    if not draw.parts and not draw.peg:
        return geometry
    from bctoolkit.core.config import build

    p = draw.parts
    update = {k: float(p[k]) for k in ("clearance", "pocket_depth", "block_height", "chamfer")
              if k in p}
    if draw.peg:
        update["peg_length"] = float(draw.peg["peg_length"])
    return build("geometry", geometry.cfg.model_copy(update=update))


def table_offset(x_true: np.ndarray, draw: AsBuilt) -> np.ndarray | None:
    """The TRUE table's pose relative to its nominal one (4, 4): shifted by ``table_z`` and
    tilted about the point under the block; None when the parts deviation is off."""
    if not draw.parts:
        return None
    from bctoolkit.sim.noise import rotation_from_rotvec

    tilt = np.eye(4)
    tx, ty = draw.parts["table_tilt"]
    tilt[:3, :3] = rotation_from_rotvec([tx, ty, 0.0])
    tilt[2, 3] = draw.parts["table_z"]
    about = np.eye(4)
    about[:2, 3] = np.asarray(x_true, float)[:2]
    return about @ tilt @ np.linalg.inv(about)


def X_WO_as_built(x_true: np.ndarray, geometry_world, draw: AsBuilt) -> np.ndarray:
    """TRUE hole pose (4, 4): the as-built block on the (shifted, tilted) table at x_true."""
    from bctoolkit.core.pose import to_se3

    X = to_se3(np.asarray(x_true, float), float(geometry_world.block_height))
    T = table_offset(x_true, draw)
    return X if T is None else T @ X


def true_intrinsics(intrinsics, draw: AsBuilt):
    """The camera's TRUE pinhole intrinsics (the nominal ones when the camera deviation is off)."""
    if not draw.camera:
        return intrinsics
    from dataclasses import replace

    c = draw.camera
    return replace(intrinsics, fx=c["fx"], fy=c["fy"], cx=c["cx"], cy=c["cy"])


def distort_depth(depth: np.ndarray, K, k1: float) -> np.ndarray:
    """Image (H, W) seen through a radial distortion x_d = x_u (1 + k1 r_u²): each distorted
    pixel takes the undistorted image's nearest pixel (no mixing: depth edges stay sharp)."""
    if k1 == 0.0:
        return depth
    H, W = depth.shape
    u, v = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    xd, yd = (u - K.cx) / K.fx, (v - K.cy) / K.fy
    xu, yu = xd.copy(), yd.copy()
    for _ in range(5):  # fixed-point inverse of the distortion
        s = 1.0 + k1 * (xu * xu + yu * yu)
        xu, yu = xd / s, yd / s
    uu = np.rint(xu * K.fx + K.cx).astype(int)
    vv = np.rint(yu * K.fy + K.cy).astype(int)
    inside = (uu >= 0) & (uu < W) & (vv >= 0) & (vv < H)
    out = np.full_like(depth, np.inf)
    out[inside] = depth[vv[inside], uu[inside]]
    return out


def flying_pixels(depth: np.ndarray, p: float, threshold: float,
                  rng: np.random.Generator) -> np.ndarray:
    """Mixed pixels: with probability ``p`` a pixel at a depth edge (a 4-neighbour with a return
    differs by more than ``threshold`` m) takes a depth uniformly between its own and that
    neighbour's (the farthest such one)."""
    d = np.asarray(depth, dtype=np.float64)
    hit = np.isfinite(d) & (d > 0)
    z = np.where(hit, d, np.nan)
    pad = np.pad(z, 1, mode="edge")
    nb = np.stack([pad[:-2, 1:-1], pad[2:, 1:-1], pad[1:-1, :-2], pad[1:-1, 2:]])
    with np.errstate(invalid="ignore"):
        jump = np.where(np.isfinite(nb), nb - z[None], 0.0)
    k = np.argmax(np.abs(jump), axis=0)
    dz = np.take_along_axis(jump, k[None], axis=0)[0]
    edge = hit & (np.abs(dz) > threshold)
    a = rng.random(d.shape)
    fly = edge & (rng.random(d.shape) < p)
    return np.where(fly, d + a * dz, d)


def correlated_field(shape: tuple[int, int], length_px: float,
                     rng: np.random.Generator) -> np.ndarray:
    """Unit-variance Gaussian random field (H, W) with Gaussian correlation of ``length_px``."""
    from scipy.ndimage import gaussian_filter

    white = rng.standard_normal(shape)
    f = gaussian_filter(white, length_px, mode="reflect")
    return f / max(float(np.std(f)), 1e-12)


def wrench_in_true_sensor_frame(w_S: np.ndarray, X_SSt: np.ndarray) -> np.ndarray:
    """Wrench [f; τ] (6,) given in S about S, re-expressed in the true sensor frame S' = S ∘
    X_SSt (about its origin): f' = Rᵀ f, τ' = Rᵀ (τ − p × f)."""
    R, p = X_SSt[:3, :3], X_SSt[:3, 3]
    f, tau = w_S[:3], w_S[3:]
    return np.concatenate([R.T @ f, R.T @ (tau - np.cross(p, f))])


def true_sensor_wrench_map(X_SSt: np.ndarray) -> np.ndarray:
    """The linear map (6, 6) of :func:`wrench_in_true_sensor_frame`: w' = A w, A = [[Rᵀ, 0],
    [−Rᵀ [p]×, Rᵀ]] (one matrix product per F/T sample)."""
    R, p = np.asarray(X_SSt[:3, :3], float), np.asarray(X_SSt[:3, 3], float)
    p_x = np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
    A = np.zeros((6, 6))
    A[:3, :3] = R.T
    A[3:, :3] = -R.T @ p_x
    A[3:, 3:] = R.T
    return A
