"""World sensor models (bctoolkit.sim.noise): known answers and statistics."""

from __future__ import annotations

import numpy as np
import pytest

from bctoolkit.core.errors import ConfigError
from bctoolkit.core.observations import CameraIntrinsics
from bctoolkit.sim.noise import (
    DepthNoiseConfig,
    FTNoiseConfig,
    FTSensorModel,
    HandEyeErrorConfig,
    apply_depth_noise,
    depth_sigma,
    rotation_from_rotvec,
    sample_hand_eye_error,
)

K = CameraIntrinsics.from_fov(200, 200, 0.6)


def test_depth_sigma_follows_stereo_formula():
    cfg = DepthNoiseConfig()
    # σ = z² · subpixel / (f · b) ⊕ floor: 0.5 m -> 0.25 · 0.08 / (650 · 0.018) = 1.709 mm
    np.testing.assert_allclose(depth_sigma(0.5, cfg), np.hypot(1e-4, 0.25 * 0.08 / 11.7),
                               rtol=1e-12)
    assert depth_sigma(0.2, cfg) < depth_sigma(0.3, cfg) < depth_sigma(0.5, cfg)


def test_depth_noise_off_is_identity_with_nan_holes():
    d = np.full((200, 200), 0.3)
    d[0, 0], d[1, 1], d[2, 2] = 0.0, np.inf, np.nan
    out = apply_depth_noise(d, K, DepthNoiseConfig(enabled=False), np.random.default_rng(0))
    assert np.all(np.isnan(out[[0, 1, 2], [0, 1, 2]]))
    m = np.isfinite(out)
    assert np.array_equal(out[m], d[m]) and m.sum() == d.size - 3


def test_depth_noise_statistics_on_a_fronto_parallel_plane():
    cfg = DepthNoiseConfig(depth_units=0.0)
    z = 0.3
    out = apply_depth_noise(np.full((200, 200), z), K, cfg, np.random.default_rng(1))
    inner = out[2:-2, 2:-2]
    ok = np.isfinite(inner)
    assert abs((~ok).mean() - cfg.p_dropout) < 0.003
    np.testing.assert_allclose(np.std(inner[ok] - z), depth_sigma(z, cfg), rtol=0.05)
    assert abs(np.mean(inner[ok] - z)) < 5 * depth_sigma(z, cfg) / np.sqrt(ok.sum())


def test_depth_quantisation_and_range():
    cfg = DepthNoiseConfig(p_dropout=0.0)
    out = apply_depth_noise(np.full((200, 200), 0.25), K, cfg, np.random.default_rng(2))
    q = out[np.isfinite(out)] / cfg.depth_units
    np.testing.assert_allclose(q, np.round(q), atol=1e-6)
    near = apply_depth_noise(np.full((200, 200), 0.05), K, cfg, np.random.default_rng(2))
    assert np.all(np.isnan(near))  # below the D405's 7 cm minimum range


def test_dropouts_concentrate_at_depth_edges_and_steep_surfaces():
    cfg = DepthNoiseConfig(p_dropout=0.0)
    d = np.full((200, 200), 0.3)
    d[:, 100:] = 0.33  # a 30 mm step
    out = apply_depth_noise(d, K, cfg, np.random.default_rng(3))
    edge = np.isnan(out[5:-5, 99:101]).mean()
    flat = np.isnan(out[5:-5, 10:90]).mean()
    assert abs(edge - cfg.p_edge) < 0.1 and flat == 0.0
    # a plane seen at ~80° incidence: z grows steeply with the image row
    # (pixel pitch ≈ 0.65 mm at 0.2-0.5 m; 3.5 mm per row: incidence > 65° (> steep_angle),
    # below the edge test)
    cfg = DepthNoiseConfig(p_dropout=0.0, edge_threshold=0.01, steep_angle=1.0)
    v = np.minimum(np.arange(200, dtype=float), 80)[:, None] * np.ones((1, 200))
    steep = 0.2 + 0.0035 * v
    out = apply_depth_noise(steep, K, cfg, np.random.default_rng(4))
    miss = np.isnan(out[5:75, 5:-5]).mean()
    assert np.isnan(out[90:-5, 5:-5]).mean() == 0.0  # the flat part keeps its returns
    assert abs(miss - cfg.p_steep) < 0.1


def test_ft_model_off_is_exact_and_tare_removes_offset():
    ft = FTSensorModel(FTNoiseConfig(enabled=False), np.random.default_rng(0))
    w = np.array([0.0, 0.0, -3.14, 0.0, -6e-4, 0.0])
    for _ in range(20):
        y = ft.measure(w, 0.002)
    np.testing.assert_array_equal(y, w)
    ft.tare(10)
    np.testing.assert_array_equal(ft.measure(w, 0.002), np.zeros(6))
    np.testing.assert_allclose(ft.measure(w + [0, 0, 5, 0, 0, 0], 0.002), [0, 0, 5, 0, 0, 0])


def test_ft_noise_level_and_bias_walk():
    cfg = FTNoiseConfig(lowpass_hz=0.0, bias_walk_force=0.0, bias_walk_torque=0.0)
    ft = FTSensorModel(cfg, np.random.default_rng(5))
    y = np.array([ft.measure(np.zeros(6), 0.002) for _ in range(4000)])
    np.testing.assert_allclose(y.std(axis=0), cfg.sigma_force + cfg.sigma_torque, rtol=0.06)
    # low-pass reduces the white noise
    ft2 = FTSensorModel(FTNoiseConfig(lowpass_hz=20.0, bias_walk_force=0.0, bias_walk_torque=0.0),
                        np.random.default_rng(5))
    y2 = np.array([ft2.measure(np.zeros(6), 0.002) for _ in range(4000)])
    assert np.all(y2[100:].std(axis=0) < 0.6 * y.std(axis=0))
    # bias random walk: Var[b(T) - b(0)] = walk² T, over many independent sensors
    walk, T, dt = 0.02, 1.0, 0.01
    cfgw = FTNoiseConfig(sigma_force=[0, 0, 0], sigma_torque=[0, 0, 0], lowpass_hz=0.0,
                         bias_walk_force=walk, initial_bias_force=0.0, initial_bias_torque=0.0)
    rng = np.random.default_rng(6)
    ends = []
    for _ in range(300):
        s = FTSensorModel(cfgw, rng)
        for _ in range(int(T / dt)):
            yy = s.measure(np.zeros(6), dt)
        ends.append(yy[:3])
    np.testing.assert_allclose(np.std(ends), walk * np.sqrt(T), rtol=0.1)


def test_hand_eye_error():
    np.testing.assert_array_equal(sample_hand_eye_error(HandEyeErrorConfig(enabled=False),
                                                        np.random.default_rng(0)), np.eye(4))
    d = sample_hand_eye_error(HandEyeErrorConfig(fixed=[0, 0, 0.01, 0.001, 0, 0]),
                              np.random.default_rng(0))
    np.testing.assert_allclose(d[:3, 3], [0.001, 0, 0])
    np.testing.assert_allclose(np.arctan2(d[1, 0], d[0, 0]), 0.01)
    r = sample_hand_eye_error(HandEyeErrorConfig(), np.random.default_rng(1))
    np.testing.assert_allclose(r[:3, :3] @ r[:3, :3].T, np.eye(3), atol=1e-12)
    assert 0 < np.linalg.norm(r[:3, 3]) < 0.01
    with pytest.raises(ConfigError, match="hand_eye.fixed"):
        sample_hand_eye_error(HandEyeErrorConfig(fixed=[0.0, 0.0]), np.random.default_rng(0))


def test_rotation_from_rotvec_known_answer():
    R = rotation_from_rotvec([0, 0, np.pi / 2])
    np.testing.assert_allclose(R @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    np.testing.assert_array_equal(rotation_from_rotvec(np.zeros(3)), np.eye(3))


@pytest.mark.parametrize("kw", [{"sigma_force": [0.02, float("nan"), 0.05]},
                                {"sigma_torque": [0.001, -0.001, 0.001]},
                                {"sigma_force": [0.02, 0.05]}])
def test_ft_noise_sigmas_validated(kw):
    from pydantic import ValidationError

    from bctoolkit.sim.noise import FTNoiseConfig

    with pytest.raises(ValidationError, match=next(iter(kw))):
        FTNoiseConfig(**kw)
