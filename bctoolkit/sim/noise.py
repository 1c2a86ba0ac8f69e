"""Sensor and calibration models of the *world* (never of the estimators' forward models).

Every model can be switched off (``enabled: false`` or a zero figure); ``enabled: null`` (the
default) means on, except in the ``ideal`` world profile (``bctoolkit.sim.as_built``). Each
default cites the datasheet or paper it comes from. All randomness comes from an explicit
``np.random.Generator``.

- :class:`DepthNoiseConfig` / :func:`apply_depth_noise`: active-stereo depth error that grows
  with range (Intel RealSense D405), missing returns at depth edges and steep surfaces,
  quantisation to the depth unit, working range.
- :class:`FTNoiseConfig` / :class:`FTSensorModel`: ATI F/T white noise, bias random walk,
  first-order low-pass, tare.
- :class:`EncoderNoiseConfig`: joint encoder noise of the iiwa.
- :class:`HandEyeErrorConfig` / :func:`sample_hand_eye_error`: camera extrinsic error.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field, model_validator

from bctoolkit.core.config import NonNegativeFloat, StrictModel
from bctoolkit.core.pose import rodrigues

__all__ = ["DepthNoiseConfig", "apply_depth_noise", "depth_sigma", "FTNoiseConfig",
           "FTSensorModel", "EncoderNoiseConfig", "HandEyeErrorConfig", "sample_hand_eye_error",
           "rotation_from_rotvec"]


# ----------------------------------------------------------------------------- depth
class DepthNoiseConfig(StrictModel):
    """Wrist depth camera (Intel RealSense D405-like active/passive stereo).

    Range error: the stereo RMS error formula of Intel's "Best-Known-Methods for tuning
    RealSense D4xx" white paper (Grunnet-Jepsen et al., 2019), σ_z = z² · subpixel /
    (f_px · baseline), with the D405's 18 mm baseline and f ≈ 650 px at 1280×720 (D405
    datasheet, rev. 2022: 87°×58° FOV), and a typical subpixel RMS of 0.08; plus a floor
    ``sigma_floor``. At 0.2 m that is ≈ 0.3 mm; at 0.5 m ≈ 1.7 mm (datasheet: ±2 % at 50 cm).
    Dropouts: stereo loses returns at depth discontinuities (occlusion shadows) and on
    surfaces seen at grazing angles; ``p_edge`` and ``p_steep`` are the missing-return
    probabilities there, ``p_dropout`` the base rate. Quantisation: the D405 depth unit is
    0.1 mm (``depth_units`` default 1e-4 m). Range: D405 ideal range 7-50 cm.
    """

    enabled: bool | None = Field(None, description="null: on unless the world profile is ideal")
    baseline: float = Field(0.018, gt=0, description="stereo baseline, m (D405)")
    focal_px: float = Field(650.0, gt=0,
                            description="focal length of the stereo pair, px (D405 @1280x720)")
    subpixel: float = Field(0.08, ge=0, description="subpixel disparity RMS (Intel D4xx BKM paper)")
    sigma_floor: float = Field(1e-4, ge=0, description="range-independent RMS, m")
    p_dropout: float = Field(0.005, ge=0, le=1, description="base missing-return probability")
    p_edge: float = Field(0.5, ge=0, le=1, description="missing-return probability at depth edges")
    edge_threshold: float = Field(0.004, gt=0,
                                  description="depth jump to a 4-neighbour that marks an edge, m")
    p_steep: float = Field(0.6, ge=0, le=1,
                           description="missing-return probability on steep surfaces")
    steep_angle: float = Field(
        1.3, gt=0, le=1.5708,
        description="incidence angle beyond which a surface is steep, rad (~75 deg)")
    depth_units: float = Field(1e-4, ge=0, description="quantisation step, m (0 = off)")
    min_range: float = Field(0.07, ge=0, description="m (D405 min-Z)")
    max_range: float = Field(0.5, gt=0, description="m (D405 ideal range upper end)")

    @model_validator(mode="after")
    def _range_order(self):
        if self.min_range >= self.max_range:
            raise ValueError(f"min_range ({self.min_range} m) must be below max_range "
                             f"({self.max_range} m)")
        return self


def depth_sigma(z: np.ndarray, cfg: DepthNoiseConfig) -> np.ndarray:
    """Depth RMS error [m] at range z [m]: floor ⊕ z² · subpixel / (f · b)."""
    z = np.asarray(z, dtype=np.float64)
    return np.hypot(cfg.sigma_floor, z * z * cfg.subpixel / (cfg.focal_px * cfg.baseline))


def apply_depth_noise(depth: np.ndarray, intrinsics, cfg: DepthNoiseConfig,
                      rng: np.random.Generator, correlated: np.ndarray | None = None
                      ) -> np.ndarray:
    """Noisy depth image (H, W) [m] from a clean one; missing returns are NaN.

    ``depth`` is the renderer's camera-frame z with inf/0/NaN for no return; ``intrinsics``
    a :class:`~bctoolkit.core.observations.CameraIntrinsics`; ``correlated`` (H, W) an extra
    noise field in units of the range RMS (added to the white draw). Vectorised.
    """
    d = np.asarray(depth, dtype=np.float64).copy()
    hit = np.isfinite(d) & (d > 0)
    d[~hit] = np.nan
    if cfg.enabled is False:
        return d
    H, W = d.shape
    z = np.where(hit, d, 0.0)
    # depth edges: a 4-neighbour differs by more than the threshold (or has no return)
    pad = np.pad(np.where(hit, z, np.inf), 1, mode="edge")
    nb = np.stack([pad[:-2, 1:-1], pad[2:, 1:-1], pad[1:-1, :-2], pad[1:-1, 2:]])
    with np.errstate(invalid="ignore"):
        jump = np.abs(nb - z[None])
    edge = hit & np.any(~np.isfinite(jump) | (jump > cfg.edge_threshold), axis=0)
    # surface normals from back-projected points; incidence angle to the viewing ray
    u, v = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    fx, fy, cx, cy = intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy
    P = np.stack([(u - cx) / fx * z, (v - cy) / fy * z, z], axis=-1)
    du = np.gradient(P, axis=1)
    dv = np.gradient(P, axis=0)
    n = np.cross(du, dv)
    nn = np.linalg.norm(n, axis=-1)
    ray = P / np.maximum(np.linalg.norm(P, axis=-1, keepdims=True), 1e-12)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos_inc = np.abs(np.sum(n * ray, axis=-1)) / nn
    steep = hit & ~edge & (nn > 0) & (cos_inc < np.cos(cfg.steep_angle))
    p_miss = np.full((H, W), cfg.p_dropout)
    p_miss[edge] = np.maximum(p_miss[edge], cfg.p_edge)
    p_miss[steep] = np.maximum(p_miss[steep], cfg.p_steep)
    miss = rng.random((H, W)) < p_miss
    white = rng.standard_normal((H, W))
    if correlated is not None:
        white = white + correlated
    noisy = z + white * depth_sigma(z, cfg)
    if cfg.depth_units > 0:
        noisy = np.round(noisy / cfg.depth_units) * cfg.depth_units
    out_of_range = (noisy < cfg.min_range) | (noisy > cfg.max_range)
    keep = hit & ~miss & ~out_of_range
    return np.where(keep, noisy, np.nan)


# ----------------------------------------------------------------------------- F/T
class FTNoiseConfig(StrictModel):
    """ATI Gamma SI-130-10-like six-axis F/T sensor (ATI F/T transducer datasheet: resolution
    1/40 N for Fx, Fy, 1/20 N for Fz, 1/800 N·m torque with the Net F/T; ATI quotes the
    noise as about the resolution, so the white noise σ is set to these figures).

    Bias drift: a random walk of ``bias_walk_force`` N/√s (thermal drift of strain-gauge
    sensors, ATI F/T manual §"Drift": tare frequently); low-pass: first-order IIR with cut-off
    ``lowpass_hz`` (the Net F/T offers selectable low-pass filters, ~0.9 Hz-2.7 kHz). The
    sensor is tared (biased) in free space before each probe.
    """

    enabled: bool | None = Field(None, description="null: on unless the world profile is ideal")
    sigma_force: list[NonNegativeFloat] = Field(
        default_factory=lambda: [0.025, 0.025, 0.05], min_length=3, max_length=3,
        description="white noise σ per force axis, N")
    sigma_torque: list[NonNegativeFloat] = Field(
        default_factory=lambda: [0.00125, 0.00125, 0.00125], min_length=3, max_length=3,
        description="white noise σ per torque axis, N·m")
    bias_walk_force: float = Field(0.02, ge=0, description="bias random walk, N/√s")
    bias_walk_torque: float = Field(0.001, ge=0, description="bias random walk, N·m/√s")
    initial_bias_force: float = Field(1.0, ge=0, description="σ of the untared offset, N")
    initial_bias_torque: float = Field(0.05, ge=0, description="σ of the untared offset, N·m")
    lowpass_hz: float = Field(200.0, ge=0, description="first-order low-pass cut-off, Hz (0 = off)")


class FTSensorModel:
    """Stateful F/T measurement model: y = LPF(w + b(t) + n) - tare (sensor frame S).

    ``measure(w_true, dt)`` advances the bias random walk and the filter by one sample.
    ``tare(n)`` stores the mean of the last ``n`` *untared* readings as the offset.
    """

    def __init__(self, cfg: FTNoiseConfig, rng: np.random.Generator):
        from collections import deque

        self.cfg = cfg
        self.rng = rng
        on = cfg.enabled is not False
        self.sigma = np.array(list(cfg.sigma_force) + list(cfg.sigma_torque)) if on else np.zeros(6)
        self.walk = (np.array([cfg.bias_walk_force] * 3 + [cfg.bias_walk_torque] * 3) if on
                     else np.zeros(6))
        self._noisy = bool(np.any(self.sigma > 0) or np.any(self.walk > 0))
        b0 = (np.array([cfg.initial_bias_force] * 3 + [cfg.initial_bias_torque] * 3) if on
              else np.zeros(6))
        self.bias = rng.standard_normal(6) * b0
        self.offset = np.zeros(6)
        self.fc = cfg.lowpass_hz if on else 0.0
        self._alpha = {}
        self.y = None  # filter state (untared)
        self.history = deque(maxlen=64)

    def reset_filter(self) -> None:
        self.y = None
        self.history.clear()

    def measure(self, w_true: np.ndarray, dt: float) -> np.ndarray:
        """Tared measurement (6,) [f; τ] in S of the true wrench ``w_true`` (6,)."""
        if self._noisy:
            n = self.rng.standard_normal(12)
            self.bias = self.bias + n[:6] * self.walk * np.sqrt(dt)
            raw = w_true + self.bias + n[6:] * self.sigma
        else:
            raw = w_true + self.bias
        if self.y is None or self.fc <= 0:
            self.y = raw
        else:
            a = self._alpha.get(dt)
            if a is None:
                a = self._alpha[dt] = 1.0 - np.exp(-2.0 * np.pi * self.fc * dt)
            self.y = self.y + a * (raw - self.y)
        self.history.append(self.y)
        return self.y - self.offset

    def tare(self, n: int = 10) -> np.ndarray:
        """Set the offset to the mean of the last ``n`` untared readings; returns it."""
        if self.history:
            self.offset = np.mean(list(self.history)[-n:], axis=0)
        return self.offset


# ----------------------------------------------------------------------------- encoders
class EncoderNoiseConfig(StrictModel):
    """Joint position measurement noise. The LBR iiwa 14 R820 has output-side joint torque and
    position sensing with a pose repeatability of ±0.15 mm (ISO 9283, KUKA spec sheet); at
    ~0.8 m reach that is ~1e-4 rad of joint error in all. ``sigma`` is the white noise per
    joint per sample, ``offset_sigma`` a per-episode constant offset (zero-point error)."""

    enabled: bool | None = Field(None, description="null: on unless the world profile is ideal")
    sigma: float = Field(2e-5, ge=0, description="rad, white, per joint and sample")
    offset_sigma: float = Field(5e-5, ge=0, description="rad, per-episode constant per joint")


# ----------------------------------------------------------------------------- hand-eye
class HandEyeErrorConfig(StrictModel):
    """Camera extrinsic (hand-eye) calibration error: the TRUE camera pose in the tool frame is
    the nominal X_TC ∘ δ with δ drawn once per world. Typical residuals of Tsai-Lenz /
    Park-Martin hand-eye calibration with a wrist RGB-D camera are 1-2 mm and 0.2-0.5°
    (e.g. Enebuse et al., IEEE Access 2021, comparative review of hand-eye calibration).
    ``fixed`` (6: rotation vector rad, translation m) overrides the random draw."""

    enabled: bool | None = Field(None, description="null: on unless the world profile is ideal")
    sigma_translation: float = Field(0.0015, ge=0, description="m per axis")
    sigma_rotation: float = Field(0.005, ge=0, description="rad per axis (~0.3 deg)")
    fixed: list[float] | None = Field(None,
                                      description="[rx, ry, rz, tx, ty, tz] instead of a draw")


def rotation_from_rotvec(r) -> np.ndarray:
    """Rotation matrix (3, 3) of a rotation vector r [rad] (axis r/|r|, angle |r|)."""
    r = np.asarray(r, dtype=np.float64)
    th = np.linalg.norm(r)
    if th < 1e-15:
        return np.eye(3)
    return rodrigues(r / th, np.sin(th), np.cos(th))


def sample_hand_eye_error(cfg: HandEyeErrorConfig, rng: np.random.Generator) -> np.ndarray:
    """δ (4, 4): the calibration error, X_TC_true = X_TC_nominal @ δ."""
    d = np.eye(4)
    if cfg.enabled is False:
        return d
    if cfg.fixed is not None:
        e = np.asarray(cfg.fixed, dtype=np.float64)
        if e.shape != (6,):
            from bctoolkit.core.errors import ConfigError

            raise ConfigError("hand_eye.fixed: expected 6 numbers [rx, ry, rz, tx, ty, tz]")
    else:
        e = np.concatenate([rng.standard_normal(3) * cfg.sigma_rotation,
                            rng.standard_normal(3) * cfg.sigma_translation])
    d[:3, :3] = rotation_from_rotvec(e[:3])
    d[:3, 3] = e[3:]
    return d
